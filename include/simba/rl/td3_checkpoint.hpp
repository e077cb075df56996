// Checkpoint sections for a whole Td3 agent (TD3 or DDPG): its configuration, actor and target
// actor, critics and target critics, the optimisers' moments and step counts, the shared RSNorm
// statistics, the agent's random engine and its update counters. The same staged loading as
// Sac's (rl/staged_agent_checkpoint.hpp): read_td3() validates everything without touching the
// agent, apply_td3() assigns and cannot fail, so a refused image leaves the agent unchanged.
//
// Sections (prefix "td3."):
//   config            string scalar type, i64 obs_dim, i64 act_dim, u64 n, n x (string key,
//                     string value): every Td3Config field, see td3_config_fields()
//   actor.parameters / actor.adamw / target_actor.parameters,
//   critic<i>.parameters / critic<i>.adamw / target<i>.parameters for each critic,
//   rsnorm            (network_checkpoint.hpp formats)
//   state             string random engine state, i64 critic update count, i64 actor update count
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
#include "simba/rl/staged_agent_checkpoint.hpp"
#include "simba/rl/td3.hpp"
#include "simba/rl/td3_config.hpp"
#include "simba/rl/trainer_agent.hpp"

namespace simba {

// Every field of a Td3Config as (name, text) pairs, in declaration order (describe_config, reals
// as exact_text).
inline ConfigFields td3_config_fields(const Td3Config& c) {
  return config_fields_text(c, exact_text);
}

// An agent's state: what write_td3() writes and read_td3() validated.
template <typename Scalar>
struct Td3CheckpointState {
  Vector<Scalar> actor, target_actor;
  AdamWState<Scalar> actor_opt;
  std::vector<Vector<Scalar>> critics, targets;
  std::vector<AdamWState<Scalar>> critic_opts;
  RunningNormStatistics rsnorm;
  Rng rng;
  std::int64_t updates = 0, actor_updates = 0;
};

// The one description of the state sections, used by both write_td3 and read_td3.
template <class Archive, typename Scalar>
void describe(Archive& a, Td3CheckpointState<Scalar>& s, const Td3<Scalar>& agent) {
  describe_parameters(a, "actor.parameters", s.actor, agent.actor().params());
  describe_adamw(a, "actor.adamw", s.actor_opt, agent.actor_optimizer());
  describe_parameters(a, "target_actor.parameters", s.target_actor, agent.target_actor().params());
  describe_critics(a, s, agent, "adamw");
  describe_running_norm(a, "rsnorm", s.rsnorm, agent.rsnorm());
  a.section("state");
  a.rng("random engine", s.rng);
  a.count("update count", s.updates);
  a.count("actor update count", s.actor_updates);
}

// The agent's current state (a copy).
template <typename Scalar>
Td3CheckpointState<Scalar> td3_state(const Td3<Scalar>& agent) {
  Td3CheckpointState<Scalar> s;
  s.actor = agent.actor().params().values();
  s.target_actor = agent.target_actor().params().values();
  s.actor_opt = adamw_state(agent.actor_optimizer());
  capture_critics(s, agent);
  s.rsnorm = running_norm_statistics(agent.rsnorm());
  s.rng = agent.rng();
  s.updates = agent.updates();
  s.actor_updates = agent.actor_updates();
  return s;
}

// Appends the agent's sections, named `prefix` + the names above.
template <typename Scalar>
void write_td3(CheckpointWriter& w, const Td3<Scalar>& agent, const std::string& prefix = "td3.") {
  write_staged_agent<Scalar>(w, agent, prefix, td3_config_fields(agent.config()), td3_state(agent));
}

// Reads and validates the agent's sections against `agent` (not modified). Throws CheckpointError
// (kLayout) when a section is missing or malformed, when the file's agent differs in scalar type,
// dimensions or any configuration field, or when a value is out of bounds.
template <typename Scalar>
Td3CheckpointState<Scalar> read_td3(const CheckpointReader& reader, const Td3<Scalar>& agent,
                                    const std::string& prefix = "td3.") {
  return read_staged_agent<Scalar, Td3CheckpointState<Scalar>>(reader, agent, prefix,
                                                               td3_config_fields(agent.config()));
}

// Assigns a state read_td3() validated against this agent (or one of the same configuration).
template <typename Scalar>
void apply_td3(Td3<Scalar>& agent, const Td3CheckpointState<Scalar>& s) {
  agent.actor().params().values() = s.actor;
  agent.target_actor().params().values() = s.target_actor;
  apply_adamw_state(agent.actor_optimizer(), s.actor_opt);
  apply_critics(agent, s);
  agent.rsnorm().set_statistics(s.rsnorm.mean, s.rsnorm.var, s.rsnorm.count);
  agent.rng() = s.rng;
  agent.set_updates(s.updates, s.actor_updates);
}

// The checkpoint hooks of Td3 (staged_agent_checkpoint.hpp): save_agent, load_agent,
// parameter_checksum and the Trainer's.
template <typename S>
struct AgentCheckpointTraits<Td3<S>> {
  using Scalar = S;
  using CheckpointState = Td3CheckpointState<S>;
  static constexpr const char* kPrefix = "td3.";  // the agent's sections are kPrefix + "..."
  static void write(CheckpointWriter& w, const Td3<S>& agent) { write_td3(w, agent); }
  static CheckpointState read(const CheckpointReader& reader, const Td3<S>& agent) {
    return read_td3(reader, agent);
  }
  static void apply(Td3<S>& agent, const CheckpointState& s) { apply_td3(agent, s); }
  static void add_parameters(std::uint32_t& crc, const Td3<S>& agent) {
    detail::crc32_add(crc, agent.actor().params().values());
    detail::crc32_add(crc, agent.target_actor().params().values());
    detail::crc32_add_critics(crc, agent);
  }
};

// The training loop's hooks (trainer_agent.hpp): Trainer<Env, Td3<S>> saves the agent as "td3.*".
template <typename S>
struct TrainerAgentTraits<Td3<S>> : AgentCheckpointTraits<Td3<S>> {
  static constexpr const char* kName = "td3";
};

}  // namespace simba
