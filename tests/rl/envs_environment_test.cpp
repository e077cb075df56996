// The environment concept's shared pieces: EpisodeClock, check_action, clip, is_environment_v.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "simba/rl/envs/environment.hpp"

namespace simba::envs {
namespace envs_environment_test {
namespace {

// A minimal type that satisfies the concept, and near misses that do not.
struct Minimal {
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(1);
  Index observation_dim() const { return 1; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return 1; }
  bool can_terminate() const { return false; }
  void reset(Rng&, Eigen::VectorXd& observation) { observation = obs; }
  StepResult step(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::VectorXd& observation) {
    observation = obs;
    return {0.0, false, true};
  }
};
struct NoStep {
  Index observation_dim() const { return 1; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return 1; }
  bool can_terminate() const { return false; }
  void reset(Rng&, Eigen::VectorXd& observation);
};
// The contract before the caller's vector (reset and step handing out the environment's memory,
// which could dangle) is not an environment any more.
struct ReturnsItsObservation {
  Index observation_dim() const { return 1; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return 1; }
  bool can_terminate() const { return false; }
  const Eigen::VectorXd& reset(Rng&);
  StepResult step(const Eigen::Ref<const Eigen::VectorXd>&);
};
// Nor one whose reset returns a value besides writing the caller's vector.
struct ResetReturnsAValue {
  Index observation_dim() const { return 1; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return 1; }
  bool can_terminate() const { return false; }
  bool reset(Rng&, Eigen::VectorXd& observation);
  StepResult step(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::VectorXd& observation);
};

static_assert(is_environment_v<Minimal>);
static_assert(!is_environment_v<NoStep>);
static_assert(!is_environment_v<ReturnsItsObservation>);
static_assert(!is_environment_v<ResetReturnsAValue>);
static_assert(!is_environment_v<int>);
// A type that does not say whether it can terminate is not an environment.
struct NoTerminationFact {
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(1);
  Index observation_dim() const { return 1; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return 1; }
  void reset(Rng&, Eigen::VectorXd& observation) { observation = obs; }
  StepResult step(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::VectorXd& observation) {
    observation = obs;
    return {0.0, false, true};
  }
};
static_assert(!is_environment_v<NoTerminationFact>);

TEST(EpisodeClock, CountsStepsAndTruncatesAtTheLimit) {
  EpisodeClock clock("Test", 3);
  EXPECT_EQ(clock.max_steps(), 3);
  EXPECT_FALSE(clock.running());
  clock.start();
  EXPECT_TRUE(clock.running());
  EXPECT_FALSE(clock.advance(false));
  EXPECT_FALSE(clock.advance(false));
  EXPECT_EQ(clock.elapsed(), 2);
  EXPECT_TRUE(clock.advance(false));
  EXPECT_FALSE(clock.running());
  EXPECT_EQ(clock.elapsed(), 3);
}

TEST(EpisodeClock, TerminationEndsTheEpisodeAndBothFlagsCanCoincide) {
  EpisodeClock clock("Test", 2);
  clock.start();
  EXPECT_FALSE(clock.advance(true));  // terminated at step 1: not truncated, but over
  EXPECT_FALSE(clock.running());
  EXPECT_THROW(clock.require_running(), std::logic_error);
  clock.start(1);                    // resume as if one step had been taken
  EXPECT_TRUE(clock.advance(true));  // terminated on the last step: truncated as well
  EXPECT_FALSE(clock.running());
}

TEST(EpisodeClock, RejectsMisuse) {
  EXPECT_THROW(EpisodeClock("Test", 0), std::invalid_argument);
  EpisodeClock clock("Test", 5);
  EXPECT_THROW(clock.require_running(), std::logic_error);  // before start
  EXPECT_THROW(clock.start(5), std::invalid_argument);
  EXPECT_THROW(clock.start(-1), std::invalid_argument);
  clock.start(4);
  EXPECT_NO_THROW(clock.require_running());
  try {
    EpisodeClock named("Named", 1);
    named.require_running();
    FAIL();
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("Named"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("reset"), std::string::npos);
  }
}

TEST(CheckAction, SizeAndFiniteness) {
  EXPECT_NO_THROW(check_action("Test", Eigen::VectorXd::Zero(3), 3));
  EXPECT_THROW(check_action("Test", Eigen::VectorXd::Zero(2), 3), std::invalid_argument);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(3);
  a[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(check_action("Test", a, 3), std::domain_error);
  a[2] = -std::numeric_limits<double>::infinity();
  EXPECT_THROW(check_action("Test", a, 3), std::domain_error);
  EXPECT_NO_THROW(check_action("Test", 1e300));
  EXPECT_THROW(check_action("Test", std::nan("")), std::domain_error);
  try {
    check_action("Named", Eigen::VectorXd::Zero(2), 4);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("Named"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("4x1"), std::string::npos);
  }
}

TEST(Clip, ClampsToTheBounds) {
  EXPECT_EQ(clip(3.0, -2.0, 2.0), 2.0);
  EXPECT_EQ(clip(-3.0, -2.0, 2.0), -2.0);
  EXPECT_EQ(clip(0.5, -2.0, 2.0), 0.5);
  EXPECT_EQ(clip(std::numeric_limits<double>::infinity(), -1.0, 1.0), 1.0);
}

}  // namespace
}  // namespace envs_environment_test
}  // namespace simba::envs
