// The training loop with SimbaV2Sac (trainer_agent.hpp, simbav2_checkpoint.hpp): trained through
// Trainer<Env, SimbaV2Sac<S>> on Pendulum with tiny networks; its reward scaler receives exactly
// the rewards and dones (terminated or truncated) of the stored transitions, warm-up included;
// resumed bit-exactly from a trainer checkpoint; a Sac trainer checkpoint is refused by a SimbaV2
// trainer (and the reverse) with a message naming both algorithms and nothing changed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "simba/core/checkpoint.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/simbav2_checkpoint.hpp"
#include "simba/rl/simbav2_sac.hpp"
#include "simba/rl/trainer.hpp"
#include "simba/rl/trainer_agent.hpp"
#include "simba/v2/reward_scaler.hpp"
#include "support/trainer_agents.hpp"

namespace simba {
namespace trainer_simbav2_test {
namespace {

using envs::Pendulum;

static_assert(is_trainer_agent_v<SimbaV2Sac<float>> && is_trainer_agent_v<SimbaV2Sac<double>>);
static_assert(has_observe_reward_v<SimbaV2Sac<float>>);
static_assert(!has_observe_reward_v<Sac<float>>);
static_assert(has_check_reward_v<SimbaV2Sac<float>> && !has_check_reward_v<Sac<float>>);

// Pendulum-shaped (3 observations, 1 action, 200-step episodes) with a reward that can be set.
class RewardEnv {
 public:
  explicit RewardEnv(std::shared_ptr<double> reward) : reward_(std::move(reward)) {}
  Index observation_dim() const { return 3; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return 200; }
  bool can_terminate() const { return false; }
  void reset(Rng&, Eigen::VectorXd& observation) {
    t_ = 0;
    observation = obs_;
  }
  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::VectorXd& observation) {
    ++t_;
    obs_[2] = t_ * 0.01;
    observation = obs_;
    return {*reward_, false, t_ == 200};
  }

