// End-to-end smoke tests: SAC with SimBa networks learns Pendulum through the Trainer.
//   SacSmoke.PendulumSmallNetworksLearnInFiveThousandSteps  default set (a few seconds; skipped
//     in sanitizer builds)
//   SacSmoke.DISABLED_PendulumPresetReachesMinus200          the example's preset (20k steps,
//     about a minute of CPU), run by ctest as sac_smoke.pendulum_preset with the label "slow"
//     (tests/sac_smoke.cmake)
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdio>

#include "../../examples/presets.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/trainer.hpp"

namespace simba {
namespace sac_smoke_test {
namespace {

struct Outcome {
  double untrained = 0;
  double trained = 0;
};

Outcome train_pendulum(const SacConfig& config, std::int64_t steps, int eval_episodes) {
  // One thread: at these sizes a second one gains little, and OpenMP's spinning on a loaded CI
  // machine can cost far more than it gains.
  Eigen::setNbThreads(1);
  Sac<float> agent(envs::Pendulum(), config);
  TrainerConfig tc;
  tc.eval_every = 0;
  tc.eval_episodes = eval_episodes;
  Trainer<envs::Pendulum> trainer(agent, envs::Pendulum(), envs::Pendulum(), tc);
  Outcome o;
  o.untrained = trainer.evaluate().mean;
  trainer.train(steps);
  o.trained = trainer.evaluate().mean;
  std::printf("Pendulum after %lld steps: eval %.1f (untrained %.1f)\n",
              static_cast<long long>(steps), o.trained, o.untrained);
  return o;
}

// A slow check (tests/sac_smoke.cmake): 25 s of one core, a third of the unit tests' run time.
TEST(SacSmoke, DISABLED_PendulumSmallNetworksLearnInFiveThousandSteps) {
#if defined(__SANITIZE_ADDRESS__)
  // About 30 times slower under ASan/UBSan (two minutes); the loop's memory safety is covered by
  // trainer_test and agent_checkpoint_test, which run there.
  GTEST_SKIP() << "learning check skipped in sanitizer builds";
#endif
  SacConfig c;
  c.actor = {"simba", 32, 1};
  c.critic = {"simba", 64, 1};
  c.batch_size = 128;
  c.buffer_capacity = 5000;
  c.warmup_steps = 1000;
  c.replay_ratio = 1.0;
  c.actor_lr = c.critic_lr = c.temperature_lr = 1e-3;
  c.gamma = discount_heuristic(envs::pendulum::kMaxEpisodeSteps);
  c.seed = 0;
  const Outcome o = train_pendulum(c, 5000, 5);
  // Untrained policies score about -1200 to -1900 here; seeds 0-3 of this configuration reach
  // -127 to -380 (the optimum is about -137).
  EXPECT_LT(o.untrained, -1000);
  EXPECT_GT(o.trained, -800);
  EXPECT_GT(o.trained - o.untrained, 700);
}

TEST(SacSmoke, DISABLED_PendulumPresetReachesMinus200) {
  const simba_examples::EnvPreset p = simba_examples::env_preset("pendulum");
  const Outcome o = train_pendulum(p.sac, p.steps, 10);
  EXPECT_GT(o.trained, -250);
}

}  // namespace
}  // namespace sac_smoke_test
}  // namespace simba
