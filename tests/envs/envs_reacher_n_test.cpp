// ReacherN: layout, hand-computed steps, resets, limits, and the reference returns of a
// damped-least-squares controller and of the zero action.

#include "support/eigen_allocation_check.hpp"  // first: it configures Eigen
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "simba/rl/envs/reacher_n.hpp"

namespace simba::envs {
namespace envs_reacher_n_test {
namespace {

using simba_test::count_eigen_allocations;

static_assert(is_environment_v<ReacherN>);

constexpr double kPi = reacher::kPi;

TEST(ReacherN, DimensionsFollowJ) {
  EXPECT_EQ(ReacherN().observation_dim(), 52);
  EXPECT_EQ(ReacherN().action_dim(), 16);
  EXPECT_EQ(ReacherN(32).observation_dim(), 100);
  EXPECT_EQ(ReacherN(32).action_dim(), 32);
  EXPECT_EQ(ReacherN().max_episode_steps(), 200);
}

TEST(ReacherN, EndEffectorOfSimplePoses) {
  // Straight arm along x: p = (1, 0) for any J.
  EXPECT_TRUE(reacher::end_effector(Eigen::VectorXd::Zero(5)).isApprox(Eigen::Vector2d(1.0, 0.0)));
  // J = 2, q = (pi/2, -pi/2): first link up, second along x: p = (0.5, 0.5).
  EXPECT_TRUE(reacher::end_effector(Eigen::Vector2d(kPi / 2, -kPi / 2))
                  .isApprox(Eigen::Vector2d(0.5, 0.5), 1e-15));
  // J = 2 folded back: p = 0.
  EXPECT_LT(reacher::end_effector(Eigen::Vector2d(0.3, kPi)).norm(), 1e-15);
}

// J = 2 by hand: q = (0, pi/2), w = (0.4, 0), goal (0.2, 0.6), a = (1, -3) -> clipped (1, -1).
TEST(ReacherN, HandComputedStepRewardAndObservation) {
  ReacherN env(2);
  ReacherState s{Eigen::Vector2d(0.0, kPi / 2), Eigen::Vector2d(0.4, 0.0),
                 Eigen::Vector2d(0.2, 0.6)};
  env.set_state(s);
  const StepResult r = env.step(Eigen::Vector2d(1.0, -3.0));
  // w' = 0.9 w + 0.5 a = (0.86, -0.5); q' = q + 0.05 w' = (0.043, pi/2 - 0.025).
  const double w0 = 0.9 * 0.4 + 0.5, w1 = -0.5;
  const double q0 = 0.05 * w0, q1 = kPi / 2 + 0.05 * w1;
  EXPECT_DOUBLE_EQ(env.state().angular_velocities[0], w0);
  EXPECT_DOUBLE_EQ(env.state().angular_velocities[1], w1);
  EXPECT_DOUBLE_EQ(env.state().angles[0], q0);
  EXPECT_DOUBLE_EQ(env.state().angles[1], q1);
  const double px = 0.5 * (std::cos(q0) + std::cos(q0 + q1));
  const double py = 0.5 * (std::sin(q0) + std::sin(q0 + q1));
  const double distance = std::hypot(px - 0.2, py - 0.6);
  // mean(a^2) of the clipped action (1, -1) is 1.
  EXPECT_NEAR(r.reward, -distance - 0.05, 1e-15);
  const Eigen::VectorXd expected = (Eigen::VectorXd(10) << std::cos(q0), std::cos(q1), std::sin(q0),
                                    std::sin(q1), w0 / 5, w1 / 5, 0.2, 0.6, px - 0.2, py - 0.6)
                                       .finished();
  EXPECT_TRUE(env.observation().isApprox(expected, 1e-15)) << env.observation().transpose();
  EXPECT_FALSE(r.terminated);
  EXPECT_FALSE(r.truncated);
}

TEST(ReacherN, ResetIsSeededAndWithinBounds) {
  ReacherN a, b;
  Rng rng_a(8), rng_b(8);
  double max_goal_radius = 0.0, max_base = 0.0;
  for (int e = 0; e < 2000; ++e) {
    const Eigen::VectorXd obs = a.reset(rng_a);
    ASSERT_EQ(obs, b.reset(rng_b));
    const ReacherState& s = a.state();
    EXPECT_GE(s.angles[0], -kPi);
    EXPECT_LT(s.angles[0], kPi);
    EXPECT_LE(s.angles.tail(15).cwiseAbs().maxCoeff(), kPi / 4);
    EXPECT_EQ(s.angular_velocities.cwiseAbs().maxCoeff(), 0.0);
    EXPECT_LE(s.goal.norm(), 0.8);
    max_goal_radius = std::max(max_goal_radius, s.goal.norm());
    max_base = std::max(max_base, std::abs(s.angles[0]));
    EXPECT_EQ(obs.segment<2>(48), s.goal);
    EXPECT_EQ(obs.segment<2>(50), a.end_effector() - s.goal);
  }
  // The draws fill their ranges (the base angle beyond the other joints' pi/4).
  EXPECT_GT(max_goal_radius, 0.79);
  EXPECT_GT(max_base, 3.0);
}

TEST(ReacherN, TruncatesAtTwoHundredStepsAndRejectsMisuse) {
  ReacherN env(3);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(3)), std::logic_error);
  Rng rng(2);
  env.reset(rng);
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(4)), std::invalid_argument);
  EXPECT_THROW(env.step(Eigen::Vector3d(INFINITY, 0.0, 0.0)), std::domain_error);
  for (int t = 1; t <= 200; ++t) {
    const StepResult r = env.step(Eigen::VectorXd::Constant(3, 0.1));
    EXPECT_FALSE(r.terminated);
    EXPECT_EQ(r.truncated, t == 200);
  }
  EXPECT_THROW(env.step(Eigen::VectorXd::Zero(3)), std::logic_error);
  ReacherState wrong{Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(3), Eigen::Vector2d::Zero()};
  EXPECT_THROW(env.set_state(wrong), std::invalid_argument);
}

