// Evaluation of a policy on an environment, usable from any training loop (the Trainer's
// evaluate() is this one with the agent's deterministic action).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/env_checks.hpp"
#include "simba/rl/envs/environment.hpp"

namespace simba {

// M evaluation episodes. std is the population standard deviation.
struct EvalResult {
  std::vector<double> returns;
  double mean = 0;
  double std = 0;
};

// Thrown by an evaluation that its stop_requested() ended (e.g. on SIGINT, so that a long
// evaluation does not delay it). What the evaluation had done is dropped.
class TrainingInterrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A stop_requested that never asks to stop.
struct NeverStop {
  bool operator()() const { return false; }
};

// Runs `episodes` (>= 1) episodes of `env` from resets drawn with `rng`, acting with
// `policy(observation)` (returns the action, e.g. [&](const Eigen::VectorXd& o) { return
// agent.act(o, true); }), and returns each episode's summed reward with their mean and standard
// deviation. Every observation and reward must be finite in Scalar (the agent's scalar type):
// std::domain_error naming the reset or step, the episode and the step otherwise.
// `stop_requested()` is polled before every step; when it returns true the evaluation throws
// TrainingInterrupted. Changes nothing but `env` and `rng`.
template <typename Scalar = double, class Env, class Policy, class Stop = NeverStop>
EvalResult evaluate_policy(Env& env, Policy&& policy, std::int64_t episodes, Rng& rng,
                           Stop&& stop_requested = Stop{}) {
  static_assert(envs::check_environment<Env>(), "evaluate_policy needs an environment type");
  require(episodes >= 1, "evaluate_policy",
          "episodes must be >= 1, got " + std::to_string(episodes));
  const auto check = [&](const Eigen::VectorXd& obs, double reward, const char* source,
                         std::int64_t episode, int step) {
    // A wrong size is named before a bad reward, a bad reward before a bad entry.
    std::string what = observation_problem<Scalar>(obs, env.observation_dim());
    if (obs.size() == env.observation_dim() && !std::isfinite(reward))
      what = "a reward that is not finite (" + std::to_string(reward) + ")";
    if (what.empty()) return;
    throw std::domain_error("evaluate_policy: the evaluation environment's " + std::string(source) +
                            " returned " + what + " in evaluation episode " +
                            std::to_string(episode + 1) + " at its step " + std::to_string(step));
  };
  EvalResult result;
  result.returns.reserve(static_cast<std::size_t>(episodes));
  Eigen::VectorXd obs(env.observation_dim()), next(env.observation_dim());
  for (std::int64_t e = 0; e < episodes; ++e) {
    env.reset(rng, obs);
    check(obs, 0.0, "reset()", e, 0);
    double total = 0;
    for (int t = 1;; ++t) {
      if (stop_requested())
        throw TrainingInterrupted("evaluate_policy: stopped in evaluation episode " +
                                  std::to_string(e + 1) + " of " + std::to_string(episodes));
      const envs::StepResult r = env.step(policy(obs), next);
      check(next, r.reward, "step()", e, t);
      total += r.reward;
      if (r.terminated || r.truncated) break;
      obs.swap(next);
    }
    result.returns.push_back(total);
  }
  double sum = 0, sq = 0;
  for (const double v : result.returns) sum += v;
  result.mean = sum / static_cast<double>(result.returns.size());
  for (const double v : result.returns) sq += (v - result.mean) * (v - result.mean);
  result.std = std::sqrt(sq / static_cast<double>(result.returns.size()));
  return result;
}

}  // namespace simba
