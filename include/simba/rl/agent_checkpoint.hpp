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
  const auto critics = static_cast<std::size_t>(agent.num_critics());
  describe_parameters(a, "actor.parameters", s.actor, agent.actor().params());
  describe_adamw(a, "actor.adamw", s.actor_opt, agent.actor_optimizer());
  s.critics.resize(critics);
  s.critic_opts.resize(critics);
  s.targets.resize(critics);
  for (std::size_t i = 0; i < critics; ++i) {
    const std::string k = std::to_string(i);
    const int c = static_cast<int>(i);
    describe_parameters(a, "critic" + k + ".parameters", s.critics[i], agent.critic(c).params());
    describe_adamw(a, "critic" + k + ".adamw", s.critic_opts[i], agent.critic_optimizer(c));
    describe_parameters(a, "target" + k + ".parameters", s.targets[i],
                        agent.target_critic(c).params());
  }
  describe_parameters(a, "temperature.parameters", s.temperature, agent.temperature());
  // The temperature is exp(log_alpha): it must be a positive finite number, not only log_alpha.
  const double alpha = std::exp(static_cast<double>(s.temperature(0)));
  a.check(std::isfinite(alpha) && alpha > 0,
          "section '" + a.name("temperature.parameters") +
              "': log_alpha is outside the range where exp(log_alpha) is finite and positive");
  describe_adamw(a, "temperature.adamw", s.temperature_opt, agent.temperature_optimizer());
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
  for (int i = 0; i < agent.num_critics(); ++i) {
    s.critics.push_back(agent.critic(i).params().values());
    s.critic_opts.push_back(adamw_state(agent.critic_optimizer(i)));
    s.targets.push_back(agent.target_critic(i).params().values());
  }
  s.temperature = agent.temperature().values();
  s.temperature_opt = adamw_state(agent.temperature_optimizer());
  s.rsnorm = running_norm_statistics(agent.rsnorm());
  s.rng = agent.rng();
  s.updates = agent.updates();
  return s;
}

namespace detail {

template <typename Scalar>
void write_sac_config(CheckpointWriter& w, const Sac<Scalar>& agent, const std::string& section) {
  w.begin_section(section);
  w.write_string(detail::scalar_type_name<Scalar>());
  w.write_i64(static_cast<std::int64_t>(agent.observation_dim()));
  w.write_i64(static_cast<std::int64_t>(agent.action_dim()));
  const auto fields = sac_config_fields(agent.config());
  w.write_u64(fields.size());
  for (const auto& [key, value] : fields) {
    w.write_string(key);
    w.write_string(value);
  }
}

// Throws kLayout naming the first difference between the file's configuration and the agent's.
template <typename Scalar>
void check_sac_config(const CheckpointReader& reader, const Sac<Scalar>& agent,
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

}  // namespace detail

// Appends the agent's sections, named `prefix` + the names above.
template <typename Scalar>
void write_sac(CheckpointWriter& w, const Sac<Scalar>& agent, const std::string& prefix = "sac.") {
  detail::write_sac_config(w, agent, prefix + "config");
  SacCheckpointState<Scalar> s = sac_state(agent);
  CheckpointOutArchive out(w, prefix);
  describe(out, s, agent);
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
  detail::check_sac_config(reader, agent, prefix + "config");
  SacCheckpointState<Scalar> s;
  CheckpointInArchive in(reader, prefix);
  describe(in, s, agent);
  in.finish();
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

// The same image written at `out`'s current position (CheckpointError kIo if the stream fails).
template <typename Scalar>
void save_agent(std::ostream& out, const Sac<Scalar>& agent) {
  CheckpointWriter w;
  write_sac(w, agent);
  w.write(out);
}

// Loads what save_agent (or a Trainer checkpoint) wrote into an agent of the same configuration.
// Throws CheckpointError and leaves the agent unchanged when the file is unreadable, damaged,
// holds another configuration or a value out of bounds (read_sac).
template <typename Scalar>
void load_agent(const std::string& path, Sac<Scalar>& agent) {
  const CheckpointReader reader(path);
  apply_sac(agent, read_sac(reader, agent));
}

// Loads one image from `in`'s current position and leaves `in` just after it.
template <typename Scalar>
void load_agent(std::istream& in, Sac<Scalar>& agent) {
  apply_sac(agent, read_sac(CheckpointReader::from_stream(in), agent));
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
