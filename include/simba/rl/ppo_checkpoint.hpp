// Checkpoint sections for a whole Ppo agent: its configuration, actor and critic parameters, both
// optimisers' moments and step counts, the RSNorm statistics, the agent's random engine and its
// counters. Staged with the off-policy agents' code (staged_agent_checkpoint.hpp): read_ppo()
// validates everything without touching the agent, apply_ppo() assigns and cannot fail, so a
// refused image leaves the agent unchanged. The rollout buffer is not saved: save between update()
// and the next collect().
//
// Sections (prefix "ppo."):
//   config            staged_agent_checkpoint.hpp's format, with every PpoConfig field
//                     (ppo_config_fields())
//   actor.parameters / actor.adamw / critic.parameters / critic.adamw / rsnorm
//                     (network_checkpoint.hpp formats)
//   state             string random engine state, i64 update count, i64 environment step count
#pragma once

#include <cstdint>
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
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/ppo.hpp"
#include "simba/rl/ppo_config.hpp"
#include "simba/rl/staged_agent_checkpoint.hpp"

namespace simba {

// Every field of a PpoConfig as (name, text) pairs, in declaration order (describe_config, reals
// as exact_text).
inline ConfigFields ppo_config_fields(const PpoConfig& c) {
  return config_fields_text(c, exact_text);
}

// An agent's state: what write_ppo() writes and read_ppo() validated.
template <typename Scalar>
struct PpoCheckpointState {
  Vector<Scalar> actor, critic;
  AdamWState<Scalar> actor_opt, critic_opt;
  RunningNormStatistics rsnorm;
  Rng rng;
  std::int64_t updates = 0, steps = 0;
};

// The one description of the state sections, used by both write_ppo and read_ppo.
template <class Archive, typename Scalar>
void describe(Archive& a, PpoCheckpointState<Scalar>& s, const Ppo<Scalar>& agent) {
  describe_parameters(a, "actor.parameters", s.actor, agent.actor().params());
  describe_adamw(a, "actor.adamw", s.actor_opt, agent.actor_optimizer());
  describe_parameters(a, "critic.parameters", s.critic, agent.critic().params());
  describe_adamw(a, "critic.adamw", s.critic_opt, agent.critic_optimizer());
  describe_running_norm(a, "rsnorm", s.rsnorm, agent.rsnorm());
  a.section("state");
  a.rng("random engine", s.rng);
  a.count("update count", s.updates);
  a.count("environment step count", s.steps);
}

// The agent's current state (a copy).
template <typename Scalar>
PpoCheckpointState<Scalar> ppo_state(const Ppo<Scalar>& agent) {
  PpoCheckpointState<Scalar> s;
  s.actor = agent.actor().params().values();
  s.critic = agent.critic().params().values();
  s.actor_opt = adamw_state(agent.actor_optimizer());
  s.critic_opt = adamw_state(agent.critic_optimizer());
  s.rsnorm = running_norm_statistics(agent.rsnorm());
  s.rng = agent.rng();
  s.updates = agent.updates();
  s.steps = agent.steps();
  return s;
}

// Appends the agent's sections, named `prefix` + the names above.
template <typename Scalar>
void write_ppo(CheckpointWriter& w, const Ppo<Scalar>& agent, const std::string& prefix = "ppo.") {
  write_staged_agent<Scalar>(w, agent, prefix, ppo_config_fields(agent.config()), ppo_state(agent));
}

// Reads and validates the agent's sections against `agent` (not modified). Throws CheckpointError
// (kLayout) when a section is missing or malformed, when the file's agent differs in scalar type,
// dimensions or any configuration field, or when a value is out of bounds.
template <typename Scalar>
PpoCheckpointState<Scalar> read_ppo(const CheckpointReader& reader, const Ppo<Scalar>& agent,
                                    const std::string& prefix = "ppo.") {
  return read_staged_agent<Scalar, PpoCheckpointState<Scalar>>(reader, agent, prefix,
                                                               ppo_config_fields(agent.config()));
}

// Assigns a state read_ppo() validated against this agent (or one of the same configuration).
// Any collected rollout is discarded (collect() again before update()).
template <typename Scalar>
void apply_ppo(Ppo<Scalar>& agent, const PpoCheckpointState<Scalar>& s) {
  agent.actor().params().values() = s.actor;
  agent.critic().params().values() = s.critic;
  apply_adamw_state(agent.actor_optimizer(), s.actor_opt);
  apply_adamw_state(agent.critic_optimizer(), s.critic_opt);
  agent.rsnorm().set_statistics(s.rsnorm.mean, s.rsnorm.var, s.rsnorm.count);
  agent.rng() = s.rng;
  agent.set_counters(s.updates, s.steps);
  agent.discard_rollout();
}

// The checkpoint hooks of Ppo (staged_agent_checkpoint.hpp): save_agent, load_agent,
// parameter_checksum.
template <typename S>
struct AgentCheckpointTraits<Ppo<S>> {
  using Scalar = S;
  using CheckpointState = PpoCheckpointState<S>;
  static constexpr const char* kPrefix = "ppo.";  // the agent's sections are kPrefix + "..."
  static void write(CheckpointWriter& w, const Ppo<S>& agent) { write_ppo(w, agent); }
  static CheckpointState read(const CheckpointReader& reader, const Ppo<S>& agent) {
    return read_ppo(reader, agent);
  }
  static void apply(Ppo<S>& agent, const CheckpointState& s) { apply_ppo(agent, s); }
  static void add_parameters(std::uint32_t& crc, const Ppo<S>& agent) {
    detail::crc32_add(crc, agent.actor().params().values());
    detail::crc32_add(crc, agent.critic().params().values());
  }
};

}  // namespace simba
