// Saving and restoring the full state of a running environment (physical state, episode clock and
// any internal random engine), so that a resumed training run continues bit for bit.
//
// EnvCheckpoint<Env> is the hook: an environment that can be checkpointed specialises it in its own
// header (the toy tasks in rl/envs/*.hpp do; a user's environment does the same next to its type),
// so this header, and rl/trainer.hpp, include no environment. A specialisation provides
//   using State = ...;                                        // everything needed to restore
//   static void write(CheckpointWriter& w, const Env& env);   // values into the open section
//   static State read(SectionReader& r, const Env& env);      // validates against env, which is
//                                                             // not modified; CheckpointError
//                                                             // (kLayout) when it does not fit
//   static void apply(Env& env, const State& s);              // assigns; cannot fail for a State
//                                                             // read() accepted for this env
// The environment must be inside an episode (after reset(), before the step that ends it): the
// restored environment continues that episode. has_env_checkpoint_v<Env> tells whether a
// specialisation exists; the Trainer refuses checkpoints for an environment without one (a
// std::invalid_argument from the constructor when checkpoint_every is set, a compile-time error
// from save_checkpoint / load_checkpoint). The helpers in simba::detail below (episode clock,
// finite values, vectors) are for specialisations.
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
#include "simba/core/types.hpp"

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

inline double read_finite(SectionReader& r, const char* what) { return r.read_finite_f64(what); }

}  // namespace detail

}  // namespace simba
