// The toy tasks by name, behind one type-erased environment type, and a training preset for each.
//
//   AnyEnv env = make_env("pendulum");          // std::invalid_argument for an unknown name
//   EnvPreset p = env_preset("pendulum");      // network sizes, steps, warm-up, discount, ...
//
// Names: pendulum, mountaincar, lqr64, lqr256, pendulum16, reacher16 (env_names()).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/envs/env_checkpoint.hpp"
#include "simba/rl/envs/environment.hpp"
#include "simba/rl/envs/lqr_distractor.hpp"
#include "simba/rl/envs/mountain_car_continuous.hpp"
#include "simba/rl/envs/multi_pendulum.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/envs/reacher_n.hpp"
#include "simba/rl/sac_config.hpp"

namespace simba {

// Any environment of the concept in envs/environment.hpp behind one type chosen at run time, with
// a name. Satisfies the same concept; one virtual call per step. Movable, not copyable. When the
// wrapped type has an EnvCheckpoint specialisation, so does AnyEnv (checkpointable() tells).
class AnyEnv {
 public:
  template <typename Env, typename = std::enable_if_t<envs::is_environment_v<Env> &&
                                                      !std::is_same_v<std::decay_t<Env>, AnyEnv>>>
  AnyEnv(std::string name, Env env)
      : name_(std::move(name)), model_(std::make_unique<Model<Env>>(std::move(env))) {}

  const std::string& name() const { return name_; }
  Index observation_dim() const { return model_->observation_dim(); }
  Index action_dim() const { return model_->action_dim(); }
  int max_episode_steps() const { return model_->max_episode_steps(); }
  const Eigen::VectorXd& reset(Rng& rng) { return model_->reset(rng); }
  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) {
    return model_->step(action);
  }

  // The wrapped environment if it is an Env, else nullptr.
  template <typename Env>
  Env* get() {
    auto* m = dynamic_cast<Model<Env>*>(model_.get());
    return m == nullptr ? nullptr : &m->env;
  }
  template <typename Env>
  const Env* get() const {
    const auto* m = dynamic_cast<const Model<Env>*>(model_.get());
    return m == nullptr ? nullptr : &m->env;
  }

  bool checkpointable() const { return model_->checkpointable(); }
  // EnvCheckpoint<Env>::write / read for the wrapped type. read_state validates and returns the
  // assignment to run later (it applies to this AnyEnv only). Both throw std::logic_error when the
  // wrapped type cannot be checkpointed.
  void write_state(CheckpointWriter& w) const { model_->write_state(w); }
  std::function<void()> read_state(SectionReader& r) { return model_->read_state(r); }

 private:
  struct Concept {
    virtual ~Concept() = default;
    virtual Index observation_dim() const = 0;
    virtual Index action_dim() const = 0;
    virtual int max_episode_steps() const = 0;
    virtual const Eigen::VectorXd& reset(Rng& rng) = 0;
    virtual envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) = 0;
    virtual bool checkpointable() const = 0;
    virtual void write_state(CheckpointWriter& w) const = 0;
    virtual std::function<void()> read_state(SectionReader& r) = 0;
  };

  template <typename Env>
  struct Model final : Concept {
    explicit Model(Env e) : env(std::move(e)) {}
    Index observation_dim() const override { return env.observation_dim(); }
    Index action_dim() const override { return env.action_dim(); }
    int max_episode_steps() const override { return env.max_episode_steps(); }
    const Eigen::VectorXd& reset(Rng& rng) override { return env.reset(rng); }
    envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action) override {
      return env.step(action);
    }
    bool checkpointable() const override { return has_env_checkpoint_v<Env>; }
    void write_state(CheckpointWriter& w) const override {
      if constexpr (has_env_checkpoint_v<Env>) {
        EnvCheckpoint<Env>::write(w, env);
      } else {
        (void)w;
        throw std::logic_error("AnyEnv: this environment type cannot be checkpointed");
      }
    }
    std::function<void()> read_state(SectionReader& r) override {
      if constexpr (has_env_checkpoint_v<Env>) {
        auto state = EnvCheckpoint<Env>::read(r, env);
        return [this, state = std::move(state)] { EnvCheckpoint<Env>::apply(env, state); };
      } else {
        (void)r;
        throw std::logic_error("AnyEnv: this environment type cannot be checkpointed");
      }
    }
    Env env;
  };

  std::string name_;
  std::unique_ptr<Concept> model_;
};

// AnyEnv's checkpoint: the name (checked on read), then the wrapped type's values.
template <>
struct EnvCheckpoint<AnyEnv> {
  using State = std::function<void()>;
  static void write(CheckpointWriter& w, const AnyEnv& env) {
    w.write_string(env.name());
    env.write_state(w);
  }
  static State read(SectionReader& r, const AnyEnv& env) {
    const std::string name = r.read_string();
    if (name != env.name())
      r.fail("the file holds the environment '" + name + "', this one is '" + env.name() + "'");
    return const_cast<AnyEnv&>(env).read_state(r);
  }
  static void apply(AnyEnv& /*env*/, const State& s) { s(); }
};

// The names make_env() and env_preset() accept.
inline std::vector<std::string> env_names() {
  return {"pendulum", "mountaincar", "lqr64", "lqr256", "pendulum16", "reacher16"};
}

inline bool is_env_name(const std::string& name) {
  for (const auto& n : env_names())
    if (n == name) return true;
  return false;
}

