// The off-policy training loop: warm-up, RSNorm updates, the replay-ratio accumulator, uniform
// replay, periodic evaluation on a separate environment, logging callbacks, checkpoints and resume,
// for any agent of the concept in trainer_agent.hpp (Sac, Td3).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <istream>
#include <limits>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/error.hpp"
#include "simba/core/loadable_image.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"
#include "simba/rl/evaluate.hpp"
#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/replay_checkpoint.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/trainer_agent.hpp"

namespace simba {

// How the loop evaluates and checkpoints. The agent's config gives the rest (warm-up, replay
// ratio, batch size, buffer capacity, seed).
struct TrainerConfig {
  std::int64_t eval_every = 5000;  // evaluate after every multiple of this many env steps; 0: never
  std::int64_t eval_episodes = 10;    // in [1, kMaxEvalEpisodes]
  bool eval_at_start = true;          // also evaluate the untrained agent before the first step
  std::int64_t checkpoint_every = 0;  // save after every multiple of this many env steps; 0: never
  std::string checkpoint_path;        // where periodic checkpoints go
  // Whether a refused step also restores the training environment, from a copy taken before every
  // step (Trainer::kEnvRollback: copyable environment types only). The copy costs what copying the
  // environment costs, every step; turn it off for an environment that is expensive to copy,
  // and a refused step then leaves it advanced (the rest of the trainer is still unchanged).
  bool rollback_environment = true;

