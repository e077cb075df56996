// MountainCarContinuous-v0 (Gymnasium classic_control/continuous_mountain_car.py), as defined in
// docs/conventions.md#mountaincarcontinuous-v0.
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

struct MountainCarState {
  double position = 0.0;
  double velocity = 0.0;
};

namespace mountain_car {

inline constexpr double kMinAction = -1.0;
inline constexpr double kMaxAction = 1.0;
inline constexpr double kMinPosition = -1.2;
inline constexpr double kMaxPosition = 0.6;
inline constexpr double kMaxSpeed = 0.07;
inline constexpr double kGoalPosition = 0.45;
inline constexpr double kGoalVelocity = 0.0;
inline constexpr double kPower = 0.0015;
inline constexpr int kMaxEpisodeSteps = 999;

struct Transition {
  double reward;
  bool terminated;
};

// One transition in double precision with the force in native units (clipped to [-1, 1] for the
// dynamics; the action penalty uses the unclipped value, as Gymnasium does). Updates `s`.
inline Transition transition(MountainCarState& s, double action) {
  const double force = clip(action, kMinAction, kMaxAction);
  double velocity = s.velocity + (force * kPower - 0.0025 * std::cos(3.0 * s.position));
  velocity = clip(velocity, -kMaxSpeed, kMaxSpeed);
  double position = s.position + velocity;
  position = clip(position, kMinPosition, kMaxPosition);
  if (position == kMinPosition && velocity < 0.0) velocity = 0.0;
  const bool terminated = position >= kGoalPosition && velocity >= kGoalVelocity;
  double reward = terminated ? 100.0 : 0.0;
  reward -= (action * action) * 0.1;
  s.position = position;
  s.velocity = velocity;
  return {reward, terminated};
}

}  // namespace mountain_car

struct MountainCarOptions {
  // Gymnasium compatibility: round the state to float32 after every step (the step itself computes
  // in double from the float32 values, as Gymnasium with numpy 1.x does, and decides termination
  // before the rounding) and report observations rounded to float32. The state set by reset() or
  // set_state() is kept as given, as in Gymnasium.
  bool float32_state = false;
  int max_episode_steps = mountain_car::kMaxEpisodeSteps;
};

// MountainCarContinuous-v0. Observation (2): [position, velocity]. Action (1): force in [-1, 1]
// (the agent's space is the native one), clipped for the dynamics. Reward: 100 on reaching the goal
// (position >= 0.45, velocity >= 0, which terminates) minus 0.1 a^2 with the unclipped a. Truncates
// after max_episode_steps (999).
class MountainCarContinuous : public CopiesObservation<MountainCarContinuous> {
 public:
  // The concept's reset(rng, observation) and step(action, observation) (environment.hpp), and
  // the one-argument forms below that return this task's own buffer.
  using CopiesObservation<MountainCarContinuous>::reset;
  using CopiesObservation<MountainCarContinuous>::step;
  static constexpr const char* kName = "MountainCarContinuous";

  explicit MountainCarContinuous(const MountainCarOptions& options = MountainCarOptions())
      : float32_state_(options.float32_state),
        clock_(kName, options.max_episode_steps),
        observation_(2) {
    observation_.setZero();
  }

  Index observation_dim() const { return 2; }
  Index action_dim() const { return 1; }
  int max_episode_steps() const { return clock_.max_steps(); }
  // Reaching the goal terminates the episode.
  bool can_terminate() const { return true; }
  int elapsed_steps() const { return clock_.elapsed(); }
  bool float32_state() const { return float32_state_; }

  // position ~ U(-0.6, -0.4), velocity 0.
  const Eigen::VectorXd& reset(Rng& rng) {
    MountainCarState s;
    s.position = uniform(rng, -0.6, -0.4);
    s.velocity = 0.0;
    return set_state(s);
  }

  StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    check_action(kName, action, 1);
    return advance(action[0]);
  }

  // The agent's space and the native one coincide; step_raw exists for the uniform interface.
  StepResult step_raw(double force) {
    check_action(kName, force);
    return advance(force);
  }
  StepResult step_raw(const Eigen::Ref<const Eigen::VectorXd>& force) {
    check_action(kName, force, 1);
    return advance(force[0]);
  }

  const MountainCarState& state() const { return state_; }
  const Eigen::VectorXd& observation() const { return observation_; }

  const Eigen::VectorXd& set_state(const MountainCarState& state, int elapsed_steps = 0) {
    clock_.start(elapsed_steps);
    state_ = state;
    write_observation();
    return observation_;
  }

 private:
  // Rounds to the nearest float. The volatile is a workaround: GCC 12.2 at -O2 turns the two
  // adjacent round trips double -> float -> double of the state into one vector round trip and then
  // drops it as if it were the identity, leaving the state unrounded.
  static double to_float(double x) {
    volatile float rounded = static_cast<float>(x);
    return static_cast<double>(rounded);
  }

  StepResult advance(double action) {
    clock_.require_running();
    const mountain_car::Transition t = mountain_car::transition(state_, action);
    if (float32_state_) {
      state_.position = to_float(state_.position);
      state_.velocity = to_float(state_.velocity);
    }
    write_observation();
    const bool truncated = clock_.advance(t.terminated);
    return StepResult{t.reward, t.terminated, truncated};
  }

  void write_observation() {
    observation_[0] = float32_state_ ? to_float(state_.position) : state_.position;
    observation_[1] = float32_state_ ? to_float(state_.velocity) : state_.velocity;
  }

  bool float32_state_;
  EpisodeClock clock_;
  MountainCarState state_;
  Eigen::VectorXd observation_;
};

}  // namespace simba::envs

namespace simba {

// Checkpoint hook (rl/env_checkpoint.hpp): the state that resumes an episode bit for bit.
template <>
struct EnvCheckpoint<envs::MountainCarContinuous> {
  struct State {
    envs::MountainCarState state;
    int elapsed = 0;
  };
  static void write(CheckpointWriter& w, const envs::MountainCarContinuous& env) {
    detail::write_episode_clock(w, env.max_episode_steps(), env.elapsed_steps());
    w.write_u32(env.float32_state() ? 1 : 0);
    w.write_f64(env.state().position);
    w.write_f64(env.state().velocity);
  }
  static State read(SectionReader& r, const envs::MountainCarContinuous& env) {
    State s;
    s.elapsed = detail::read_episode_clock(r, env.max_episode_steps());
    const bool float32 = r.read_u32() != 0;
    if (float32 != env.float32_state())
      r.fail("the file's environment has float32_state " + std::to_string(float32) + ", this one " +
             std::to_string(env.float32_state()));
    s.state.position = detail::read_finite(r, "position");
    s.state.velocity = detail::read_finite(r, "velocity");
    return s;
  }
  static void apply(envs::MountainCarContinuous& env, const State& s) {
    env.set_state(s.state, s.elapsed);
  }
};

}  // namespace simba
