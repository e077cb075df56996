// The off-policy training loop: warm-up, RSNorm updates, the replay-ratio schedule, uniform replay,
// periodic evaluation on a separate environment, logging callbacks, checkpoints and resume, for any
// agent of the concept in trainer_agent.hpp (Sac, Td3, SimbaV2Sac). Its parts are headers of their
// own, for a loop of your own: replay_ratio.hpp (which steps are warm-up, how many updates each
// step is owed), evaluate.hpp (evaluate_policy), training_log.hpp (the report windows),
// env_checks.hpp (what the environment returns), step_rollback.hpp (what a refused step restores)
// and trainer_checkpoint.hpp (the checkpoint sections); trainer_config.hpp has its settings, hooks
// and seed streams.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <istream>
#include <limits>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "simba/core/checkpoint.hpp"
#include "simba/core/error.hpp"
#include "simba/core/loadable_image.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/env_checks.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"
#include "simba/rl/evaluate.hpp"
#include "simba/rl/replay_buffer.hpp"
#include "simba/rl/replay_ratio.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/step_rollback.hpp"
#include "simba/rl/trainer_agent.hpp"
#include "simba/rl/trainer_checkpoint.hpp"
#include "simba/rl/trainer_config.hpp"
#include "simba/rl/training_log.hpp"

namespace simba {

static_assert(ReplayRatio::kMaxRatio == SacConfig::kMaxReplayRatio,
              "the schedule accepts every ratio an agent's config does");

// Trains an agent (the concept of trainer_agent.hpp: Sac, Td3, SimbaV2Sac) on one environment:
// Trainer<Env> trains a Sac<float>, Trainer<Env, Td3<float>> a Td3<float>. The second parameter is
// always the agent type; a floating-point type there does not compile (write
// Trainer<Env, Sac<double>>, not Trainer<Env, double>).
// Each env step:
//   1. the agent's RSNorm statistics take the observation it acts from (observe), during
//      warm-up too;
//   2. the action is uniform on [-1, 1]^A for the first warmup_steps steps (trainer engine; a draw
//      is held for warmup_action_repeat steps), then a sample of the policy (agent engine);
//   3. the transition (raw observations, both flags) goes into the replay buffer; updates use only
//      `terminated`, so a time-limit truncation never stops bootstrapping; after either flag the
//      env is reset (reset engine) and the next step acts from the new episode's observation;
//   4. the updates the step is owed run (ReplayRatio of replay_ratio and warmup_steps: none in
//      warm-up, then floor(r) or floor(r) + 1 so that the long-run average is exact), each on a
//      batch sampled uniformly with replacement (trainer engine) into a preallocated batch;
//   5. every eval_every steps, eval_episodes episodes with deterministic actions run on the
//      separate evaluation env, reset from an engine re-seeded identically for every evaluation
//      (so each evaluation sees the same start states); evaluation changes neither the RSNorm
//      statistics nor any engine of training; then on_report is called;
//   6. every checkpoint_every steps, save_checkpoint(checkpoint_path).
// An agent with observe_reward(reward, done) (SimbaV2Sac's reward scaler) is given the step's
// reward and terminated || truncated after step 4, before step 5 (trainer_agent.hpp).
// Steps 1-3 are all-or-nothing (see step()). The agent must outlive the trainer; it is not owned.
// Neither copyable nor movable.
template <typename Env, typename AgentType = Sac<float>>
class Trainer {
  static_assert(envs::check_environment<Env>(),
                "Trainer needs a type of the environment concept (rl/envs/environment.hpp)");
  static_assert(!std::is_floating_point_v<AgentType>,
                "Trainer<Env, Agent>: the second parameter is the agent type; for SAC in a scalar "
                "S write Trainer<Env, Sac<S>>");

 public:
  using Agent = AgentType;
  static_assert(std::is_floating_point_v<Agent> || detail::has_trainer_traits<Agent>::value,
                "Trainer needs an agent type with a TrainerAgentTraits specialisation "
                "(trainer_agent.hpp; for Td3 include simba/rl/td3_checkpoint.hpp)");
  static_assert(std::is_floating_point_v<Agent> || is_trainer_agent_v<Agent>,
                "Trainer needs an agent type of the concept described in trainer_agent.hpp");
  using Traits = TrainerAgentTraits<Agent>;
  using Scalar = typename Traits::Scalar;

