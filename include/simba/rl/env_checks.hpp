// The checks of what an environment returns before a loop uses it: an observation of the agent's
// size whose entries are finite in the agent's scalar, and a finite reward. evaluate_policy and
// Trainer refuse what these find with std::domain_error naming where it came from.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "simba/core/types.hpp"

namespace simba {

// What is wrong with an observation that must have `dim` entries, each finite in Scalar (what a
// replay buffer of Scalar stores and an agent of Scalar reads): "an observation of N values,
// expected M" or "an observation whose entry i is not finite in the agent's scalar (v)"; empty
// when nothing is. Allocates nothing when nothing is wrong.
template <typename Scalar>
std::string observation_problem(const Eigen::VectorXd& obs, Index dim) {
  if (obs.size() != dim)
    return "an observation of " + std::to_string(obs.size()) + " values, expected " +
           std::to_string(dim);
  for (Index i = 0; i < obs.size(); ++i)
    if (!std::isfinite(static_cast<Scalar>(obs[i])))
      return "an observation whose entry " + std::to_string(i) +
             " is not finite in the agent's scalar (" + std::to_string(obs[i]) + ")";
  return std::string();
}

// The training environment's step that would be env step `env_step` (counted from 1) returned
// `obs` and `reward`: throws std::domain_error unless the reward is finite in Scalar and the
// observation passes observation_problem. The message says that Trainer::step changed nothing.
template <typename Scalar>
void check_training_step(const Eigen::VectorXd& obs, double reward, Index dim,
                         std::int64_t env_step) {
  std::string what;
  if (!std::isfinite(static_cast<Scalar>(reward)))
    what = "a reward that is not finite in the agent's scalar (" + std::to_string(reward) + ")";
  else
    what = observation_problem<Scalar>(obs, dim);
  if (what.empty()) return;
  throw std::domain_error("Trainer::step: the training environment returned " + what +
                          " at env step " + std::to_string(env_step) +
                          "; the trainer, its agent and (if kEnvRollback) the environment "
                          "are unchanged");
}

// The training environment's reset() returned `obs`: the first of the run when `after_env_step` is
// 0, else the one after env step `after_env_step`. Throws std::domain_error unless it passes
// observation_problem, refused here, naming the reset, rather than by the agent's RSNorm at the
// next step.
template <typename Scalar>
void check_training_reset(const Eigen::VectorXd& obs, Index dim, std::int64_t after_env_step) {
  const std::string what = observation_problem<Scalar>(obs, dim);
  if (what.empty()) return;
  throw std::domain_error(
      after_env_step == 0 ? "Trainer: the training environment's first reset() returned " + what
                          : "Trainer::step: the training environment's reset() after env step " +
                                std::to_string(after_env_step) + " returned " + what +
                                "; the trainer, its agent and (if kEnvRollback) the "
                                "environment are unchanged");
}

}  // namespace simba