  static constexpr std::int64_t kMaxEvalEpisodes = 1'000'000;
};

// What the loop reports after each evaluation (one row of a learning curve). The loss columns are
// means over the updates since the previous report (NaN when there were none, e.g. in warm-up, or
// when the agent's statistics lack the field: alpha and entropy for Td3; the actor loss is a mean
// over the window's policy updates for an agent whose statistics have actor_updated); the rates
// are over the same window.
struct TrainingReport {
  std::int64_t env_step = 0;
  std::int64_t updates = 0;  // total
  double wall_seconds = 0;   // total training time, across resumes
  double eval_return_mean = 0;
  double eval_return_std = 0;
  double critic_loss = 0, actor_loss = 0, alpha = 0, entropy = 0, q_mean = 0;
  double env_steps_per_s = 0;
  double updates_per_s = 0;
};

// One finished training episode.
struct EpisodeReport {
  std::int64_t env_step = 0;  // total env steps when it ended
  std::int64_t episode = 0;   // 1 for the first
  double episode_return = 0;
  int length = 0;
  bool terminated = false;  // else truncated by the time limit
};

// Sums over the updates of the current logging window (saved with checkpoints, so that a resumed
// run reports the same means).
struct TrainerWindowSums {
  std::int64_t count = 0;
  double critic_loss = 0, actor_loss = 0, alpha = 0, entropy = 0, q_mean = 0;
  // Updates that were policy updates, for agents whose statistics have actor_updated (saved only
  // for them, so Sac trainer checkpoints keep their layout).
  std::int64_t actor_count = 0;
};

// The training loop's own state (section "trainer.state" of a Trainer checkpoint); the agent, the
// environment and the replay buffer have their own sections.
struct TrainerLoopState {
  std::int64_t env_steps = 0, episodes = 0;
  double accumulator = 0;  // replay-ratio accumulator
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

// Callbacks the loop calls; empty ones are skipped.
struct TrainerCallbacks {
  std::function<void(const TrainingReport&)> on_report;
  std::function<void(const EpisodeReport&)> on_episode;
  std::function<void(const std::string& path)> on_checkpoint;
  // Polled at every step of an evaluation episode; when it returns true the evaluation stops with
  // TrainingInterrupted (e.g. a SIGINT flag, so that a long evaluation does not delay it).
  std::function<bool()> stop_requested;
};

// An evaluation that stop_requested ended throws TrainingInterrupted (rl/evaluate.hpp). The step
// that led to it is committed and its report is not: the trainer evaluates that step again before
// the next one (see step()), so a checkpoint saved now resumes into the same run.

// Seeds of the loop's engines, derived from the agent's seed with SplitMix64 so that the streams
// are unrelated: 1 = trainer (warm-up actions, replay sampling), 2 = training resets, 3 =
// evaluation resets.
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + stream * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// The replay-ratio accumulator, exact. The ratio r in [0, SacConfig::kMaxReplayRatio] is used as
// its whole part q plus its fraction rounded to a multiple of 2^-52 (r' = q + f); the accumulator
// stays a multiple of 2^-52 in [0, 1), so every sum below is exact and the accumulator can never
// freeze (a growing double accumulator stops changing at 2^53). Returns the number of updates of
// one env step, q or q + 1, and advances `accumulator`; after n steps from 0, exactly
// floor(n * r') updates have run. Throws std::invalid_argument for a ratio out of range.
inline std::int64_t replay_updates_for_step(double ratio, double& accumulator) {
  require(std::isfinite(ratio) && ratio >= 0 && ratio <= SacConfig::kMaxReplayRatio,
          "replay_updates_for_step", "replay ratio out of [0, kMaxReplayRatio]");
  const double whole = std::floor(ratio);
  const double fraction = std::ldexp(std::nearbyint(std::ldexp(ratio - whole, 52)), -52);
  // A value outside the grid (only from a hand-made checkpoint) is put back on it.
  double acc = std::ldexp(std::nearbyint(std::ldexp(accumulator, 52)), -52) + fraction;
  std::int64_t updates = static_cast<std::int64_t>(whole);
  while (acc >= 1.0) {  // at most twice: acc < 2
    acc -= 1.0;
    ++updates;
  }
  accumulator = acc;
  return updates;
}

namespace detail {
// Trainer's second parameter: a floating-point type S names Sac<S> (Trainer<Env, float> as before
// the loop was generic), anything else is the agent type.
template <typename T, bool = std::is_floating_point_v<T>>
struct trainer_agent_type {
  using type = T;
};
template <typename T>
struct trainer_agent_type<T, true> {
  using type = Sac<T>;
};

template <typename T, typename = void>
struct has_alpha_stat : std::false_type {};
template <typename T>
struct has_alpha_stat<T, std::void_t<decltype(std::declval<const T&>().alpha)>> : std::true_type {};
template <typename T, typename = void>
struct has_entropy_stat : std::false_type {};
template <typename T>
struct has_entropy_stat<T, std::void_t<decltype(std::declval<const T&>().entropy)>>
    : std::true_type {};
template <typename T, typename = void>
struct has_q_mean_stat : std::false_type {};
template <typename T>
struct has_q_mean_stat<T, std::void_t<decltype(std::declval<const T&>().q_mean)>> : std::true_type {
};
template <typename T, typename = void>
struct has_actor_updated_stat : std::false_type {};
template <typename T>
struct has_actor_updated_stat<T, std::void_t<decltype(std::declval<const T&>().actor_updated)>>
    : std::true_type {};
template <typename T, typename = void>
struct has_alpha_getter : std::false_type {};
template <typename T>
struct has_alpha_getter<T, std::void_t<decltype(std::declval<const T&>().alpha())>>
    : std::true_type {};
}  // namespace detail

// Trains an agent (the concept of trainer_agent.hpp: Sac, Td3) on one environment.
// Trainer<Env, Agent> trains an Agent: Trainer<Env> a Sac<float>, Trainer<Env, Td3<float>> a
// Td3<float>, Trainer<Env, SimbaV2Sac<double>> a SimbaV2Sac<double>. A floating-point type names
// Sac of it (Trainer<Env, double> is Trainer<Env, Sac<double>>), as before the loop was generic.
// Each env step:
//   1. the agent's RSNorm statistics take the observation it acts from (observe), during
//      warm-up too;
//   2. the action is uniform on [-1, 1]^A for the first warmup_steps steps (trainer engine; a draw
//      is held for warmup_action_repeat steps), then a sample of the policy (agent engine);
//   3. the transition (raw observations, both flags) goes into the replay buffer; updates use only
//      `terminated`, so a time-limit truncation never stops bootstrapping; after either flag the
//      env is reset (reset engine) and the next step acts from the new episode's observation;
//   4. after warm-up, the accumulator gains replay_ratio and one update runs per whole unit in it
//      (exactly, see replay_updates_for_step), each on a batch sampled uniformly with replacement
//      (trainer engine) into a preallocated batch;
//   5. every eval_every steps, eval_episodes episodes with deterministic actions run on the
//      separate evaluation env, reset from an engine re-seeded identically for every evaluation
//      (so each evaluation sees the same start states); evaluation changes neither the RSNorm
//      statistics nor any engine of training; then on_report is called;
//   6. every checkpoint_every steps, save_checkpoint(checkpoint_path).
// An agent with observe_reward(reward, done) (SimbaV2Sac's reward scaler) is given the step's
// reward and terminated || truncated after step 4, before step 5 (trainer_agent.hpp).
// Steps 1-3 are all-or-nothing (see step()). The agent must outlive the trainer; it is not owned.
// Neither copyable nor movable.
template <typename Env, typename AgentOrScalar = Sac<float>>
class Trainer {
  static_assert(envs::check_environment<Env>(),
                "Trainer needs a type of the environment concept (rl/envs/environment.hpp)");

