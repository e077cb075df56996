// The ceilings the network benchmarks are compared against, measured in the same process:
//   fma_peak/threads:n             AVX-512 (else AVX2) FMA chains with 16 independent accumulators
//                                  per thread: the FP32 arithmetic peak
//   sgemm_<backend>/<shape>/...    one SGEMM at a shape of the critic (d_in 91, h 512, batch 256)
//   gemms_<backend>/<net>/...      every product of one forward+backward of a network, in order:
//                                  the time a network would take if only its GEMMs cost anything;
//                                  sac_paper and sac_small: every product of one SAC update
// <backend> is `eigen` (Eigen's own kernels; in a SIMBA_USE_BLAS build these go to OpenBLAS too,
// see the gemm_backend context), `openblas` (cblas_sgemm, linked directly) or `onednn`
// (dnnl_sgemm, linked directly where CMake finds oneDNN, whatever SIMBA_USE_ONEDNN says).
// Shapes tiny_* are a small network's (hidden 64, batch 100), where call overheads dominate.
// OpenBLAS picks its kernels from OPENBLAS_CORETYPE: unset it to get the AVX-512 (SkylakeX /
// Cooperlake) kernels on this machine, whose environment sets it to Haswell (AVX2).
#include <benchmark/benchmark.h>
#include <immintrin.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <string>
#include <vector>

#include "bench_support.hpp"
#include "gemm_sets.hpp"

