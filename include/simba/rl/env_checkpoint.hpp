// Saving and restoring the full state of a running environment (physical state, episode clock and
// any internal random engine), so that a resumed training run continues bit for bit.
//
// EnvCheckpoint<Env> is specialised for each task; a specialisation provides
//   using State = ...;                                        // everything needed to restore
//   static void write(CheckpointWriter& w, const Env& env);   // values into the open section
//   static State read(SectionReader& r, const Env& env);      // validates against env, which is
//                                                             // not modified; CheckpointError
//                                                             // (kLayout) when it does not fit
//   static void apply(Env& env, const State& s);              // assigns; cannot fail for a State
//                                                             // read() accepted for this env
// The environment must be inside an episode (after reset(), before the step that ends it): the
// restored environment continues that episode. has_env_checkpoint_v<Env> tells whether a
// specialisation exists.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/random.hpp"
#include "simba/rl/envs/lqr_distractor.hpp"
#include "simba/rl/envs/mountain_car_continuous.hpp"
#include "simba/rl/envs/multi_pendulum.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/envs/reacher_n.hpp"

namespace simba {

template <typename Env, typename = void>
struct EnvCheckpoint;

template <typename Env, typename = void>
struct has_env_checkpoint : std::false_type {};
template <typename Env>
struct has_env_checkpoint<Env, std::void_t<typename EnvCheckpoint<Env>::State>> : std::true_type {};
template <typename Env>
inline constexpr bool has_env_checkpoint_v = has_env_checkpoint<Env>::value;

namespace detail {

// Writes the episode clock: max steps (checked on read) and elapsed steps.
inline void write_episode_clock(CheckpointWriter& w, int max_steps, int elapsed) {
  w.write_i64(max_steps);
  w.write_i64(elapsed);
}

// Reads what write_episode_clock wrote; returns the elapsed steps after checking them against the
// environment's time limit.
inline int read_episode_clock(SectionReader& r, int max_steps) {
  const std::int64_t file_max = r.read_i64();
  if (file_max != max_steps)
    r.fail("the file's environment has a time limit of " + std::to_string(file_max) +
           " steps, this one " + std::to_string(max_steps));
  const std::int64_t elapsed = r.read_i64();
  if (elapsed < 0 || elapsed >= max_steps)
    r.fail("elapsed steps " + std::to_string(elapsed) + " outside [0, " +
           std::to_string(max_steps) + ")");
  return static_cast<int>(elapsed);
}

inline void write_vector(CheckpointWriter& w, const Eigen::VectorXd& v) { w.write_array(v); }

inline Eigen::VectorXd read_vector(SectionReader& r, Index size, const char* what) {
  Eigen::VectorXd v = r.read_vector<double>();
  if (v.size() != size)
    r.fail(std::string(what) + " has " + std::to_string(v.size()) + " entries, " +
           std::to_string(size) + " expected");
  if (!v.allFinite()) r.fail(std::string(what) + " has non-finite entries");
  return v;
}

inline double read_finite(SectionReader& r, const char* what) {
  const double v = r.read_f64();
  if (!std::isfinite(v)) r.fail(std::string(what) + " is not finite");
  return v;
}

}  // namespace detail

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

template <>
struct EnvCheckpoint<envs::LqrDistractor> {
  struct State {
    envs::LqrDistractorState state;
    int elapsed = 0;
    Rng noise;
  };
  static void write(CheckpointWriter& w, const envs::LqrDistractor& env) {
    detail::write_episode_clock(w, env.max_episode_steps(), env.elapsed_steps());
    w.write_u64(static_cast<std::uint64_t>(env.num_integrators()));
    w.write_u64(static_cast<std::uint64_t>(env.num_distractors()));
    detail::write_vector(w, env.state().position);
    detail::write_vector(w, env.state().velocity);
    detail::write_vector(w, env.state().distractors);
    // LqrDistractor exposes its noise engine through a non-const accessor only; this reads it.
    w.write_string(rng_state(env.noise_rng()));
  }
  static State read(SectionReader& r, const envs::LqrDistractor& env) {
    State s;
    s.elapsed = detail::read_episode_clock(r, env.max_episode_steps());
    const std::uint64_t j = r.read_u64(), k = r.read_u64();
    if (j != static_cast<std::uint64_t>(env.num_integrators()) ||
        k != static_cast<std::uint64_t>(env.num_distractors()))
      r.fail("the file's environment has " + std::to_string(j) + " integrators and " +
             std::to_string(k) + " distractors, this one " + std::to_string(env.num_integrators()) +
             " and " + std::to_string(env.num_distractors()));
    s.state.position = detail::read_vector(r, env.num_integrators(), "position");
    s.state.velocity = detail::read_vector(r, env.num_integrators(), "velocity");
    s.state.distractors = detail::read_vector(r, env.num_distractors(), "distractors");
    try {
      set_rng_state(s.noise, r.read_string());
    } catch (const std::invalid_argument&) {
      r.fail("malformed noise engine state");
    }
    return s;
  }
  static void apply(envs::LqrDistractor& env, const State& s) {
    env.set_state(s.state, s.elapsed);
    env.noise_rng() = s.noise;
  }
};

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