// Damped least squares: the end effector should move a fraction `gain` of the way to the goal in
// one step; the joint velocity that does it is J'(JJ' + lambda^2 I)^-1 (gain (g - p)) / dt, and the
// acceleration that reaches it undoes the velocity damping: a = (w* - (1 - c dt) w) / (dt alpha).
class DampedLeastSquares {
 public:
  DampedLeastSquares(Index joints, double gain, double lambda)
      : gain_(gain), lambda_(lambda), jacobian_(2, joints), phi_(joints), action_(joints) {}

  const Eigen::VectorXd& act(const ReacherN& env) {
    using namespace reacher;
    const Index j = env.num_joints();
    const ReacherState& s = env.state();
    double phi = 0.0;
    for (Index i = 0; i < j; ++i) phi_[i] = phi += s.angles[i];
    // dp/dq_k = (1/J) sum_{i >= k} (-sin phi_i, cos phi_i).
    double dx = 0.0, dy = 0.0;
    for (Index k = j - 1; k >= 0; --k) {
      dx -= std::sin(phi_[k]);
      dy += std::cos(phi_[k]);
      jacobian_(0, k) = dx / static_cast<double>(j);
      jacobian_(1, k) = dy / static_cast<double>(j);
    }
    const Eigen::Matrix2d m =
        jacobian_ * jacobian_.transpose() + lambda_ * lambda_ * Eigen::Matrix2d::Identity();
    const Eigen::Vector2d error = s.goal - env.end_effector();
    const Eigen::Vector2d y = m.llt().solve(gain_ / kDt * error);
    action_.noalias() = jacobian_.transpose() * y;
    action_ -= (1.0 - kVelocityDamping * kDt) * s.angular_velocities;
    action_ /= kDt * kMaxAngularAcceleration;
    action_ = action_.cwiseMax(-1.0).cwiseMin(1.0);
    return action_;
  }

 private:
  double gain_;
  double lambda_;
  Eigen::MatrixXd jacobian_;
  Eigen::VectorXd phi_;
  Eigen::VectorXd action_;
};

// ENVIRONMENTS.md: a damped-least-squares controller scores -5.47 (J=16), the zero action -179.9.
// The reference controller's gain and damping are not given. Measured over 1000 episodes, gains
// 0.3-0.5 and damping 0.05-0.2 give means between -5.69 and -6.01 (per-episode SD about 4.3); with
// 500 episodes the standard error is about 0.19. The bound of 1.5 covers the design spread plus
// 3 standard errors, and still asks for a normalised score (R - R_zero) / (R_ref - R_zero) within
// 1 +- 0.009.
TEST(ReacherN, DampedLeastSquaresControllerScoresNearTheReference) {
  ReacherN env(16);
  DampedLeastSquares controller(16, 0.4, 0.1);
  Rng rng(123);
  const int episodes = 500;
  double total = 0.0;
  for (int e = 0; e < episodes; ++e) {
    env.reset(rng);
    for (bool done = false; !done;) {
      const StepResult r = env.step(controller.act(env));
      total += r.reward;
      done = r.truncated;
    }
  }
  const double mean = total / episodes;
  EXPECT_NEAR(mean, -5.47, 1.5);
  const double normalised = (mean - -179.9) / (-5.47 - -179.9);
  EXPECT_NEAR(normalised, 1.0, 0.009);
}

// With the zero action the arm never moves, so each reward is -|p(q0) - g| and the return is
// exactly -200 |p(q0) - g|. Our estimate over 200000 resets is -177.96 +- 0.17; the -179.9 of
// ENVIRONMENTS.md is itself a Monte Carlo estimate (per-episode SD about 77, so about 2.4 for 1000
// episodes). 20000 resets here (standard error 0.54); the bound of 3 covers both errors.
TEST(ReacherN, ZeroActionScoresAboutTheReference) {
  ReacherN env(16);
  Rng rng(77);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(16);
  // A few full episodes: the return is exactly 200 times the first reward.
  for (int e = 0; e < 5; ++e) {
    env.reset(rng);
    const double first = -(env.end_effector() - env.state().goal).norm();
    double episode_return = 0.0;
    for (bool done = false; !done;) {
      const StepResult r = env.step(zero);
      EXPECT_EQ(r.reward, first);
      episode_return += r.reward;
      done = r.truncated;
    }
    EXPECT_NEAR(episode_return, 200.0 * first, 1e-10);
  }
  const int resets = 20000;
  double total = 0.0;
  for (int e = 0; e < resets; ++e) {
    env.reset(rng);
    total += -200.0 * (env.end_effector() - env.state().goal).norm();
  }
  EXPECT_NEAR(total / resets, -179.9, 3.0);
}

TEST(ReacherN, StepDoesNotAllocate) {
  ReacherN env;
  Rng rng(5);
  env.reset(rng);
  const Eigen::VectorXd action = Eigen::VectorXd::Constant(16, 0.3);
  const int allocations = count_eigen_allocations([&] {
    for (int t = 0; t < 100; ++t) env.step(action);
  });
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace envs_reacher_n_test
}  // namespace simba::envs
