// The oneDNN backend of simba/core/gemm.hpp's float products (SIMBA_USE_ONEDNN): dnnl_sgemm.
//
// Enabled by defining SIMBA_USE_ONEDNN and linking oneDNN (CMake: DNNL::dnnl from
// find_package(dnnl CONFIG), Debian: libdnnl-dev); the project's programs get both from
// -DSIMBA_USE_ONEDNN=ON. Without the macro this header declares nothing, so that it compiles
// alone on a machine without oneDNN.
//
// dnnl_sgemm is row-major. A column-major m x n matrix with leading dimension ld is, in the same
// memory, the row-major n x m matrix of its transpose with the same ld, so each column-major
// product is computed as the row-major product of the transposes:
//   C  = A B    <=>  C^T = B^T A^T   dnnl_sgemm('N', 'N', n, m, k, 1, B, ldb, A, lda, 0, C, ldc)
//   C += A B^T  <=>  C^T += B A^T    dnnl_sgemm('T', 'N', n, m, k, 1, B, ldb, A, lda, 1, C, ldc)
//   C  = A^T B  <=>  C^T = B^T A     dnnl_sgemm('N', 'T', n, m, k, 1, B, ldb, A, lda, 0, C, ldc)
// (in each, B's memory read as row-major is B^T, A's is A^T; 'T' transposes it back).
//
// Every layout and shape goes to oneDNN: none was measured slower than Eigen, so none is routed
// back. bench_gemm, 1 thread, medians of 5, GFLOP/s of CPU time (a shared, loaded 2-core AMD EPYC
// Zen 5), Eigen / OpenBLAS / oneDNN: critic (d_in 91, h 512, batch 256) forward 149-156 / 198-204
// / 218-225, weight gradient 136-147 / 209-211 / 198-221, input gradient 150-158 / 192-200 /
// 197-211, all 17 products of its forward+backward 132 / 187 / 192; small (64 x 64, batch 100)
// 137 / 164-205 / 164-205.
//
// Threads: Debian's oneDNN runs on OpenMP with omp_get_max_threads() threads. Each call first sets
// the calling thread's OpenMP thread count to Eigen::nbThreads() (what the programs' --threads and
// a user's Eigen::setNbThreads set), so that oneDNN's products use as many threads as Eigen's
// would; this changes the caller's omp_get_max_threads() as a side effect. In a program compiled
// without OpenMP (no _OPENMP) the count cannot be set from here: oneDNN then follows
// OMP_NUM_THREADS (default: every core).
//
// Allocation: dnnl_sgemm allocates its packing buffer on every call and frees it before returning
// (oneDNN 2.6.3 measured with posix_memalign/malloc interposed, after warm-up: on 1 thread one
// posix_memalign per call, 74 KB at every critic shape up to 2.5 MB at 512 x 2048 x 256; on 2
// threads 2-6 posix_memalign and 1 malloc per call). The C API has no scratchpad argument, so this
// cannot be avoided here; the allocation tests count operator new and Eigen's mallocs only and do
// not see these (the README's Limits say so).
#pragma once

#ifdef SIMBA_USE_ONEDNN

#include <dnnl.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <Eigen/Core>
#include <stdexcept>
#include <string>

#include "simba/core/types.hpp"

namespace simba {
namespace gemm {
namespace onednn {

// Makes oneDNN's OpenMP thread count Eigen's (see the header comment).
inline void follow_eigen_threads() {
#ifdef _OPENMP
  const int threads = Eigen::nbThreads();
  if (omp_get_max_threads() != threads) omp_set_num_threads(threads);
#endif
}

// Row-major dnnl_sgemm C = op(A) op(B) + beta C (C: m x n), throwing std::runtime_error with the
// call's arguments when oneDNN refuses them.
inline void row_major_sgemm(char transa, char transb, Index m, Index n, Index k, const float* a,
                            Index lda, const float* b, Index ldb, float beta, float* c, Index ldc) {
  if (m == 0 || n == 0) return;
  if (k == 0) {
    // C = beta C: nothing to add. Done here, as oneDNN's handling of k = 0 is not documented.
    if (beta == 0.0f) {
      for (Index i = 0; i < m; ++i)
        for (Index j = 0; j < n; ++j) c[i * ldc + j] = 0.0f;
    }
    return;
  }
  follow_eigen_threads();
  const dnnl_status_t status =
      dnnl_sgemm(transa, transb, m, n, k, 1.0f, a, lda, b, ldb, beta, c, ldc);
  if (status != dnnl_success) {
    throw std::runtime_error("simba::gemm (oneDNN): dnnl_sgemm(" + std::string(1, transa) + ", " +
                             std::string(1, transb) + ", M=" + std::to_string(m) +
                             ", N=" + std::to_string(n) + ", K=" + std::to_string(k) +
                             ", lda=" + std::to_string(lda) + ", ldb=" + std::to_string(ldb) +
                             ", ldc=" + std::to_string(ldc) + ") failed with status " +
                             std::to_string(static_cast<int>(status)));
  }
}

// Column-major, as gemm.hpp's functions: A, B, C with leading dimensions lda, ldb, ldc.
// C = A B (A: m x k, B: k x n).
inline void multiply(const float* a, Index lda, const float* b, Index ldb, float* c, Index ldc,
                     Index m, Index n, Index k) {
  row_major_sgemm('N', 'N', n, m, k, b, ldb, a, lda, 0.0f, c, ldc);
}
// C += A B^T (A: m x k, B: n x k).
inline void multiply_add_transposed_rhs(const float* a, Index lda, const float* b, Index ldb,
                                        float* c, Index ldc, Index m, Index n, Index k) {
  row_major_sgemm('T', 'N', n, m, k, b, ldb, a, lda, 1.0f, c, ldc);
}
// C = A^T B (A: k x m, B: k x n).
inline void multiply_transposed_lhs(const float* a, Index lda, const float* b, Index ldb, float* c,
                                    Index ldc, Index m, Index n, Index k) {
  row_major_sgemm('N', 'T', n, m, k, b, ldb, a, lda, 0.0f, c, ldc);
}

}  // namespace onednn
}  // namespace gemm
}  // namespace simba

#endif  // SIMBA_USE_ONEDNN
