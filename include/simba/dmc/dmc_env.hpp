// A DeepMind Control task as an environment of simba's concept (rl/envs/environment.hpp), with the
// SimBa authors' wrappers: RepeatAction(action_repeat) over a dm_control task of 1000 steps.
//
// Episode: reset(rng) runs mj_resetData, the task's initial-state draws (from `rng`, in the
// document's order) and mj_forward. One agent step applies the same action for action_repeat
// dm_control steps (control_step in physics.hpp: n_sub_steps x mj_step, then mj_step1) and returns
// the sum of their rewards, each computed from the state after its own step; the observation is
// that of the last one. The time limit is 1000 dm_control steps: max_episode_steps() =
// ceil(1000 / action_repeat) agent steps (500 with the default 2), the last one cut short at the
// limit as RepeatAction stops at a truncation. No task terminates early. env_steps() counts
// dm_control steps.
//
// A Task type provides (see the tasks in this folder):
//   static constexpr const char* kName;        // "dmc:cheetah-run"
//   static constexpr const char* kModelFile;   // "cheetah.xml"
//   static constexpr int kObservationDim, kSubSteps;
//   static std::shared_ptr<mjModel> load(const std::string& model_dir);  // usually load_model()
//   explicit Task(const mjModel*);             // resolves names, checks the model
//   void initialize_episode(const mjModel*, mjData*, Rng&);  // writes qpos/qvel (after reset)
//   double reward(const mjModel*, const mjData*) const;
//   void write_observation(const mjModel*, const mjData*, double* out) const;
//   Eigen::VectorXd episode_state() const; void set_episode_state(const Eigen::VectorXd&);
//                                              // what an episode draws beyond qpos (reacher's
//                                              // target), for checkpoints
// reset(rng, observation) and step(action, observation), the concept's forms, write into the
// caller's vector; reset(rng) and step(action) keep the observation in observation(). A step
// allocates nothing (tests/dmc/allocation_test.cpp).
// Copies are independent values (the model is shared read-only, the simulation state deep-copied).
// A wrong action size throws std::invalid_argument, a NaN or infinite action std::domain_error.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <algorithm>
#include <string>
#include <utility>

#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/dmc/model.hpp"
#include "simba/dmc/physics.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"

namespace simba::dmc {

inline constexpr int kEpisodeEnvSteps = 1000;   // dm_control's time limit in control steps
inline constexpr int kDefaultActionRepeat = 2;  // the SimBa authors' setting

struct DmcOptions {
  int action_repeat = kDefaultActionRepeat;
  std::string model_dir;  // searched first for the model file when non-empty (model.hpp)
};

inline int checked_action_repeat(const char* owner, int repeat) {
  if (repeat < 1 || repeat > kEpisodeEnvSteps)
    throw std::invalid_argument(std::string(owner) + ": action_repeat must lie in [1, " +
                                std::to_string(kEpisodeEnvSteps) + "], got " +
                                std::to_string(repeat));
  return repeat;
}

template <typename Task>
class DmcEnv : public envs::CopiesObservation<DmcEnv<Task>> {
 public:
  // The concept's reset(rng, observation) and step(action, observation) (rl/envs/environment.hpp),
  // and the one-argument forms below that return this environment's own buffer.
  using envs::CopiesObservation<DmcEnv<Task>>::reset;
  using envs::CopiesObservation<DmcEnv<Task>>::step;
  static constexpr const char* kName = Task::kName;

  explicit DmcEnv(DmcOptions options = {})
      : repeat_(checked_action_repeat(kName, options.action_repeat)),
        physics_(Task::load(options.model_dir)),
        task_(physics_.model()),
        clock_(kName, (kEpisodeEnvSteps + repeat_ - 1) / repeat_),
        observation_(Eigen::VectorXd::Zero(Task::kObservationDim)) {}

  Index observation_dim() const { return Task::kObservationDim; }
  Index action_dim() const { return physics_.model()->nu; }
  int max_episode_steps() const { return clock_.max_steps(); }
  bool can_terminate() const { return false; }
  int action_repeat() const { return repeat_; }
  // Physics steps per dm_control step.
  static constexpr int sub_steps() { return Task::kSubSteps; }
  // Agent steps and dm_control steps taken in the current (or last) episode.
  int elapsed_steps() const { return clock_.elapsed(); }
  int env_steps() const { return env_steps_; }

  const Eigen::VectorXd& reset(Rng& rng) {
    const mjModel* m = physics_.model();
    mjData* d = physics_.data();
    mj_resetData(m, d);
    task_.initialize_episode(m, d, rng);
    mj_forward(m, d);
    env_steps_ = 0;
    clock_.start();
    task_.write_observation(m, d, observation_.data());
    return observation_;
  }

  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    envs::check_action(kName, action, action_dim());
    clock_.require_running();
    const mjModel* m = physics_.model();
    mjData* d = physics_.data();
    const int n = std::min(repeat_, kEpisodeEnvSteps - env_steps_);
    double reward = 0.0;
    for (int k = 0; k < n; ++k) {
      control_step(m, d, action.data(), Task::kSubSteps);
      reward += task_.reward(m, d);
    }
    env_steps_ += n;
    task_.write_observation(m, d, observation_.data());
    const bool truncated = clock_.advance(false);
    return envs::StepResult{reward, false, truncated};
  }

