// Tests of the checks of what an environment returns (include/simba/rl/env_checks.hpp): the size
// and finiteness in the agent's scalar, and the messages the trainer's step and reset give.
#include "simba/rl/env_checks.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <limits>
#include <stdexcept>
#include <string>

namespace simba {
namespace env_checks_test {
namespace {

template <typename F>
std::string domain_error_of(F&& f) {
  try {
    f();
  } catch (const std::domain_error& e) {
    return e.what();
  }
  return "";
}

TEST(EnvChecks, AnObservationMustHaveTheSizeAndBeFiniteInTheAgentsScalar) {
  Eigen::VectorXd obs(3);
  obs << 1, -2, 3;
  EXPECT_EQ(observation_problem<float>(obs, 3), "");
  EXPECT_EQ(observation_problem<float>(obs, 4), "an observation of 3 values, expected 4");
  obs[1] = 1e39;  // finite in double, beyond float
  EXPECT_EQ(observation_problem<double>(obs, 3), "");
  EXPECT_EQ(observation_problem<float>(obs, 3),
            "an observation whose entry 1 is not finite in the agent's scalar (" +
                std::to_string(1e39) + ")");
  obs[0] = std::numeric_limits<double>::quiet_NaN();  // the first bad entry is named
  EXPECT_NE(observation_problem<double>(obs, 3).find("entry 0"), std::string::npos);
}

TEST(EnvChecks, TheTrainingStepNamesTheRewardFirstThenTheObservationAndTheEnvStep) {
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(2);
  EXPECT_NO_THROW(check_training_step<float>(obs, -1.5, 2, 7));
  const std::string reward = domain_error_of([&] { check_training_step<float>(obs, 1e39, 2, 7); });
  EXPECT_EQ(reward,
            "Trainer::step: the training environment returned a reward that is not finite "
            "in the agent's scalar (" +
                std::to_string(1e39) +
                ") at env step 7; the trainer, its agent and (if kEnvRollback) the "
                "environment are unchanged");
  EXPECT_NO_THROW(check_training_step<double>(obs, 1e39, 2, 7));
  obs[1] = std::numeric_limits<double>::infinity();
  const std::string both = domain_error_of(
      [&] { check_training_step<double>(obs, std::numeric_limits<double>::quiet_NaN(), 2, 9); });
  EXPECT_NE(both.find("a reward that is not finite"), std::string::npos) << both;
  const std::string entry = domain_error_of([&] { check_training_step<double>(obs, 0, 2, 9); });
  EXPECT_NE(entry.find("entry 1 is not finite"), std::string::npos) << entry;
  EXPECT_NE(entry.find("at env step 9;"), std::string::npos) << entry;
}

TEST(EnvChecks, TheFirstResetAndALaterOneAreNamedApart) {
  const Eigen::VectorXd short_obs = Eigen::VectorXd::Zero(1);
  EXPECT_EQ(domain_error_of([&] { check_training_reset<float>(short_obs, 2, 0); }),
            "Trainer: the training environment's first reset() returned an observation of 1 "
            "values, expected 2");
  EXPECT_EQ(domain_error_of([&] { check_training_reset<float>(short_obs, 2, 12); }),
            "Trainer::step: the training environment's reset() after env step 12 returned an "
            "observation of 1 values, expected 2; the trainer, its agent and (if kEnvRollback) the "
            "environment are unchanged");
  EXPECT_NO_THROW(check_training_reset<float>(Eigen::VectorXd::Ones(2), 2, 12));
}

}  // namespace
}  // namespace env_checks_test
}  // namespace simba
