// Pendulum-xK: layout, the mean reward, agreement with single Pendulum-v1 copies, resets, limits.

#include "support/eigen_allocation_check.hpp"  // first: it configures Eigen
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "simba/rl/envs/multi_pendulum.hpp"

namespace simba::envs {
namespace envs_multi_pendulum_test {
namespace {

using simba_test::count_eigen_allocations;

static_assert(is_environment_v<MultiPendulum>);

TEST(MultiPendulum, DimensionsFollowK) {
  EXPECT_EQ(MultiPendulum().observation_dim(), 48);
  EXPECT_EQ(MultiPendulum().action_dim(), 16);
  EXPECT_EQ(MultiPendulum(32).observation_dim(), 96);
  EXPECT_EQ(MultiPendulum(32).action_dim(), 32);
  EXPECT_EQ(MultiPendulum().max_episode_steps(), 200);
}

// K = 2 by hand: states (pi, 0) and (0, 1), agent actions (0.5, -1) -> torques (1, -2).
TEST(MultiPendulum, RewardIsTheMeanOfHandComputedPendulumRewards) {
  MultiPendulum env(2);
  const double pi = pendulum::kPi;
  env.set_state({PendulumState{pi, 0.0}, PendulumState{0.0, 1.0}});
  const StepResult r = env.step(Eigen::Vector2d(0.5, -1.0));
  // angle_normalize(pi) = -pi; cost_1 = pi^2 + 0.001 * 1^2; cost_2 = 0.1 * 1^2 + 0.001 * 2^2.
  const double cost1 = pi * pi + 0.001;
  const double cost2 = 0.1 + 0.004;
  EXPECT_NEAR(r.reward, -(cost1 + cost2) / 2.0, 1e-14);
  // thetadot' = thetadot + (15 sin(theta) + 3 u) dt; theta' = theta + thetadot' dt.
  const double w1 = 0.0 + (15.0 * std::sin(pi) + 3.0 * 1.0) * 0.05;
  const double w2 = 1.0 + (15.0 * std::sin(0.0) + 3.0 * -2.0) * 0.05;
  EXPECT_DOUBLE_EQ(env.state()[0].thetadot, w1);
  EXPECT_DOUBLE_EQ(env.state()[1].thetadot, w2);
  EXPECT_DOUBLE_EQ(env.state()[0].theta, pi + w1 * 0.05);
  EXPECT_DOUBLE_EQ(env.state()[1].theta, 0.0 + w2 * 0.05);
  // Layout: the triples in order.
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(env.observation()[3 * i + 0], std::cos(env.state()[i].theta));
    EXPECT_EQ(env.observation()[3 * i + 1], std::sin(env.state()[i].theta));
    EXPECT_EQ(env.observation()[3 * i + 2], env.state()[i].thetadot);
  }
}

// Built on Pendulum-v1: each copy evolves exactly like a single Pendulum given the same torque,
// including torques beyond the bounds (clipped per pendulum).
TEST(MultiPendulum, EachCopyMatchesASinglePendulumBitForBit) {
  const Index k = 5;
  MultiPendulum multi(k);
  std::vector<Pendulum> singles(k);
  Rng rng(17);
  multi.reset(rng);
  for (Index i = 0; i < k; ++i) singles[i].set_state(multi.state()[i]);
  Eigen::VectorXd torque(k);
  for (int t = 0; t < 200; ++t) {
    fill_uniform(torque, rng, -3.0, 3.0);
    const StepResult r = multi.step_raw(torque);
    double sum = 0.0;
    for (Index i = 0; i < k; ++i) {
      const StepResult s = singles[i].step_raw(torque[i]);
      sum += s.reward;
      ASSERT_EQ(multi.observation().segment(3 * i, 3), singles[i].observation());
      ASSERT_EQ(r.truncated, s.truncated);
    }
    ASSERT_EQ(r.reward, sum / static_cast<double>(k));
  }
}

TEST(MultiPendulum, AgentActionsAreScaledByTheMaxTorque) {
  MultiPendulum a(3), b(3);
  Rng rng(4);
  a.reset(rng);
  b.set_state(a.state());
  const Eigen::Vector3d action(0.25, -0.75, 1.0);
  EXPECT_EQ(a.step(action).reward, b.step_raw(2.0 * action).reward);
  EXPECT_EQ(a.observation(), b.observation());
}

TEST(MultiPendulum, ResetsAreIndependentSeededAndWithinBounds) {
  MultiPendulum a, b;
  Rng rng_a(21), rng_b(21);
  std::set<double> thetas;
  for (int e = 0; e < 100; ++e) {
    const Eigen::VectorXd obs = a.reset(rng_a);
    EXPECT_EQ(obs, b.reset(rng_b));
    for (const PendulumState& s : a.state()) {
      EXPECT_GE(s.theta, -pendulum::kPi);
      EXPECT_LT(s.theta, pendulum::kPi);
      EXPECT_GE(s.thetadot, -1.0);
      EXPECT_LT(s.thetadot, 1.0);
      thetas.insert(s.theta);
    }
  }
  // Every pendulum of every reset got its own draw.
  EXPECT_EQ(thetas.size(), 1600u);
  // Draw order: pendulum i takes the (2i)th and (2i+1)th draws, as K single resets would.
  Rng rng(99), same(99);
  a.reset(rng);
  for (Index i = 0; i < a.num_pendulums(); ++i) {
    Pendulum single;
    single.reset(same);
    EXPECT_EQ(single.state().theta, a.state()[i].theta);
    EXPECT_EQ(single.state().thetadot, a.state()[i].thetadot);
  }
}

TEST(MultiPendulum, TruncatesAtTwoHundredSteps) {
  MultiPendulum env(4);
  Rng rng(3);
  env.reset(rng);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(4);
  for (int t = 1; t <= 200; ++t) {
    const StepResult r = env.step(zero);
    EXPECT_FALSE(r.terminated);
    EXPECT_EQ(r.truncated, t == 200);
  }
  EXPECT_THROW(env.step(zero), std::logic_error);
}

// ENVIRONMENTS.md: the zero action scores about -1215 per pendulum. Per-episode SD of the K=16 mean
// is about 88 (measured), so 100 episodes have a standard error near 9; the bound is 40.
TEST(MultiPendulum, ZeroActionScoresAboutTheReference) {
  MultiPendulum env(16);
  Rng rng(5);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(16);
  const int episodes = 100;
  double total = 0.0;
  for (int e = 0; e < episodes; ++e) {
    env.reset(rng);
    for (bool done = false; !done;) {
      const StepResult r = env.step(zero);
      total += r.reward;
      done = r.truncated;
    }
  }
  EXPECT_NEAR(total / episodes, -1215.0, 40.0);
}

TEST(MultiPendulum, RejectsBadActionsAndMisuse) {
  MultiPendulum env(3);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(3)), std::logic_error);
  Rng rng(1);
  env.reset(rng);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(2)), std::invalid_argument);
  EXPECT_THROW(env.step(Eigen::Vector3d(0.0, std::nan(""), 0.0)), std::domain_error);
  EXPECT_THROW(env.set_state(std::vector<PendulumState>(2)), std::invalid_argument);
  EXPECT_THROW(MultiPendulum(0), std::invalid_argument);
}

TEST(MultiPendulum, StepDoesNotAllocate) {
  MultiPendulum env;
  Rng rng(5);
  env.reset(rng);
  const Eigen::VectorXd action = Eigen::VectorXd::Constant(16, 0.3);
  const int allocations = count_eigen_allocations([&] {
    for (int t = 0; t < 100; ++t) env.step(action);
  });
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace envs_multi_pendulum_test
}  // namespace simba::envs
