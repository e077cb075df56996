// One full Sac<float>::update (actor step, temperature step, critic step, Polyak target update)
// on a batch of 256 fixed random transitions, at 1 and 2 threads.
//   sac_paper  obs 85, act 6 (critic input 91): actor SimBa h 128 / 1 block, critic SimBa h 512 /
//              2 blocks, one critic (the SacConfig defaults, the paper's table)
//   sac_small  obs 3, act 1 (Pendulum): actor and critic SimBa h 64 / 1 block, one critic
//   v2sac_paper  obs 85, act 6: SimbaV2Sac<float> with the reference's networks (actor h 128 /
//              1 block, critic h 512 / 2 blocks, 101 atoms), one critic, gamma 0.99: sac_paper's
//              SimbaV2 counterpart (actor, temperature, critic, projections, target)
// Names are <case>/update/threads:<n>, as in benchmarks/pytorch/simba_torch.py. The update draws
// its own noise from the agent's engine (part of the measured cost, as torch.randn is in PyTorch).
#include <benchmark/benchmark.h>

#include <string>

#include "bench_support.hpp"
#include "simba/core/random.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/simbav2_sac.hpp"

namespace {

using simba_bench::Index;
using simba_bench::kBatch;
using simba_bench::Mat;

struct SacCase {
  const char* name;
  Index obs_dim, act_dim;
  simba::NetworkConfig actor, critic;
};

void run_update(benchmark::State& state, SacCase c) {
  simba_bench::set_threads(static_cast<int>(state.range(0)));
  simba::SacConfig config;
  config.actor = c.actor;
  config.critic = c.critic;
  config.num_critics = 1;
  config.gamma = 0.99;
  simba::Sac<float> sac(c.obs_dim, c.act_dim, config);

  simba::Rng rng(21);
  Mat obs(c.obs_dim, kBatch), next_obs(c.obs_dim, kBatch), action(c.act_dim, kBatch),
      reward(1, kBatch);
  simba::fill_standard_normal(obs, rng);
  simba::fill_standard_normal(next_obs, rng);
  simba::fill_uniform(action, rng, -1.0, 1.0);
  simba::fill_standard_normal(reward, rng);
  const Mat terminated = Mat::Zero(1, kBatch);

  double loss = sac.update(obs, action, reward, next_obs, terminated).critic_loss;
  for (auto _ : state) {
    loss += sac.update(obs, action, reward, next_obs, terminated).critic_loss;
  }
  benchmark::DoNotOptimize(loss);

  const auto actor =
      simba_bench::simba_layers(c.obs_dim, c.actor.hidden, c.actor.depth, 2, c.act_dim);
  const auto critic =
      simba_bench::simba_layers(c.obs_dim + c.act_dim, c.critic.hidden, c.critic.depth, 1, 1);
  simba_bench::set_flop_counters(
      state, simba_bench::total_flops(simba_bench::sac_update_gemms(actor, critic, kBatch)));
}

void run_v2_update(benchmark::State& state, Index obs_dim, Index act_dim) {
  simba_bench::set_threads(static_cast<int>(state.range(0)));
  simba::SimbaV2SacConfig config;
  config.num_critics = 1;
  config.gamma = 0.99;
  simba::SimbaV2Sac<float> sac(obs_dim, act_dim, config);

  simba::Rng rng(21);
  Mat obs(obs_dim, kBatch), next_obs(obs_dim, kBatch), action(act_dim, kBatch), reward(1, kBatch);
  simba::fill_standard_normal(obs, rng);
  simba::fill_standard_normal(next_obs, rng);
  simba::fill_uniform(action, rng, -1.0, 1.0);
  simba::fill_standard_normal(reward, rng);
  const Mat terminated = Mat::Zero(1, kBatch);

  double loss = sac.update(obs, action, reward, next_obs, terminated).critic_loss;
  for (auto _ : state) {
    loss += sac.update(obs, action, reward, next_obs, terminated).critic_loss;
  }
  benchmark::DoNotOptimize(loss);

  const auto actor =
      simba_bench::simbav2_layers(obs_dim, config.actor.hidden, config.actor.depth, 2, act_dim);
  const auto critic = simba_bench::simbav2_layers(obs_dim + act_dim, config.critic.hidden,
                                                  config.critic.depth, 1, config.support.atoms);
  simba_bench::set_flop_counters(
      state, simba_bench::total_flops(simba_bench::sac_update_gemms(actor, critic, kBatch)));
}

}  // namespace

int main(int argc, char** argv) {
  const SacCase cases[] = {
      {"sac_paper", 85, 6, {"simba", 128, 1}, {"simba", 512, 2}},
      {"sac_small", 3, 1, {"simba", 64, 1}, {"simba", 64, 1}},
  };
  for (const SacCase& c : cases) {
    benchmark::RegisterBenchmark((std::string(c.name) + "/update").c_str(), run_update, c)
        ->Apply(simba_bench::thread_args);
  }
  benchmark::RegisterBenchmark("v2sac_paper/update", run_v2_update, Index{85}, Index{6})
      ->Apply(simba_bench::thread_args);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  simba_bench::add_build_context();
  simba_bench::apply_bf16_env();  // before any benchmark runs a product
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
