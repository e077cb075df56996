// MountainCarContinuous-v0 against the golden transitions (tests/data, copied from
// ../shared/golden/).

#include "support/eigen_allocation_check.hpp"  // first: it configures Eigen
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "simba/rl/envs/mountain_car_continuous.hpp"
#include "support/golden_csv.hpp"

namespace simba::envs {
namespace envs_mountain_car_continuous_test {
namespace {

using simba_test::count_eigen_allocations;

static_assert(is_environment_v<MountainCarContinuous>);

using simba_test::GoldenTable;
using simba_test::read_golden;

const GoldenTable& golden() {
  static const GoldenTable table = read_golden("mountaincar_golden_public.csv");
  return table;
}

std::vector<std::size_t> rows_of(const std::string& variant) {
  std::vector<std::size_t> rows;
  for (std::size_t r = 0; r < golden().variant.size(); ++r)
    if (golden().variant[r] == variant) rows.push_back(r);
  return rows;
}

MountainCarState state_of(std::size_t row) {
  return MountainCarState{golden().at(row, "position"), golden().at(row, "velocity")};
}

MountainCarContinuous make_env(bool float32_state) {
  MountainCarOptions options;
  options.float32_state = float32_state;
  return MountainCarContinuous(options);
}

// Every field of the step against the row, with ==.
void expect_bit_exact(const MountainCarContinuous& env, const StepResult& r, std::size_t row) {
  const GoldenTable& g = golden();
  SCOPED_TRACE("golden row " + std::to_string(row + 2));
  EXPECT_EQ(r.reward, g.at(row, "reward"));
  EXPECT_EQ(env.state().position, g.at(row, "next_position"));
  EXPECT_EQ(env.state().velocity, g.at(row, "next_velocity"));
  EXPECT_EQ(env.observation()[0], g.at(row, "next_obs_position"));
  EXPECT_EQ(env.observation()[1], g.at(row, "next_obs_velocity"));
  EXPECT_EQ(r.terminated, g.at(row, "terminated") != 0.0);
  EXPECT_EQ(r.truncated, g.at(row, "truncated") != 0.0);
}

// One step from each recorded state.
void check_one_step_at_a_time(const std::string& variant, bool float32_state) {
  const GoldenTable& g = golden();
  MountainCarContinuous env = make_env(float32_state);
  for (std::size_t row : rows_of(variant)) {
    const Eigen::VectorXd& obs = env.set_state(state_of(row), static_cast<int>(g.at(row, "step")));
    ASSERT_EQ(obs[0], g.at(row, "obs_position")) << "row " << row + 2;
    ASSERT_EQ(obs[1], g.at(row, "obs_velocity")) << "row " << row + 2;
    ASSERT_EQ(clip(g.at(row, "action"), -1.0, 1.0), g.at(row, "action_clipped"));
    const StepResult r = env.step_raw(g.at(row, "action"));
    expect_bit_exact(env, r, row);
    if (::testing::Test::HasFailure()) return;
  }
}

// Whole episodes from their first recorded state, feeding the recorded actions.
void check_rollouts(const std::string& variant, bool float32_state) {
  const GoldenTable& g = golden();
  const std::vector<std::size_t> rows = rows_of(variant);
  MountainCarContinuous env = make_env(float32_state);
  int episodes = 0;
  int terminated_episodes = 0;
  int truncated_episodes = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::size_t row = rows[i];
    if (g.at(row, "step") == 0.0) {
      env.set_state(state_of(row));
      ++episodes;
    } else {
      ASSERT_EQ(env.state().position, g.at(row, "position")) << "row " << row + 2;
      ASSERT_EQ(env.state().velocity, g.at(row, "velocity")) << "row " << row + 2;
    }
    ASSERT_EQ(env.elapsed_steps(), static_cast<int>(g.at(row, "step")));
    const StepResult r = env.step_raw(g.at(row, "action"));
    expect_bit_exact(env, r, row);
    if (::testing::Test::HasFailure()) return;
    // Some recorded episodes stop before the time limit without ending; an episode that ends is
    // the last one recorded.
    const bool last = i + 1 == rows.size() || g.at(rows[i + 1], "step") == 0.0;
    if (r.terminated || r.truncated) {
      EXPECT_TRUE(last);
      terminated_episodes += r.terminated;
      truncated_episodes += r.truncated;
      EXPECT_THROW(env.step_raw(0.0), std::logic_error);
    }
  }
  EXPECT_EQ(episodes, 8);
  EXPECT_EQ(terminated_episodes, 3);  // episodes 2, 5 and 7 reach the goal
  EXPECT_EQ(truncated_episodes, 1);   // episode 6 runs the full 999 steps
}

TEST(MountainCarGolden, SpecRowsBitExactOneStepAtATime) { check_one_step_at_a_time("spec", false); }

TEST(MountainCarGolden, SpecRolloutsBitExactIncludingTerminationAndTruncation) {
  check_rollouts("spec", false);
}

// Gymnasium (numpy 1.x) computes each step in double from the float32 state and rounds the new
// state to float32; the float32_state mode reproduces that exactly.
TEST(MountainCarGolden, GymRowsExactOneStepAtATimeInFloat32Mode) {
  check_one_step_at_a_time("gym", true);
}

TEST(MountainCarGolden, GymRolloutsExactInFloat32Mode) { check_rollouts("gym", true); }

// The modes really differ: plain double does not reproduce the gym rows.
TEST(MountainCarGolden, DoubleModeDiffersFromGymRows) {
  const GoldenTable& g = golden();
  MountainCarContinuous env = make_env(false);
  int differing = 0;
  for (std::size_t row : rows_of("gym")) {
    env.set_state(state_of(row), static_cast<int>(g.at(row, "step")));
    env.step_raw(g.at(row, "action"));
    differing += env.state().position != g.at(row, "next_position");
  }
  EXPECT_GT(differing, 1000);
}

TEST(MountainCar, PenaltyUsesUnclippedActionDynamicsClipped) {
  MountainCarContinuous a;
  MountainCarContinuous b;
  const MountainCarState start{-0.5, 0.01};
  a.set_state(start);
  b.set_state(start);
  const StepResult ra = a.step(Eigen::VectorXd::Constant(1, 1.0));
  const StepResult rb = b.step(Eigen::VectorXd::Constant(1, 3.0));
  EXPECT_EQ(a.state().position, b.state().position);
  EXPECT_EQ(a.state().velocity, b.state().velocity);
  EXPECT_DOUBLE_EQ(ra.reward, -0.1);
  EXPECT_DOUBLE_EQ(rb.reward, -0.9);
  // Hand-computed step: v = 0.01 + 0.0015 - 0.0025 cos(-1.5), x = -0.5 + v.
  const double v = 0.01 + (0.0015 - 0.0025 * std::cos(-1.5));
  EXPECT_EQ(a.state().velocity, v);
  EXPECT_EQ(a.state().position, -0.5 + v);
}

TEST(MountainCar, LeftWallStopsTheCarAndSpeedIsClipped) {
  MountainCarContinuous env;
  env.set_state(MountainCarState{-1.19, -0.05});
  env.step_raw(-1.0);
  EXPECT_EQ(env.state().position, -1.2);
  EXPECT_EQ(env.state().velocity, 0.0);
  // cos(3x) = 0 at x = pi/6, so v = 0.0699 + 0.0015 exceeds the bound.
  env.set_state(MountainCarState{0.5235987755982988, 0.0699});
  env.step_raw(1.0);
  EXPECT_EQ(env.state().velocity, 0.07);
  env.set_state(MountainCarState{-0.3, -0.0699});
  env.step_raw(-1.0);
  EXPECT_EQ(env.state().velocity, -0.07);
}

TEST(MountainCar, GoalTerminatesWithBonus) {
  MountainCarContinuous env;
  env.set_state(MountainCarState{0.44, 0.02});
  const StepResult r = env.step_raw(0.5);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_DOUBLE_EQ(r.reward, 100.0 - 0.1 * 0.25);
  EXPECT_THROW(env.step_raw(0.5), std::logic_error);
  // At the goal position but moving left: no termination.
  env.set_state(MountainCarState{0.5, -0.001});
  EXPECT_FALSE(env.step_raw(-1.0).terminated);
}

TEST(MountainCar, TruncatesAt999Steps) {
  MountainCarContinuous env;
  Rng rng(11);
  env.reset(rng);
  EXPECT_EQ(env.max_episode_steps(), 999);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(1);
  for (int t = 1; t <= 999; ++t) {
    const StepResult r = env.step(zero);
    ASSERT_FALSE(r.terminated);  // doing nothing never reaches the goal
    ASSERT_EQ(r.truncated, t == 999);
  }
  EXPECT_THROW(env.step(zero), std::logic_error);
}

TEST(MountainCar, ResetIsSeededAndWithinBounds) {
  MountainCarContinuous a;
  MountainCarContinuous b = make_env(true);
  Rng rng_a(2);
  Rng rng_b(2);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::VectorXd obs = a.reset(rng_a);
    const Eigen::VectorXd obs32 = b.reset(rng_b);
    EXPECT_EQ(a.state().position, b.state().position);
    EXPECT_GE(obs[0], -0.6);
    EXPECT_LT(obs[0], -0.4);
    EXPECT_EQ(obs[1], 0.0);
    // The float32 mode keeps the drawn state but reports float32 observations, as Gymnasium does.
    EXPECT_EQ(obs32[0], static_cast<double>(static_cast<float>(obs[0])));
  }
}

TEST(MountainCar, RejectsBadActionsAndMisuse) {
  MountainCarContinuous env;
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(1)), std::logic_error);
  Rng rng(1);
  env.reset(rng);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(2)), std::invalid_argument);
  EXPECT_THROW(env.step(Eigen::VectorXd::Constant(1, std::nan(""))), std::domain_error);
  EXPECT_THROW(env.step_raw(-INFINITY), std::domain_error);
  EXPECT_EQ(env.elapsed_steps(), 0);
  MountainCarOptions options;
  options.max_episode_steps = 0;
  EXPECT_THROW(MountainCarContinuous{options}, std::invalid_argument);
}

TEST(MountainCar, StepDoesNotAllocate) {
  MountainCarContinuous env = make_env(true);
  Rng rng(5);
  env.reset(rng);
  const Eigen::VectorXd action = Eigen::VectorXd::Constant(1, 0.7);
  const int allocations = count_eigen_allocations([&] {
    for (int t = 0; t < 100; ++t) env.step(action);
  });
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace envs_mountain_car_continuous_test
}  // namespace simba::envs
