// How far a policy for LQR-D is from the exact optimum, and how much it listens to the distractor
// dimensions: the diagnosis that tells a critic or actor that has not yet learned the task (a large
// action gap) from one that has fitted the noise (a large distractor sensitivity).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/envs/lqr_distractor.hpp"

namespace simba {

struct LqrPolicyReport {
  int episodes = 0;
  double mean_return = 0;  // mean episode return of the policy
  // Mean over episodes of sum_t |clip(a_t)|^2, the reward's action term.
  double mean_action_cost = 0;
  // Mean over every visited step of |clip(a_t) - a*_t|^2, with a*_t = -K_t [p_t; v_t] the Riccati
  // action for the visited state at its elapsed step.
  double mean_squared_action_gap = 0;
  // At p = v = 0 the optimal action is 0 whatever the distractors: the standard deviation of each
  // action component over independent N(0, I) distractor draws there, averaged over components.
  double distractor_sensitivity = 0;
  double optimal_expected_return = 0;      // -tr(P_0 Sigma_0)
  double zero_action_expected_return = 0;  // the zero policy's expected return
  // (mean_return - zero) / (optimal - zero): 1 is the optimum, 0 the zero action.
  double normalized_score = 0;
};

// Runs `episodes` episodes of `policy` on a copy of `env` (the caller's instance is not touched),
// resetting from an engine seeded with `seed`, then probes the origin with `distractor_draws`
// distractor vectors drawn from the same engine. `policy(obs)` maps an observation [p, v, d] to an
// action of J components; it is called in episode order, step by step, so a policy may keep time.
// Throws std::invalid_argument on a non-positive episode or draw count and std::domain_error when
// the policy returns an action of the wrong size or with NaN or infinite values.
template <typename Policy>
LqrPolicyReport lqr_policy_report(envs::LqrDistractor env, Policy&& policy, int episodes,
                                  std::uint64_t seed, int distractor_draws = 256) {
  const char* where = "lqr_policy_report";
  require(episodes > 0, where, "episodes must be positive, got " + std::to_string(episodes));
  require(distractor_draws > 1, where,
          "distractor_draws must be at least 2, got " + std::to_string(distractor_draws));
  const Index j = env.num_integrators();
  const Index k = env.num_distractors();
  const envs::LqrSolution optimum = env.solve();

  const auto act = [&](const Eigen::VectorXd& obs) {
    Eigen::VectorXd a = policy(obs);
    if (a.size() != j)
      throw std::domain_error(std::string(where) + ": the policy returned " +
                              std::to_string(a.size()) + " action components, expected " +
                              std::to_string(j));
    if (!a.allFinite())
      throw std::domain_error(std::string(where) + ": the policy returned NaN or infinite values");
    return Eigen::VectorXd(a.cwiseMax(-1.0).cwiseMin(1.0));
  };

  LqrPolicyReport report;
  report.episodes = episodes;
  Rng rng(seed);
  double total_return = 0, total_action_cost = 0, total_gap = 0;
  std::int64_t steps = 0;
  for (int e = 0; e < episodes; ++e) {
    Eigen::VectorXd obs = env.reset(rng);
    for (bool done = false; !done;) {
      const Eigen::VectorXd a = act(obs);
      const Eigen::VectorXd optimal =
          -optimum.gains[static_cast<std::size_t>(env.elapsed_steps())] * obs.head(2 * j);
      total_gap += (a - optimal).squaredNorm();
      total_action_cost += a.squaredNorm();
      ++steps;
      const envs::StepResult r = env.step(a);
      total_return += r.reward;
      done = r.terminated || r.truncated;
      obs = env.observation();
    }
  }
  report.mean_return = total_return / episodes;
  report.mean_action_cost = total_action_cost / episodes;
  report.mean_squared_action_gap = total_gap / static_cast<double>(steps);

  Eigen::VectorXd origin = Eigen::VectorXd::Zero(2 * j + k);
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(j), sum_sq = Eigen::VectorXd::Zero(j);
  for (int d = 0; d < distractor_draws; ++d) {
    for (Index i = 0; i < k; ++i) origin[2 * j + i] = standard_normal(rng);
    const Eigen::VectorXd a = act(origin);
    sum += a;
    sum_sq += a.cwiseAbs2();
  }
  const double n = distractor_draws;
  const Eigen::ArrayXd variance = (sum_sq.array() / n - (sum.array() / n).square()).max(0.0);
  report.distractor_sensitivity = variance.sqrt().mean();

  report.optimal_expected_return = env.optimal_expected_return();
  report.zero_action_expected_return = env.zero_action_expected_return();
  report.normalized_score = (report.mean_return - report.zero_action_expected_return) /
                            (report.optimal_expected_return - report.zero_action_expected_return);
  return report;
}

}  // namespace simba
