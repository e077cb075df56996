// The checks an off-policy agent's update(batch) runs on a batch of raw transitions before it
// changes anything (Sac, Td3, SimbaV2Sac).
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"

namespace simba {

namespace detail {

// Throws std::domain_error naming the first (column-major) entry of m that is NaN or infinite.
template <typename Scalar>
void require_finite_entries(const char* where, const char* what, const ConstMatrixRef<Scalar>& m) {
  if (m.allFinite()) return;
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j)))
        throw std::domain_error(std::string(where) + ": " + what + "(" + std::to_string(i) + ", " +
                                std::to_string(j) + ") is not finite (" +
                                std::to_string(static_cast<double>(m(i, j))) +
                                "); the agent is unchanged");
}

}  // namespace detail

// An off-policy agent's observe(obs): folds one raw observation into its RSNorm statistics
// (norm.update of obs converted to Scalar). Throws std::domain_error, with the statistics
// unchanged, when an entry is not finite ("<where>: the observation is not finite: entry i is
// nan; ...", or "not finite in the agent's scalar" for a finite double beyond Scalar's range), and
// when the RSNorm refuses the observation (its message, after "<where>: "), e.g. a value whose
// square overflows the variance.
template <typename Scalar, typename Norm>
void observe_into_rsnorm(const char* where, Norm& norm,
                         const Eigen::Ref<const Eigen::VectorXd>& obs) {
  for (Index i = 0; i < obs.size(); ++i)
    if (!std::isfinite(static_cast<Scalar>(obs(i))))
      throw std::domain_error(std::string(where) + ": the observation is not finite" +
                              (std::isfinite(obs(i)) ? " in the agent's scalar" : "") + ": entry " +
                              std::to_string(i) + " is " + number_string(obs(i)) +
                              "; the RSNorm statistics are unchanged");
  try {
    norm.update(obs.cast<Scalar>());
  } catch (const std::domain_error& e) {
    throw std::domain_error(std::string(where) + ": " + e.what());
  }
}

// Checks one batch of B transitions, columns are samples: obs and next_obs obs_dim x B, action
// act_dim x B, reward and terminated 1 x B. `where` names the agent's entry point, e.g.
// "Sac::update"; every message starts with it and names the offending argument.
// Throws, in this order:
//   std::invalid_argument  the batch is empty (B = 0), or an argument has the wrong shape
//                          (message: argument, actual and expected shapes);
//   std::domain_error      an entry is NaN or infinite (message: argument, entry and value), or a
//                          `terminated` entry is outside [0, 1] (message: entry and value).
// Reads only; allocates nothing when the batch passes.
template <typename Scalar>
void check_transition_batch(const char* where, Index obs_dim, Index act_dim,
                            const ConstMatrixRef<Scalar>& obs, const ConstMatrixRef<Scalar>& action,
                            const ConstMatrixRef<Scalar>& reward,
                            const ConstMatrixRef<Scalar>& next_obs,
                            const ConstMatrixRef<Scalar>& terminated) {
  const Index b = obs.cols();
  require(b > 0, where, "empty batch");
  require_shape(where, "obs", obs, obs_dim, kAnyDim);
  require_shape(where, "action", action, act_dim, b);
  require_shape(where, "reward", reward, 1, b);
  require_shape(where, "next_obs", next_obs, obs_dim, b);
  require_shape(where, "terminated", terminated, 1, b);
  detail::require_finite_entries<Scalar>(where, "obs", obs);
  detail::require_finite_entries<Scalar>(where, "action", action);
  detail::require_finite_entries<Scalar>(where, "reward", reward);
  detail::require_finite_entries<Scalar>(where, "next_obs", next_obs);
  detail::require_finite_entries<Scalar>(where, "terminated", terminated);
  for (Index j = 0; j < b; ++j)
    if (!(terminated(0, j) >= 0 && terminated(0, j) <= 1))
      throw std::domain_error(std::string(where) + ": terminated(0, " + std::to_string(j) +
                              ") = " + std::to_string(static_cast<double>(terminated(0, j))) +
                              " is outside [0, 1]; the agent is unchanged");
}

}  // namespace simba
