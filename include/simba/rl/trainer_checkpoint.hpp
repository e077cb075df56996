// The checkpoint of an off-policy training loop (Trainer): the agent's sections
// (TrainerAgentTraits<Agent>: "sac.*", "td3.*", "simbav2.*"), the loop's own state
// ("trainer.state", TrainerLoopState), the training environment ("trainer.env", EnvCheckpoint) and
// the replay buffer ("trainer.replay"). Reading is staged: read_trainer_checkpoint validates
// everything against the live trainer's parts and changes nothing; apply_trainer_checkpoint then
// assigns and cannot fail, so that a refused checkpoint leaves the trainer as it was.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/error.hpp"
#include "simba/core/loadable_image.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/replay_checkpoint.hpp"
#include "simba/rl/trainer_agent.hpp"
#include "simba/rl/training_log.hpp"

namespace simba {

// The training loop's own state (section "trainer.state" of a Trainer checkpoint); the agent, the
// environment and the replay buffer have their own sections.
struct TrainerLoopState {
  std::int64_t env_steps = 0, episodes = 0;
  double accumulator = 0;  // replay-ratio accumulator (ReplayRatio::accumulator)
  Rng rng, env_rng;        // trainer engine, training-reset engine
  Eigen::VectorXd obs;     // the observation the next step acts from
  double episode_return = 0;
  int episode_length = 0;
  double wall_seconds = 0;
  bool started = false;
  TrainerWindowSums window;
  bool has_report = false;
  TrainingReport last_report;
  Eigen::VectorXd action;  // the held warm-up action
};

// What a TrainerLoopState must fit: the agent's dimensions and the training env's time limit.
struct TrainerStateShape {
  Index observation_dim = 0, action_dim = 0;
  int max_episode_steps = 0;
  bool actor_count = false;  // the window has actor_count (see TrainerWindowSums)
};

// The one description of the loop state (core/checkpoint_archive.hpp), for writing and reading;
// each field's bound is checked where it is read. Counts are in [0, kMaxCheckpointCount]; a
// report's loss means may be NaN (a window without updates) but not infinite.
template <class Archive>
void describe(Archive& a, TrainerLoopState& s, const TrainerStateShape& shape) {
  a.section("trainer.state");
  a.count("env_steps", s.env_steps);
  a.count("episodes", s.episodes);
  a.check(s.episodes <= s.env_steps, "more episodes than env steps");
  a.finite("replay-ratio accumulator", s.accumulator);
  a.check(s.accumulator >= 0 && s.accumulator < 1, "replay-ratio accumulator outside [0, 1)");
  a.rng("trainer random engine", s.rng);
  a.rng("reset random engine", s.env_rng);
  a.vector("current observation", s.obs, shape.observation_dim);
  a.finite("episode_return", s.episode_return);
  a.count("episode_length", s.episode_length, std::max(0, shape.max_episode_steps - 1));
  a.finite("wall_seconds", s.wall_seconds);
  a.check(s.wall_seconds >= 0, "negative wall_seconds");
  a.flag("started", s.started);
  a.count("window count", s.window.count);
  a.finite("window critic_loss sum", s.window.critic_loss);
  a.finite("window actor_loss sum", s.window.actor_loss);
  a.finite("window alpha sum", s.window.alpha);
  a.finite("window entropy sum", s.window.entropy);
  a.finite("window q_mean sum", s.window.q_mean);
  if (shape.actor_count) {
    a.count("window actor update count", s.window.actor_count);
    a.check(s.window.actor_count <= s.window.count,
            "more policy updates than updates in the window");
  }
  a.flag("has_report", s.has_report);
  TrainingReport& r = s.last_report;
  a.count("report env_step", r.env_step);
  a.count("report updates", r.updates);
  a.finite("report wall_seconds", r.wall_seconds);
  a.finite("report eval_return_mean", r.eval_return_mean);
  a.finite("report eval_return_std", r.eval_return_std);
  for (double* mean : {&r.critic_loss, &r.actor_loss, &r.alpha, &r.entropy, &r.q_mean}) {
    a.real("report loss mean", *mean);
    a.check(!std::isinf(*mean), "infinite mean in the last report");
  }
  a.finite("report env_steps_per_s", r.env_steps_per_s);
  a.finite("report updates_per_s", r.updates_per_s);
  a.vector("held warm-up action", s.action, shape.action_dim);
}

// What read_trainer_checkpoint validated, before any of it is assigned.
template <class Agent, class Env>
struct TrainerCheckpointState {
  typename TrainerAgentTraits<Agent>::CheckpointState agent;
  TrainerLoopState loop;
  typename EnvCheckpoint<Env>::State env;
  ReplayBufferState<typename TrainerAgentTraits<Agent>::Scalar> replay;
};

// A checkpoint without this agent's configuration section but with another's was saved by a
// trainer of another algorithm: refused with a message naming both (CheckpointError kLayout).
// Returns when the checkpoint has the agent's section.
template <class Agent>
void check_trainer_agent_kind(const CheckpointReader& reader) {
  using Traits = TrainerAgentTraits<Agent>;
  const std::string own = std::string(Traits::kPrefix) + "config";
  if (reader.has_section(own)) return;
  std::string others;
  for (const std::string& name : reader.section_names()) {
    const std::string suffix = ".config";
    if (name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      others += (others.empty() ? "'" : ", '") + name.substr(0, name.size() - 6) + "*'";
  }
  throw CheckpointError(
      CheckpointError::Kind::kLayout, reader.path(),
      "this trainer's agent is " + std::string(Traits::kName) + " (sections '" + Traits::kPrefix +
          "*'), but the checkpoint has no section '" + own + "'" +
          (others.empty() ? std::string()
                          : " (its agent sections: " + others +
                                "): it was saved by a trainer of another algorithm"));
}

// Appends the agent's and the loop's sections to `w`.
template <class Agent>
void write_trainer_state(CheckpointWriter& w, const Agent& agent, TrainerLoopState loop,
                         const TrainerStateShape& shape) {
  TrainerAgentTraits<Agent>::write(w, agent);
  CheckpointOutArchive out(w);
  describe(out, loop, shape);
}

// Appends all the sections of a trainer checkpoint to `w`, in the order the format has.
template <class Agent, class Env, typename Scalar>
void write_trainer_checkpoint(CheckpointWriter& w, const Agent& agent, const TrainerLoopState& loop,
                              const TrainerStateShape& shape, const Env& env,
                              const ReplayBuffer<Scalar>& buffer) {
  static_assert(has_env_checkpoint_v<Env>,
                "checkpoints need an EnvCheckpoint specialisation for the environment type");
  write_trainer_state(w, agent, loop, shape);
  w.begin_section("trainer.env");
  EnvCheckpoint<Env>::write(w, env);
  write_replay_buffer(w, "trainer.replay", buffer);
}

// Reads and validates the loop's section against `shape` (CheckpointError otherwise).
inline TrainerLoopState read_trainer_loop_state(const CheckpointReader& reader,
                                                const TrainerStateShape& shape) {
  TrainerLoopState loop;
  CheckpointInArchive in(reader);
  describe(in, loop, shape);
  in.finish();
  return loop;
}

// Reads and validates a whole trainer checkpoint against the live agent, environment and buffer
// (their configuration, dimensions and capacity); throws CheckpointError and changes nothing.
template <class Agent, class Env, typename Scalar>
TrainerCheckpointState<Agent, Env> read_trainer_checkpoint(const CheckpointReader& reader,
                                                           const Agent& agent,
                                                           const TrainerStateShape& shape,
                                                           const Env& env,
                                                           const ReplayBuffer<Scalar>& buffer) {
  static_assert(has_env_checkpoint_v<Env>,
                "checkpoints need an EnvCheckpoint specialisation for the environment type");
  check_trainer_agent_kind<Agent>(reader);
  auto agent_state = TrainerAgentTraits<Agent>::read(reader, agent);
  TrainerLoopState loop = read_trainer_loop_state(reader, shape);
  SectionReader env_section = reader.section("trainer.env");
  auto env_state = EnvCheckpoint<Env>::read(env_section, env);
  env_section.expect_end();
  auto replay = read_replay_buffer(reader, "trainer.replay", buffer);
  return TrainerCheckpointState<Agent, Env>{std::move(agent_state), std::move(loop),
                                            std::move(env_state), std::move(replay)};
}

// Assigns a state read_trainer_checkpoint validated for these parts; does not throw.
template <class Agent, class Env, typename Scalar>
void apply_trainer_checkpoint(TrainerCheckpointState<Agent, Env>&& s, Agent& agent,
                              TrainerLoopState& loop, Env& env, ReplayBuffer<Scalar>& buffer) {
  TrainerAgentTraits<Agent>::apply(agent, s.agent);
  EnvCheckpoint<Env>::apply(env, s.env);
  apply_replay_buffer(buffer, s.replay);
  loop = std::move(s.loop);
}

// Checks that the agent and the loop state would pass loading: UnsavableStateError naming `what`
// otherwise (e.g. an optimiser's second moment or a logged loss that overflowed to inf). The
// environment and the replay buffer are not checked (a loop validates them as they come in).
// Changes nothing.
template <class Agent>
void check_trainer_state(const Agent& agent, const TrainerLoopState& loop,
                         const TrainerStateShape& shape, const std::string& what) {
  CheckpointWriter w;
  write_trainer_state(w, agent, loop, shape);
  require_loadable(w, what, [&](const CheckpointReader& r) {
    (void)TrainerAgentTraits<Agent>::read(r, agent);
    (void)read_trainer_loop_state(r, shape);
  });
}

}  // namespace simba
