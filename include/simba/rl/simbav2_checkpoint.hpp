// Checkpoint sections for a whole SimbaV2Sac agent: its configuration, actor, critics, target
// critics, temperature, the three Adam optimisers' moments and step counts (the step counts are
// the learning-rate schedule's position), the RSNorm statistics, the reward scaler's statistics,
// the agent's random engine and its update counter. Staged like Sac's
// (rl/staged_agent_checkpoint.hpp): read (and validate everything) first, then apply, so a refused
// image leaves the agent unchanged.
//
// Sections (prefix "simbav2_sac."):
//   config            string scalar type, i64 obs_dim, i64 act_dim, u64 n, n x (key, value):
//                     simbav2_sac_config_fields()
//   actor.parameters / actor.adam, critic<i>.parameters / critic<i>.adam / target<i>.parameters,
//   temperature.parameters / temperature.adam, rsnorm (network_checkpoint.hpp formats)
//   reward_scaler     f64 gamma, f64 g_max, f64 G, G_max, mean, var, count
//   state             string random engine state, i64 update count
#pragma once

#include <cmath>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/crc32.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/running_norm_checkpoint.hpp"
#include "simba/optim/adamw_checkpoint.hpp"
#include "simba/rl/simbav2_sac.hpp"
#include "simba/rl/simbav2_sac_config.hpp"
#include "simba/rl/staged_agent_checkpoint.hpp"
#include "simba/rl/trainer_agent.hpp"
#include "simba/v2/reward_scaler.hpp"

namespace simba {

template <typename Scalar>
struct SimbaV2SacCheckpointState {
  Vector<Scalar> actor, temperature;
  AdamWState<Scalar> actor_opt, temperature_opt;
  std::vector<Vector<Scalar>> critics, targets;
  std::vector<AdamWState<Scalar>> critic_opts;
  RunningNormStatistics rsnorm;
  RewardScalerStatistics reward;
  Rng rng;
  std::int64_t updates = 0;
};

template <class Archive, typename Scalar>
void describe(Archive& a, SimbaV2SacCheckpointState<Scalar>& s, const SimbaV2Sac<Scalar>& agent) {
  describe_parameters(a, "actor.parameters", s.actor, agent.actor().params());
  describe_adamw(a, "actor.adam", s.actor_opt, agent.actor_optimizer());
  describe_critics(a, s, agent, "adam");
  describe_temperature(a, s, agent, "adam");
  describe_running_norm(a, "rsnorm", s.rsnorm, agent.rsnorm());
  agent.reward_scaler().describe(a, "reward_scaler", s.reward);
  a.section("state");
  a.rng("random engine", s.rng);
  a.count("update count", s.updates);
}

template <typename Scalar>
SimbaV2SacCheckpointState<Scalar> simbav2_sac_state(const SimbaV2Sac<Scalar>& agent) {
  SimbaV2SacCheckpointState<Scalar> s;
  s.actor = agent.actor().params().values();
  s.actor_opt = adamw_state(agent.actor_optimizer());
  capture_critics(s, agent);
  s.temperature = agent.temperature().values();
  s.temperature_opt = adamw_state(agent.temperature_optimizer());
  s.rsnorm = running_norm_statistics(agent.rsnorm());
  s.reward = agent.reward_scaler().statistics();
  s.rng = agent.rng();
  s.updates = agent.updates();
  return s;
}

template <typename Scalar>
void write_simbav2_sac(CheckpointWriter& w, const SimbaV2Sac<Scalar>& agent,
                       const std::string& prefix = "simbav2_sac.") {
  write_staged_agent<Scalar>(w, agent, prefix, simbav2_sac_config_fields(agent.config()),
                             simbav2_sac_state(agent));
}

// Reads and validates against `agent` (not modified); CheckpointError (kLayout) names the first
// problem: a missing or malformed section, another scalar type, dimensions or configuration field,
// non-finite values, a reward scaler of another gamma.
template <typename Scalar>
SimbaV2SacCheckpointState<Scalar> read_simbav2_sac(const CheckpointReader& reader,
                                                   const SimbaV2Sac<Scalar>& agent,
                                                   const std::string& prefix = "simbav2_sac.") {
  return read_staged_agent<Scalar, SimbaV2SacCheckpointState<Scalar>>(
      reader, agent, prefix, simbav2_sac_config_fields(agent.config()));
}

// Assigns a state read_simbav2_sac() validated against an agent of this configuration.
template <typename Scalar>
void apply_simbav2_sac(SimbaV2Sac<Scalar>& agent, const SimbaV2SacCheckpointState<Scalar>& s) {
  agent.actor().params().values() = s.actor;
  apply_adamw_state(agent.actor_optimizer(), s.actor_opt);
  apply_critics(agent, s);
  agent.temperature().values() = s.temperature;
  apply_adamw_state(agent.temperature_optimizer(), s.temperature_opt);
  agent.rsnorm().set_statistics(s.rsnorm.mean, s.rsnorm.var, s.rsnorm.count);
  agent.reward_scaler().set_statistics(s.reward);
  agent.rng() = s.rng;
  agent.set_updates(s.updates);
}

// The checkpoint hooks of SimbaV2Sac (staged_agent_checkpoint.hpp): save_agent, load_agent,
// parameter_checksum and the Trainer's.
template <typename S>
struct AgentCheckpointTraits<SimbaV2Sac<S>> {
  using Scalar = S;
  using CheckpointState = SimbaV2SacCheckpointState<S>;
  static constexpr const char* kPrefix =
      "simbav2_sac.";  // the agent's sections are kPrefix + "..."
  static void write(CheckpointWriter& w, const SimbaV2Sac<S>& agent) {
    write_simbav2_sac(w, agent);
  }
  static CheckpointState read(const CheckpointReader& reader, const SimbaV2Sac<S>& agent) {
    return read_simbav2_sac(reader, agent);
  }
  static void apply(SimbaV2Sac<S>& agent, const CheckpointState& s) { apply_simbav2_sac(agent, s); }
  static void add_parameters(std::uint32_t& crc, const SimbaV2Sac<S>& agent) {
    detail::crc32_add(crc, agent.actor().params().values());
    detail::crc32_add_critics(crc, agent);
    detail::crc32_add(crc, agent.temperature().values());
  }
};

// The training loop's hooks (trainer_agent.hpp): Trainer<Env, SimbaV2Sac<S>> saves the agent as
// "simbav2_sac.*" (staged: read validates, apply cannot fail) and feeds its reward scaler through
// observe_reward.
template <typename S>
struct TrainerAgentTraits<SimbaV2Sac<S>> : AgentCheckpointTraits<SimbaV2Sac<S>> {
  static constexpr const char* kName = "simbav2";
};

}  // namespace simba