 public:
  using Agent = typename detail::trainer_agent_type<AgentOrScalar>::type;
  static_assert(detail::has_trainer_traits<Agent>::value,
                "Trainer needs an agent type with a TrainerAgentTraits specialisation "
                "(trainer_agent.hpp; for Td3 include simba/rl/td3_checkpoint.hpp)");
  static_assert(is_trainer_agent_v<Agent>,
                "Trainer needs an agent type of the concept described in trainer_agent.hpp");
  using Traits = TrainerAgentTraits<Agent>;
  using Scalar = typename Traits::Scalar;

  Trainer(Agent& agent, Env train_env, Env eval_env, TrainerConfig config = {},
          TrainerCallbacks callbacks = {})
      : agent_(agent),
        train_env_(std::move(train_env)),
        eval_env_(std::move(eval_env)),
        config_(std::move(config)),
        callbacks_(std::move(callbacks)),
        buffer_(agent.config().buffer_capacity, agent.observation_dim(), agent.action_dim()) {
    loop_.rng = Rng(derive_seed(agent.config().seed, 1));
    loop_.env_rng = Rng(derive_seed(agent.config().seed, 2));
    loop_.action = Eigen::VectorXd::Zero(agent.action_dim());
    check_env(train_env_, "training");
    check_env(eval_env_, "evaluation");
    require(config_.eval_every >= 0 && config_.checkpoint_every >= 0, "Trainer",
            "eval_every and checkpoint_every must be >= 0");
    require(config_.eval_episodes > 0 && config_.eval_episodes <= TrainerConfig::kMaxEvalEpisodes,
            "Trainer",
            "eval_episodes must be in [1, " + std::to_string(TrainerConfig::kMaxEvalEpisodes) +
                "], got " + std::to_string(config_.eval_episodes));
    require(config_.checkpoint_every == 0 || !config_.checkpoint_path.empty(), "Trainer",
            "checkpoint_every needs a checkpoint_path");
    require(config_.checkpoint_every == 0 || has_env_checkpoint_v<Env>, "Trainer",
            "checkpoints need an EnvCheckpoint specialisation for the environment type");
    train_env_.reset(loop_.env_rng, loop_.obs);
    check_reset(loop_.obs, "first");
    next_obs_.resize(loop_.obs.size());
    reset_obs_.resize(loop_.obs.size());
    if constexpr (kEnvRollback) {
      if (config_.rollback_environment) env_backup_.emplace(train_env_);
    }
    session_start_ = Clock::now();
    start_rate_window();
  }
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  // Runs env steps until env_steps() == total_env_steps (a total, so a resumed run given the same
  // number continues to the same end). Does nothing if already there.
  void train(std::int64_t total_env_steps) {
    while (loop_.env_steps < total_env_steps) step();
  }

