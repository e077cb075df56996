// What a refused environment step of the training loop restores, so that Trainer::step is
// all-or-nothing: everything acting and stepping change before the step commits.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <type_traits>

#include "simba/core/random.hpp"
#include "simba/rl/trainer_checkpoint.hpp"

namespace simba {

// Whether a refused step can also restore the training environment: true for copy-constructible
// and copy-assignable environment types (a copy is assigned before each step; for the toy tasks
// and AnyEnv that copies a few vectors and allocates nothing).
template <typename Env>
inline constexpr bool env_rollback_possible_v =
    std::is_copy_constructible_v<Env>&& std::is_copy_assignable_v<Env>;

// A copy of the state one env step may change before its commit: the agent's RSNorm statistics
// (observe) and engine (act), the loop's trainer and reset engines and held warm-up action, and,
// when `with_env` was given and env_rollback_possible_v<Env>, the environment. save() before the
// step, restore() if it is refused; neither throws once the copies are sized (after the first
// save), and neither allocates then.
template <typename Env>
class StepRollback {
 public:
  StepRollback(const Env& env, bool with_env) {
    if constexpr (env_rollback_possible_v<Env>) {
      if (with_env) env_.emplace(env);
    } else {
      (void)env;
      (void)with_env;
    }
  }

  template <class Agent>
  void save(Agent& agent, const TrainerLoopState& loop, const Env& env) {
    const auto& norm = agent.rsnorm();
    mean_ = norm.mean();
    var_ = norm.var();
    count_ = norm.count();
    agent_rng_ = agent.rng();
    rng_ = loop.rng;
    env_rng_ = loop.env_rng;
    action_ = loop.action;
    if constexpr (env_rollback_possible_v<Env>) {
      if (env_) *env_ = env;
    } else {
      (void)env;
    }
  }

  template <class Agent>
  void restore(Agent& agent, TrainerLoopState& loop, Env& env) const {
    agent.rsnorm().set_statistics(mean_, var_, count_);
    agent.rng() = agent_rng_;
    loop.rng = rng_;
    loop.env_rng = env_rng_;
    loop.action = action_;
    if constexpr (env_rollback_possible_v<Env>) {
      if (env_) env = *env_;
    } else {
      (void)env;
    }
  }

 private:
  Eigen::VectorXd mean_, var_, action_;
  double count_ = 0;
  Rng agent_rng_, rng_, env_rng_;
  std::optional<Env> env_;  // only for env_rollback_possible_v<Env>
};

}  // namespace simba
