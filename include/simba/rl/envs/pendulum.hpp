// Pendulum-v1 (Gymnasium 1.x classic_control/pendulum.py), as defined in
// docs/conventions.md#pendulum-v1.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>

#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"

namespace simba::envs {

// Internal state: theta = 0 is upright; theta is never wrapped.
struct PendulumState {
  double theta = 0.0;
  double thetadot = 0.0;
};

namespace pendulum {

inline constexpr double kPi = 3.141592653589793;  // the double nearest pi (numpy's np.pi)
inline constexpr double kGravity = 10.0;
inline constexpr double kMass = 1.0;
inline constexpr double kLength = 1.0;
inline constexpr double kDt = 0.05;
inline constexpr double kMaxSpeed = 8.0;
inline constexpr double kMaxTorque = 2.0;
inline constexpr int kMaxEpisodeSteps = 200;

// ((x + pi) mod 2pi) - pi with the floor-style modulo of Python and numpy (result in [-pi, pi),
// computed exactly as they do it: fmod, then add the divisor to a negative remainder).
inline double angle_normalize(double x) {
  constexpr double kTwoPi = 2.0 * kPi;
  double m = std::fmod(x + kPi, kTwoPi);
  if (m != 0.0) {
    if (m < 0.0) m += kTwoPi;
  } else {
    m = 0.0;  // +0 as copysign(0, 2pi)
  }
  return m - kPi;
}

// One transition of Pendulum-v1 with the torque in native units (clipped to [-2, 2] here).
// Updates `s` and returns the reward. The expressions follow Gymnasium's order of operations so
// that a build without FMA contraction reproduces its double results bit for bit.
inline double transition(PendulumState& s, double torque) {
  const double u = clip(torque, -kMaxTorque, kMaxTorque);
  const double th = s.theta;
  const double thdot = s.thetadot;
  const double an = angle_normalize(th);
  const double cost = an * an + 0.1 * (thdot * thdot) + 0.001 * (u * u);
  constexpr double kGravityTerm = 3.0 * kGravity / (2.0 * kLength);    // 15
  constexpr double kTorqueTerm = 3.0 / (kMass * (kLength * kLength));  // 3
  double new_thdot = thdot + (kGravityTerm * std::sin(th) + kTorqueTerm * u) * kDt;
  new_thdot = clip(new_thdot, -kMaxSpeed, kMaxSpeed);
  s.theta = th + new_thdot * kDt;
  s.thetadot = new_thdot;
  return -cost;
}

// Writes the observation [cos theta, sin theta, thetadot] into out[0..2].
inline void write_observation(const PendulumState& s, double* out) {
  out[0] = std::cos(s.theta);
  out[1] = std::sin(s.theta);
  out[2] = s.thetadot;
}

// Draws a start state: theta ~ U(-pi, pi), then thetadot ~ U(-1, 1).
inline PendulumState sample_initial_state(Rng& rng) {
  PendulumState s;
  s.theta = uniform(rng, -kPi, kPi);
  s.thetadot = uniform(rng, -1.0, 1.0);
  return s;
}

}  // namespace pendulum

// Pendulum-v1 swing-up. Observation (3): [cos theta, sin theta, thetadot]. Action (1): the agent's
// a in [-1, 1] is scaled by 2 to a torque, clipped to [-2, 2]. Reward: -(angle_normalize(theta)^2 +
// 0.1 thetadot^2 + 0.001 u^2) on the pre-step state. Never terminates; truncates after
// max_episode_steps (200).
class Pendulum : public CopiesObservation<Pendulum> {
 public:
  // The concept's reset(rng, observation) and step(action, observation) (environment.hpp), and
  // the one-argument forms below that return this task's own buffer.
  using CopiesObservation<Pendulum>::reset;
  using CopiesObservation<Pendulum>::step;
  static constexpr const char* kName = "Pendulum";

  explicit Pendulum(int max_episode_steps = pendulum::kMaxEpisodeSteps)
      : clock_(kName, max_episode_steps), observation_(3) {
    observation_.setZero();
  }

  Index observation_dim() const { return 3; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return clock_.max_steps(); }
  // Only the time limit ends an episode.
  bool can_terminate() const { return false; }
  // Steps taken in the current (or last) episode.
  int elapsed_steps() const { return clock_.elapsed(); }

  const Eigen::VectorXd& reset(Rng& rng) { return set_state(pendulum::sample_initial_state(rng)); }

  // action: agent space [-1, 1], scaled by max torque.
  StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    check_action(kName, action, 1);
    return advance(pendulum::kMaxTorque * action[0]);
  }

  // torque in native units (clipped to [-2, 2]).
  StepResult step_raw(double torque) {
    check_action(kName, torque);
    return advance(torque);
  }
  StepResult step_raw(const Eigen::Ref<const Eigen::VectorXd>& torque) {
    check_action(kName, torque, 1);
    return advance(torque[0]);
  }

  const PendulumState& state() const { return state_; }
  const Eigen::VectorXd& observation() const { return observation_; }

  // Starts an episode from `state` as if `elapsed_steps` steps had been taken; returns the
  // observation.
  const Eigen::VectorXd& set_state(const PendulumState& state, int elapsed_steps = 0) {
    clock_.start(elapsed_steps);
    state_ = state;
    pendulum::write_observation(state_, observation_.data());
    return observation_;
  }

 private:
  StepResult advance(double torque) {
    clock_.require_running();
    const double reward = pendulum::transition(state_, torque);
    pendulum::write_observation(state_, observation_.data());
    const bool truncated = clock_.advance(false);
    return StepResult{reward, false, truncated};
  }

  EpisodeClock clock_;
  PendulumState state_;
  Eigen::VectorXd observation_;
};

}  // namespace simba::envs

namespace simba {

// Checkpoint hook (rl/env_checkpoint.hpp): the state that resumes an episode bit for bit.
template <>
struct EnvCheckpoint<envs::Pendulum> {
  struct State {
    envs::PendulumState state;
    int elapsed = 0;
  };
  static void write(CheckpointWriter& w, const envs::Pendulum& env) {
    detail::write_episode_clock(w, env.max_episode_steps(), env.elapsed_steps());
    w.write_f64(env.state().theta);
    w.write_f64(env.state().thetadot);
  }
  static State read(SectionReader& r, const envs::Pendulum& env) {
    State s;
    s.elapsed = detail::read_episode_clock(r, env.max_episode_steps());
    s.state.theta = detail::read_finite(r, "theta");
    s.state.thetadot = detail::read_finite(r, "thetadot");
    return s;
  }
  static void apply(envs::Pendulum& env, const State& s) { env.set_state(s.state, s.elapsed); }
};

}  // namespace simba