  // One env step with everything that follows it (updates, evaluation, checkpoint).
  //
  // The transition is all-or-nothing: if acting, the environment's step or the transition's check
  // throws (e.g. std::domain_error for a reward or observation that is not finite in Scalar), the
  // trainer is exactly as before the call: the RSNorm statistics, the trainer's, the agent's and
  // the reset engines, the held action, the buffer, the counters, the episode and the training
  // environment (restored from a copy taken before the step; see kEnvRollback). The updates that
  // follow a committed transition work on validated data (Sac::update has the strong guarantee).
  //
  // An evaluation that is due and was not made (interrupted, see TrainingInterrupted; or a run
  // resumed from a checkpoint saved in between) is made first.
  void step() {
    if (loop_.env_steps == 0 && config_.eval_at_start && config_.eval_every > 0 && !loop_.started)
      report();
    if (report_pending()) report();
    loop_.started = true;
    const bool warm = loop_.env_steps < agent_.config().warmup_steps;
    transition(warm);
    if (!warm) {
      const std::int64_t n =
          replay_updates_for_step(agent_.config().replay_ratio, loop_.accumulator);
      for (std::int64_t i = 0; i < n; ++i) update_once(i, n);
    }
    if constexpr (has_observe_reward_v<Agent>) agent_.observe_reward(last_reward_, last_done_);
    if (config_.eval_every > 0 && loop_.env_steps % config_.eval_every == 0) report();
    if constexpr (has_env_checkpoint_v<Env>) {
      if (config_.checkpoint_every > 0 && loop_.env_steps % config_.checkpoint_every == 0)
        save_checkpoint(config_.checkpoint_path);
    }
  }

  // Whether a refused step can also restore the training environment: true for copy-constructible
  // and copy-assignable environment types (the trainer assigns a copy before each step; for the
  // toy tasks and AnyEnv that copies a few vectors and allocates nothing), and done unless
  // TrainerConfig::rollback_environment is false. Otherwise a refused step leaves the environment
  // advanced while the rest of the trainer is unchanged.
  static constexpr bool kEnvRollback =
      std::is_copy_constructible_v<Env> && std::is_copy_assignable_v<Env>;

  // Whether the evaluation of the current step is due and has not been made (see step()).
  bool report_pending() const {
    return config_.eval_every > 0 && loop_.env_steps > 0 &&
           loop_.env_steps % config_.eval_every == 0 &&
           !(loop_.has_report && loop_.last_report.env_step == loop_.env_steps);
  }

  // Runs eval_episodes deterministic episodes on the evaluation env. Changes nothing the training
  // depends on. Throws TrainingInterrupted when callbacks().stop_requested says so.
  EvalResult evaluate() {
    Rng rng(derive_seed(agent_.config().seed, 3));
    const auto act = [&](const Eigen::VectorXd& obs) { return agent_.act(obs, true); };
    const auto stop = [&] { return callbacks_.stop_requested && callbacks_.stop_requested(); };
    try {
      return evaluate_policy<Scalar>(eval_env_, act, config_.eval_episodes, rng, stop);
    } catch (const TrainingInterrupted& e) {
      throw TrainingInterrupted(std::string(e.what()) + ", at env step " +
                                std::to_string(loop_.env_steps));
    } catch (const std::domain_error& e) {
      throw std::domain_error(std::string(e.what()) + ", in the evaluation of env step " +
                              std::to_string(loop_.env_steps) +
                              " (that training step is committed; its evaluation is not)");
    }
  }

  // Evaluates, builds the report of the window since the previous one, calls on_report and starts
  // a new window. The state is checked first (check_state()): a run whose state is no longer
  // representable stops here with UnsavableStateError, before a report or checkpoint of it.
  TrainingReport report() {
    check_state();
    TrainingReport rep = preview_report();
    loop_.last_report = rep;
    loop_.has_report = true;
    loop_.window = TrainerWindowSums{};
    start_rate_window();
    if (callbacks_.on_report) callbacks_.on_report(rep);
    return rep;
  }

