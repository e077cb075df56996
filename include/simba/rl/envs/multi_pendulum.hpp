// Pendulum-xK: K independent Pendulum-v1 copies stepped together, as defined in
// docs/conventions.md#pendulum-xk.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"
#include "simba/rl/envs/pendulum.hpp"

namespace simba::envs {

// K independent Pendulum-v1 copies (K = 16: 48 observation dimensions, K = 32: 96).
// Observation (3K): the K triples [cos theta_i, sin theta_i, thetadot_i] concatenated. Action (K):
// the agent's a in [-1, 1]^K scaled by 2 to torques, clipped to [-2, 2] per pendulum. Reward: the
// MEAN of the K pendulum rewards. Never terminates; truncates after 200 steps. Each pendulum resets
// independently (theta_i, thetadot_i drawn in the order i = 0 .. K-1).
class MultiPendulum : public CopiesObservation<MultiPendulum> {
 public:
  // The concept's reset(rng, observation) and step(action, observation) (environment.hpp), and
  // the one-argument forms below that return this task's own buffer.
  using CopiesObservation<MultiPendulum>::reset;
  using CopiesObservation<MultiPendulum>::step;
  static constexpr const char* kName = "MultiPendulum";

  explicit MultiPendulum(Index num_pendulums = 16,
                         int max_episode_steps = pendulum::kMaxEpisodeSteps)
      : k_(num_pendulums), clock_(kName, max_episode_steps) {
    require(num_pendulums > 0, kName, "the number of pendulums must be positive");
    states_.resize(static_cast<std::size_t>(k_));
    observation_ = Eigen::VectorXd::Zero(3 * k_);
    write_observation();
  }

  Index observation_dim() const { return 3 * k_; }
  Index action_dim() const { return k_; }
  Index num_pendulums() const { return k_; }
  int max_episode_steps() const { return clock_.max_steps(); }
  // Only the time limit ends an episode.
  bool can_terminate() const { return false; }
  int elapsed_steps() const { return clock_.elapsed(); }

  const Eigen::VectorXd& reset(Rng& rng) {
    clock_.start();
    for (PendulumState& s : states_) s = pendulum::sample_initial_state(rng);
    write_observation();
    return observation_;
  }

  StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    check_action(kName, action, k_);
    return advance(action, pendulum::kMaxTorque);
  }

  // Torques in native units, each clipped to [-2, 2].
  StepResult step_raw(const Eigen::Ref<const Eigen::VectorXd>& torque) {
    check_action(kName, torque, k_);
    return advance(torque, 1.0);
  }

  // One state per pendulum.
  const std::vector<PendulumState>& state() const { return states_; }
  const Eigen::VectorXd& observation() const { return observation_; }

  const Eigen::VectorXd& set_state(const std::vector<PendulumState>& states,
                                   int elapsed_steps = 0) {
    require(static_cast<Index>(states.size()) == k_, kName,
            "expected " + std::to_string(k_) + " pendulum states, got " +
                std::to_string(states.size()));
    clock_.start(elapsed_steps);
    states_ = states;
    write_observation();
    return observation_;
  }

 private:
  StepResult advance(const Eigen::Ref<const Eigen::VectorXd>& action, double scale) {
    clock_.require_running();
    double sum = 0.0;
    for (Index i = 0; i < k_; ++i)
      sum += pendulum::transition(states_[static_cast<std::size_t>(i)], scale * action[i]);
    write_observation();
    const bool truncated = clock_.advance(false);
    return StepResult{sum / static_cast<double>(k_), false, truncated};
  }

  void write_observation() {
    for (Index i = 0; i < k_; ++i)
      pendulum::write_observation(states_[static_cast<std::size_t>(i)],
                                  observation_.data() + 3 * i);
  }

  Index k_;
  EpisodeClock clock_;
  std::vector<PendulumState> states_;
  Eigen::VectorXd observation_;
};

}  // namespace simba::envs

namespace simba {

// Checkpoint hook (rl/env_checkpoint.hpp): the state that resumes an episode bit for bit.
template <>
struct EnvCheckpoint<envs::MultiPendulum> {
  struct State {
    std::vector<envs::PendulumState> states;
    int elapsed = 0;
  };
  static void write(CheckpointWriter& w, const envs::MultiPendulum& env) {
    detail::write_episode_clock(w, env.max_episode_steps(), env.elapsed_steps());
    w.write_u64(static_cast<std::uint64_t>(env.num_pendulums()));
    for (const envs::PendulumState& s : env.state()) {
      w.write_f64(s.theta);
      w.write_f64(s.thetadot);
    }
  }
  static State read(SectionReader& r, const envs::MultiPendulum& env) {
    State s;
    s.elapsed = detail::read_episode_clock(r, env.max_episode_steps());
    const std::uint64_t k = r.read_u64();
    if (k != static_cast<std::uint64_t>(env.num_pendulums()))
      r.fail("the file's environment has " + std::to_string(k) + " pendulums, this one " +
             std::to_string(env.num_pendulums()));
    s.states.resize(static_cast<std::size_t>(k));
    for (envs::PendulumState& p : s.states) {
      p.theta = detail::read_finite(r, "theta");
      p.thetadot = detail::read_finite(r, "thetadot");
    }
    return s;
  }
  static void apply(envs::MultiPendulum& env, const State& s) {
    env.set_state(s.states, s.elapsed);
  }
};

}  // namespace simba
