// Checkpoint sections for a whole SimbaV2Sac agent: its configuration, actor, critics, target
// critics, temperature, the three Adam optimisers' moments and step counts (the step counts are
// the learning-rate schedule's position), the RSNorm statistics, the reward scaler's statistics,
// the agent's random engine and its update counter. Staged like agent_checkpoint.hpp: read (and
// validate everything) first, then apply, so a refused image leaves the agent unchanged.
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
  const auto critics = static_cast<std::size_t>(agent.num_critics());
  describe_parameters(a, "actor.parameters", s.actor, agent.actor().params());
  describe_adamw(a, "actor.adam", s.actor_opt, agent.actor_optimizer());
  s.critics.resize(critics);
  s.critic_opts.resize(critics);
  s.targets.resize(critics);
  for (std::size_t i = 0; i < critics; ++i) {
    const std::string k = std::to_string(i);
    const int c = static_cast<int>(i);
    describe_parameters(a, "critic" + k + ".parameters", s.critics[i], agent.critic(c).params());
    describe_adamw(a, "critic" + k + ".adam", s.critic_opts[i], agent.critic_optimizer(c));
    describe_parameters(a, "target" + k + ".parameters", s.targets[i],
                        agent.target_critic(c).params());
  }
  describe_parameters(a, "temperature.parameters", s.temperature, agent.temperature());
  const double alpha = std::exp(static_cast<double>(s.temperature(0)));
  a.check(std::isfinite(alpha) && alpha > 0,
          "section '" + a.name("temperature.parameters") +
              "': log_alpha is outside the range where exp(log_alpha) is finite and positive");
  describe_adamw(a, "temperature.adam", s.temperature_opt, agent.temperature_optimizer());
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
  for (int i = 0; i < agent.num_critics(); ++i) {
    s.critics.push_back(agent.critic(i).params().values());
    s.critic_opts.push_back(adamw_state(agent.critic_optimizer(i)));
    s.targets.push_back(agent.target_critic(i).params().values());
  }
  s.temperature = agent.temperature().values();
  s.temperature_opt = adamw_state(agent.temperature_optimizer());
  s.rsnorm = running_norm_statistics(agent.rsnorm());
  s.reward = agent.reward_scaler().statistics();
  s.rng = agent.rng();
  s.updates = agent.updates();
  return s;
}

namespace detail {

template <typename Scalar>
void write_simbav2_sac_config(CheckpointWriter& w, const SimbaV2Sac<Scalar>& agent,
                              const std::string& section) {
  w.begin_section(section);
  w.write_string(detail::scalar_type_name<Scalar>());
  w.write_i64(static_cast<std::int64_t>(agent.observation_dim()));
  w.write_i64(static_cast<std::int64_t>(agent.action_dim()));
  const auto fields = simbav2_sac_config_fields(agent.config());
  w.write_u64(fields.size());
  for (const auto& [key, value] : fields) {
    w.write_string(key);
    w.write_string(value);
  }
}

template <typename Scalar>
void check_simbav2_sac_config(const CheckpointReader& reader, const SimbaV2Sac<Scalar>& agent,
                              const std::string& section) {
  SectionReader r = reader.section(section);
  const std::string type = r.read_string();
  if (type != detail::scalar_type_name<Scalar>())
    r.fail("the file holds a " + type + " agent, this agent is " +
           detail::scalar_type_name<Scalar>());
  const std::int64_t obs_dim = r.read_i64(), act_dim = r.read_i64();
  if (obs_dim != agent.observation_dim() || act_dim != agent.action_dim())
    r.fail("the file's agent has observation/action dimensions " + std::to_string(obs_dim) + "/" +
           std::to_string(act_dim) + ", this agent " + std::to_string(agent.observation_dim()) +
           "/" + std::to_string(agent.action_dim()));
  const auto expected = simbav2_sac_config_fields(agent.config());
  const std::uint64_t n = r.read_u64();
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::string key = r.read_string(), value = r.read_string();
    if (k >= expected.size()) r.fail("unknown configuration field '" + key + "' in the file");
    const auto& [want_key, want_value] = expected[static_cast<std::size_t>(k)];
    if (key != want_key)
      r.fail("configuration field " + std::to_string(k) + " is '" + key + "' in the file, '" +
             want_key + "' expected");
    if (value != want_value)
      r.fail("configuration differs: " + key + " is " + value + " in the file, " + want_value +
             " in this agent");
  }
  if (n < expected.size())
    r.fail("configuration field '" + expected[static_cast<std::size_t>(n)].first +
           "' is missing from the file");
  r.expect_end();
}

}  // namespace detail

template <typename Scalar>
void write_simbav2_sac(CheckpointWriter& w, const SimbaV2Sac<Scalar>& agent,
                       const std::string& prefix = "simbav2_sac.") {
  detail::write_simbav2_sac_config(w, agent, prefix + "config");
  SimbaV2SacCheckpointState<Scalar> s = simbav2_sac_state(agent);
  CheckpointOutArchive out(w, prefix);
  describe(out, s, agent);
}