  // The report() an evaluation now would give, without making it one: the window goes on, nothing
  // is stored and on_report is not called. For a last evaluation at the end of a run that is not on
  // the eval_every grid: a checkpoint saved after it, resumed to a later end, logs the same windows
  // as one run to that end.
  TrainingReport preview_report() {
    const EvalResult eval = evaluate();
    const auto now = Clock::now();
    const double window_s = seconds(window_start_, now);
    TrainingReport rep;
    rep.env_step = loop_.env_steps;
    rep.updates = agent_.updates();
    rep.wall_seconds = wall_seconds();
    rep.eval_return_mean = eval.mean;
    rep.eval_return_std = eval.std;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double n = static_cast<double>(loop_.window.count);
    rep.critic_loss = loop_.window.count ? loop_.window.critic_loss / n : nan;
    rep.actor_loss = loop_.window.count ? loop_.window.actor_loss / n : nan;
    if constexpr (kActorCount)
      rep.actor_loss = loop_.window.actor_count
                           ? loop_.window.actor_loss / static_cast<double>(loop_.window.actor_count)
                           : nan;
    if constexpr (detail::has_alpha_stat<Stats>::value) {
      if (loop_.window.count) rep.alpha = loop_.window.alpha / n;
    } else {
      rep.alpha = nan;
    }
    if (!loop_.window.count) {
      if constexpr (detail::has_alpha_getter<Agent>::value)
        rep.alpha = agent_.alpha();
      else
        rep.alpha = nan;
    }
    rep.entropy = loop_.window.count && detail::has_entropy_stat<Stats>::value
                      ? loop_.window.entropy / n
                      : nan;
    rep.q_mean =
        loop_.window.count && detail::has_q_mean_stat<Stats>::value ? loop_.window.q_mean / n : nan;
    rep.env_steps_per_s =
        window_s > 0 ? static_cast<double>(loop_.env_steps - rate_start_steps_) / window_s : 0;
    rep.updates_per_s =
        window_s > 0 ? static_cast<double>(agent_.updates() - rate_start_updates_) / window_s : 0;
    return rep;
  }

  // Checks that the agent and the loop state (not the environment and the replay buffer, which
  // step() validates as they come in) would pass load_checkpoint: UnsavableStateError naming the
  // state and the env step otherwise (e.g. an optimiser's second moment or the logged critic loss
  // overflowed to inf after too large a learning rate). Changes nothing.
  void check_state() const {
    CheckpointWriter w;
    Traits::write(w, agent_);
    TrainerLoopState loop = loop_state();
    CheckpointOutArchive out(w);
    describe(out, loop, state_shape());
    require_loadable(w, state_description(), [&](const CheckpointReader& r) {
      (void)Traits::read(r, agent_);
      TrainerLoopState staged;
      CheckpointInArchive in(r);
      describe(in, staged, state_shape());
      in.finish();
    });
  }

  // --- Checkpoints. A trainer checkpoint holds the agent (TrainerAgentTraits<Agent>::write:
  // sections "sac.*" for Sac, "td3.*" for Td3) and the loop: step and episode counters, the
  // replay-ratio accumulator, the trainer's and the reset engines, the current observation and
  // episode, the logging window, the training env's state and the replay buffer (contents,
  // position, size). Saving is atomic (CheckpointWriter::save).
  // A state that load_checkpoint would refuse is not written (UnsavableStateError; `path` keeps
  // what it held).
  void save_checkpoint(const std::string& path) const {
    CheckpointWriter w;
    write(w);
    require_loadable(w, state_description(), [&](const CheckpointReader& r) { verify(r); });
    w.save(path);
    if (callbacks_.on_checkpoint) callbacks_.on_checkpoint(path);
  }

  // The same image written at `out`'s current position (CheckpointError kIo if the stream fails;
  // UnsavableStateError, with nothing written, as above).
  void save_checkpoint(std::ostream& out) const {
    CheckpointWriter w;
    write(w);
    require_loadable(w, state_description(), [&](const CheckpointReader& r) { verify(r); });
    w.write(out);
  }

  // Appends the sections of save_checkpoint to a writer (to add sections of one's own).
  void write(CheckpointWriter& w) const {
    static_assert(has_env_checkpoint_v<Env>,
                  "checkpoints need an EnvCheckpoint specialisation for the environment type");
    Traits::write(w, agent_);
    TrainerLoopState loop = loop_state();
    CheckpointOutArchive out(w);
    describe(out, loop, state_shape());
    w.begin_section("trainer.env");
    EnvCheckpoint<Env>::write(w, train_env_);
    write_replay_buffer(w, "trainer.replay", buffer_);
  }

  // Restores what save_checkpoint wrote into this trainer and its agent, which must have the same
  // configuration. Everything is read and validated first: on CheckpointError (unreadable,
  // truncated or corrupt file, another configuration, another environment, another algorithm's
  // agent) the trainer, its agent and its environments are unchanged.
  void load_checkpoint(const std::string& path) {
    const CheckpointReader reader(path);
    load(reader);
  }

