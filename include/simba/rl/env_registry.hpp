// The toy tasks by name, behind one type-erased environment type.
//
//   AnyEnv env = make_env("pendulum");          // std::invalid_argument for an unknown name
//
// Names: pendulum, mountaincar, lqr64, lqr256, pendulum16, reacher16 (env_names()). Training
// recipes for them (network sizes, steps, warm-up, ...) are not part of the library: see
// examples/presets.hpp.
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

namespace simba {

// Any environment of the concept in envs/environment.hpp behind one type chosen at run time, with
// a name. Satisfies the same concept; one virtual call per step. A value: copies are deep and
// independent (the wrapped type must be copy-constructible); assigning an AnyEnv that wraps the
// same type copy-assigns the wrapped environment in place (no allocation when its members keep
// their sizes), which is what Trainer's all-or-nothing step relies on. When the wrapped type has an
// EnvCheckpoint specialisation, so does AnyEnv (checkpointable() tells).
class AnyEnv {
 public:
  template <typename Env, typename = std::enable_if_t<envs::is_environment_v<Env> &&
                                                      std::is_copy_constructible_v<Env> &&
                                                      !std::is_same_v<std::decay_t<Env>, AnyEnv>>>
  AnyEnv(std::string name, Env env)
      : name_(std::move(name)), model_(std::make_unique<Model<Env>>(std::move(env))) {}

  AnyEnv(const AnyEnv& other) : name_(other.name_), model_(other.model_->clone()) {}
  AnyEnv& operator=(const AnyEnv& other) {
    if (this == &other) return *this;
    if (!model_ || !model_->assign_from(*other.model_)) model_ = other.model_->clone();
    name_ = other.name_;
    return *this;
  }
  AnyEnv(AnyEnv&&) noexcept = default;
  AnyEnv& operator=(AnyEnv&&) noexcept = default;
  ~AnyEnv() = default;

  const std::string& name() const { return name_; }
  Index observation_dim() const { return model_->observation_dim(); }
  Index action_dim() const { return model_->action_dim(); }
  int max_episode_steps() const { return model_->max_episode_steps(); }
  bool can_terminate() const { return model_->can_terminate(); }
  void reset(Rng& rng, Eigen::VectorXd& observation) { model_->reset(rng, observation); }
  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action,
                        Eigen::VectorXd& observation) {
    return model_->step(action, observation);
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
    virtual bool can_terminate() const = 0;
    virtual std::unique_ptr<Concept> clone() const = 0;
    // Copy-assigns the other's environment if it wraps the same type; false otherwise.
    virtual bool assign_from(const Concept& other) = 0;
    virtual void reset(Rng& rng, Eigen::VectorXd& observation) = 0;
    virtual envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action,
                                  Eigen::VectorXd& observation) = 0;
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
    bool can_terminate() const override { return env.can_terminate(); }
    std::unique_ptr<Concept> clone() const override { return std::make_unique<Model>(env); }
    bool assign_from(const Concept& other) override {
      if constexpr (std::is_copy_assignable_v<Env>) {
        const auto* same = dynamic_cast<const Model*>(&other);
        if (same == nullptr) return false;
        env = same->env;
        return true;
      } else {
        (void)other;
        return false;
      }
    }
    void reset(Rng& rng, Eigen::VectorXd& observation) override { env.reset(rng, observation); }
    envs::StepResult step(const Eigen::Ref<const Eigen::VectorXd>& action,
                          Eigen::VectorXd& observation) override {
      return env.step(action, observation);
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

// The names make_env() accepts.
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

}  // namespace simba
