// Shared pieces of the benchmark programs: thread control, FLOP counts, counters, fixed inputs.
#pragma once

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "product_lists.hpp"
#include "simba/core/gemm_bf16.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

#ifdef EIGEN_USE_BLAS
extern "C" void openblas_set_num_threads(int num_threads);
#endif

namespace simba_bench {

using simba::Index;
using Mat = simba::Matrix<float>;

// The batch size of every network benchmark (the paper's).
inline constexpr Index kBatch = 256;

// Sets the number of threads the products use: Eigen's OpenMP threads, and OpenBLAS's own pool
// when Eigen forwards its products to BLAS (SIMBA_USE_BLAS=ON).
inline void set_threads(int threads) {
  Eigen::setNbThreads(threads);
#ifdef EIGEN_USE_BLAS
  openblas_set_num_threads(threads);
#endif
}

// Names the product backend in every benchmark's JSON context.
inline void add_build_context() {
#if defined(SIMBA_USE_ONEDNN)
  benchmark::AddCustomContext("gemm_backend", "oneDNN (SIMBA_USE_ONEDNN)");
#elif defined(EIGEN_USE_BLAS)
  benchmark::AddCustomContext("gemm_backend", "OpenBLAS via EIGEN_USE_BLAS");
#else
  benchmark::AddCustomContext("gemm_backend",
                              "Eigen " EIGEN_MAKESTRING(EIGEN_WORLD_VERSION) "." EIGEN_MAKESTRING(
                                  EIGEN_MAJOR_VERSION) "." EIGEN_MAKESTRING(EIGEN_MINOR_VERSION));
#endif
}

// SIMBA_BENCH_BF16=1 in the environment: bfloat16 products (simba::gemm::set_bf16) for the whole
// run, so one binary of a oneDNN build times both f32 and bf16 under the same benchmark names
// (benchmarks/compare.py's ours-onednn-bf16 column). Unset, empty or "0": float products. Call
// once at the start of main, before any product runs. Contract: if bf16 is asked for and
// set_bf16 refuses it (no SIMBA_USE_ONEDNN, no AVX512_BF16/AMX, reference kernel only), prints
// the reason and exits with status 2, so a comparison never reports float times as bf16 ones.
// Also names the products' precision in every benchmark's JSON context ("products").
inline void apply_bf16_env() {
  const char* v = std::getenv("SIMBA_BENCH_BF16");
  const bool want = v != nullptr && v[0] != '\0' && std::strcmp(v, "0") != 0;
  if (want) {
    std::string why;
    if (!simba::gemm::set_bf16(true, &why)) {
      std::fprintf(stderr, "SIMBA_BENCH_BF16=%s: bf16 products unavailable: %s\n", v, why.c_str());
      std::exit(2);
    }
  }
  benchmark::AddCustomContext("products",
                              want ? "bf16 inputs, f32 accumulate (oneDNN matmul)" : "f32");
}

// --- FLOP counts, from the product lists of product_lists.hpp.
inline double linear_flops(Index in, Index out, Index batch) {
  return total_flops(forward_gemms({{in, out}}, batch));
}

// Matrix-product FLOPs of one forward and of the backward that trains it.
struct NetworkFlops {
  double forward = 0;
  double backward = 0;  // weight gradients of every layer + input gradients of all but the first
  double forward_backward() const { return forward + backward; }
};

inline NetworkFlops network_flops(const Layers& layers, Index batch) {
  return {total_flops(forward_gemms(layers, batch)),
          total_flops(backward_gemms(layers, batch, true))};
}

// Adds the counters every network benchmark reports: `FLOPS` (matrix-product FLOPs per second of
// wall time) and `GFLOP` (per iteration, for reading the table).
inline void set_flop_counters(benchmark::State& state, double flops_per_iteration) {
  state.counters["FLOPS"] =
      benchmark::Counter(flops_per_iteration, benchmark::Counter::kIsIterationInvariantRate,
                         benchmark::Counter::OneK::kIs1000);
  state.counters["GFLOP"] = benchmark::Counter(flops_per_iteration * 1e-9);
}

// A rows x cols matrix of standard normal draws from a fixed seed.
inline Mat random_matrix(Index rows, Index cols, std::uint64_t seed) {
  simba::Rng rng(seed);
  Mat m(rows, cols);
  simba::fill_standard_normal(m, rng);
  return m;
}

// The thread counts every benchmark runs at (argument "threads").
inline void thread_args(benchmark::internal::Benchmark* b) {
  b->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
}

}  // namespace simba_bench