// A fresh environment by name; throws std::invalid_argument naming the valid names otherwise.
inline AnyEnv make_env(const std::string& name) {
  if (name == "pendulum") return AnyEnv(name, envs::Pendulum());
  if (name == "mountaincar") return AnyEnv(name, envs::MountainCarContinuous());
  if (name == "lqr64") return AnyEnv(name, envs::LqrDistractor::preset_64());
  if (name == "lqr256") return AnyEnv(name, envs::LqrDistractor::preset_256());
  if (name == "pendulum16") return AnyEnv(name, envs::MultiPendulum(16));
  if (name == "reacher16") return AnyEnv(name, envs::ReacherN(16));
  std::string valid;
  for (const auto& n : env_names()) valid += (valid.empty() ? "" : ", ") + n;
  throw std::invalid_argument("make_env: unknown environment '" + name + "' (valid: " + valid +
                              ")");
}

// A training recipe for one task: the agent's configuration (networks, optimiser, discount from
// the heuristic, critics, batch, warm-up, replay ratio) and the loop's length and evaluation
// schedule. Explicit command-line flags override these fields.
struct EnvPreset {
  std::string env;
  SacConfig sac;
  std::int64_t steps = 0;
  std::int64_t eval_every = 0;
  int eval_episodes = 10;
  // Reference returns for reports: what doing nothing scores and a strong reference (optimum or
  // published result), NaN when unknown.
  double zero_action_return = 0;
  double reference_return = 0;
};

// The preset of a task (std::invalid_argument for an unknown name). With paper_sizes the networks
// are the paper's (actor SimBa h=128 L=1, critic SimBa h=512 L=2) and the learning rates its 1e-4;
// otherwise smaller networks sized to finish in minutes on two cores.
inline EnvPreset env_preset(const std::string& name, bool paper_sizes = false) {
  if (!is_env_name(name)) (void)make_env(name);  // throws the descriptive error
  EnvPreset p;
  p.env = name;
  SacConfig& c = p.sac;
  int max_episode_steps = 200;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  p.zero_action_return = nan;
  p.reference_return = nan;
  if (name == "pendulum") {
    // Measured (benchmarks/results/pendulum_preset/README.md): about 45 s of one core for 20k
    // steps, final evaluation -137 to -172 over seeds 0-3. A critic of width 128 learns as well but
    // costs 2.5 times as much.
    c.actor = {"simba", 64, 1};
    c.critic = {"simba", 64, 1};
    c.num_critics = 1;
    c.actor_lr = c.critic_lr = c.temperature_lr = 1e-3;
    c.warmup_steps = 2000;
    c.replay_ratio = 1.0;
    p.steps = 20'000;
    p.eval_every = 2'000;
    p.zero_action_return = -1215;
    p.reference_return = -137;
  } else if (name == "mountaincar") {
    max_episode_steps = envs::mountain_car::kMaxEpisodeSteps;
    c.actor = {"simba", 64, 1};
    c.critic = {"simba", 128, 1};
    c.num_critics = 2;  // the task can terminate: clipped double Q
    c.actor_lr = c.critic_lr = c.temperature_lr = 3e-4;
    c.warmup_steps = 5000;
    // With iid uniform warm-up actions the buffer never holds a goal transition and SAC settles on
    // doing nothing (return 0); held actions reach the goal in most warm-up episodes.
    c.warmup_action_repeat = 20;
    c.replay_ratio = 1.0;
    p.steps = 50'000;
    p.eval_every = 5'000;
    p.eval_episodes = 5;
    p.zero_action_return = 0;
    p.reference_return = 94.7;
  } else if (name == "lqr64" || name == "lqr256") {
    // Measured on lqr64 (benchmarks/results/learning/README.md). The first policies after the
    // warm-up saturate and the undamped integrators run away (rewards of -1e4 to -1e5 per step);
    // a replay buffer of 20k steps forgets those transitions, one of 1e6 keeps the critic's loss
    // at 1e5 for the whole run. Clipped double Q, although the task never terminates, halved the
    // steps to a normalised score of 0.9 (about 90k against 140k with one critic, seed 0); at
    // 100k steps one seed of three was still at 0.899, hence 150k.
    c.actor = {"simba", 64, 1};
    c.critic = {"simba", 128, 1};
    c.num_critics = 2;
    c.actor_lr = c.critic_lr = c.temperature_lr = 3e-4;
    c.warmup_steps = 5000;
    c.replay_ratio = 1.0;
    p.steps = 150'000;
    p.eval_every = 10'000;
    const bool big = name == "lqr256";
    p.zero_action_return = big ? -533.33 : -266.67;
    p.reference_return = big ? -58.6381 : -29.3191;
  } else {  // pendulum16, reacher16
    c.actor = {"simba", 64, 1};
    c.critic = {"simba", 128, 1};
    c.num_critics = 1;
    c.actor_lr = c.critic_lr = c.temperature_lr = 3e-4;
    c.warmup_steps = 5000;
    c.replay_ratio = 1.0;
    p.steps = 100'000;
    p.eval_every = 10'000;
    p.eval_episodes = 5;
    const bool reacher = name == "reacher16";
    p.zero_action_return = reacher ? -179.9 : -1215;
    p.reference_return = reacher ? -5.47 : -137;
  }
  c.batch_size = 256;
  c.gamma = discount_heuristic(max_episode_steps);
  c.buffer_capacity = name == "lqr64" || name == "lqr256" ? 20'000 : static_cast<Index>(p.steps);
  if (paper_sizes) {
    c.actor = {"simba", 128, 1};
    c.critic = {"simba", 512, 2};
    c.actor_lr = c.critic_lr = c.temperature_lr = 1e-4;
  }
  return p;
}

}  // namespace simba
