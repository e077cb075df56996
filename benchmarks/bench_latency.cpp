// Batch-1 latency: one observation in, one action (or one Q value) out, at one thread.
//   <case>/act_deterministic   Sac::act(obs, true, action): cast, RSNorm, actor, tanh(mean)
//   <case>/act_stochastic      Sac::act(obs, false, action): the same plus act_dim normal draws and
//                              the tanh-Gaussian sample
//   <case>/actor               the actor alone on a normalised observation: tanh(mean)
//   <case>/critic              one critic alone: Q(s, a) on a normalised (obs, action) column
// Cases (the sizes of bench_sac.cpp):
//   latency_paper     obs 85, act 6: actor SimBa h 128 / 1 block, critic SimBa h 512 / 2 blocks
//   latency_small     obs 3, act 1: actor and critic SimBa h 64 / 1 block
//   latency_v2_paper  SimbaV2Sac (RSNorm in double, HyperTanhGaussianHead, distributional critic
//                     with 101 atoms, Q its expectation) at the reference's sizes: obs 85, act 6,
//                     actor h 128 / 1 block, critic h 512 / 2 blocks, expansion 4
//   latency_v2_small  SimbaV2Sac, obs 3, act 1: actor and critic h 64 / 1 block
// Names are <case>/<item>/threads:1, as in benchmarks/pytorch/simba_torch.py. Times in us.
//
// The counter `allocs` is the number of heap allocations per call, counted over the timed loop
// (after one warm-up call): this program replaces glibc's malloc family, so it sees every
// allocation of the process, Eigen's (std::malloc, which bypasses operator new) and operator new's
// alike (libstdc++'s operator new calls malloc). It must be 0.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>

#include "bench_support.hpp"
#include "simba/core/random.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/simbav2_sac.hpp"

// --- Counting malloc: the replacement functions glibc documents ("Replacing malloc"), forwarding
// to glibc's own implementation. Every allocation of the process passes here.
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);
}

namespace {
std::atomic<std::int64_t> g_allocations{0};
void count_one() { g_allocations.fetch_add(1, std::memory_order_relaxed); }
}  // namespace

extern "C" {
void* malloc(std::size_t size) {
  count_one();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  count_one();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  count_one();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  count_one();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  count_one();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  count_one();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void free(void* p) { __libc_free(p); }
}

namespace {

using simba_bench::Index;
using simba_bench::Mat;

struct LatencyCase {
  const char* name;
  Index obs_dim, act_dim;
  simba::NetworkConfig actor, critic;
};
struct LatencyCaseV2 {
  const char* name;
  Index obs_dim, act_dim;
  simba::SimbaV2NetworkConfig actor, critic;
};

enum class Item { kActDeterministic, kActStochastic, kActor, kCritic };

const char* item_name(Item item) {
  switch (item) {
    case Item::kActDeterministic:
      return "act_deterministic";
    case Item::kActStochastic:
      return "act_stochastic";
    case Item::kActor:
      return "actor";
    case Item::kCritic:
      return "critic";
  }
  return "?";
}

// One agent (Sac or SimbaV2Sac) with RSNorm statistics from 64 observations, one raw
// observation, its normalised version and a normalised (obs, action) column.
template <typename Agent>
class Latency {
 public:
  static constexpr bool kV2 = std::is_same_v<Agent, simba::SimbaV2Sac<float>>;
  using Case = std::conditional_t<kV2, LatencyCaseV2, LatencyCase>;

  explicit Latency(const Case& c) : agent_(c.obs_dim, c.act_dim, config(c)) {
    simba::Rng rng(31);
    Eigen::VectorXd o(c.obs_dim);
    for (int i = 0; i < 64; ++i) {
      simba::fill_standard_normal(o, rng);
      agent_.observe(o);
    }
    obs_ = Eigen::VectorXd(c.obs_dim);
    simba::fill_standard_normal(obs_, rng);
    action_ = Eigen::VectorXd::Zero(c.act_dim);
    if constexpr (kV2) {
      obs_n_ = agent_.rsnorm().predict(obs_).template cast<float>();
    } else {
      obs_n_ = agent_.rsnorm().predict(obs_.cast<float>());
    }
    obs_action_ = Mat(c.obs_dim + c.act_dim, 1);
    obs_action_.topRows(c.obs_dim) = obs_n_;
    auto action_rows = obs_action_.bottomRows(c.act_dim);
    simba::fill_uniform(action_rows, rng, -1.0, 1.0);
  }

  void once(Item item) {
    switch (item) {
      case Item::kActDeterministic:
        agent_.act(obs_, true, action_);
        benchmark::DoNotOptimize(action_.data());
        break;
      case Item::kActStochastic:
        agent_.act(obs_, false, action_);
        benchmark::DoNotOptimize(action_.data());
        break;
      case Item::kActor:
        benchmark::DoNotOptimize(agent_.actor().infer_deterministic(obs_n_).data());
        break;
      case Item::kCritic:
        if constexpr (kV2) {
          benchmark::DoNotOptimize(agent_.critic(0).infer_q(obs_action_).data());
        } else {
          benchmark::DoNotOptimize(agent_.critic(0).infer(obs_action_).data());
        }
        break;
    }
    benchmark::ClobberMemory();
  }

 private:
  static simba::SacConfig config(const LatencyCase& c) {
    simba::SacConfig s;
    s.actor = c.actor;
    s.critic = c.critic;
    s.num_critics = 1;
    s.gamma = 0.99;
    return s;
  }
  static simba::SimbaV2SacConfig config(const LatencyCaseV2& c) {
    simba::SimbaV2SacConfig s;
    s.actor = c.actor;
    s.critic = c.critic;
    s.num_critics = 1;
    s.gamma = 0.99;
    return s;
  }

  Agent agent_;
  Eigen::VectorXd obs_, action_;
  Mat obs_n_, obs_action_;
};

template <typename Agent>
void run_item(benchmark::State& state, typename Latency<Agent>::Case c, Item item) {
  simba_bench::set_threads(1);
  Latency<Agent> latency(c);
  latency.once(item);  // sizes every buffer
  const std::int64_t before = g_allocations.load(std::memory_order_relaxed);
  for (auto _ : state) latency.once(item);
  const std::int64_t allocations = g_allocations.load(std::memory_order_relaxed) - before;
  state.counters["allocs"] =
      benchmark::Counter(static_cast<double>(allocations), benchmark::Counter::kAvgIterations);
}

template <typename Agent>
void register_case(const typename Latency<Agent>::Case& c) {
  for (Item item : {Item::kActDeterministic, Item::kActStochastic, Item::kActor, Item::kCritic}) {
    const std::string name = std::string(c.name) + "/" + item_name(item);
    benchmark::RegisterBenchmark(name.c_str(), run_item<Agent>, c, item)
        ->ArgName("threads")
        ->Arg(1)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const LatencyCase cases[] = {
      {"latency_paper", 85, 6, {"simba", 128, 1}, {"simba", 512, 2}},
      {"latency_small", 3, 1, {"simba", 64, 1}, {"simba", 64, 1}},
  };
  const LatencyCaseV2 v2_cases[] = {
      {"latency_v2_paper", 85, 6, {128, 1, 4}, {512, 2, 4}},
      {"latency_v2_small", 3, 1, {64, 1, 4}, {64, 1, 4}},
  };
  for (const LatencyCase& c : cases) register_case<simba::Sac<float>>(c);
  for (const LatencyCaseV2& c : v2_cases) register_case<simba::SimbaV2Sac<float>>(c);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  simba_bench::add_build_context();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