 private:
  std::shared_ptr<double> reward_;
  int t_ = 0;
  Eigen::VectorXd obs_ = Eigen::VectorXd::Zero(3);
};

using testing::expect_refused;
using testing::tiny_trainer_sac;
using testing::trainer_loop_config;

std::string temp_path(const std::string& name) {
  return testing::trainer_temp_path("trainer_simbav2_test", name);
}

SimbaV2SacConfig tiny_v2() {
  SimbaV2SacConfig c;
  c.actor = {8, 1, 2};
  c.critic = {8, 1, 2};
  c.support = {11, -5.0, 5.0};
  c.gamma = 0.99;
  c.batch_size = 8;
  c.buffer_capacity = 400;
  c.warmup_steps = 40;
  c.replay_ratio = 0.5;
  c.lr_decay_updates = 200;
  c.lr_init = 1e-3;
  c.lr_end = 1e-4;
  c.seed = 3;
  return c;
}

template <typename S>
using V2Trainer = Trainer<Pendulum, SimbaV2Sac<S>>;

// A reward finite in the agent's scalar whose discounted return overflows the reward scaler's
// statistics (1e200 in double: its square is past DBL_MAX) was
// refused by observe_reward after the step had committed and its updates had run. The loop now
// asks check_reward before the commit: the step is refused and changes nothing.
TEST(TrainerSimbaV2, ARewardTheScalerWouldRefuseIsRefusedBeforeTheStepCommits) {
  const auto reward = std::make_shared<double>(-1.0);
  SimbaV2Sac<double> agent(RewardEnv(reward), tiny_v2());
  Trainer<RewardEnv, SimbaV2Sac<double>> t(agent, RewardEnv(reward), RewardEnv(reward),
                                           trainer_loop_config());
  t.train(50);
  const std::int64_t updates = t.updates();
  const Index stored = t.buffer().size();
  *reward = 1e200;
  try {
    t.step();
    ADD_FAILURE() << "an overflowing reward accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("RewardScaler"), std::string::npos) << e.what();
  }
  EXPECT_EQ(t.env_steps(), 50);
  EXPECT_EQ(t.updates(), updates);
  EXPECT_EQ(t.buffer().size(), stored);
  *reward = -1.0;
  EXPECT_NO_THROW(t.train(60));
}

TEST(TrainerSimbaV2, TrainsAndFeedsTheRewardScalerExactlyTheStoredTransitions) {
  SimbaV2Sac<double> agent(Pendulum(60), tiny_v2());
  EXPECT_EQ(agent.num_critics(), 1);  // Pendulum never terminates
  V2Trainer<double> t(agent, Pendulum(60), Pendulum(60), trainer_loop_config());
  t.train(250);
  EXPECT_EQ(t.env_steps(), 250);
  EXPECT_EQ(agent.updates(), 105);  // (250 - 40 warm-up steps) * 0.5
  EXPECT_EQ(agent.actor_optimizer().step_count(), 105);
  ASSERT_TRUE(t.has_report());
  const TrainingReport& r = t.last_report();
  EXPECT_EQ(r.env_step, 250);
  EXPECT_TRUE(std::isfinite(r.critic_loss));
  EXPECT_TRUE(std::isfinite(r.actor_loss));
  EXPECT_TRUE(std::isfinite(r.alpha));
  EXPECT_TRUE(std::isfinite(r.entropy));
  EXPECT_TRUE(std::isfinite(r.q_mean));
  EXPECT_TRUE(std::isfinite(r.eval_return_mean));

  // The buffer (capacity 400, double) holds every transition: recompute the scaler from them.
  ASSERT_EQ(t.buffer().size(), 250);
  RewardScaler expect(0.99, 5.0);
  for (Index k = 0; k < 250; ++k)
    expect.observe(t.buffer().rewards()(0, k),
                   t.buffer().terminations()(0, k) > 0 || t.buffer().truncations()(0, k) > 0);
  EXPECT_GT(t.buffer().truncations().sum(), 3.0);  // 4 episodes ended by the time limit
  const RewardScalerStatistics &got = agent.reward_scaler().statistics(),
                               &want = expect.statistics();
  EXPECT_EQ(got.G, want.G);
  EXPECT_EQ(got.G_max, want.G_max);
  EXPECT_EQ(got.mean, want.mean);
  EXPECT_EQ(got.var, want.var);
  EXPECT_EQ(got.count, want.count);
  EXPECT_DOUBLE_EQ(got.count, 1e-4 + 250);
}

TEST(TrainerSimbaV2, UpdatesOfAStepSeeTheRewardsThroughThePreviousStep) {
  // Warm-up 3, one update per step: the first update (step 4) scales with the statistics of the
  // first 3 rewards, not 4.
  SimbaV2SacConfig c = tiny_v2();
  c.warmup_steps = 3;
  c.replay_ratio = 1;
  c.batch_size = 1;
  SimbaV2Sac<double> agent(Pendulum(60), c);
  TrainerConfig quiet;
  quiet.eval_every = 0;
  V2Trainer<double> t(agent, Pendulum(60), Pendulum(60), quiet);
  t.train(3);
  EXPECT_DOUBLE_EQ(agent.reward_scaler().statistics().count, 1e-4 + 3);
  const double denominator = agent.reward_scaler().denominator();
  // The update at step 4 (the scaler is fed after the updates of the step) used that scale.
  t.step();
  EXPECT_EQ(agent.updates(), 1);
  const double raw = agent.scaled_reward()(0, 0) * denominator;
  bool found = false;
  for (Index k = 0; k < 4; ++k)
    found = found || std::abs(t.buffer().rewards()(0, k) - raw) <= 1e-12 * std::abs(raw);
  EXPECT_TRUE(found) << "the update's reward / the scale after 3 rewards is no stored reward";
  EXPECT_DOUBLE_EQ(agent.reward_scaler().statistics().count, 1e-4 + 4);
}

void expect_same_training(V2Trainer<float>& a, V2Trainer<float>& b) {
  const SimbaV2Sac<float>& x = a.agent();
  const SimbaV2Sac<float>& y = b.agent();
  testing::expect_same_agent(x, y);
  EXPECT_EQ(x.temperature().values(), y.temperature().values());
  EXPECT_EQ(x.reward_scaler().statistics().G, y.reward_scaler().statistics().G);
  EXPECT_EQ(x.reward_scaler().statistics().var, y.reward_scaler().statistics().var);
  EXPECT_EQ(x.reward_scaler().statistics().count, y.reward_scaler().statistics().count);
  testing::expect_same_loop(a, b);
  EXPECT_EQ(a.last_report().alpha, b.last_report().alpha);
}

TEST(TrainerSimbaV2, ResumedTrainingIsBitIdenticalToAnUninterruptedRun) {
  SimbaV2SacConfig c = tiny_v2();
  c.buffer_capacity = 120;  // smaller than the run: the ring wraps around
  const int n = 151;        // odd: the accumulator holds 0.5 at the save; mid-episode
  SimbaV2Sac<float> straight_agent(Pendulum(60), c);
  V2Trainer<float> straight(straight_agent, Pendulum(60), Pendulum(60), trainer_loop_config());
  straight.train(2 * n);

  const std::string path = temp_path("resume");
  {
    SimbaV2Sac<float> first_agent(Pendulum(60), c);
    V2Trainer<float> first(first_agent, Pendulum(60), Pendulum(60), trainer_loop_config());
    first.train(n);
    ASSERT_EQ(first.replay_accumulator(), 0.5);
    first.save_checkpoint(path);
  }
  SimbaV2Sac<float> resumed_agent(Pendulum(60), c);
  V2Trainer<float> resumed(resumed_agent, Pendulum(60), Pendulum(60), trainer_loop_config());
  resumed.load_checkpoint(path);
  EXPECT_EQ(resumed.env_steps(), n);
  resumed.train(2 * n);
  EXPECT_EQ(resumed_agent.updates(), 131);  // (302 - 40) * 0.5
  expect_same_training(straight, resumed);
  std::remove(path.c_str());
}

TEST(TrainerSimbaV2, SacCheckpointIsRefusedBySimbaV2TrainerAndTheReverse) {
  const std::string v2_path = temp_path("v2"), sac_path = temp_path("sac");
  SimbaV2Sac<float> v2(Pendulum(60), tiny_v2());
  V2Trainer<float> v2_trainer(v2, Pendulum(60), Pendulum(60), trainer_loop_config());
  v2_trainer.train(60);
  v2_trainer.save_checkpoint(v2_path);
  Sac<float> sac(Pendulum(60), tiny_trainer_sac());
  Trainer<Pendulum> sac_trainer(sac, Pendulum(60), Pendulum(60), trainer_loop_config());
  sac_trainer.train(60);
  sac_trainer.save_checkpoint(sac_path);

  const Vector<float> actor = v2.actor().params().values();
  const RewardScalerStatistics scaler = v2.reward_scaler().statistics();
  const std::uint32_t sac_sum = parameter_checksum(sac);
  expect_refused(v2_trainer, sac_path, "simbav2", "sac.");
  expect_refused(sac_trainer, v2_path, "sac", "simbav2_sac.");
  // Nothing changed.
  EXPECT_EQ(v2.actor().params().values(), actor);
  EXPECT_EQ(v2.reward_scaler().statistics().G, scaler.G);
  EXPECT_EQ(v2.reward_scaler().statistics().count, scaler.count);
  EXPECT_EQ(parameter_checksum(sac), sac_sum);
  EXPECT_EQ(v2_trainer.env_steps(), 60);
  EXPECT_EQ(sac_trainer.env_steps(), 60);
  EXPECT_NO_THROW(v2_trainer.load_checkpoint(v2_path));
  EXPECT_NO_THROW(sac_trainer.load_checkpoint(sac_path));
  std::remove(v2_path.c_str());
  std::remove(sac_path.c_str());
}

}  // namespace
}  // namespace trainer_simbav2_test
}  // namespace simba