  Trainer(Agent& agent, Env train_env, Env eval_env, TrainerConfig config = {},
          TrainerCallbacks callbacks = {})
      : agent_(agent),
        train_env_(std::move(train_env)),
        eval_env_(std::move(eval_env)),
        rollback_(train_env_, config.rollback_environment),
        config_(std::move(config)),
        callbacks_(std::move(callbacks)),
        buffer_(agent.config().buffer_capacity, agent.observation_dim(), agent.action_dim()) {
    loop_.rng = Rng(derive_seed(agent.config().seed, 1));
    loop_.env_rng = Rng(derive_seed(agent.config().seed, 2));
    loop_.action = Eigen::VectorXd::Zero(agent.action_dim());
    check_env(train_env_, "training");
    check_env(eval_env_, "evaluation");
    validate(config_);
    require(config_.checkpoint_every == 0 || has_env_checkpoint_v<Env>, "Trainer",
            "checkpoints need an EnvCheckpoint specialisation for the environment type");
    (void)replay_schedule();  // refuses a replay ratio or warm-up out of range
    train_env_.reset(loop_.env_rng, loop_.obs);
    check_training_reset<Scalar>(loop_.obs, agent_.observation_dim(), 0);
    next_obs_.resize(loop_.obs.size());
    reset_obs_.resize(loop_.obs.size());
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
    ReplayRatio schedule = replay_schedule();
    loop_.started = true;
    transition(schedule.next_is_warmup());
    const std::int64_t n = schedule.step();
    loop_.accumulator = schedule.accumulator();
    for (std::int64_t i = 0; i < n; ++i) update_once(i, n);
    if constexpr (has_observe_reward_v<Agent>) agent_.observe_reward(last_reward_, last_done_);
    if (config_.eval_every > 0 && loop_.env_steps % config_.eval_every == 0) report();
    if constexpr (has_env_checkpoint_v<Env>) {
      if (config_.checkpoint_every > 0 && loop_.env_steps % config_.checkpoint_every == 0)
        save_checkpoint(config_.checkpoint_path);
    }
  }

  // Whether a refused step can also restore the training environment (env_rollback_possible_v:
  // copyable environment types), done unless TrainerConfig::rollback_environment is false.
  // Otherwise a refused step leaves the environment advanced while the rest of the trainer is
  // unchanged.
  static constexpr bool kEnvRollback = env_rollback_possible_v<Env>;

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
    TrainingReport rep;
    rep.env_step = loop_.env_steps;
    rep.updates = agent_.updates();
    rep.wall_seconds = wall_seconds();
    rep.eval_return_mean = eval.mean;
    rep.eval_return_std = eval.std;
    double alpha = std::numeric_limits<double>::quiet_NaN();
    if constexpr (detail::has_alpha_getter<Agent>::value) alpha = agent_.alpha();
    loop_.window.means_into<Stats>(rep, alpha);
    rates_.rates_into(rep);
    return rep;
  }

  // Checks that the agent and the loop state (not the environment and the replay buffer, which
  // step() validates as they come in) would pass load_checkpoint: UnsavableStateError naming the
  // state and the env step otherwise (e.g. an optimiser's second moment or the logged critic loss
  // overflowed to inf after too large a learning rate). Changes nothing.
  void check_state() const {
    check_trainer_state(agent_, loop_state(), state_shape(), state_description());
  }

  // --- Checkpoints (trainer_checkpoint.hpp). A trainer checkpoint holds the agent
  // (TrainerAgentTraits<Agent>::write: sections "sac.*" for Sac, "td3.*" for Td3) and the loop:
  // step and episode counters, the replay-ratio accumulator, the trainer's and the reset engines,
  // the current observation and episode, the logging window, the training env's state and the
  // replay buffer (contents, position, size). Saving is atomic (CheckpointWriter::save).
  // A state that load_checkpoint would refuse is not written (UnsavableStateError; `path` keeps
  // what it held).
  void save_checkpoint(const std::string& path) const {
    checked_image().save(path);
    if (callbacks_.on_checkpoint) callbacks_.on_checkpoint(path);
  }

