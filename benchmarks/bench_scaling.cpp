// How the critic's forward+backward cost grows with width and batch, next to its own GEMMs run
// alone (the ceiling). d_in 91, 2 blocks, expansion 4; loss mean((q - y)^2).
//   critic_fwd_bwd/width:W/batch:B/threads:n   zero_grad + forward + backward of simba::Critic
//   gemms_openblas/width:W/batch:B/threads:n   the same products through cblas_sgemm
//   gemms_eigen/width:W/batch:B/threads:n      the same products through Eigen
// Widths 64..1024 at batch 256 and batches 32..1024 at width 512. benchmarks/scaling.sh runs it
// and draws the plot.
#include <benchmark/benchmark.h>

#include <set>
#include <string>
#include <utility>

#include "bench_support.hpp"
#include "gemm_sets.hpp"
#include "simba/rl/networks.hpp"

namespace {

using simba_bench::Index;
using simba_bench::Mat;

constexpr Index kInput = 91, kActions = 6, kBlocks = 2;

void critic_fwd_bwd(benchmark::State& state) {
  const Index width = state.range(0), batch = state.range(1);
  simba_bench::set_threads(static_cast<int>(state.range(2)));
  simba::Rng rng(1);
  simba::Critic<float> critic(kInput - kActions, kActions,
                              simba::NetworkConfig{"simba", width, kBlocks}, rng);
  const Mat x = simba_bench::random_matrix(kInput, batch, 2);
  const Mat y = simba_bench::random_matrix(1, batch, 3);
  Mat dq(1, batch);
  auto once = [&] {
    critic.params().zero_grad();
    const Mat& q = critic.forward(x);
    dq.noalias() = (q - y) * (2.0f / static_cast<float>(batch));
    benchmark::DoNotOptimize(critic.backward(dq).data());
  };
  once();
  for (auto _ : state) once();
  simba_bench::set_flop_counters(
      state,
      simba_bench::network_flops(simba_bench::simba_layers(kInput, width, kBlocks, 1, 1), batch)
          .forward_backward());
}

void gemms(benchmark::State& state, bool openblas) {
  const Index width = state.range(0), batch = state.range(1);
  simba_bench::run_gemm_set(
      state,
      simba_bench::network_gemms(simba_bench::simba_layers(kInput, width, kBlocks, 1, 1), batch),
      openblas ? simba_bench::Backend::kOpenBlas : simba_bench::Backend::kEigen,
      static_cast<int>(state.range(2)));
}

void shapes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"width", "batch", "threads"});
  std::set<std::pair<Index, Index>> cases;
  for (Index w : {64, 128, 256, 512, 1024}) cases.insert({w, 256});
  for (Index n : {32, 64, 128, 256, 512, 1024}) cases.insert({512, n});
  for (int threads : {1, 2})
    for (const auto& [w, n] : cases) b->Args({w, n, threads});
  b->UseRealTime()->Unit(benchmark::kMillisecond);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::RegisterBenchmark("critic_fwd_bwd", critic_fwd_bwd)->Apply(shapes);
  if (simba_bench::kHaveOpenBlas)
    benchmark::RegisterBenchmark("gemms_openblas", gemms, true)->Apply(shapes);
  benchmark::RegisterBenchmark("gemms_eigen", gemms, false)->Apply(shapes);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  simba_bench::add_build_context();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