  // Loads one image from `in`'s current position and leaves `in` just after it.
  void load_checkpoint(std::istream& in) { load(CheckpointReader::from_stream(in)); }

  // Restores from a verified checkpoint (a file, stream or memory buffer) with the same guarantee.
  void load(const CheckpointReader& reader) {
    Staged staged = stage(reader);
    Traits::apply(agent_, staged.agent);
    EnvCheckpoint<Env>::apply(train_env_, staged.env);
    apply_replay_buffer(buffer_, staged.replay);
    set_loop_state(std::move(staged.loop));
    session_start_ = Clock::now();
    start_rate_window();
  }

  // Everything load() checks, without loading: throws what load() would throw, changes nothing.
  void verify(const CheckpointReader& reader) const { (void)stage(reader); }

  // --- State.
  // The loop's own state as saved in checkpoints.
  TrainerLoopState loop_state() const {
    TrainerLoopState s = loop_;
    s.wall_seconds = wall_seconds();
    return s;
  }
  TrainerStateShape state_shape() const {
    return {agent_.observation_dim(), agent_.action_dim(), train_env_.max_episode_steps(),
            kActorCount};
  }
  Agent& agent() { return agent_; }
  const Agent& agent() const { return agent_; }
  const TrainerConfig& config() const { return config_; }
  TrainerCallbacks& callbacks() { return callbacks_; }
  std::int64_t env_steps() const { return loop_.env_steps; }
  std::int64_t episodes() const { return loop_.episodes; }
  std::int64_t updates() const { return agent_.updates(); }
  double replay_accumulator() const { return loop_.accumulator; }
  const Eigen::VectorXd& observation() const { return loop_.obs; }
  Env& train_env() { return train_env_; }
  Env& eval_env() { return eval_env_; }
  ReplayBuffer<Scalar>& buffer() { return buffer_; }
  const ReplayBuffer<Scalar>& buffer() const { return buffer_; }
  Rng& rng() { return loop_.rng; }
  Rng& env_rng() { return loop_.env_rng; }
  bool has_report() const { return loop_.has_report; }
  const TrainingReport& last_report() const { return loop_.last_report; }
  // Training time so far, including the sessions before a resume.
  double wall_seconds() const { return loop_.wall_seconds + seconds(session_start_, Clock::now()); }

 private:
  using Clock = std::chrono::steady_clock;
  using Stats = std::decay_t<decltype(std::declval<Agent&>().update(
      std::declval<const typename ReplayBuffer<Scalar>::Batch&>()))>;
  static constexpr bool kActorCount = detail::has_actor_updated_stat<Stats>::value;

  // What load() reads and validates before assigning any of it.
  struct Staged {
    typename Traits::CheckpointState agent;
    TrainerLoopState loop;
    typename EnvCheckpoint<Env>::State env;
    ReplayBufferState<Scalar> replay;
  };

  Staged stage(const CheckpointReader& reader) const {
    static_assert(has_env_checkpoint_v<Env>,
                  "checkpoints need an EnvCheckpoint specialisation for the environment type");
    check_agent_kind(reader);
    typename Traits::CheckpointState agent_state = Traits::read(reader, agent_);
    TrainerLoopState loop;
    {
      CheckpointInArchive in(reader);
      describe(in, loop, state_shape());
      in.finish();
    }
    SectionReader env_section = reader.section("trainer.env");
    auto env_state = EnvCheckpoint<Env>::read(env_section, train_env_);
    env_section.expect_end();
    auto replay = read_replay_buffer(reader, "trainer.replay", buffer_);
    return Staged{std::move(agent_state), std::move(loop), std::move(env_state), std::move(replay)};
  }

  std::string state_description() const {
    return std::string(Traits::kName) + " trainer's state at env step " +
           std::to_string(loop_.env_steps);
  }

