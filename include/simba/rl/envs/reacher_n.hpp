// ReacherN: a planar kinematic arm of J links reaching for a target, as defined in
// docs/conventions.md#reachern.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"

namespace simba::envs {

namespace reacher {

inline constexpr double kPi = 3.141592653589793;
inline constexpr double kDt = 0.05;
inline constexpr double kMaxAngularAcceleration = 10.0;  // alpha_max
inline constexpr double kVelocityDamping = 2.0;          // c
inline constexpr double kGoalRadius = 0.8;
inline constexpr double kVelocityObservationScale = 5.0;  // the observation holds w / 5
inline constexpr double kActionCost = 0.05;
inline constexpr int kMaxEpisodeSteps = 200;

// End effector of the arm with joint angles q and links of length 1/J:
// p = (1/J) sum_i (cos phi_i, sin phi_i) with phi_i = q_0 + ... + q_i.
inline Eigen::Vector2d end_effector(const Eigen::Ref<const Eigen::VectorXd>& q) {
  double phi = 0.0;
  double x = 0.0;
  double y = 0.0;
  for (Index i = 0; i < q.size(); ++i) {
    phi += q[i];
    x += std::cos(phi);
    y += std::sin(phi);
  }
  const double link = 1.0 / static_cast<double>(q.size());
  return Eigen::Vector2d(link * x, link * y);
}

}  // namespace reacher

struct ReacherState {
  Eigen::VectorXd angles;              // q, J
  Eigen::VectorXd angular_velocities;  // w, J
  Eigen::Vector2d goal = Eigen::Vector2d::Zero();
};

// ReacherN task with J joints (J = 16: 52 observation dimensions, J = 32: 100).
// Observation (3J + 4): [cos q, sin q, w / 5, g, p - g] with p the end effector. Action (J):
// angular accelerations a in [-1, 1]^J (the agent's space is the native one), clipped.
// Dynamics: w' = (1 - c dt) w + dt alpha_max a, q' = q + dt w'. Reward after the step:
// -|p(q') - g| - 0.05 mean(a^2) with the clipped a. Never terminates; truncates after 200 steps.
// Start: q_0 ~ U(-pi, pi), q_i ~ U(-pi/4, pi/4) for i >= 1, w = 0, then the goal uniform in the
// disk of radius 0.8 (radius 0.8 sqrt(u), angle U(-pi, pi)).
class ReacherN : public CopiesObservation<ReacherN> {
 public:
  // The concept's reset(rng, observation) and step(action, observation) (environment.hpp), and
  // the one-argument forms below that return this task's own buffer.
  using CopiesObservation<ReacherN>::reset;
  using CopiesObservation<ReacherN>::step;
  static constexpr const char* kName = "ReacherN";

  explicit ReacherN(Index num_joints = 16, int max_episode_steps = reacher::kMaxEpisodeSteps)
      : j_(num_joints), clock_(kName, max_episode_steps) {
    require(num_joints > 0, kName, "the number of joints must be positive");
    state_.angles = Eigen::VectorXd::Zero(j_);
    state_.angular_velocities = Eigen::VectorXd::Zero(j_);
    clipped_ = Eigen::VectorXd::Zero(j_);
    observation_ = Eigen::VectorXd::Zero(3 * j_ + 4);
    write_observation();
  }

  Index observation_dim() const { return 3 * j_ + 4; }
  Index action_dim() const { return j_; }
  Index num_joints() const { return j_; }
  int max_episode_steps() const { return clock_.max_steps(); }
  // Only the time limit ends an episode.
  bool can_terminate() const { return false; }
  int elapsed_steps() const { return clock_.elapsed(); }

  const Eigen::VectorXd& reset(Rng& rng) {
    using reacher::kPi;
    clock_.start();
    state_.angles[0] = uniform(rng, -kPi, kPi);
    for (Index i = 1; i < j_; ++i) state_.angles[i] = uniform(rng, -kPi / 4.0, kPi / 4.0);
    state_.angular_velocities.setZero();
    const double radius = reacher::kGoalRadius * std::sqrt(uniform01(rng));
    const double angle = uniform(rng, -kPi, kPi);
    state_.goal = Eigen::Vector2d(radius * std::cos(angle), radius * std::sin(angle));
    write_observation();
    return observation_;
  }

  StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    check_action(kName, action, j_);
    return advance(action);
  }
  // The agent's space and the native one coincide.
  StepResult step_raw(const Eigen::Ref<const Eigen::VectorXd>& action) { return step(action); }

  const ReacherState& state() const { return state_; }
  const Eigen::VectorXd& observation() const { return observation_; }
  const Eigen::Vector2d& end_effector() const { return end_effector_; }

  // Starts an episode from `state` (sizes J, J) as if `elapsed_steps` had been taken.
  const Eigen::VectorXd& set_state(const ReacherState& state, int elapsed_steps = 0) {
    require_shape(kName, "angles", state.angles, j_, 1);
    require_shape(kName, "angular velocities", state.angular_velocities, j_, 1);
    clock_.start(elapsed_steps);
    state_.angles = state.angles;
    state_.angular_velocities = state.angular_velocities;
    state_.goal = state.goal;
    write_observation();
    return observation_;
  }

 private:
  StepResult advance(const Eigen::Ref<const Eigen::VectorXd>& action) {
    using namespace reacher;
    clock_.require_running();
    for (Index i = 0; i < j_; ++i) clipped_[i] = clip(action[i], -1.0, 1.0);
    state_.angular_velocities = (1.0 - kVelocityDamping * kDt) * state_.angular_velocities +
                                (kDt * kMaxAngularAcceleration) * clipped_;
    state_.angles += kDt * state_.angular_velocities;
    write_observation();
    const double distance = (end_effector_ - state_.goal).norm();
    const double reward =
        -distance - kActionCost * clipped_.squaredNorm() / static_cast<double>(j_);
    const bool truncated = clock_.advance(false);
    return StepResult{reward, false, truncated};
  }

  void write_observation() {
    end_effector_ = reacher::end_effector(state_.angles);
    for (Index i = 0; i < j_; ++i) {
      observation_[i] = std::cos(state_.angles[i]);
      observation_[j_ + i] = std::sin(state_.angles[i]);
      observation_[2 * j_ + i] = state_.angular_velocities[i] / reacher::kVelocityObservationScale;
    }
    observation_.segment<2>(3 * j_) = state_.goal;
    observation_.segment<2>(3 * j_ + 2) = end_effector_ - state_.goal;
  }

  Index j_;
  EpisodeClock clock_;
  ReacherState state_;
  Eigen::VectorXd clipped_;
  Eigen::Vector2d end_effector_ = Eigen::Vector2d::Zero();
  Eigen::VectorXd observation_;
};

}  // namespace simba::envs

namespace simba {

// Checkpoint hook (rl/env_checkpoint.hpp): the state that resumes an episode bit for bit.
template <>
struct EnvCheckpoint<envs::ReacherN> {
  struct State {
    envs::ReacherState state;
    int elapsed = 0;
  };
  static void write(CheckpointWriter& w, const envs::ReacherN& env) {
    detail::write_episode_clock(w, env.max_episode_steps(), env.elapsed_steps());
    w.write_u64(static_cast<std::uint64_t>(env.num_joints()));
    detail::write_vector(w, env.state().angles);
    detail::write_vector(w, env.state().angular_velocities);
    w.write_f64(env.state().goal.x());
    w.write_f64(env.state().goal.y());
  }
  static State read(SectionReader& r, const envs::ReacherN& env) {
    State s;
    s.elapsed = detail::read_episode_clock(r, env.max_episode_steps());
    const std::uint64_t j = r.read_u64();
    if (j != static_cast<std::uint64_t>(env.num_joints()))
      r.fail("the file's environment has " + std::to_string(j) + " joints, this one " +
             std::to_string(env.num_joints()));
    s.state.angles = detail::read_vector(r, env.num_joints(), "angles");
    s.state.angular_velocities = detail::read_vector(r, env.num_joints(), "angular velocities");
    s.state.goal.x() = detail::read_finite(r, "goal x");
    s.state.goal.y() = detail::read_finite(r, "goal y");
    return s;
  }
  static void apply(envs::ReacherN& env, const State& s) { env.set_state(s.state, s.elapsed); }
};

}  // namespace simba
