// The staged checkpoint of an off-policy agent, written once for Sac (agent_checkpoint.hpp), Td3
// (td3_checkpoint.hpp) and SimbaV2Sac (simbav2_checkpoint.hpp): a configuration section, then
// state sections listed by one describe(archive, state, agent) per agent
// (core/checkpoint_archive.hpp), and the pieces the three agents' states share (critic ensemble,
// temperature).
//
// Loading is staged: read_staged_agent() reads every section into a fresh state and validates it
// against an existing agent without touching it; the agent's apply_*() then assigns it and cannot
// fail. So a refused image (missing or malformed section, another configuration, a value out of
// bounds) leaves the agent unchanged.
//
// The configuration section `prefix` + "config":
//   string scalar type, i64 obs_dim, i64 act_dim, u64 n, n x (string key, string value)
// with the agent's configuration fields (sac_config_fields(), td3_config_fields(),
// simbav2_sac_config_fields(), ppo_config_fields()); on load every key must equal this agent's,
// and so must the value of every architecture field; a training field (is_training_field<Config>,
// from the configuration's description: rl/config_description.hpp) may differ, and
// config_differences() lists where it does. A replay buffer of another capacity is still refused
// by its own section's check.
//
// save_agent, load_agent and parameter_checksum, written once here for every agent type with an
// AgentCheckpointTraits specialisation (Sac, Td3, SimbaV2Sac, Ppo).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/crc32.hpp"
#include "simba/core/loadable_image.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/types.hpp"
#include "simba/optim/adamw_checkpoint.hpp"
#include "simba/rl/config_description.hpp"

namespace simba {

// A training field whose value in a checkpoint differs from the loading agent's.
struct ConfigDifference {
  std::string key, in_file, in_agent;
};

namespace detail {

template <typename Scalar>
void write_agent_config(CheckpointWriter& w, const std::string& section, Index obs_dim,
                        Index act_dim, const ConfigFields& fields) {
  w.begin_section(section);
  w.write_string(scalar_type_name<Scalar>());
  w.write_i64(static_cast<std::int64_t>(obs_dim));
  w.write_i64(static_cast<std::int64_t>(act_dim));
  w.write_u64(fields.size());
  for (const auto& [key, value] : fields) {
    w.write_string(key);
    w.write_string(value);
  }
}

// Throws kLayout naming the first difference between the file's configuration and the expected
// one (scalar type, dimensions, the field names in order, then the values of the architecture
// fields: is_training(key) false). Training fields may differ (config_differences lists them).
template <typename Scalar>
void check_agent_config(const CheckpointReader& reader, const std::string& section, Index obs_dim,
                        Index act_dim, const ConfigFields& expected,
                        bool (*is_training)(const std::string&)) {
  SectionReader r = reader.section(section);
  const std::string type = r.read_string();
  if (type != scalar_type_name<Scalar>())
    r.fail("the file holds a " + type + " agent, this agent is " + scalar_type_name<Scalar>());
  const std::int64_t file_obs = r.read_i64(), file_act = r.read_i64();
  if (file_obs != obs_dim || file_act != act_dim)
    r.fail("the file's agent has observation/action dimensions " + std::to_string(file_obs) + "/" +
           std::to_string(file_act) + ", this agent " + std::to_string(obs_dim) + "/" +
           std::to_string(act_dim));
  const std::uint64_t n = r.read_u64();
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::string key = r.read_string(), value = r.read_string();
    if (k >= expected.size()) r.fail("unknown configuration field '" + key + "' in the file");
    const auto& [want_key, want_value] = expected[static_cast<std::size_t>(k)];
    if (key != want_key)
      r.fail("configuration field " + std::to_string(k) + " is '" + key + "' in the file, '" +
             want_key + "' expected");
    if (value != want_value && !is_training(key))
      r.fail("configuration differs: " + key + " is " + value + " in the file, " + want_value +
             " in this agent (it defines the networks or the state's layout, so it must match)");
  }
  if (n < expected.size())
    r.fail("configuration field '" + expected[static_cast<std::size_t>(n)].first +
           "' is missing from the file");
  r.expect_end();
}

// Adds v's bytes to a running CRC-32 (parameter_checksum of each agent).
template <typename Scalar>
void crc32_add(std::uint32_t& crc, const Vector<Scalar>& v) {
  crc = crc32(v.data(), static_cast<std::size_t>(v.size()) * sizeof(Scalar), crc);
}

// Adds the parameter vectors of the agent's critics, then of its target critics.
template <class Agent>
void crc32_add_critics(std::uint32_t& crc, const Agent& agent) {
  for (int i = 0; i < agent.num_critics(); ++i) crc32_add(crc, agent.critic(i).params().values());
  for (int i = 0; i < agent.num_critics(); ++i)
    crc32_add(crc, agent.target_critic(i).params().values());
}

}  // namespace detail

