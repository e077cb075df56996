// SimBa actor and critic networks at batch 256: predict, forward, forward+backward, the AdamW step
// alone and a whole training step (forward+backward+AdamW), at 1 and 2 threads.
//
// Networks (benchmarks/README.md):
//   critic91   SimbaEncoder(91, 512, 2 blocks) + ValueHead     the paper's critic, obs 85 + act 6
//   critic261  SimbaEncoder(261, 512, 2 blocks) + ValueHead    a large input (DMC dog: 223 + 38)
//   actor91    SimbaEncoder(91, 128, 1 block) + TanhGaussianHead(6 actions)
//   tiny4      SimbaEncoder(4, 64, 1 block) + ValueHead        a Pendulum-sized critic (3 + 1)
//   v2critic91 SimbaV2Critic(91, 512, 2 blocks): SimbaV2Encoder + HyperCategoricalValueHead
//              (101 atoms), critic91's SimbaV2 counterpart
//   v2critic261 the same with input 261
// Names are <network>/<item>/threads:<n>; benchmarks/pytorch/simba_torch.py times the same items
// under the same names. The critic's loss is mean((q - y)^2) against fixed targets; the actor's is
// mean(alpha * log pi - w . a) with fixed noise and fixed w, the shape of SAC's actor loss.
// The SimbaV2 critic's loss is the cross-entropy -mean_b sum_j t_jb log p_jb against a fixed target
// distribution t; its optimiser is Adam (no decay), and its `adamw` item and training step
// include the projection of its HyperDense rows onto the sphere (part of every SimbaV2 step).
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "bench_support.hpp"
#include "simba/optim/adamw.hpp"
#include "simba/rl/networks.hpp"
#include "simba/v2/simbav2_networks.hpp"

namespace {

using simba_bench::Index;
using simba_bench::kBatch;
using simba_bench::Mat;

struct CriticCase {
  const char* name;
  Index obs_dim, act_dim, hidden, blocks;
};

struct ActorCase {
  const char* name;
  Index obs_dim, act_dim, hidden, blocks;
};

// What every network bench shares: the network, built with its random engine, its optimiser and
// its FLOP counts (set by the derived bench). The derived bench (CRTP) holds the inputs and gives
// forward, predict and forward_backward; train_step() is its forward_backward() and adamw().
template <class Derived, class Net>
class NetworkBench {
 public:
  void adamw() {
    opt_.step();
    benchmark::ClobberMemory();
  }
  void train_step() {
    self().forward_backward();
    self().adamw();
  }
  const simba_bench::NetworkFlops& flops() const { return flops_; }
  Index parameters() const { return net_.params().size(); }

 protected:
  // The network is Net(net_args..., rng_), rng_ seeded with `seed`.
  template <class... NetArgs>
  NetworkBench(simba::Rng::result_type seed, const simba::AdamWConfig& opt,
               const NetArgs&... net_args)
      : rng_(seed), net_(net_args..., rng_), opt_(net_.params(), opt) {}

  simba::Rng rng_;
  Net net_;
  simba::AdamW<float> opt_;
  simba_bench::NetworkFlops flops_;

 private:
  Derived& self() { return static_cast<Derived&>(*this); }
};

// A critic with its optimiser, inputs and regression targets.
class CriticBench : public NetworkBench<CriticBench, simba::Critic<float>> {
 public:
  explicit CriticBench(const CriticCase& c)
      : NetworkBench(1, simba::AdamWConfig{}, c.obs_dim, c.act_dim,
                     simba::NetworkConfig{"simba", c.hidden, c.blocks}),
        x_(simba_bench::random_matrix(c.obs_dim + c.act_dim, kBatch, 2)),
        y_(simba_bench::random_matrix(1, kBatch, 3)),
        dq_(1, kBatch) {
    flops_ = simba_bench::network_flops(
        simba_bench::simba_layers(c.obs_dim + c.act_dim, c.hidden, c.blocks, 1, 1), kBatch);
  }

  void forward() { benchmark::DoNotOptimize(net_.forward(x_).data()); }
  void predict() {
    Mat q = net_.predict(x_);
    benchmark::DoNotOptimize(q.data());
  }
  void forward_backward() {
    net_.params().zero_grad();
    const Mat& q = net_.forward(x_);
    dq_.noalias() = (q - y_) * (2.0f / static_cast<float>(kBatch));
    benchmark::DoNotOptimize(net_.backward(dq_).data());
  }

 private:
  Mat x_, y_, dq_;
};

// A SimbaV2 critic with its Adam optimiser, inputs and a fixed target distribution.
class V2CriticBench : public NetworkBench<V2CriticBench, simba::SimbaV2Critic<float>> {
 public:
  explicit V2CriticBench(const CriticCase& c)
      : NetworkBench(1, simba::AdamWConfig{1e-4, 0.9, 0.999, 1e-8, 0.0}, c.obs_dim, c.act_dim,
                     simba::SimbaV2NetworkConfig{c.hidden, c.blocks, 4}),
        x_(simba_bench::random_matrix(c.obs_dim + c.act_dim, kBatch, 2)),
        d_log_probs_(simba_bench::random_matrix(net_.atoms(), kBatch, 3)),
        d_q_(Mat::Zero(1, kBatch)) {
    flops_ = simba_bench::network_flops(
        simba_bench::simbav2_layers(c.obs_dim + c.act_dim, c.hidden, c.blocks, 1, net_.atoms()),
        kBatch);
    // d loss / d log p = -t / B, t a softmax of random logits per sample.
    for (Index j = 0; j < kBatch; ++j) {
      auto col = d_log_probs_.col(j).array();
      col = (col - col.maxCoeff()).exp();
      col /= -col.sum() * static_cast<float>(kBatch);
    }
  }