namespace {

using simba_bench::Gemm;
using simba_bench::Index;
using simba_bench::kBatch;
using simba_bench::network_gemms;
using simba_bench::Op;
using simba_bench::Operands;
using simba_bench::sac_update_gemms;
using simba_bench::simba_layers;

// --- FMA peak. Each iteration runs kAccumulators independent FMA chains, enough to cover the FMA
// latency (4 cycles) times the number of FMA pipes (2) with room to spare. acc = acc * a + b with
// a slightly below 1 keeps the values finite and normal.
constexpr int kAccumulators = 16;

#if defined(__AVX512F__)
using Vec = __m512;
constexpr int kLanes = 16;
inline Vec vset1(float x) { return _mm512_set1_ps(x); }
inline Vec vfma(Vec a, Vec b, Vec c) { return _mm512_fmadd_ps(a, b, c); }
inline Vec vadd(Vec a, Vec b) { return _mm512_add_ps(a, b); }
inline float vsum(Vec a) { return _mm512_reduce_add_ps(a); }
const char* const kIsa = "AVX-512";
#else
using Vec = __m256;
constexpr int kLanes = 8;
inline Vec vset1(float x) { return _mm256_set1_ps(x); }
inline Vec vfma(Vec a, Vec b, Vec c) { return _mm256_fmadd_ps(a, b, c); }
inline Vec vadd(Vec a, Vec b) { return _mm256_add_ps(a, b); }
inline float vsum(Vec a) {
  alignas(32) float v[8];
  _mm256_store_ps(v, a);
  return v[0] + v[1] + v[2] + v[3] + v[4] + v[5] + v[6] + v[7];
}
const char* const kIsa = "AVX2";
#endif

constexpr double kFlopsPerFmaIteration = 2.0 * kLanes * kAccumulators;

[[gnu::noinline]] float fma_chains(long iterations, float seed) {
  const Vec a = vset1(0.9999999f), b = vset1(1e-7f);
  Vec acc[kAccumulators];
  for (int i = 0; i < kAccumulators; ++i) acc[i] = vset1(seed + static_cast<float>(i));
  for (long it = 0; it < iterations; ++it) {
#pragma GCC unroll 16
    for (int i = 0; i < kAccumulators; ++i) acc[i] = vfma(acc[i], a, b);
  }
  Vec total = acc[0];
  for (int i = 1; i < kAccumulators; ++i) total = vadd(total, acc[i]);
  return vsum(total);
}

void fma_peak(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  constexpr long kIterations = 1 << 20;  // about 2 ms per thread
  float sink = 0;
  for (auto _ : state) {
    float partial = 0;
#ifdef _OPENMP
#pragma omp parallel num_threads(threads) reduction(+ : partial)
    partial += fma_chains(kIterations, static_cast<float>(omp_get_thread_num()));
#else
    // Without OpenMP the peak is one core's, whatever `threads` says (the label says so).
    partial += fma_chains(kIterations, 0.0f);
#endif
    sink += partial;
  }
  benchmark::DoNotOptimize(sink);
  simba_bench::set_flop_counters(state, kFlopsPerFmaIteration * kIterations * threads);
#ifdef _OPENMP
  state.SetLabel(kIsa);
#else
  state.SetLabel(std::string(kIsa) + ", 1 thread (no OpenMP)");
#endif
}

void run_gemm(benchmark::State& state, Gemm g, simba_bench::Backend backend) {
  simba_bench::set_gemm_threads(static_cast<int>(state.range(0)));
  Operands ops(g);
  auto once = [&] { ops.run(backend); };
  once();
  for (auto _ : state) {
    once();
    benchmark::DoNotOptimize(ops.c.data());
  }
  simba_bench::set_flop_counters(state, g.flops());
}

void run_network_gemms(benchmark::State& state, std::vector<Gemm> gemms,
                       simba_bench::Backend backend) {
  simba_bench::run_gemm_set(state, gemms, backend, static_cast<int>(state.range(0)));
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::RegisterBenchmark("fma_peak", fma_peak)->Apply(simba_bench::thread_args);

  const Index h = 512, e = 2048, b = kBatch;
  const std::vector<Gemm> shapes = {
      {"embed_fwd_512x256x91", Op::kNN, h, b, 91, false},
      {"fc1_fwd_2048x256x512", Op::kNN, e, b, h, false},
      {"fc2_fwd_512x256x2048", Op::kNN, h, b, e, false},
      {"fc1_dw_2048x512x256", Op::kNT, e, h, b, true},
      {"fc2_dw_512x2048x256", Op::kNT, h, e, b, true},
      {"fc1_dx_512x256x2048", Op::kTN, h, b, e, false},
      {"fc2_dx_2048x256x512", Op::kTN, e, b, h, false},
      {"tiny_fwd_64x100x64", Op::kNN, 64, 100, 64, false},
      {"tiny_dw_64x64x100", Op::kNT, 64, 64, 100, true},
      {"tiny_dx_64x100x64", Op::kTN, 64, 100, 64, false},
  };
  for (simba_bench::Backend backend : simba_bench::gemm_backends()) {
    const std::string name = simba_bench::backend_name(backend);
    for (const Gemm& g : shapes)
      benchmark::RegisterBenchmark(("sgemm_" + name + "/" + g.name).c_str(), run_gemm, g, backend)
          ->Apply(simba_bench::thread_args);
  }

  const std::pair<const char*, std::vector<Gemm>> nets[] = {
      {"critic91", network_gemms(simba_layers(91, 512, 2, 1, 1), kBatch)},
      {"critic261", network_gemms(simba_layers(261, 512, 2, 1, 1), kBatch)},
      {"actor91", network_gemms(simba_layers(91, 128, 1, 2, 6), kBatch)},
      {"tiny4", network_gemms(simba_layers(4, 64, 1, 1, 1), kBatch)},
      // bench_sac's cases: sac_paper obs 85, act 6; sac_small obs 3, act 1.
      {"sac_paper",
       sac_update_gemms(simba_layers(85, 128, 1, 2, 6), simba_layers(91, 512, 2, 1, 1), kBatch)},
      {"sac_small",
       sac_update_gemms(simba_layers(3, 64, 1, 2, 1), simba_layers(4, 64, 1, 1, 1), kBatch)},
  };
  for (simba_bench::Backend backend : simba_bench::gemm_backends()) {
    const std::string backend_name = simba_bench::backend_name(backend);
    for (const auto& [name, gemms] : nets)
      benchmark::RegisterBenchmark(("gemms_" + backend_name + "/" + name).c_str(),
                                   run_network_gemms, gemms, backend)
          ->Apply(simba_bench::thread_args);
  }

  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  simba_bench::add_build_context();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
