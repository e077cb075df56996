// lqr_policy_report: the Riccati policy has no action gap, no distractor sensitivity and scores the
// optimum; the zero policy scores the zero action; a policy that listens to the distractors is
// measured as doing so; bad policies and counts are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "simba/rl/envs/lqr_policy_report.hpp"

namespace simba {
namespace envs_lqr_policy_report_test {
namespace {

using envs::LqrDistractor;

// The optimal time-varying linear controller; keeps time itself (one call per step, in order).
struct RiccatiPolicy {
  explicit RiccatiPolicy(const LqrDistractor& env, double distractor_gain = 0.0)
      : solution(env.solve()),
        j(env.num_integrators()),
        gain(distractor_gain),
        horizon(env.max_episode_steps()) {}
  Eigen::VectorXd operator()(const Eigen::VectorXd& obs) {
    Eigen::VectorXd a = -solution.gains[static_cast<std::size_t>(t)] * obs.head(2 * j);
    a += gain * obs.segment(2 * j, j);  // the first J distractors leak into the action
    t = (t + 1) % horizon;  // the probe at the origin calls it after the last full episode
    return a;
  }
  envs::LqrSolution solution;
  Index j;
  double gain;
  int horizon;
  int t = 0;
};

TEST(LqrPolicyReport, RiccatiPolicyIsOptimalAndIgnoresTheDistractors) {
  const LqrDistractor env = LqrDistractor::preset_64();
  const LqrPolicyReport r = lqr_policy_report(env, RiccatiPolicy(env), 200, 7);
  EXPECT_EQ(r.episodes, 200);
  EXPECT_NEAR(r.optimal_expected_return, -29.3191, 1e-3);
  EXPECT_NEAR(r.zero_action_expected_return, -266.67, 1e-2);
  // Per-episode return is -x0' P0 x0 with std about 13 over p0 ~ U(-1, 1)^4: the mean of 200 is
  // within 3 standard errors (2.8) of the expectation.
  EXPECT_NEAR(r.mean_return, r.optimal_expected_return, 2.8);
  EXPECT_NEAR(r.normalized_score, 1.0, 2.8 / 237.35);
  EXPECT_LT(r.mean_squared_action_gap, 1e-20);
  EXPECT_EQ(r.distractor_sensitivity, 0.0);
  EXPECT_GT(r.mean_action_cost, 0.0);
}

TEST(LqrPolicyReport, ZeroPolicyScoresTheZeroAction) {
  const LqrDistractor env = LqrDistractor::preset_64();
  const LqrPolicyReport r = lqr_policy_report(
      env, [](const Eigen::VectorXd&) { return Eigen::VectorXd::Zero(4); }, 200, 7);
  // Per-episode std about 119 (200 sum p0^2): 3 standard errors of the mean of 200 is 25.
  EXPECT_NEAR(r.mean_return, -266.67, 25.0);
  EXPECT_NEAR(r.normalized_score, 0.0, 25.0 / 237.35);
  EXPECT_EQ(r.mean_action_cost, 0.0);
  EXPECT_GT(r.mean_squared_action_gap, 0.01);  // the optimum acts when p != 0
  EXPECT_EQ(r.distractor_sensitivity, 0.0);
}

TEST(LqrPolicyReport, MeasuresHowMuchThePolicyFollowsTheDistractors) {
  const LqrDistractor env = LqrDistractor::preset_64();
  // At the origin the action is 0.3 d[0..3] with d ~ N(0, 1): std 0.3 per component. With 4000
  // draws the sample std of each is within about 1.1% of that.
  const LqrPolicyReport r = lqr_policy_report(env, RiccatiPolicy(env, 0.3), 20, 3, 4000);
  EXPECT_NEAR(r.distractor_sensitivity, 0.3, 0.3 * 0.05);
  EXPECT_GT(r.mean_squared_action_gap, 0.3 * 0.3 * 4 * 0.5);  // about 0.36 (d has unit variance)
  // Same seed, same start states: any deviation from the Riccati actions costs return (for a
  // deterministic LQR the cost is x0'P0x0 plus a positive-definite form in the deviations).
  const LqrPolicyReport optimal = lqr_policy_report(env, RiccatiPolicy(env), 20, 3, 4000);
  EXPECT_LT(r.mean_return, optimal.mean_return - 1.0);
}

TEST(LqrPolicyReport, LeavesTheCallersEnvironmentAlone) {
  LqrDistractor env = LqrDistractor::preset_64();
  Rng rng(1);
  const Eigen::VectorXd before = env.reset(rng);
  (void)lqr_policy_report(env, RiccatiPolicy(env), 2, 5);
  EXPECT_EQ(env.elapsed_steps(), 0);
  EXPECT_EQ(env.observation(), before);
}

TEST(LqrPolicyReport, SameSeedSameReport) {
  const LqrDistractor env = LqrDistractor::preset_64();
  const LqrPolicyReport a = lqr_policy_report(env, RiccatiPolicy(env, 0.1), 3, 11);
  const LqrPolicyReport b = lqr_policy_report(env, RiccatiPolicy(env, 0.1), 3, 11);
  EXPECT_EQ(a.mean_return, b.mean_return);
  EXPECT_EQ(a.distractor_sensitivity, b.distractor_sensitivity);
  const LqrPolicyReport c = lqr_policy_report(env, RiccatiPolicy(env, 0.1), 3, 12);
  EXPECT_NE(a.mean_return, c.mean_return);
}

TEST(LqrPolicyReport, RefusesBadCountsAndBadActions) {
  const LqrDistractor env = LqrDistractor::preset_64();
  const auto zero = [](const Eigen::VectorXd&) { return Eigen::VectorXd::Zero(4); };
  EXPECT_THROW(lqr_policy_report(env, zero, 0, 1), std::invalid_argument);
  EXPECT_THROW(lqr_policy_report(env, zero, 1, 1, 1), std::invalid_argument);
  try {
    lqr_policy_report(
        env, [](const Eigen::VectorXd&) { return Eigen::VectorXd::Zero(3); }, 1, 1);
    FAIL() << "a 3-component action was accepted";
  } catch (const std::domain_error& e) {
    EXPECT_NE(std::string(e.what()).find("3 action components, expected 4"), std::string::npos)
        << e.what();
  }
  const auto nan = [](const Eigen::VectorXd&) {
    return Eigen::VectorXd::Constant(4, std::numeric_limits<double>::quiet_NaN());
  };
  EXPECT_THROW(lqr_policy_report(env, nan, 1, 1), std::domain_error);
}

}  // namespace
}  // namespace envs_lqr_policy_report_test
}  // namespace simba
