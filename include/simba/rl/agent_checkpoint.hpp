// Checkpoint sections for a whole Sac agent: its configuration, actor, critics, target critics,
// temperature, the three optimisers' moments and step counts, the shared RSNorm statistics, the
// agent's random engine and its update counter.
//
// Loading is staged (rl/staged_agent_checkpoint.hpp): read_sac() reads and validates every section
// against an existing agent without touching it, apply_sac() then assigns and cannot fail. A loader
// that combines several objects (the Trainer's checkpoint) reads them all first, then applies them
// all, so a refused file leaves every running object unchanged.
//
// Sections (prefix "sac."):
//   config            string scalar type, i64 obs_dim, i64 act_dim, u64 n, n x (string key,
//                     string value): every SacConfig field, see sac_config_fields()
//   actor.parameters / actor.adamw,
//   critic<i>.parameters / critic<i>.adamw / target<i>.parameters for each critic,
//   temperature.parameters / temperature.adamw,
//   rsnorm            (network_checkpoint.hpp formats)
//   state             string random engine state, i64 update count
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <istream>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/crc32.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/running_norm_checkpoint.hpp"
#include "simba/optim/adamw_checkpoint.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/sac_config.hpp"
#include "simba/rl/staged_agent_checkpoint.hpp"

namespace simba {

// Every field of a SacConfig as (name, text) pairs, in declaration order (describe_config, reals
// as exact_text). Used to store the configuration in checkpoints (and to compare it on load) and
// to print it.
inline ConfigFields sac_config_fields(const SacConfig& c) {
  return config_fields_text(c, exact_text);
}

// An agent's state: everything read_sac() validated, waiting to be assigned by apply_sac(), and
// what write_sac() writes (captured from the agent by sac_state()).
template <typename Scalar>
struct SacCheckpointState {
  Vector<Scalar> actor, temperature;
  AdamWState<Scalar> actor_opt, temperature_opt;
  std::vector<Vector<Scalar>> critics, targets;
  std::vector<AdamWState<Scalar>> critic_opts;
  RunningNormStatistics rsnorm;
  Rng rng;
  std::int64_t updates = 0;
};

// The one description of an agent's state sections (core/checkpoint_archive.hpp), used by both
// write_sac and read_sac. `agent` gives the layouts and dimensions the state must fit.
template <class Archive, typename Scalar>
void describe(Archive& a, SacCheckpointState<Scalar>& s, const Sac<Scalar>& agent) {
  describe_parameters(a, "actor.parameters", s.actor, agent.actor().params());
  describe_adamw(a, "actor.adamw", s.actor_opt, agent.actor_optimizer());
  describe_critics(a, s, agent, "adamw");
  describe_temperature(a, s, agent, "adamw");
  describe_running_norm(a, "rsnorm", s.rsnorm, agent.rsnorm());
  a.section("state");
  a.rng("random engine", s.rng);
  a.count("update count", s.updates);
}

// The agent's current state (a copy).
template <typename Scalar>
SacCheckpointState<Scalar> sac_state(const Sac<Scalar>& agent) {
  SacCheckpointState<Scalar> s;
  s.actor = agent.actor().params().values();
  s.actor_opt = adamw_state(agent.actor_optimizer());
  capture_critics(s, agent);
  s.temperature = agent.temperature().values();
  s.temperature_opt = adamw_state(agent.temperature_optimizer());
  s.rsnorm = running_norm_statistics(agent.rsnorm());
  s.rng = agent.rng();
  s.updates = agent.updates();
  return s;
}

// Appends the agent's sections, named `prefix` + the names above.
template <typename Scalar>
void write_sac(CheckpointWriter& w, const Sac<Scalar>& agent, const std::string& prefix = "sac.") {
  write_staged_agent<Scalar>(w, agent, prefix, sac_config_fields(agent.config()), sac_state(agent));
}

// Reads and validates the agent's sections against `agent` (not modified). Throws CheckpointError:
// kLayout when a section is missing or malformed, when the file's agent differs from `agent` in
// scalar type, dimensions or any configuration field (the message names the first difference), or
// when a value is out of bounds: non-finite parameters or moments, a temperature exp(log_alpha)
// that is not a positive finite number, a step or update count outside [0, kMaxCheckpointCount],
// a random engine state that does not round-trip or is degenerate.
template <typename Scalar>
SacCheckpointState<Scalar> read_sac(const CheckpointReader& reader, const Sac<Scalar>& agent,
                                    const std::string& prefix = "sac.") {
  return read_staged_agent<Scalar, SacCheckpointState<Scalar>>(reader, agent, prefix,
                                                               sac_config_fields(agent.config()));
}

// Assigns a state read_sac() validated against this agent (or one of the same configuration).
// Does not throw for such a state: sizes and values were checked, and same-size assignments do
// not reallocate, so the layers' views into the parameter vectors stay valid.
template <typename Scalar>
void apply_sac(Sac<Scalar>& agent, const SacCheckpointState<Scalar>& s) {
  agent.actor().params().values() = s.actor;
  apply_adamw_state(agent.actor_optimizer(), s.actor_opt);
  apply_critics(agent, s);
  agent.temperature().values() = s.temperature;
  apply_adamw_state(agent.temperature_optimizer(), s.temperature_opt);
  agent.rsnorm().set_statistics(s.rsnorm.mean, s.rsnorm.var, s.rsnorm.count);
  agent.rng() = s.rng;
  agent.set_updates(s.updates);
}

// The checkpoint hooks of Sac (staged_agent_checkpoint.hpp): save_agent, load_agent,
// parameter_checksum and the Trainer's (trainer_agent.hpp).
template <typename S>
struct AgentCheckpointTraits<Sac<S>> {
  using Scalar = S;
  using CheckpointState = SacCheckpointState<S>;
  static constexpr const char* kPrefix = "sac.";  // the agent's sections are kPrefix + "..."
  static void write(CheckpointWriter& w, const Sac<S>& agent) { write_sac(w, agent); }
  static CheckpointState read(const CheckpointReader& reader, const Sac<S>& agent) {
    return read_sac(reader, agent);
  }
  static void apply(Sac<S>& agent, const CheckpointState& s) { apply_sac(agent, s); }
  static void add_parameters(std::uint32_t& crc, const Sac<S>& agent) {
    detail::crc32_add(crc, agent.actor().params().values());
    detail::crc32_add_critics(crc, agent);
    detail::crc32_add(crc, agent.temperature().values());
  }
};

}  // namespace simba