  // The same image written at `out`'s current position (CheckpointError kIo if the stream fails;
  // UnsavableStateError, with nothing written, as above).
  void save_checkpoint(std::ostream& out) const { checked_image().write(out); }

  // Appends the sections of save_checkpoint to a writer (to add sections of one's own).
  void write(CheckpointWriter& w) const {
    write_trainer_checkpoint(w, agent_, loop_state(), state_shape(), train_env_, buffer_);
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
    auto staged = read_trainer_checkpoint(reader, agent_, state_shape(), train_env_, buffer_);
    apply_trainer_checkpoint(std::move(staged), agent_, loop_, train_env_, buffer_);
    session_start_ = Clock::now();
    start_rate_window();
  }

  // Everything load() checks, without loading: throws what load() would throw, changes nothing.
  void verify(const CheckpointReader& reader) const {
    (void)read_trainer_checkpoint(reader, agent_, state_shape(), train_env_, buffer_);
  }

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
  // The replay-ratio schedule where the loop stands: the agent's replay_ratio and warmup_steps,
  // env_steps() taken, replay_accumulator().
  ReplayRatio replay_schedule() const {
    return ReplayRatio(agent_.config().replay_ratio, agent_.config().warmup_steps, loop_.env_steps,
                       loop_.accumulator);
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
  double wall_seconds() const {
    return loop_.wall_seconds +
           std::chrono::duration<double>(Clock::now() - session_start_).count();
  }

 private:
  using Clock = std::chrono::steady_clock;
  using Stats = std::decay_t<decltype(std::declval<Agent&>().update(
      std::declval<const typename ReplayBuffer<Scalar>::Batch&>()))>;
  static constexpr bool kActorCount = stats_have_actor_updated_v<Stats>;

  // The checkpoint image, verified to load (UnsavableStateError otherwise).
  CheckpointWriter checked_image() const {
    CheckpointWriter w;
    write(w);
    require_loadable(w, state_description(), [&](const CheckpointReader& r) { verify(r); });
    return w;
  }

  std::string state_description() const {
    return std::string(Traits::kName) + " trainer's state at env step " +
           std::to_string(loop_.env_steps);
  }

  // The rates of a report are measured from here: the previous report or this session's start.
  void start_rate_window() { rates_.restart(loop_.env_steps, agent_.updates()); }

  void check_env(const Env& env, const char* which) const {
    require(env.observation_dim() == agent_.observation_dim() &&
                env.action_dim() == agent_.action_dim(),
            "Trainer",
            std::string("the ") + which +
                " environment's observation/action dimensions differ from the agent's");
  }

  // Steps 1-3 of the class comment, all-or-nothing (see step()).
  void transition(bool warm) {
    rollback_.save(agent_, loop_, train_env_);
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
      check_training_step<Scalar>(next_obs_, r.reward, agent_.observation_dim(),
                                  loop_.env_steps + 1);
      const bool ends = r.terminated || r.truncated;
      if constexpr (has_check_reward_v<Agent>) agent_.check_reward(r.reward, ends ? 1.0 : 0.0);
      const double reward = r.reward;
      const bool terminated = r.terminated, truncated = r.truncated;
      // The next episode's first observation is checked before the commit too.
      if (ends) {
        train_env_.reset(loop_.env_rng, reset_obs_);
        check_training_reset<Scalar>(reset_obs_, agent_.observation_dim(), loop_.env_steps + 1);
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
      if (!committed) rollback_.restore(agent_, loop_, train_env_);
      throw;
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
    loop_.window.add(s);
  }

  Agent& agent_;
  Env train_env_, eval_env_;
  StepRollback<Env> rollback_;  // what a refused transition restores
  // The committed transition's reward and done, for observe_reward (has_observe_reward_v).
  double last_reward_ = 0, last_done_ = 0;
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
  Clock::time_point session_start_;
  RateWindow rates_;
};

}  // namespace simba