// Reads and validates against `agent` (not modified); CheckpointError (kLayout) names the first
// problem: a missing or malformed section, another scalar type, dimensions or configuration field,
// non-finite values, a reward scaler of another gamma.
template <typename Scalar>
SimbaV2SacCheckpointState<Scalar> read_simbav2_sac(const CheckpointReader& reader,
                                                   const SimbaV2Sac<Scalar>& agent,
                                                   const std::string& prefix = "simbav2_sac.") {
  detail::check_simbav2_sac_config(reader, agent, prefix + "config");
  SimbaV2SacCheckpointState<Scalar> s;
  CheckpointInArchive in(reader, prefix);
  describe(in, s, agent);
  in.finish();
  return s;
}

// Assigns a state read_simbav2_sac() validated against an agent of this configuration.
template <typename Scalar>
void apply_simbav2_sac(SimbaV2Sac<Scalar>& agent, const SimbaV2SacCheckpointState<Scalar>& s) {
  agent.actor().params().values() = s.actor;
  agent.actor_optimizer().set_state(s.actor_opt.exp_avg, s.actor_opt.exp_avg_sq, s.actor_opt.step);
  for (int i = 0; i < agent.num_critics(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    agent.critic(i).params().values() = s.critics[k];
    agent.critic_optimizer(i).set_state(s.critic_opts[k].exp_avg, s.critic_opts[k].exp_avg_sq,
                                        s.critic_opts[k].step);
    agent.target_critic(i).params().values() = s.targets[k];
  }
  agent.temperature().values() = s.temperature;
  agent.temperature_optimizer().set_state(s.temperature_opt.exp_avg, s.temperature_opt.exp_avg_sq,
                                          s.temperature_opt.step);
  agent.rsnorm().set_statistics(s.rsnorm.mean, s.rsnorm.var, s.rsnorm.count);
  agent.reward_scaler().set_statistics(s.reward);
  agent.rng() = s.rng;
  agent.set_updates(s.updates);
}

// The whole agent (no replay buffer or loop state) as one image at `out`'s position, or
// atomically to a file.
template <typename Scalar>
void save_agent(std::ostream& out, const SimbaV2Sac<Scalar>& agent) {
  CheckpointWriter w;
  write_simbav2_sac(w, agent);
  w.write(out);
}
template <typename Scalar>
void save_agent(const std::string& path, const SimbaV2Sac<Scalar>& agent) {
  CheckpointWriter w;
  write_simbav2_sac(w, agent);
  w.save(path);
}
// Loads what save_agent wrote into an agent of the same configuration; CheckpointError and the
// agent unchanged otherwise.
template <typename Scalar>
void load_agent(std::istream& in, SimbaV2Sac<Scalar>& agent) {
  apply_simbav2_sac(agent, read_simbav2_sac(CheckpointReader::from_stream(in), agent));
}
template <typename Scalar>
void load_agent(const std::string& path, SimbaV2Sac<Scalar>& agent) {
  const CheckpointReader reader(path);
  apply_simbav2_sac(agent, read_simbav2_sac(reader, agent));
}

// CRC-32 over the parameter vectors of the actor, the critics, the target critics and the
// temperature (as parameter_checksum of Sac and Td3: a fingerprint of a run's outcome).
template <typename Scalar>
std::uint32_t parameter_checksum(const SimbaV2Sac<Scalar>& agent) {
  std::uint32_t crc = 0;
  const auto add = [&](const Vector<Scalar>& v) {
    crc = crc32(v.data(), static_cast<std::size_t>(v.size()) * sizeof(Scalar), crc);
  };
  add(agent.actor().params().values());
  for (int i = 0; i < agent.num_critics(); ++i) add(agent.critic(i).params().values());
  for (int i = 0; i < agent.num_critics(); ++i) add(agent.target_critic(i).params().values());
  add(agent.temperature().values());
  return crc;
}

// The training loop's hooks (trainer_agent.hpp): Trainer<Env, SimbaV2Sac<S>> saves the agent as
// "simbav2_sac.*" (staged: read validates, apply cannot fail) and feeds its reward scaler through
// observe_reward.
template <typename S>
struct TrainerAgentTraits<SimbaV2Sac<S>> {
  using Scalar = S;
  using CheckpointState = SimbaV2SacCheckpointState<S>;
  static constexpr const char* kName = "simbav2";
  static constexpr const char* kPrefix = "simbav2_sac.";
  static void write(CheckpointWriter& w, const SimbaV2Sac<S>& agent) {
    write_simbav2_sac(w, agent);
  }
  static CheckpointState read(const CheckpointReader& reader, const SimbaV2Sac<S>& agent) {
    return read_simbav2_sac(reader, agent);
  }
  static void apply(SimbaV2Sac<S>& agent, const CheckpointState& s) { apply_simbav2_sac(agent, s); }
};

}  // namespace simba
