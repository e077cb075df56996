// Checkpoint sections for a whole Sac agent: its configuration, actor, critics, target critics,
// temperature, the three optimisers' moments and step counts, the shared RSNorm statistics, the
// agent's random engine and its update counter.
//
// Loading is staged: read_sac() reads and validates every section against an existing agent
// without touching it, apply_sac() then assigns and cannot fail. A loader that combines several
// objects (the Trainer's checkpoint) reads them all first, then applies them all, so a refused file
// leaves every running object unchanged.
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

#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/crc32.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/sac_config.hpp"

namespace simba {

// Exact text of a double: "%.17g" round-trips, so equal texts mean equal values.
inline std::string exact_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Every field of a SacConfig as (name, text) pairs, in declaration order. Used to store the
// configuration in checkpoints (and to compare it on load) and to print it.
inline std::vector<std::pair<std::string, std::string>> sac_config_fields(const SacConfig& c) {
  std::vector<std::pair<std::string, std::string>> f;
  const auto net = [&](const std::string& name, const NetworkConfig& n) {
    f.emplace_back(name + ".arch", n.arch);
    f.emplace_back(name + ".hidden", std::to_string(n.hidden));
    f.emplace_back(name + ".depth", std::to_string(n.depth));
  };
  net("actor", c.actor);
  net("critic", c.critic);
  f.emplace_back("num_critics", c.num_critics ? std::to_string(*c.num_critics) : "unset");
  f.emplace_back("actor_lr", exact_text(c.actor_lr));
  f.emplace_back("critic_lr", exact_text(c.critic_lr));
  f.emplace_back("temperature_lr", exact_text(c.temperature_lr));
  f.emplace_back("actor_weight_decay", exact_text(c.actor_weight_decay));
  f.emplace_back("critic_weight_decay", exact_text(c.critic_weight_decay));
  f.emplace_back("adam_beta1", exact_text(c.adam_beta1));
  f.emplace_back("adam_beta2", exact_text(c.adam_beta2));
  f.emplace_back("adam_eps", exact_text(c.adam_eps));
  f.emplace_back("initial_temperature", exact_text(c.initial_temperature));
  f.emplace_back("target_entropy_scale", exact_text(c.target_entropy_scale));
  f.emplace_back("tau", exact_text(c.tau));
  f.emplace_back("gamma", c.gamma ? exact_text(*c.gamma) : "unset");
  f.emplace_back("batch_size", std::to_string(c.batch_size));
  f.emplace_back("buffer_capacity", std::to_string(c.buffer_capacity));
  f.emplace_back("warmup_steps", std::to_string(c.warmup_steps));
  f.emplace_back("warmup_action_repeat", std::to_string(c.warmup_action_repeat));
  f.emplace_back("replay_ratio", exact_text(c.replay_ratio));
  f.emplace_back("seed", std::to_string(c.seed));
  return f;
}

// Everything read_sac() validated, waiting to be assigned by apply_sac().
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

// Appends the agent's sections, named `prefix` + the names above.
template <typename Scalar>
void write_sac(CheckpointWriter& w, const Sac<Scalar>& agent, const std::string& prefix = "sac.") {
  const Sac<Scalar>& a = agent;
  const auto name = [&](const std::string& s) { return prefix + s; };
  w.begin_section(name("config"));
  w.write_string(detail::scalar_type_name<Scalar>());
  w.write_i64(static_cast<std::int64_t>(agent.observation_dim()));
  w.write_i64(static_cast<std::int64_t>(agent.action_dim()));
  const auto fields = sac_config_fields(agent.config());
  w.write_u64(fields.size());
  for (const auto& [key, value] : fields) {
    w.write_string(key);
    w.write_string(value);
  }
  write_parameters(w, name("actor.parameters"), agent.actor().params());
  write_adamw(w, name("actor.adamw"), a.actor_optimizer());
  for (int i = 0; i < agent.num_critics(); ++i) {
    const std::string k = std::to_string(i);
    write_parameters(w, name("critic" + k + ".parameters"), agent.critic(i).params());
    write_adamw(w, name("critic" + k + ".adamw"), a.critic_optimizer(i));
    write_parameters(w, name("target" + k + ".parameters"), agent.target_critic(i).params());
  }
  write_parameters(w, name("temperature.parameters"), agent.temperature());
  write_adamw(w, name("temperature.adamw"), a.temperature_optimizer());
  write_running_norm(w, name("rsnorm"), agent.rsnorm());
  w.begin_section(name("state"));
  w.write_string(rng_state(a.rng()));
  w.write_i64(agent.updates());
}

// Reads and validates the agent's sections against `agent` (not modified). Throws CheckpointError:
// kLayout when a section is missing or malformed, or when the file's agent differs from `agent` in
// scalar type, dimensions or any configuration field (the message names the first difference).
template <typename Scalar>
SacCheckpointState<Scalar> read_sac(const CheckpointReader& reader, const Sac<Scalar>& agent,
                                    const std::string& prefix = "sac.") {
  const Sac<Scalar>& a = agent;
  const auto name = [&](const std::string& s) { return prefix + s; };
  {
    SectionReader r = reader.section(name("config"));
    const std::string type = r.read_string();
    if (type != detail::scalar_type_name<Scalar>())
      r.fail("the file holds a " + type + " agent, this agent is " +
             detail::scalar_type_name<Scalar>());
    const std::int64_t obs_dim = r.read_i64(), act_dim = r.read_i64();
    if (obs_dim != agent.observation_dim() || act_dim != agent.action_dim())
      r.fail("the file's agent has observation/action dimensions " + std::to_string(obs_dim) + "/" +
             std::to_string(act_dim) + ", this agent " + std::to_string(agent.observation_dim()) +
             "/" + std::to_string(agent.action_dim()));
    const auto expected = sac_config_fields(agent.config());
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

  SacCheckpointState<Scalar> s;
  s.actor = read_parameters(reader, name("actor.parameters"), agent.actor().params());
  s.actor_opt = read_adamw(reader, name("actor.adamw"), a.actor_optimizer());
  for (int i = 0; i < agent.num_critics(); ++i) {
    const std::string k = std::to_string(i);
    s.critics.push_back(
        read_parameters(reader, name("critic" + k + ".parameters"), agent.critic(i).params()));
    s.critic_opts.push_back(
        read_adamw(reader, name("critic" + k + ".adamw"), a.critic_optimizer(i)));
    s.targets.push_back(read_parameters(reader, name("target" + k + ".parameters"),
                                        agent.target_critic(i).params()));
  }
  s.temperature = read_parameters(reader, name("temperature.parameters"), agent.temperature());
  s.temperature_opt = read_adamw(reader, name("temperature.adamw"), a.temperature_optimizer());
  s.rsnorm = read_running_norm(reader, name("rsnorm"), agent.rsnorm());
  SectionReader r = reader.section(name("state"));
  const std::string engine = r.read_string();
  try {
    set_rng_state(s.rng, engine);
  } catch (const std::invalid_argument&) {
    r.fail("malformed random engine state");
  }
  s.updates = r.read_i64();
  if (s.updates < 0) r.fail("negative update count");
  r.expect_end();
  return s;
}

// Assigns a state read_sac() validated against this agent (or one of the same configuration).
// Does not throw for such a state: sizes and values were checked, and same-size assignments do
// not reallocate, so the layers' views into the parameter vectors stay valid.
template <typename Scalar>
void apply_sac(Sac<Scalar>& agent, const SacCheckpointState<Scalar>& s) {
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
  agent.rng() = s.rng;
  agent.set_updates(s.updates);
}

// Saves the agent alone (no replay buffer or training loop state) atomically to `path`: enough to
// act, evaluate or keep training with a fresh buffer.
template <typename Scalar>
void save_agent(const std::string& path, const Sac<Scalar>& agent) {
  CheckpointWriter w;
  write_sac(w, agent);
  w.save(path);
}

// Loads what save_agent (or a Trainer checkpoint) wrote into an agent of the same configuration.
// Throws CheckpointError and leaves the agent unchanged when the file is unreadable, damaged or
// holds another configuration.
template <typename Scalar>
void load_agent(const std::string& path, Sac<Scalar>& agent) {
  const CheckpointReader reader(path);
  apply_sac(agent, read_sac(reader, agent));
}

// CRC-32 over the parameter vectors of the actor, critics, target critics and temperature, in that
// order: a short fingerprint to compare two agents (e.g. two runs) for bit-identical parameters.
template <typename Scalar>
std::uint32_t parameter_checksum(const Sac<Scalar>& agent) {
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

}  // namespace simba
