// SAC's losses and targets as free functions with their gradients, for an update of one's own
// (another algorithm, an ablation): what Sac::update computes, written once here and called by it.
// Rows are 1 x B (one column per sample); nothing is allocated once the outputs have their size.
//
//   soft_td_target       y = r + gamma (1 - terminated) (min_i Q_targ_i(s', a') - alpha log
//   pi(a'|s')) fold_lower           the elementwise minimum over critics (clipped double Q) and
//   which one sac_actor_loss       mean(alpha log pi(a~|s) - min_i Q_i(s, a~)), with d/d log pi and
//   d/d Q sac_temperature_loss alpha (H - H_target) for log_alpha, with its derivative
//   mse_critic_loss      mean((Q - y)^2), with d/dQ
// The formulas are docs/conventions.md#sac-with-simba's.
#pragma once

#include <Eigen/Core>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"

namespace simba {

// out (1 x B) = reward + gamma * (1 - terminated) * (next_min_q - alpha * next_log_prob): the soft
// TD target; `terminated` (0 or 1) alone stops bootstrapping. All inputs are 1 x B.
template <typename Scalar>
void soft_td_target(const ConstMatrixRef<Scalar>& reward, const ConstMatrixRef<Scalar>& terminated,
                    const ConstMatrixRef<Scalar>& next_min_q,
                    const ConstMatrixRef<Scalar>& next_log_prob, Scalar alpha, Scalar gamma,
                    Matrix<Scalar>& out) {
  const Index batch = reward.cols();
  const char* where = "soft_td_target";
  require_shape(where, "reward", reward, 1, batch);
  require_shape(where, "terminated", terminated, 1, batch);
  require_shape(where, "next_min_q", next_min_q, 1, batch);
  require_shape(where, "next_log_prob", next_log_prob, 1, batch);
  out.resize(1, batch);
  out.array() = reward.array() + gamma * (Scalar(1) - terminated.array()) *
                                     (next_min_q.array() - alpha * next_log_prob.array());
}

// Folds critic i's estimates q (1 x B) into the running elementwise minimum over critics (clipped
// double Q): i == 0 starts it (min_q = q, argmin = 0); for i > 0 a strictly lower estimate replaces
// the minimum and records i in argmin, so ties keep the first critic.
template <typename Scalar>
void fold_lower(const ConstMatrixRef<Scalar>& q, int i, Matrix<Scalar>& min_q,
                Eigen::Matrix<int, 1, Eigen::Dynamic>& argmin) {
  const Index batch = q.cols();
  require_shape("fold_lower", "estimates", q, 1, batch);
  require(i >= 0, "fold_lower", "a negative critic index");
  if (i == 0) {
    min_q = q;
    argmin.setZero(1, batch);
    return;
  }
  require_shape("fold_lower", "running minimum", min_q.rows(), min_q.cols(), 1, batch);
  for (Index j = 0; j < batch; ++j)
    if (q(0, j) < min_q(0, j)) {
      min_q(0, j) = q(0, j);
      argmin(0, j) = i;
    }
}

// SAC's actor loss mean(alpha * log_prob - min_q) over the B samples of a~ ~ pi(.|s). Its
// gradients are constants: d/d log_prob(j) = alpha / B into d_log_prob (1 x B, resized) and
// d/d min_q(j) = -1 / B, returned through d_min_q (the critic of argmin(j) gets it).
template <typename Scalar>
Scalar sac_actor_loss(const ConstMatrixRef<Scalar>& log_prob, const ConstMatrixRef<Scalar>& min_q,
                      Scalar alpha, Matrix<Scalar>* d_log_prob = nullptr,
                      Scalar* d_min_q = nullptr) {
  const Index batch = log_prob.cols();
  require_shape("sac_actor_loss", "log_prob", log_prob, 1, batch);
  require_shape("sac_actor_loss", "min_q", min_q, 1, batch);
  require(batch > 0, "sac_actor_loss", "an empty batch");
  const Scalar loss = (alpha * log_prob.array() - min_q.array()).mean();
  const Scalar inv_b = Scalar(1) / static_cast<Scalar>(batch);
  if (d_log_prob) d_log_prob->setConstant(1, batch, alpha * inv_b);
  if (d_min_q) *d_min_q = -inv_b;
  return loss;
}

// The temperature's loss for log_alpha, alpha * (entropy - target_entropy), with the actor step's
// entropy estimate H held constant; its derivative with respect to log_alpha is the same value
// (d alpha / d log_alpha = alpha), written to *d_log_alpha.
inline double sac_temperature_loss(double alpha, double entropy, double target_entropy,
                                   double* d_log_alpha = nullptr) {
  const double diff = entropy - target_entropy;
  if (d_log_alpha) *d_log_alpha = alpha * diff;
  return alpha * diff;
}

// mean((q - target)^2) over the B samples (1 x B each), in double; d_q (1 x B, resized) receives
// 2 / B * (q - target), the target being a constant.
template <typename Scalar>
double mse_critic_loss(const ConstMatrixRef<Scalar>& q, const ConstMatrixRef<Scalar>& target,
                       Matrix<Scalar>* d_q = nullptr) {
  const Index batch = q.cols();
  require_shape("mse_critic_loss", "q", q, 1, batch);
  require_shape("mse_critic_loss", "target", target, 1, batch);
  require(batch > 0, "mse_critic_loss", "an empty batch");
  const double loss = static_cast<double>((q - target).squaredNorm()) / static_cast<double>(batch);
  if (d_q) *d_q = (Scalar(2) / static_cast<Scalar>(batch)) * (q - target);
  return loss;
}

}  // namespace simba