  const Eigen::VectorXd& observation() const { return observation_; }
  const mjModel* model() const { return physics_.model(); }
  const mjData* data() const { return physics_.data(); }
  // For tests and tools: the simulation state, to be followed by refresh().
  mjData* mutable_data() { return physics_.data(); }
  const Task& task() const { return task_; }
  Task& mutable_task() { return task_; }
  // Recomputes the observation from the current simulation state (after mj_forward or mj_step1).
  const Eigen::VectorXd& refresh_observation() {
    task_.write_observation(physics_.model(), physics_.data(), observation_.data());
    return observation_;
  }

  // What a checkpoint holds: the simulation state that the next step depends on, the episode's
  // own draws, the clock and the observation the agent holds (so a resumed episode continues bit
  // for bit, touch sensors' lag included).
  struct State {
    double time = 0.0;
    Eigen::VectorXd qpos, qvel, act, qacc_warmstart, ctrl, observation, episode;
    int elapsed = 0;
    int env_steps = 0;
  };
  State state() const {
    const mjModel* m = physics_.model();
    const mjData* d = physics_.data();
    State s;
    s.time = d->time;
    s.qpos = Eigen::Map<const Eigen::VectorXd>(d->qpos, m->nq);
    s.qvel = Eigen::Map<const Eigen::VectorXd>(d->qvel, m->nv);
    s.act = Eigen::Map<const Eigen::VectorXd>(d->act, m->na);
    s.qacc_warmstart = Eigen::Map<const Eigen::VectorXd>(d->qacc_warmstart, m->nv);
    s.ctrl = Eigen::Map<const Eigen::VectorXd>(d->ctrl, m->nu);
    s.observation = observation_;
    s.episode = task_.episode_state();
    s.elapsed = clock_.elapsed();
    s.env_steps = env_steps_;
    return s;
  }
  // Continues the episode of `s` (sizes as state() gives them; the checkpoint hook checks them).
  void set_state(const State& s) {
    const mjModel* m = physics_.model();
    mjData* d = physics_.data();
    mj_resetData(m, d);
    d->time = s.time;
    Eigen::Map<Eigen::VectorXd>(d->qpos, m->nq) = s.qpos;
    Eigen::Map<Eigen::VectorXd>(d->qvel, m->nv) = s.qvel;
    Eigen::Map<Eigen::VectorXd>(d->act, m->na) = s.act;
    Eigen::Map<Eigen::VectorXd>(d->ctrl, m->nu) = s.ctrl;
    task_.set_episode_state(s.episode);
    mj_forward(m, d);
    // After mj_forward, which overwrites the warm start with its own solution (MuJoCo 2.2.2).
    Eigen::Map<Eigen::VectorXd>(d->qacc_warmstart, m->nv) = s.qacc_warmstart;
    observation_ = s.observation;
    clock_.start(s.elapsed);
    env_steps_ = s.env_steps;
  }

 private:
  int repeat_;
  Physics physics_;
  Task task_;
  envs::EpisodeClock clock_;
  int env_steps_ = 0;
  Eigen::VectorXd observation_;
};

// The part of a task that needs no per-episode state beyond qpos and qvel.
struct StatelessEpisode {
  Eigen::VectorXd episode_state() const { return {}; }
  void set_episode_state(const Eigen::VectorXd&) {}
};

}  // namespace simba::dmc

namespace simba {

// Checkpoint hook (rl/envs/env_checkpoint.hpp).
template <typename Task>
struct EnvCheckpoint<dmc::DmcEnv<Task>> {
  using Env = dmc::DmcEnv<Task>;
  using State = typename Env::State;
  static void write(CheckpointWriter& w, const Env& env) {
    const State s = env.state();
    detail::write_episode_clock(w, env.max_episode_steps(), s.elapsed);
    w.write_i64(env.action_repeat());
    w.write_i64(s.env_steps);
    w.write_f64(s.time);
    for (const Eigen::VectorXd* v :
         {&s.qpos, &s.qvel, &s.act, &s.qacc_warmstart, &s.ctrl, &s.observation, &s.episode})
      detail::write_vector(w, *v);
  }
  static State read(SectionReader& r, const Env& env) {
    const State now = env.state();
    State s;
    s.elapsed = detail::read_episode_clock(r, env.max_episode_steps());
    const std::int64_t repeat = r.read_i64();
    if (repeat != env.action_repeat())
      r.fail("the file's environment repeats each action " + std::to_string(repeat) +
             " times, this one " + std::to_string(env.action_repeat()));
    const std::int64_t env_steps = r.read_i64();
    if (env_steps != static_cast<std::int64_t>(s.elapsed) * repeat)
      r.fail("dm_control steps " + std::to_string(env_steps) + " do not match " +
             std::to_string(s.elapsed) + " agent steps");
    s.env_steps = static_cast<int>(env_steps);
    s.time = detail::read_finite(r, "time");
    s.qpos = detail::read_vector(r, now.qpos.size(), "qpos");
    s.qvel = detail::read_vector(r, now.qvel.size(), "qvel");
    s.act = detail::read_vector(r, now.act.size(), "act");
    s.qacc_warmstart = detail::read_vector(r, now.qacc_warmstart.size(), "qacc_warmstart");
    s.ctrl = detail::read_vector(r, now.ctrl.size(), "ctrl");
    s.observation = detail::read_vector(r, now.observation.size(), "observation");
    s.episode = detail::read_vector(r, now.episode.size(), "episode state");
    return s;
  }
  static void apply(Env& env, const State& s) { env.set_state(s); }
};

}  // namespace simba