// The checkpoint hooks of an agent type, specialised beside its sections (agent_checkpoint.hpp for
// Sac, td3_checkpoint.hpp, simbav2_checkpoint.hpp, ppo_checkpoint.hpp); undefined otherwise:
//   Scalar, CheckpointState (what read() validated and apply() assigns),
//   kPrefix                      the prefix of its sections' names ("sac."),
//   write(w, agent)              appends its sections,
//   read(reader, agent)          reads and validates them against the agent, changes nothing,
//                                throws CheckpointError,
//   apply(agent, state)          assigns a state read() validated (cannot fail),
//   add_parameters(crc, agent)   adds the parameter vectors parameter_checksum() covers.
// The Trainer's hooks (TrainerAgentTraits, trainer_agent.hpp) are these and its name.
template <typename Agent>
struct AgentCheckpointTraits;

namespace detail {
// The agent's image, checked by its own loader (core/loadable_image.hpp): UnsavableStateError for
// a state load_agent would refuse (a parameter or optimiser moment no longer finite, a counter past
// its bound).
template <class Agent, class Traits>
CheckpointWriter loadable_agent_image(const Agent& agent) {
  CheckpointWriter w;
  Traits::write(w, agent);
  require_loadable(w, "agent", [&](const CheckpointReader& r) { (void)Traits::read(r, agent); });
  return w;
}
}  // namespace detail

// Saves the agent alone (no replay buffer or training loop state) atomically to `path`: enough to
// act, evaluate or keep training with a fresh buffer. A state that load_agent would refuse is not
// written: UnsavableStateError, and `path` keeps what it held.
template <class Agent, class Traits = AgentCheckpointTraits<Agent>,
          class = typename Traits::CheckpointState>
void save_agent(const std::string& path, const Agent& agent) {
  detail::loadable_agent_image<Agent, Traits>(agent).save(path);
}

// The same image written at `out`'s current position (CheckpointError kIo if the stream fails;
// UnsavableStateError, with nothing written, as above).
template <class Agent, class Traits = AgentCheckpointTraits<Agent>,
          class = typename Traits::CheckpointState>
void save_agent(std::ostream& out, const Agent& agent) {
  detail::loadable_agent_image<Agent, Traits>(agent).write(out);
}

// Loads what save_agent (or a Trainer checkpoint) wrote into an agent of the same configuration.
// Throws CheckpointError and leaves the agent unchanged when the file is unreadable, damaged,
// holds another configuration or a value out of bounds (the agent's read_*()).
template <class Agent, class Traits = AgentCheckpointTraits<Agent>,
          class = typename Traits::CheckpointState>
void load_agent(const std::string& path, Agent& agent) {
  const CheckpointReader reader(path);
  Traits::apply(agent, Traits::read(reader, agent));
}

// Loads one image from `in`'s current position and leaves `in` just after it.
template <class Agent, class Traits = AgentCheckpointTraits<Agent>,
          class = typename Traits::CheckpointState>
void load_agent(std::istream& in, Agent& agent) {
  Traits::apply(agent, Traits::read(CheckpointReader::from_stream(in), agent));
}

// CRC-32 over the agent's parameter vectors (Traits::add_parameters: Sac's and SimbaV2Sac's actor,
// critics, target critics and temperature; Td3's actor, target actor, critics and target critics;
// Ppo's actor and critic), in that order: a short fingerprint to compare two agents (e.g. two
// runs) for bit-identical parameters.
template <class Agent, class Traits = AgentCheckpointTraits<Agent>,
          class = typename Traits::CheckpointState>
std::uint32_t parameter_checksum(const Agent& agent) {
  std::uint32_t crc = 0;
  Traits::add_parameters(crc, agent);
  return crc;
}

// Appends the agent's configuration section and its state sections (describe(archive, s, agent)),
// all named `prefix` + the section's name. A count outside its checkpoint bound throws
// CheckpointError (kLayout) unless check_counts is false (CheckpointOutArchive: for tests that
// craft files a load must refuse).
template <typename Scalar, class Agent, class State>
void write_staged_agent(CheckpointWriter& w, const Agent& agent, const std::string& prefix,
                        const ConfigFields& fields, State s, bool check_counts = true) {
  detail::write_agent_config<Scalar>(w, prefix + "config", agent.observation_dim(),
                                     agent.action_dim(), fields);
  CheckpointOutArchive out(w, prefix, check_counts);
  describe(out, s, agent);
}

// The configuration section's (key, value) pairs as the file holds them (after the scalar type
// and the dimensions). Throws CheckpointError for a malformed section.
inline ConfigFields read_config_fields(const CheckpointReader& reader, const std::string& section) {
  SectionReader r = reader.section(section);
  (void)r.read_string();
  (void)r.read_i64();
  (void)r.read_i64();
  const std::uint64_t n = r.read_u64();
  ConfigFields fields;
  for (std::uint64_t k = 0; k < n; ++k) {
    std::string key = r.read_string();
    std::string value = r.read_string();
    fields.emplace_back(std::move(key), std::move(value));
  }
  r.expect_end();
  return fields;
}

