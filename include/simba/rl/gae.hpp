// Generalised advantage estimation, GAE(lambda) (Schulman et al. 2016), over a rollout of N
// environments and T steps.
#pragma once

#include <cmath>
#include <string>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"

namespace simba {

// Rollout layout: every input is N x T (row i = environment i, column t = step t), so a rollout
// stored step-major as 1 x (T N) columns (column t N + i) is the same memory viewed N x T.
//   reward(i, t), value(i, t) = V(s_t), next_value(i, t) = V(s_{t+1}) where s_{t+1} is the
//   observation the step produced (for a truncated step the episode's final observation, not the
//   next episode's first), terminated(i, t) and done(i, t) in {0, 1}, done = terminated or
//   truncated (the episode ended at step t; the next column of row i belongs to a new episode).
// Computes, backwards in t with A(i, T) = 0:
//   delta(i, t) = reward + gamma (1 - terminated) next_value - value
//   A(i, t)     = delta + gamma lambda (1 - done) A(i, t + 1)
//   returns     = A + value  (the value targets, TD(lambda) returns)
// So termination does not bootstrap, truncation bootstraps from V(final observation) but stops
// the recursion, and the last step of the rollout bootstraps from next_value(i, T - 1).
// advantages and returns are resized to N x T (allocation-free when already that size). Throws
// std::invalid_argument for mismatched shapes or gamma / lambda outside [0, 1].
template <typename Scalar>
void compute_gae(const ConstMatrixRef<Scalar>& reward, const ConstMatrixRef<Scalar>& value,
                 const ConstMatrixRef<Scalar>& next_value, const ConstMatrixRef<Scalar>& terminated,
                 const ConstMatrixRef<Scalar>& done, double gamma, double lambda,
                 Matrix<Scalar>& advantages, Matrix<Scalar>& returns) {
  const char* where = "compute_gae";
  const Index n = reward.rows(), t_len = reward.cols();
  require_shape(where, "value", value, n, t_len);
  require_shape(where, "next_value", next_value, n, t_len);
  require_shape(where, "terminated", terminated, n, t_len);
  require_shape(where, "done", done, n, t_len);
  require(gamma >= 0 && gamma <= 1, where, "gamma must be in [0, 1]");
  require(lambda >= 0 && lambda <= 1, where, "lambda must be in [0, 1]");
  advantages.resize(n, t_len);
  returns.resize(n, t_len);
  const auto g = static_cast<Scalar>(gamma);
  const auto gl = static_cast<Scalar>(gamma * lambda);
  for (Index i = 0; i < n; ++i) {
    Scalar next_adv = 0;
    for (Index t = t_len - 1; t >= 0; --t) {
      const Scalar delta =
          reward(i, t) + g * (Scalar(1) - terminated(i, t)) * next_value(i, t) - value(i, t);
      next_adv = delta + gl * (Scalar(1) - done(i, t)) * next_adv;
      advantages(i, t) = next_adv;
    }
  }
  returns = advantages + value;
}

}  // namespace simba
