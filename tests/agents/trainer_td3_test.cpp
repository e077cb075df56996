// The training loop with another agent of its concept (trainer_agent.hpp): Td3 trained through
// Trainer<Env, Td3<float>> on Pendulum, resumed bit-exactly from a trainer checkpoint; a Td3
// trainer checkpoint is refused by a Sac trainer and the reverse, with a message naming both
// algorithms and nothing changed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "simba/core/checkpoint.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/td3.hpp"
#include "simba/rl/td3_checkpoint.hpp"
#include "simba/rl/trainer.hpp"
#include "simba/rl/trainer_agent.hpp"
#include "support/trainer_agents.hpp"

namespace simba {
namespace trainer_td3_test {
namespace {

using envs::Pendulum;

static_assert(is_trainer_agent_v<Sac<float>> && is_trainer_agent_v<Sac<double>>);
static_assert(is_trainer_agent_v<Td3<float>> && is_trainer_agent_v<Td3<double>>);
static_assert(!is_trainer_agent_v<int> && !is_trainer_agent_v<Pendulum>);
// The second parameter is the agent (a scalar there does not compile: tests/compile_fail/).
static_assert(std::is_same_v<Trainer<Pendulum>::Agent, Sac<float>>);
static_assert(std::is_same_v<Trainer<Pendulum, Sac<double>>::Agent, Sac<double>>);
static_assert(std::is_same_v<Trainer<Pendulum, Td3<float>>::Agent, Td3<float>>);

using testing::expect_refused;
using testing::tiny_trainer_sac;
using testing::trainer_loop_config;

std::string temp_path(const std::string& name) {
  return testing::trainer_temp_path("trainer_td3_test", name);
}

Td3Config tiny_td3() {
  Td3Config c;
  c.actor = {"simba", 8, 1};
  c.critic = {"mlp", 16, 2};
  c.gamma = 0.99;
  c.batch_size = 16;
  c.buffer_capacity = 120;  // smaller than the runs below: the ring wraps around
  c.warmup_steps = 40;
  c.warmup_action_repeat = 3;
  c.replay_ratio = 0.5;
  c.actor_lr = c.critic_lr = 1e-3;
  c.seed = 5;
  return c;
}

using Td3Trainer = Trainer<Pendulum, Td3<float>>;

void expect_same_td3_training(Td3Trainer& a, Td3Trainer& b) {
  const Td3<float>& x = a.agent();
  const Td3<float>& y = b.agent();
  testing::expect_same_agent(x, y);
  EXPECT_EQ(x.target_actor().params().values(), y.target_actor().params().values());
  EXPECT_EQ(x.actor_updates(), y.actor_updates());
  EXPECT_EQ(parameter_checksum(x), parameter_checksum(y));
  testing::expect_same_loop(a, b);
}

TEST(TrainerTd3, TrainsAndReportsTd3Statistics) {
  Td3<float> agent(Pendulum(60), tiny_td3());
  Td3Trainer t(agent, Pendulum(60), Pendulum(60), trainer_loop_config());
  t.train(200);
  EXPECT_EQ(t.env_steps(), 200);
  EXPECT_EQ(agent.updates(), 80);        // (200 - 40 warm-up steps) * 0.5
  EXPECT_EQ(agent.actor_updates(), 40);  // policy_delay 2
  EXPECT_EQ(t.buffer().size(), 120);
  ASSERT_TRUE(t.has_report());
  const TrainingReport& r = t.last_report();
  EXPECT_EQ(r.env_step, 200);
  EXPECT_TRUE(std::isfinite(r.critic_loss));
  EXPECT_TRUE(std::isfinite(r.actor_loss));
  EXPECT_TRUE(std::isfinite(r.q_mean));
  EXPECT_TRUE(std::isnan(r.alpha));  // TD3 has no temperature or entropy
  EXPECT_TRUE(std::isnan(r.entropy));
  // The actor loss is a mean over the window's policy updates only: -mean Q_1 is not 0.
  EXPECT_NE(r.actor_loss, 0.0);
}

TEST(TrainerTd3, WarmupHoldsEachUniformActionForTheConfiguredRepeat) {
  Td3<float> agent(Pendulum(60), tiny_td3());
  TrainerConfig quiet;
  quiet.eval_every = 0;
  Td3Trainer t(agent, Pendulum(60), Pendulum(60), quiet);
  t.train(9);
  const auto& actions = t.buffer().actions();
  for (int k = 0; k < 9; ++k) EXPECT_EQ(actions(0, k), actions(0, k / 3 * 3)) << k;
  EXPECT_NE(actions(0, 0), actions(0, 3));
}

TEST(TrainerTd3, ResumedTrainingIsBitIdenticalToAnUninterruptedRun) {
  const int n = 151;  // odd: the accumulator holds 0.5 at the save; mid-episode; buffer wrapped
  Td3<float> straight_agent(Pendulum(60), tiny_td3());
  Td3Trainer straight(straight_agent, Pendulum(60), Pendulum(60), trainer_loop_config());
  straight.train(2 * n);

  const std::string path = temp_path("resume");
  {
    Td3<float> first_agent(Pendulum(60), tiny_td3());
    Td3Trainer first(first_agent, Pendulum(60), Pendulum(60), trainer_loop_config());
    first.train(n);
    ASSERT_EQ(first.replay_accumulator(), 0.5);
    first.save_checkpoint(path);
  }
  Td3<float> resumed_agent(Pendulum(60), tiny_td3());
  Td3Trainer resumed(resumed_agent, Pendulum(60), Pendulum(60), trainer_loop_config());
  resumed.load_checkpoint(path);
  EXPECT_EQ(resumed.env_steps(), n);
  resumed.train(2 * n);
  EXPECT_GE(resumed_agent.updates(), 131);
  expect_same_td3_training(straight, resumed);
  std::remove(path.c_str());
}

TEST(TrainerTd3, CheckpointOfOneAlgorithmIsRefusedByTheOthersTrainer) {
  const std::string td3_path = temp_path("td3"), sac_path = temp_path("sac");
  Td3<float> td3(Pendulum(60), tiny_td3());
  Td3Trainer td3_trainer(td3, Pendulum(60), Pendulum(60), trainer_loop_config());
  td3_trainer.train(60);
  td3_trainer.save_checkpoint(td3_path);
  Sac<float> sac(Pendulum(60), tiny_trainer_sac());
  Trainer<Pendulum> sac_trainer(sac, Pendulum(60), Pendulum(60), trainer_loop_config());
  sac_trainer.train(60);
  sac_trainer.save_checkpoint(sac_path);

  const std::uint32_t sac_sum = parameter_checksum(sac), td3_sum = parameter_checksum(td3);
  expect_refused(sac_trainer, td3_path, "sac", "td3.");
  expect_refused(td3_trainer, sac_path, "td3", "sac.");
  // Nothing changed: both trainers go on as if no load had been tried.
  EXPECT_EQ(parameter_checksum(sac), sac_sum);
  EXPECT_EQ(parameter_checksum(td3), td3_sum);
  EXPECT_EQ(sac_trainer.env_steps(), 60);
  EXPECT_EQ(td3_trainer.env_steps(), 60);
  // Each still loads its own.
  EXPECT_NO_THROW(sac_trainer.load_checkpoint(sac_path));
  EXPECT_NO_THROW(td3_trainer.load_checkpoint(td3_path));
  std::remove(td3_path.c_str());
  std::remove(sac_path.c_str());
}

}  // namespace
}  // namespace trainer_td3_test
}  // namespace simba
