// Pendulum-v1 against the golden transitions (tests/data, copied from ../shared/golden/).

#include "support/eigen_allocation_check.hpp"  // first: it configures Eigen
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "simba/rl/envs/pendulum.hpp"
#include "support/golden_csv.hpp"

namespace simba::envs {
namespace envs_pendulum_test {
namespace {

using simba_test::count_eigen_allocations;

static_assert(is_environment_v<Pendulum>);

using simba_test::GoldenTable;
using simba_test::read_golden;

const GoldenTable& golden() {
  static const GoldenTable table = read_golden("pendulum_golden_public.csv");
  return table;
}

std::vector<std::size_t> rows_of(const std::string& variant) {
  std::vector<std::size_t> rows;
  for (std::size_t r = 0; r < golden().variant.size(); ++r)
    if (golden().variant[r] == variant) rows.push_back(r);
  return rows;
}

PendulumState state_of(std::size_t row) {
  return PendulumState{golden().at(row, "theta"), golden().at(row, "thetadot")};
}

// Every field of the step against the row, with ==.
void expect_bit_exact(const Pendulum& env, const StepResult& r, std::size_t row) {
  const GoldenTable& g = golden();
  SCOPED_TRACE("golden row " + std::to_string(row + 2));
  EXPECT_EQ(r.reward, g.at(row, "reward"));
  EXPECT_EQ(env.state().theta, g.at(row, "next_theta"));
  EXPECT_EQ(env.state().thetadot, g.at(row, "next_thetadot"));
  EXPECT_EQ(env.observation()[0], g.at(row, "next_obs_cos"));
  EXPECT_EQ(env.observation()[1], g.at(row, "next_obs_sin"));
  EXPECT_EQ(env.observation()[2], g.at(row, "next_obs_thetadot"));
  EXPECT_EQ(r.terminated, g.at(row, "terminated") != 0.0);
  EXPECT_EQ(r.truncated, g.at(row, "truncated") != 0.0);
}

TEST(PendulumGolden, TableHasSevenEpisodesOfEachVariant) {
  EXPECT_EQ(rows_of("spec").size(), 7u * 200u);
  EXPECT_EQ(rows_of("gym").size(), 7u * 200u);
}

TEST(PendulumGolden, SpecRowsBitExactOneStepAtATime) {
  const GoldenTable& g = golden();
  Pendulum env;
  for (std::size_t row : rows_of("spec")) {
    const int step = static_cast<int>(g.at(row, "step"));
    const Eigen::VectorXd& obs = env.set_state(state_of(row), step);
    ASSERT_EQ(obs[0], g.at(row, "obs_cos"));
    ASSERT_EQ(obs[1], g.at(row, "obs_sin"));
    ASSERT_EQ(obs[2], g.at(row, "obs_thetadot"));
    ASSERT_EQ(clip(g.at(row, "action"), -2.0, 2.0), g.at(row, "action_clipped"));
    const StepResult r = env.step_raw(g.at(row, "action"));
    expect_bit_exact(env, r, row);
    if (::testing::Test::HasFailure()) return;
  }
}

TEST(PendulumGolden, SpecRolloutsBitExactIncludingTruncation) {
  const GoldenTable& g = golden();
  const std::vector<std::size_t> rows = rows_of("spec");
  Pendulum env, concept_env;
  Eigen::VectorXd caller_obs(3);
  int episodes = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::size_t row = rows[i];
    if (g.at(row, "step") == 0.0) {
      env.set_state(state_of(row));
      ++episodes;
    } else {
      // The state carried over from the previous step is the recorded one.
      ASSERT_EQ(env.state().theta, g.at(row, "theta"));
      ASSERT_EQ(env.state().thetadot, g.at(row, "thetadot"));
    }
    ASSERT_EQ(env.elapsed_steps(), static_cast<int>(g.at(row, "step")));
    const StepResult r = env.step_raw(g.at(row, "action"));
    expect_bit_exact(env, r, row);
    // The concept's form, with the torque as an agent action (halving and doubling are exact):
    // the same transition, written into the caller's vector.
    if (g.at(row, "step") == 0.0) concept_env.set_state(state_of(row));
    const StepResult c =
        concept_env.step(Eigen::VectorXd::Constant(1, g.at(row, "action") / 2), caller_obs);
    ASSERT_EQ(c.reward, r.reward);
    ASSERT_EQ(c.truncated, r.truncated);
    ASSERT_EQ(caller_obs, env.observation());
    if (::testing::Test::HasFailure()) return;
    const bool last = i + 1 == rows.size() || g.at(rows[i + 1], "step") == 0.0;
    EXPECT_EQ(r.truncated, last);
    if (last) {
      EXPECT_THROW(env.step_raw(0.0), std::logic_error);
    }
  }
  EXPECT_EQ(episodes, 7);
}

// Gymnasium itself: numpy's sin/cos differ from glibc by a few ULP, so one step at a time within
// 1e-12 relative; observations are Gymnasium's float32 values.
TEST(PendulumGolden, GymRowsOneStepWithinTolerance) {
  const GoldenTable& g = golden();
  auto near = [](double actual, double expected) {
    return std::abs(actual - expected) <= 1e-12 * std::abs(expected);
  };
  auto same_float = [](double actual, double expected_float) {
    return std::abs(static_cast<float>(actual) - static_cast<float>(expected_float)) <=
           std::numeric_limits<float>::epsilon() * std::abs(static_cast<float>(expected_float));
  };
  Pendulum env;
  for (std::size_t row : rows_of("gym")) {
    SCOPED_TRACE("golden row " + std::to_string(row + 2));
    const Eigen::VectorXd& obs = env.set_state(state_of(row), static_cast<int>(g.at(row, "step")));
    EXPECT_TRUE(same_float(obs[0], g.at(row, "obs_cos")));
    EXPECT_TRUE(same_float(obs[1], g.at(row, "obs_sin")));
    EXPECT_TRUE(same_float(obs[2], g.at(row, "obs_thetadot")));
    const StepResult r = env.step_raw(g.at(row, "action"));
    EXPECT_TRUE(near(r.reward, g.at(row, "reward"))) << r.reward << " vs " << g.at(row, "reward");
    EXPECT_TRUE(near(env.state().theta, g.at(row, "next_theta")));
    EXPECT_TRUE(near(env.state().thetadot, g.at(row, "next_thetadot")));
    EXPECT_TRUE(same_float(env.observation()[0], g.at(row, "next_obs_cos")));
    EXPECT_TRUE(same_float(env.observation()[1], g.at(row, "next_obs_sin")));
    EXPECT_TRUE(same_float(env.observation()[2], g.at(row, "next_obs_thetadot")));
    EXPECT_EQ(r.terminated, g.at(row, "terminated") != 0.0);
    EXPECT_EQ(r.truncated, g.at(row, "truncated") != 0.0);
    if (::testing::Test::HasFailure()) return;
  }
}

TEST(Pendulum, AgentActionIsScaledToTorque) {
  Pendulum scaled;
  Pendulum raw;
  const PendulumState start{0.3, -0.7};
  for (double a : {-1.5, -1.0, -0.25, 0.0, 0.6, 1.0, 3.0}) {
    scaled.set_state(start);
    raw.set_state(start);
    const StepResult r1 = scaled.step(Eigen::VectorXd::Constant(1, a));
    const StepResult r2 = raw.step_raw(2.0 * a);
    EXPECT_EQ(r1.reward, r2.reward);
    EXPECT_EQ(scaled.state().theta, raw.state().theta);
    EXPECT_EQ(scaled.state().thetadot, raw.state().thetadot);
  }
  // Beyond the bounds the torque is clipped: a = 1 and a = 3 are the same step.
  scaled.set_state(start);
  const double r_one = scaled.step(Eigen::VectorXd::Constant(1, 1.0)).reward;
  scaled.set_state(start);
  EXPECT_EQ(scaled.step(Eigen::VectorXd::Constant(1, 3.0)).reward, r_one);
}

TEST(Pendulum, AngleNormalizeIsFloorModulo) {
  using pendulum::angle_normalize;
  using pendulum::kPi;
  EXPECT_EQ(angle_normalize(0.0), 0.0);
  EXPECT_EQ(angle_normalize(kPi), -kPi);  // [-pi, pi): pi maps to -pi
  EXPECT_EQ(angle_normalize(-kPi), -kPi);
  EXPECT_NEAR(angle_normalize(3.0 * kPi / 2.0), -kPi / 2.0, 1e-15);
  EXPECT_NEAR(angle_normalize(-3.0 * kPi / 2.0), kPi / 2.0, 1e-15);
  EXPECT_NEAR(angle_normalize(7.0), 7.0 - 2.0 * kPi, 1e-15);
  EXPECT_NEAR(angle_normalize(-7.0), -7.0 + 2.0 * kPi, 1e-15);
  for (double x = -20.0; x < 20.0; x += 0.37) {
    const double y = angle_normalize(x);
    EXPECT_GE(y, -kPi);
    EXPECT_LT(y, kPi);
    EXPECT_NEAR(std::cos(y), std::cos(x), 1e-13);
    EXPECT_NEAR(std::sin(y), std::sin(x), 1e-13);
  }
}

TEST(Pendulum, ResetIsSeededAndWithinBounds) {
  Pendulum a;
  Pendulum b;
  Rng rng_a(7);
  Rng rng_b(7);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::VectorXd obs = a.reset(rng_a);
    EXPECT_EQ(obs, b.reset(rng_b));
    EXPECT_EQ(a.elapsed_steps(), 0);
    EXPECT_GE(a.state().theta, -pendulum::kPi);
    EXPECT_LT(a.state().theta, pendulum::kPi);
    EXPECT_GE(a.state().thetadot, -1.0);
    EXPECT_LT(a.state().thetadot, 1.0);
    EXPECT_EQ(obs[0], std::cos(a.state().theta));
    EXPECT_EQ(obs[1], std::sin(a.state().theta));
    EXPECT_EQ(obs[2], a.state().thetadot);
  }
  Rng other(8);
  EXPECT_NE(Pendulum().reset(other), Pendulum().reset(rng_a));
}

TEST(Pendulum, TruncatesAtTwoHundredStepsAndNeverTerminates) {
  Pendulum env;
  Rng rng(3);
  env.reset(rng);
  EXPECT_EQ(env.max_episode_steps(), 200);
  const Eigen::VectorXd action = Eigen::VectorXd::Constant(1, 0.5);
  for (int t = 1; t <= 200; ++t) {
    const StepResult r = env.step(action);
    EXPECT_FALSE(r.terminated);
    EXPECT_EQ(r.truncated, t == 200);
    EXPECT_EQ(env.elapsed_steps(), t);
  }
  EXPECT_THROW(env.step(action), std::logic_error);
  env.reset(rng);
  EXPECT_NO_THROW(env.step(action));
  // A shorter limit is honoured.
  Pendulum short_env(3);
  short_env.reset(rng);
  EXPECT_FALSE(short_env.step(action).truncated);
  EXPECT_FALSE(short_env.step(action).truncated);
  EXPECT_TRUE(short_env.step(action).truncated);
  EXPECT_THROW(Pendulum(0), std::invalid_argument);
}

TEST(Pendulum, RejectsBadActionsAndMisuse) {
  Pendulum env;
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(1)), std::logic_error);  // before reset
  Rng rng(1);
  env.reset(rng);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(2)), std::invalid_argument);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(0)), std::invalid_argument);
  EXPECT_THROW(env.step(Eigen::VectorXd::Constant(1, std::nan(""))), std::domain_error);
  EXPECT_THROW(env.step(Eigen::VectorXd::Constant(1, INFINITY)), std::domain_error);
  EXPECT_THROW(env.step_raw(std::nan("")), std::domain_error);
  EXPECT_THROW(env.step_raw(Eigen::VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_EQ(env.elapsed_steps(), 0);  // rejected actions do not count as steps
  EXPECT_THROW(env.set_state(PendulumState{}, 200), std::invalid_argument);
  EXPECT_THROW(env.set_state(PendulumState{}, -1), std::invalid_argument);
}

TEST(Pendulum, StepDoesNotAllocate) {
  Pendulum env;
  Rng rng(5);
  env.reset(rng);
  const Eigen::VectorXd action = Eigen::VectorXd::Constant(1, -0.3);
  const int allocations = count_eigen_allocations([&] {
    for (int t = 0; t < 100; ++t) env.step(action);
  });
  EXPECT_EQ(allocations, 0);
  // The counter sees an allocation when there is one.
  const int control = count_eigen_allocations([&] {
    Eigen::VectorXd copy = env.observation();
    EXPECT_EQ(copy.size(), 3);
  });
  EXPECT_EQ(control, 1);
}

}  // namespace
}  // namespace envs_pendulum_test
}  // namespace simba::envs
