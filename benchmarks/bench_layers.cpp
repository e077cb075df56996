// Each layer alone at the critic's sizes, batch 256: predict, forward and forward+backward, at 1
// and 2 threads. Names are <layer>/<item>/threads:<n>.
//   linear91x512    Linear(91 -> 512)       the critic's embedding
//   linear512x2048  Linear(512 -> 2048)     a block's fc1
//   linear2048x512  Linear(2048 -> 512)     a block's fc2
//   layernorm512    LayerNorm(512)
//   block512        ResidualBlock(512, expansion 4)
//   rsnorm91        RunningNorm(91)          no products: reports bytes per second instead
// forward+backward zeroes the gradients, runs forward, then backward with a fixed upstream
// gradient. FLOPs count matrix products only (bench_support.hpp); a layer's backward here includes
// its input gradient.
#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <utility>

#include "bench_support.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/residual_block.hpp"
#include "simba/layers/running_norm.hpp"

namespace {

using simba_bench::Index;
using simba_bench::kBatch;
using simba_bench::Mat;

enum class Item { kPredict, kForward, kForwardBackward };

const char* item_name(Item item) {
  switch (item) {
    case Item::kPredict:
      return "predict";
    case Item::kForward:
      return "forward";
    case Item::kForwardBackward:
      return "fwd_bwd";
  }
  return "?";
}

// A layer in its own store, with a fixed input and upstream gradient.
template <typename Layer>
class LayerBench {
 public:
  template <typename... Args>
  LayerBench(Index in, Index out, Args&&... args)
      : layer_(store_, "layer", std::forward<Args>(args)...),
        x_(simba_bench::random_matrix(in, kBatch, 11)),
        dy_(simba_bench::random_matrix(out, kBatch, 12)) {
    store_.allocate();
    simba::Rng rng(13);
    layer_.reset_parameters(rng);
  }

  void run(Item item) {
    switch (item) {
      case Item::kPredict: {
        Mat y = layer_.predict(x_);
        benchmark::DoNotOptimize(y.data());
        break;
      }
      case Item::kForward:
        benchmark::DoNotOptimize(layer_.forward(x_).data());
        break;
      case Item::kForwardBackward:
        store_.zero_grad();
        layer_.forward(x_);
        benchmark::DoNotOptimize(layer_.backward(dy_).data());
        break;
    }
  }

 private:
  simba::ParameterStore<float> store_;
  Layer layer_;
  Mat x_, dy_;
};

// `forward_flops` is the matrix-product count of one forward; backward is twice that.
template <typename Make>
void run_layer(benchmark::State& state, Make make, Item item, double forward_flops) {
  simba_bench::set_threads(static_cast<int>(state.range(0)));
  auto bench = make();
  bench->run(item);
  for (auto _ : state) bench->run(item);
  simba_bench::set_flop_counters(
      state, item == Item::kForwardBackward ? 3.0 * forward_flops : forward_flops);
}

template <typename Make>
void register_layer(const std::string& name, Make make, double forward_flops) {
  for (Item item : {Item::kPredict, Item::kForward, Item::kForwardBackward}) {
    benchmark::RegisterBenchmark((name + "/" + item_name(item)).c_str(), run_layer<Make>, make,
                                 item, forward_flops)
        ->Apply(simba_bench::thread_args);
  }
}

// RunningNorm has no store and no parameters; its backward is dY / std.
void run_rsnorm(benchmark::State& state, Item item) {
  simba_bench::set_threads(static_cast<int>(state.range(0)));
  const Index dim = 91;
  simba::RunningNorm<float> norm("rsnorm", dim);
  norm.update(simba_bench::random_matrix(dim, 1000, 14) * 3.0f);
  const Mat x = simba_bench::random_matrix(dim, kBatch, 15);
  const Mat dy = simba_bench::random_matrix(dim, kBatch, 16);
  auto once = [&] {
    switch (item) {
      case Item::kPredict: {
        Mat y = norm.predict(x);
        benchmark::DoNotOptimize(y.data());
        break;
      }
      case Item::kForward:
        benchmark::DoNotOptimize(norm.forward(x).data());
        break;
      case Item::kForwardBackward:
        norm.forward(x);
        benchmark::DoNotOptimize(norm.backward(dy).data());
        break;
    }
  };
  once();
  for (auto _ : state) once();
  const int64_t passes = item == Item::kForwardBackward ? 2 : 1;
  // Each pass reads one dim x B matrix and writes one.
  state.SetBytesProcessed(state.iterations() * passes * 2 * dim * kBatch *
                          static_cast<int64_t>(sizeof(float)));
}

}  // namespace

int main(int argc, char** argv) {
  using simba::Linear;
  const auto linear = [](Index in, Index out) {
    return [in, out] { return std::make_unique<LayerBench<Linear<float>>>(in, out, in, out); };
  };
  register_layer("linear91x512", linear(91, 512), simba_bench::linear_flops(91, 512, kBatch));
  register_layer("linear512x2048", linear(512, 2048), simba_bench::linear_flops(512, 2048, kBatch));
  register_layer("linear2048x512", linear(2048, 512), simba_bench::linear_flops(2048, 512, kBatch));
  register_layer(
      "layernorm512",
      [] { return std::make_unique<LayerBench<simba::LayerNorm<float>>>(512, 512, 512); }, 0.0);
  register_layer(
      "block512",
      [] { return std::make_unique<LayerBench<simba::ResidualBlock<float>>>(512, 512, 512); },
      2.0 * simba_bench::linear_flops(512, 2048, kBatch));
  for (Item item : {Item::kPredict, Item::kForward, Item::kForwardBackward}) {
    benchmark::RegisterBenchmark((std::string("rsnorm91/") + item_name(item)).c_str(), run_rsnorm,
                                 item)
        ->Apply(simba_bench::thread_args);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  simba_bench::add_build_context();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
