// The denormal cliff (issue 12 item 1): one AdamW step over a critic-sized parameter vector whose
// moments have decayed into the subnormal range under zero gradients (the state of parameters that
// stopped receiving gradient, e.g. behind dead ReLU units), with subnormals flushed (the default,
// AdamWConfig::flush_denormals) and with IEEE gradual underflow (flush_denormals = false, what
// PyTorch does by default), beside the same step on moments in the normal range.
//
// On Intel cores every operation on a subnormal takes a microcode assist, so the IEEE step is many
// times slower; AMD Zen cores handle most subnormals in hardware. The ratio ieee / flushed, read
// from one run, is the figure to quote.

#include <benchmark/benchmark.h>

#include <limits>

#include "bench_support.hpp"
#include "simba/core/denormals.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/optim/adamw.hpp"

namespace {

using simba::Index;

// About the size of a SimBa critic at the paper's widths (h512, 2 blocks: 4.4 M parameters) would
// take long per iteration; 1 M keeps each step near a millisecond and far outside every cache.
constexpr Index kParameters = Index{1} << 20;

enum class State { kNormal, kSubnormalFlushed, kSubnormalIeee };

void BM_AdamWStep(benchmark::State& state, State which) {
  simba::ParameterStore<float> store;
  store.declare("w", kParameters, 1);
  store.allocate();
  simba::Rng rng(1);
  simba::fill_uniform(store.values(), rng, -1.0, 1.0);

  simba::AdamWConfig config;
  config.flush_denormals = which != State::kSubnormalIeee;
  simba::AdamW<float> opt(store, config);

  // Moments: spread over the subnormal range (smallest normal down to ~1e-43), or over a normal
  // range; gradients zero for the subnormal states (no gradient reaches these parameters) and
  // random for the normal one.
  simba::Vector<float> m(kParameters), v(kParameters);
  const float smallest = std::numeric_limits<float>::min();
  for (Index i = 0; i < kParameters; ++i) {
    const float f = 1.0f / static_cast<float>(1 + i % 1000);
    m(i) = which == State::kNormal ? 1e-3f * f : smallest * f;
    v(i) = which == State::kNormal ? 1e-6f * f : smallest * f;
  }
  if (which == State::kNormal)
    simba::fill_uniform(store.grads(), rng, -1e-3, 1e-3);
  else
    store.grads().setZero();

  for (auto _ : state) {
    // Every step starts from the same state: flushed steps would otherwise zero the moments once
    // and then time arithmetic on zeros.
    state.PauseTiming();
    opt.set_state(m, v, 1000);
    state.ResumeTiming();
    opt.step();
    benchmark::DoNotOptimize(store.values().data());
    benchmark::ClobberMemory();
  }
  state.counters["subnormal_cpu_support"] = simba::FlushDenormalsScope::supported ? 1 : 0;
  state.SetItemsProcessed(state.iterations() * kParameters);
}

}  // namespace

BENCHMARK_CAPTURE(BM_AdamWStep, normal_moments, State::kNormal)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_AdamWStep, subnormal_moments_flushed, State::kSubnormalFlushed)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_AdamWStep, subnormal_moments_ieee, State::kSubnormalIeee)
    ->Unit(benchmark::kMicrosecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  simba_bench::add_build_context();
  simba_bench::set_threads(1);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