// The training fields of Config (is_training_field<Config>) whose value in the configuration
// section `section` of `reader` differs from `expected` (an agent's *_config_fields()), in the
// file's order: what a load that succeeded took over with other training settings. Throws
// CheckpointError for a malformed section.
template <class Config>
std::vector<ConfigDifference> config_differences(const CheckpointReader& reader,
                                                 const std::string& section,
                                                 const ConfigFields& expected) {
  std::vector<ConfigDifference> out;
  for (const auto& [key, value] : read_config_fields(reader, section))
    for (const auto& [want_key, want_value] : expected)
      if (key == want_key && value != want_value && is_training_field<Config>(key))
        out.push_back({key, value, want_value});
  return out;
}

// Reads and validates the sections write_staged_agent() wrote against `agent` (not modified):
// the configuration must match `fields` (names, and the values of the architecture fields of the
// agent's configuration type; see is_training_field<Config>) and the agent's dimensions and scalar
// type, the state fit the agent's layouts and bounds. Throws CheckpointError (kLayout) naming the
// first problem.
template <typename Scalar, class State, class Agent>
State read_staged_agent(const CheckpointReader& reader, const Agent& agent,
                        const std::string& prefix, const ConfigFields& fields) {
  using Config = std::decay_t<decltype(agent.config())>;
  detail::check_agent_config<Scalar>(reader, prefix + "config", agent.observation_dim(),
                                     agent.action_dim(), fields, &is_training_field<Config>);
  State s;
  CheckpointInArchive in(reader, prefix);
  describe(in, s, agent);
  in.finish();
  return s;
}

// The critic ensemble's sections, for each critic i: critic<i>.parameters, critic<i>.<opt_name>
// (its optimiser) and target<i>.parameters. State has vectors critics, critic_opts, targets.
template <class Archive, class State, class Agent>
void describe_critics(Archive& a, State& s, const Agent& agent, const char* opt_name) {
  const auto critics = static_cast<std::size_t>(agent.num_critics());
  s.critics.resize(critics);
  s.critic_opts.resize(critics);
  s.targets.resize(critics);
  for (std::size_t i = 0; i < critics; ++i) {
    const std::string k = std::to_string(i);
    const int c = static_cast<int>(i);
    describe_parameters(a, "critic" + k + ".parameters", s.critics[i], agent.critic(c).params());
    describe_adamw(a, "critic" + k + "." + opt_name, s.critic_opts[i], agent.critic_optimizer(c));
    describe_parameters(a, "target" + k + ".parameters", s.targets[i],
                        agent.target_critic(c).params());
  }
}

// The temperature's sections: temperature.parameters (log_alpha, with exp(log_alpha) finite and
// positive) and temperature.<opt_name>. State has temperature and temperature_opt.
template <class Archive, class State, class Agent>
void describe_temperature(Archive& a, State& s, const Agent& agent, const char* opt_name) {
  describe_parameters(a, "temperature.parameters", s.temperature, agent.temperature());
  // The temperature is exp(log_alpha): it must be a positive finite number, not only log_alpha.
  const double alpha = std::exp(static_cast<double>(s.temperature(0)));
  a.check(std::isfinite(alpha) && alpha > 0,
          "section '" + a.name("temperature.parameters") +
              "': log_alpha is outside the range where exp(log_alpha) is finite and positive");
  describe_adamw(a, std::string("temperature.") + opt_name, s.temperature_opt,
                 agent.temperature_optimizer());
}

// Copies the critics, their optimisers and the target critics into s (as describe_critics).
template <class State, class Agent>
void capture_critics(State& s, const Agent& agent) {
  for (int i = 0; i < agent.num_critics(); ++i) {
    s.critics.push_back(agent.critic(i).params().values());
    s.critic_opts.push_back(adamw_state(agent.critic_optimizer(i)));
    s.targets.push_back(agent.target_critic(i).params().values());
  }
}

// Assigns an optimiser state validated against `opt` (same sizes: cannot fail).
template <typename Scalar, class Optimizer>
void apply_adamw_state(Optimizer& opt, const AdamWState<Scalar>& s) {
  opt.set_state(s.exp_avg, s.exp_avg_sq, s.step);
}

// Assigns the critic ensemble of a validated state (cannot fail).
template <class Agent, class State>
void apply_critics(Agent& agent, const State& s) {
  for (int i = 0; i < agent.num_critics(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    agent.critic(i).params().values() = s.critics[k];
    apply_adamw_state(agent.critic_optimizer(i), s.critic_opts[k]);
    agent.target_critic(i).params().values() = s.targets[k];
  }
}

}  // namespace simba