  // A checkpoint without this agent's configuration section but with another's was saved by a
  // trainer of another algorithm: refused with a message naming both (CheckpointError kLayout).
  void check_agent_kind(const CheckpointReader& reader) const {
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

  // The rates of a report are measured from here: the previous report or this session's start.
  void start_rate_window() {
    window_start_ = Clock::now();
    rate_start_steps_ = loop_.env_steps;
    rate_start_updates_ = agent_.updates();
  }

  static double seconds(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  }

  // Assigns a state describe() accepted for state_shape(); does not throw.
  void set_loop_state(TrainerLoopState&& loop) { loop_ = std::move(loop); }

  void check_env(const Env& env, const char* which) const {
    require(env.observation_dim() == agent_.observation_dim() &&
                env.action_dim() == agent_.action_dim(),
            "Trainer",
            std::string("the ") + which +
                " environment's observation/action dimensions differ from the agent's");
  }

  // Steps 1-3 of the class comment, all-or-nothing (see step()).
  void transition(bool warm) {
    save_for_rollback();
    bool committed = false;
    try {
      agent_.observe(loop_.obs);
      if (warm) {
        // Between multiples of warmup_action_repeat, loop_.action still holds the last draw.
        if (loop_.env_steps % agent_.config().warmup_action_repeat == 0)
          for (Index i = 0; i < loop_.action.size(); ++i)
            loop_.action[i] = uniform(loop_.rng, -1.0, 1.0);
      } else {
        loop_.action = agent_.act(loop_.obs, false);
      }
      const envs::StepResult r = train_env_.step(loop_.action, next_obs_);
      check_transition(r, next_obs_);
      const bool ends = r.terminated || r.truncated;
      if constexpr (has_check_reward_v<Agent>) agent_.check_reward(r.reward, ends ? 1.0 : 0.0);
      const double reward = r.reward;
      const bool terminated = r.terminated, truncated = r.truncated;
      // The next episode's first observation is checked before the commit too.
      if (ends) {
        train_env_.reset(loop_.env_rng, reset_obs_);
        check_reset(reset_obs_, "next");
      }
      // Commit: nothing below can fail on the checked values.
      buffer_.add(loop_.obs, loop_.action, reward, next_obs_, terminated, truncated);
      committed = true;
      last_reward_ = reward;
      last_done_ = ends ? 1.0 : 0.0;
      loop_.episode_return += reward;
      ++loop_.episode_length;
      ++loop_.env_steps;
      if (ends) {
        ++loop_.episodes;
        const EpisodeReport done{loop_.env_steps, loop_.episodes, loop_.episode_return,
                                 loop_.episode_length, terminated};
        loop_.episode_return = 0;
        loop_.episode_length = 0;
        loop_.obs = reset_obs_;
        if (callbacks_.on_episode) callbacks_.on_episode(done);
      } else {
        loop_.obs = next_obs_;
      }
    } catch (...) {
      if (!committed) rollback();
      throw;
    }
  }

  // The reward and next observation must be finite in Scalar (what the buffer stores).
  void check_transition(const envs::StepResult& r, const Eigen::VectorXd& observation) const {
    const auto refuse = [&](const std::string& what) {
      throw std::domain_error("Trainer::step: the training environment returned " + what +
                              " at env step " + std::to_string(loop_.env_steps + 1) +
                              "; the trainer, its agent and (if kEnvRollback) the environment "
                              "are unchanged");
    };
    if (!std::isfinite(static_cast<Scalar>(r.reward)))
      refuse("a reward that is not finite in the agent's scalar (" + std::to_string(r.reward) +
             ")");
    if (observation.size() != agent_.observation_dim())
      refuse("an observation of " + std::to_string(observation.size()) + " values, expected " +
             std::to_string(agent_.observation_dim()));
    for (Index i = 0; i < observation.size(); ++i)
      if (!std::isfinite(static_cast<Scalar>(observation[i])))
        refuse("an observation whose entry " + std::to_string(i) +
               " is not finite in the agent's scalar (" + std::to_string(observation[i]) + ")");
  }

  // The first observation of the training environment's next episode must be finite in Scalar:
  // refused here, naming the reset, rather than by the agent's RSNorm at the next step.
  void check_reset(const Eigen::VectorXd& obs, const char* which) const {
    const bool first = std::string(which) == "first";
    const auto refuse = [&](const std::string& what) {
      throw std::domain_error(
          first ? "Trainer: the training environment's first reset() returned " + what
                : "Trainer::step: the training environment's reset() after env step " +
                      std::to_string(loop_.env_steps + 1) + " returned " + what +
                      "; the trainer, its agent and (if kEnvRollback) the environment are "
                      "unchanged");
    };
    if (obs.size() != agent_.observation_dim())
      refuse("an observation of " + std::to_string(obs.size()) + " values, expected " +
             std::to_string(agent_.observation_dim()));
    for (Index i = 0; i < obs.size(); ++i)
      if (!std::isfinite(static_cast<Scalar>(obs[i])))
        refuse("an observation whose entry " + std::to_string(i) +
               " is not finite in the agent's scalar (" + std::to_string(obs[i]) + ")");
  }

  // Everything transition() may change before its commit point. The copies reuse their storage
  // after the first step.
  void save_for_rollback() {
    const auto& norm = agent_.rsnorm();
    backup_mean_ = norm.mean();
    backup_var_ = norm.var();
    backup_count_ = norm.count();
    backup_agent_rng_ = agent_.rng();
    backup_rng_ = loop_.rng;
    backup_env_rng_ = loop_.env_rng;
    backup_action_ = loop_.action;
    if constexpr (kEnvRollback) {
      if (env_backup_) *env_backup_ = train_env_;
    }
  }

  void rollback() {
    agent_.rsnorm().set_statistics(backup_mean_, backup_var_, backup_count_);
    agent_.rng() = backup_agent_rng_;
    loop_.rng = backup_rng_;
    loop_.env_rng = backup_env_rng_;
    loop_.action = backup_action_;
    if constexpr (kEnvRollback) {
      if (env_backup_) train_env_ = *env_backup_;
    }
  }

  // An update's error says that the env step before it is committed (the agent's message says
  // what of the update was).
  void update_once(std::int64_t k, std::int64_t n) {
    buffer_.sample(agent_.config().batch_size, loop_.rng, batch_);
    const auto context = [&] {
      return "Trainer::step: env step " + std::to_string(loop_.env_steps) +
             " is committed; its update " + std::to_string(k + 1) + " of " + std::to_string(n) +
             " failed: ";
    };
    Stats s;
    try {
      s = agent_.update(batch_);
    } catch (const std::domain_error& e) {
      throw std::domain_error(context() + e.what());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(context() + e.what());
    }
    ++loop_.window.count;
    loop_.window.critic_loss += s.critic_loss;
    if constexpr (kActorCount) {
      if (s.actor_updated) {
        loop_.window.actor_loss += s.actor_loss;
        ++loop_.window.actor_count;
      }
    } else {
      loop_.window.actor_loss += s.actor_loss;
    }
    if constexpr (detail::has_alpha_stat<Stats>::value) loop_.window.alpha += s.alpha;
    if constexpr (detail::has_entropy_stat<Stats>::value) loop_.window.entropy += s.entropy;
    if constexpr (detail::has_q_mean_stat<Stats>::value) loop_.window.q_mean += s.q_mean;
  }

  Agent& agent_;
  Env train_env_, eval_env_;
  std::optional<Env> env_backup_;  // set when kEnvRollback and config().rollback_environment
  Eigen::VectorXd backup_mean_, backup_var_, backup_action_;
  double backup_count_ = 0;
  // The committed transition's reward and done, for observe_reward (has_observe_reward_v).
  double last_reward_ = 0, last_done_ = 0;
  Rng backup_agent_rng_, backup_rng_, backup_env_rng_;
  // The environment writes the step's observation and the next episode's first into these; they
  // become loop_.obs only at the commit. Sized once, at the first reset.
  Eigen::VectorXd next_obs_, reset_obs_;
  TrainerConfig config_;
  TrainerCallbacks callbacks_;
  // The loop's state, held as checkpoints hold it, so that saving and loading copy it whole
  // (loop_.wall_seconds counts the sessions before this one; wall_seconds() adds this one's).
  TrainerLoopState loop_;
  ReplayBuffer<Scalar> buffer_;
  typename ReplayBuffer<Scalar>::Batch batch_;
  Clock::time_point session_start_, window_start_;
  std::int64_t rate_start_steps_ = 0, rate_start_updates_ = 0;
};

}  // namespace simba
