// Column-block parallelism for the layers' elementwise passes (issue 12, item 4).
//
// for_column_blocks(cols, rows, f) calls f(begin, count) over a partition of [0, cols) into
// contiguous blocks, in order of begin: block b of t is [cols * b / t, cols * (b + 1) / t). Every
// column is in exactly one block, and no block is empty. It runs the blocks on t = min(
// Eigen::nbThreads(), cols) OpenMP threads when all of these hold, and otherwise calls f(0, cols)
// once on the calling thread:
//   - the program is compiled with OpenMP (_OPENMP; without it every pass is serial),
//   - Eigen::nbThreads() > 1 (the thread count the GEMMs use: Eigen::setNbThreads),
//   - the caller is not already inside a parallel region (no nested teams),
//   - rows * cols >= kMinParallelElements.
// The threshold (an estimate, not tuned): starting and joining a team costs a few microseconds, of
// the order of one core's time for a cheap pass over 32768 floats (128 KiB), so smaller passes
// (acting on a few observations, the Pendulum-sized networks) stay serial. At the critic's widths
// (512 x 256 = 131072) each pass is worth splitting. The blocks also follow Eigen's GEMM, which
// gives its thread i the i-th of t blocks of the product's columns (Parallelizer.h; it rounds the
// block width down to a multiple of 4): with schedule(static), thread i here gets block i, so a
// pass after a product mostly reads the columns the same thread has just written, in its cache.
//
// The caller's contract, which makes the result bit-identical to f(0, cols) at any thread count:
// f(begin, count) touches only columns [begin, begin + count) of what it writes, and each column's
// arithmetic does not depend on the others (per-column or elementwise work). Reductions across
// columns (a bias gradient's row sums) must not be split by columns. f must not throw (an
// exception cannot leave an OpenMP region). Nothing is allocated on the heap. Several threads may
// call it at once (each gets its own team, as with Eigen's GEMM).
#pragma once

#include <Eigen/Core>
#include <algorithm>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "simba/core/types.hpp"

namespace simba {

// Passes with fewer elements run serially (see the header comment).
inline constexpr Index kMinParallelElements = 32768;

// The number of blocks for_column_blocks uses for a rows x cols pass: 1 when it runs serially.
inline int column_block_count(Index cols, Index rows) {
#ifdef _OPENMP
  const int threads = Eigen::nbThreads();
  if (threads <= 1 || cols < 2 || rows * cols < kMinParallelElements || omp_in_parallel()) {
    return 1;
  }
  return static_cast<int>(std::min<Index>(threads, cols));
#else
  (void)cols;
  (void)rows;
  return 1;
#endif
}

template <class F>
void for_column_blocks(Index cols, Index rows, F&& f) {
  const int blocks = column_block_count(cols, rows);
  if (blocks <= 1) {
    f(Index(0), cols);
    return;
  }
#ifdef _OPENMP
#pragma omp parallel for num_threads(blocks) schedule(static)
  for (int b = 0; b < blocks; ++b) {
    const Index begin = cols * b / blocks;
    const Index end = cols * (b + 1) / blocks;
    f(begin, end - begin);
  }
#endif
}

}  // namespace simba