  void forward() { benchmark::DoNotOptimize(net_.forward(x_).data()); }
  void predict() {
    Mat q = net_.predict_q(x_);
    benchmark::DoNotOptimize(q.data());
  }
  void forward_backward() {
    net_.params().zero_grad();
    net_.forward(x_);
    benchmark::DoNotOptimize(net_.backward(d_log_probs_, d_q_).data());
  }
  // The Adam step, then the projection onto the sphere.
  void adamw() {
    opt_.step();
    net_.project();
    benchmark::ClobberMemory();
  }

 private:
  Mat x_, d_log_probs_, d_q_;
};

class ActorBench : public NetworkBench<ActorBench, simba::Actor<float>> {
 public:
  explicit ActorBench(const ActorCase& c)
      : NetworkBench(4, simba::AdamWConfig{}, c.obs_dim, c.act_dim,
                     simba::NetworkConfig{"simba", c.hidden, c.blocks}),
        x_(simba_bench::random_matrix(c.obs_dim, kBatch, 5)),
        noise_(simba_bench::random_matrix(c.act_dim, kBatch, 6)),
        // d loss / d action = -w / B, d loss / d log pi = alpha / B (alpha = 0.01).
        d_action_(simba_bench::random_matrix(c.act_dim, kBatch, 7) / -static_cast<float>(kBatch)),
        d_log_prob_(Mat::Constant(1, kBatch, 0.01f / static_cast<float>(kBatch))) {
    flops_ = simba_bench::network_flops(
        simba_bench::simba_layers(c.obs_dim, c.hidden, c.blocks, 2, c.act_dim), kBatch);
  }

  void forward() { benchmark::DoNotOptimize(net_.forward(x_, noise_).data()); }
  void predict() {
    Mat a = net_.sample(x_, noise_);
    benchmark::DoNotOptimize(a.data());
  }
  void forward_backward() {
    net_.params().zero_grad();
    net_.forward(x_, noise_);
    net_.backward(d_action_, d_log_prob_);
    benchmark::ClobberMemory();
  }

 private:
  Mat x_, noise_, d_action_, d_log_prob_;
};

enum class Item { kPredict, kForward, kForwardBackward, kAdamW, kTrainStep };

const char* item_name(Item item) {
  switch (item) {
    case Item::kPredict:
      return "predict";
    case Item::kForward:
      return "forward";
    case Item::kForwardBackward:
      return "fwd_bwd";
    case Item::kAdamW:
      return "adamw";
    case Item::kTrainStep:
      return "fwd_bwd_adamw";
  }
  return "?";
}

double item_flops(Item item, const simba_bench::NetworkFlops& f) {
  switch (item) {
    case Item::kPredict:
    case Item::kForward:
      return f.forward;
    case Item::kForwardBackward:
    case Item::kTrainStep:
      return f.forward_backward();
    case Item::kAdamW:
      return 0;
  }
  return 0;
}

// Times one item of a network built from `spec`; the argument is the thread count.
template <typename Bench, typename Spec>
void run_item(benchmark::State& state, Spec spec, Item item) {
  simba_bench::set_threads(static_cast<int>(state.range(0)));
  Bench net(spec);
  auto once = [&] {
    switch (item) {
      case Item::kPredict:
        net.predict();
        break;
      case Item::kForward:
        net.forward();
        break;
      case Item::kForwardBackward:
        net.forward_backward();
        break;
      case Item::kAdamW:
        net.adamw();
        break;
      case Item::kTrainStep:
        net.train_step();
        break;
    }
  };
  once();  // sizes every buffer
  for (auto _ : state) once();
  if (item == Item::kAdamW) {
    // AdamW reads p, g, m, v and writes p, m, v: 7 floats per parameter.
    state.SetBytesProcessed(state.iterations() * net.parameters() * 7 *
                            static_cast<int64_t>(sizeof(float)));
  } else {
    simba_bench::set_flop_counters(state, item_flops(item, net.flops()));
  }
  state.counters["params"] = static_cast<double>(net.parameters());
}

template <typename Bench, typename Spec>
void register_network(const Spec& spec) {
  for (Item item :
       {Item::kPredict, Item::kForward, Item::kForwardBackward, Item::kAdamW, Item::kTrainStep}) {
    const std::string name = std::string(spec.name) + "/" + item_name(item);
    benchmark::RegisterBenchmark(name.c_str(), run_item<Bench, Spec>, spec, item)
        ->Apply(simba_bench::thread_args);
  }
}

}  // namespace

int main(int argc, char** argv) {
  register_network<CriticBench>(CriticCase{"critic91", 85, 6, 512, 2});
  register_network<CriticBench>(CriticCase{"critic261", 223, 38, 512, 2});
  register_network<ActorBench>(ActorCase{"actor91", 91, 6, 128, 1});
  register_network<CriticBench>(CriticCase{"tiny4", 3, 1, 64, 1});
  register_network<V2CriticBench>(CriticCase{"v2critic91", 85, 6, 512, 2});
  register_network<V2CriticBench>(CriticCase{"v2critic261", 223, 38, 512, 2});
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  simba_bench::add_build_context();
  simba_bench::apply_bf16_env();  // before any benchmark runs a product
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
