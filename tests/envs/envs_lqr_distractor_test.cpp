// LQR-D and the finite-horizon Riccati solver: the check values of ENVIRONMENTS.md, and simulation
// of the optimal and zero policies in the environment.

#include "support/eigen_allocation_check.hpp"  // first: it configures Eigen
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "simba/rl/envs/lqr_distractor.hpp"

namespace simba::envs {
namespace envs_lqr_distractor_test {
namespace {

using simba_test::count_eigen_allocations;

static_assert(is_environment_v<LqrDistractor>);

TEST(FiniteHorizonLqr, ScalarProblemMatchesHandRecursion) {
  // x' = 2x + u, cost x^2 + 3u^2, T = 2. P_1 = 1; K_0 = (3 + 1)^-1 * 1 * 2 = 0.5;
  // P_0 = 1 + 4 - 2 * 1 * 0.5 = 4. K_1 = 0 (P_2 = 0).
  LqrProblem p{Eigen::MatrixXd::Constant(1, 1, 2.0), Eigen::MatrixXd::Constant(1, 1, 1.0),
               Eigen::MatrixXd::Constant(1, 1, 1.0), Eigen::MatrixXd::Constant(1, 1, 3.0)};
  const LqrSolution s = solve_finite_horizon_lqr(p, 2);
  ASSERT_EQ(s.gains.size(), 2u);
  EXPECT_DOUBLE_EQ(s.gains[1](0, 0), 0.0);
  EXPECT_DOUBLE_EQ(s.gains[0](0, 0), 0.5);
  EXPECT_DOUBLE_EQ(s.cost_to_go(0, 0), 4.0);
}

TEST(FiniteHorizonLqr, CostToGoIsTheCostOfTheGainPolicyAndNoPerturbationBeatsIt) {
  // A random coupled 3-state, 2-input problem: simulate the gain policy from random starts and
  // compare its cost with x0' P0 x0; perturbed gains cost more.
  Rng rng(42);
  const Index n = 3, m = 2;
  LqrProblem p;
  p.a = Eigen::MatrixXd::Identity(n, n);
  p.b = Eigen::MatrixXd(n, m);
  Eigen::MatrixXd l(n, n), lr(m, m);
  fill_standard_normal(l, rng);
  fill_standard_normal(lr, rng);
  Eigen::MatrixXd noise(n, n);
  fill_standard_normal(noise, rng);
  p.a += 0.2 * noise;
  fill_standard_normal(p.b, rng);
  p.q = l * l.transpose();
  p.r = lr * lr.transpose() + Eigen::MatrixXd::Identity(m, m);
  const int horizon = 30;
  const LqrSolution s = solve_finite_horizon_lqr(p, horizon);
  auto cost = [&](const Eigen::VectorXd& x0, double gain_scale, const Eigen::VectorXd& offset) {
    Eigen::VectorXd x = x0;
    double total = 0.0;
    for (int t = 0; t < horizon; ++t) {
      const Eigen::VectorXd u = -gain_scale * s.gains[static_cast<std::size_t>(t)] * x + offset;
      total += x.dot(p.q * x) + u.dot(p.r * u);
      x = p.a * x + p.b * u;
    }
    return total;
  };
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd x0(n);
    fill_standard_normal(x0, rng);
    const double optimum = x0.dot(s.cost_to_go * x0);
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m);
    EXPECT_NEAR(cost(x0, 1.0, zero), optimum, 1e-9 * optimum);
    EXPECT_GT(cost(x0, 0.95, zero), optimum);
    EXPECT_GT(cost(x0, 1.05, zero), optimum);
    EXPECT_GT(cost(x0, 1.0, Eigen::VectorXd::Constant(m, 1e-3)), optimum);
  }
  EXPECT_TRUE(s.cost_to_go.isApprox(s.cost_to_go.transpose()));
}

TEST(FiniteHorizonLqr, RejectsBadShapes) {
  LqrProblem p{Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Zero(3, 1),
               Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(1, 1)};
  EXPECT_THROW(solve_finite_horizon_lqr(p, 5), std::invalid_argument);
  p.b = Eigen::MatrixXd::Zero(2, 1);
  EXPECT_THROW(solve_finite_horizon_lqr(p, 0), std::invalid_argument);
  p.r = -Eigen::MatrixXd::Identity(1, 1);
  EXPECT_THROW(solve_finite_horizon_lqr(p, 5), std::invalid_argument);
}

TEST(LqrDistractor, PresetsHaveTheDocumentedDimensions) {
  EXPECT_EQ(LqrDistractor::preset_64().observation_dim(), 64);
  EXPECT_EQ(LqrDistractor::preset_64().action_dim(), 4);
  EXPECT_EQ(LqrDistractor::preset_256().observation_dim(), 256);
  EXPECT_EQ(LqrDistractor::preset_256().action_dim(), 8);
  EXPECT_EQ(LqrDistractor::preset_64().max_episode_steps(), 200);
}

// The check values of ENVIRONMENTS.md.
TEST(LqrDistractor, RiccatiCheckValues) {
  for (const LqrDistractor& env : {LqrDistractor::preset_64(), LqrDistractor::preset_256()}) {
    const Index j = env.num_integrators();
    const LqrSolution s = env.solve();
    ASSERT_EQ(s.gains.size(), 200u);
    for (Index i = 0; i < j; ++i) {
      EXPECT_NEAR(s.cost_to_go(i, i), 21.98929025, 5e-9);
      EXPECT_NEAR(s.gains[0](i, i), 0.948903, 5e-7);
      EXPECT_NEAR(s.gains[0](i, j + i), 1.043285, 5e-7);
    }
    // The integrators are decoupled: no gain from another integrator.
    Eigen::MatrixXd off = s.gains[0];
    for (Index i = 0; i < j; ++i) off(i, i) = off(i, j + i) = 0.0;
    EXPECT_EQ(off.cwiseAbs().maxCoeff(), 0.0);
  }
  EXPECT_NEAR(LqrDistractor::preset_64().optimal_expected_return(), -29.3191, 5e-5);
  EXPECT_NEAR(LqrDistractor::preset_64().zero_action_expected_return(), -800.0 / 3.0, 1e-9);
  EXPECT_NEAR(LqrDistractor::preset_256().optimal_expected_return(), -58.6381, 5e-5);
  EXPECT_NEAR(LqrDistractor::preset_256().zero_action_expected_return(), -1600.0 / 3.0, 1e-9);
}

struct Rollout {
  double episode_return = 0.0;
  double max_abs_action = 0.0;
  double predicted = 0.0;  // -x0' P0 x0 for the optimal policy, -T |p0|^2 for the zero action
};

// Runs one episode with a = -K_t [p; v] (optimal) or a = 0.
Rollout run_episode(LqrDistractor& env, const LqrSolution& solution, Rng& rng, bool optimal,
                    Eigen::VectorXd& x, Eigen::VectorXd& action) {
  const Index j = env.num_integrators();
  Rollout out;
  env.reset(rng);
  x << env.state().position, env.state().velocity;
  out.predicted = optimal ? -x.dot(solution.cost_to_go * x)
                          : -env.max_episode_steps() * env.state().position.squaredNorm();
  for (int t = 0;; ++t) {
    x.head(j) = env.state().position;
    x.tail(j) = env.state().velocity;
    if (optimal) {
      action.noalias() = -solution.gains[static_cast<std::size_t>(t)] * x;
    } else {
      action.setZero();
    }
    out.max_abs_action = std::max(out.max_abs_action, action.cwiseAbs().maxCoeff());
    const StepResult r = env.step(action);
    EXPECT_FALSE(r.terminated);
    out.episode_return += r.reward;
    if (r.truncated) {
      EXPECT_EQ(t, env.max_episode_steps() - 1);
      break;
    }
  }
  return out;
}

// The Riccati policy in the environment: each episode's return is exactly -x0'P0x0 (the distractors
// do not enter the cost), and the mean over episodes matches -tr(P0 Sigma0) within the sampling
// error of p0.
void check_simulated_returns(LqrDistractor env, int episodes, double optimal_ref, double zero_ref) {
  const Index j = env.num_integrators();
  const LqrSolution solution = env.solve();
  Eigen::VectorXd x(2 * j), action(j);
  Rng rng(2024);
  double optimal_sum = 0.0, zero_sum = 0.0, max_action = 0.0;
  for (int e = 0; e < episodes; ++e) {
    const Rollout opt = run_episode(env, solution, rng, true, x, action);
    EXPECT_NEAR(opt.episode_return, opt.predicted, 1e-9 * std::abs(opt.predicted) + 1e-12);
    optimal_sum += opt.episode_return;
    max_action = std::max(max_action, opt.max_abs_action);
    const Rollout zero = run_episode(env, solution, rng, false, x, action);
    EXPECT_NEAR(zero.episode_return, zero.predicted, 1e-9 * std::abs(zero.predicted) + 1e-12);
    zero_sum += zero.episode_return;
  }
  // Optimal actions stay below 0.949 (the largest first-step gain on |p0| <= 1): clipping never
  // binds.
  EXPECT_LT(max_action, 0.949);
  // Per episode, the optimal return is -P0(0,0) |p0|^2 and the zero-action return -200 |p0|^2, and
  // Var(|p0|^2) = J (1/5 - 1/9) = 4J/45 for p0 ~ U(-1,1)^J. The bounds are 4.5 standard errors.
  const double sd_sum_p2 = std::sqrt(4.0 * static_cast<double>(j) / 45.0);
  const double se_optimal = 21.98929025 * sd_sum_p2 / std::sqrt(episodes);
  const double se_zero = 200.0 * sd_sum_p2 / std::sqrt(episodes);
  EXPECT_NEAR(optimal_sum / episodes, optimal_ref, 4.5 * se_optimal);
  EXPECT_NEAR(zero_sum / episodes, zero_ref, 4.5 * se_zero);
  EXPECT_NEAR(optimal_ref, env.optimal_expected_return(), 1e-4);
  EXPECT_NEAR(zero_ref, env.zero_action_expected_return(), 1e-2);
}

TEST(LqrDistractor, SimulatedRiccatiPolicyAchievesThePredictedReturn64) {
  check_simulated_returns(LqrDistractor::preset_64(), 400, -29.3191, -266.67);
}

TEST(LqrDistractor, SimulatedRiccatiPolicyAchievesThePredictedReturn256) {
  check_simulated_returns(LqrDistractor::preset_256(), 100, -58.6381, -533.33);
}

TEST(LqrDistractor, StepFollowsTheDynamics) {
  LqrDistractor env(2, 3);
  LqrDistractorState s{Eigen::Vector2d(0.5, -0.25), Eigen::Vector2d(1.0, 2.0),
                       Eigen::Vector3d(0.1, -0.2, 0.3)};
  const Eigen::VectorXd& obs0 = env.set_state(s);
  EXPECT_EQ(obs0, (Eigen::VectorXd(7) << 0.5, -0.25, 1.0, 2.0, 0.1, -0.2, 0.3).finished());
  const StepResult r = env.step(Eigen::Vector2d(0.5, 3.0));  // the second entry clips to 1
  EXPECT_DOUBLE_EQ(r.reward, -((0.25 + 0.0625) + 0.1 * (1.0 + 4.0) + (0.25 + 1.0)));
  EXPECT_DOUBLE_EQ(env.state().position[0], 0.5 + 0.05 * 1.0);
  EXPECT_DOUBLE_EQ(env.state().position[1], -0.25 + 0.05 * 2.0);
  EXPECT_DOUBLE_EQ(env.state().velocity[0], 1.0 + 0.1 * 0.5);
  EXPECT_DOUBLE_EQ(env.state().velocity[1], 2.0 + 0.1 * 1.0);
  EXPECT_EQ(env.observation().head(2), env.state().position);
  EXPECT_EQ(env.observation().segment(2, 2), env.state().velocity);
  EXPECT_EQ(env.observation().tail(3), env.state().distractors);
}

TEST(LqrDistractor, DistractorsAreStationaryAr1AndIgnoreActions) {
  LqrDistractor a(1, 50);
  LqrDistractor b(1, 50);
  Rng rng_a(9), rng_b(9);
  double sum = 0.0, sum_sq = 0.0, lag_product = 0.0;
  long count = 0;
  Eigen::VectorXd previous(50);
  for (int e = 0; e < 20; ++e) {
    a.reset(rng_a);
    b.reset(rng_b);
    previous = a.state().distractors;
    for (int t = 0; t < 200; ++t) {
      a.step(Eigen::VectorXd::Constant(1, 1.0));
      b.step(Eigen::VectorXd::Constant(1, -1.0));
      // Same seed, different actions: the same distractors.
      ASSERT_EQ(a.state().distractors, b.state().distractors);
      const Eigen::VectorXd& d = a.state().distractors;
      sum += d.sum();
      sum_sq += d.squaredNorm();
      lag_product += d.dot(previous);
      count += 50;
      previous = d;
    }
  }
  // 200000 draws, but correlated (effective sample about count * (1 - 0.95) / (1 + 0.95)): bounds
  // of several standard errors.
  EXPECT_NEAR(sum / count, 0.0, 0.05);
  EXPECT_NEAR(sum_sq / count, 1.0, 0.05);
  EXPECT_NEAR(lag_product / count, 0.95, 0.05);
}

TEST(LqrDistractor, ResetIsSeededAndWithinBounds) {
  LqrDistractor a = LqrDistractor::preset_64();
  LqrDistractor b = LqrDistractor::preset_64();
  Rng rng_a(5), rng_b(5);
  for (int e = 0; e < 50; ++e) {
    const Eigen::VectorXd obs = a.reset(rng_a);
    EXPECT_EQ(obs, b.reset(rng_b));
    EXPECT_LE(obs.head(4).cwiseAbs().maxCoeff(), 1.0);
    EXPECT_EQ(obs.segment(4, 4).cwiseAbs().maxCoeff(), 0.0);
    const StepResult ra = a.step(Eigen::VectorXd::Zero(4));
    const double reward_a = ra.reward;
    EXPECT_EQ(reward_a, b.step(Eigen::VectorXd::Zero(4)).reward);
    EXPECT_EQ(a.observation(), b.observation());  // the noise engine is seeded by the reset
  }
}

TEST(LqrDistractor, TruncatesAndRejectsMisuse) {
  LqrDistractor env(2, 2);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(2)), std::logic_error);
  Rng rng(1);
  env.reset(rng);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(3)), std::invalid_argument);
  Eigen::VectorXd bad = Eigen::VectorXd::Zero(2);
  bad[1] = std::nan("");
  EXPECT_THROW(env.step(bad), std::domain_error);
  for (int t = 1; t <= 200; ++t) EXPECT_EQ(env.step(Eigen::VectorXd::Zero(2)).truncated, t == 200);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(2)), std::logic_error);
  LqrDistractorState wrong{Eigen::VectorXd::Zero(3), Eigen::VectorXd::Zero(2),
                           Eigen::VectorXd::Zero(2)};
  EXPECT_THROW(env.set_state(wrong), std::invalid_argument);
  EXPECT_THROW(LqrDistractor(0, 3), std::invalid_argument);
}

TEST(LqrDistractor, StepDoesNotAllocate) {
  LqrDistractor env = LqrDistractor::preset_256();
  Rng rng(5);
  env.reset(rng);
  const Eigen::VectorXd action = Eigen::VectorXd::Constant(8, 0.2);
  const int allocations = count_eigen_allocations([&] {
    for (int t = 0; t < 100; ++t) env.step(action);
  });
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace envs_lqr_distractor_test
}  // namespace simba::envs
