// TD3's and DDPG's losses and targets as free functions with their gradients, for an update of
// one's own: what Td3::update computes, written once here and called by it. Matrices are
// column-major, features x B (one column per sample); nothing is allocated once the outputs have
// their shapes.
//
//   sample_target_noise       clip(sigma N(0, 1), -c, c): target policy smoothing noise
//   smoothed_target_action    a' = clip(pi_targ(s') + noise, -1, 1)
//   td_target                 y = r + gamma (1 - terminated) min_i Q_targ_i(s', a')
//   deterministic_actor_loss  -mean Q(s, pi(s)), with d/dQ = -1 / B
// The critics' loss is mse_critic_loss (rl/sac_losses.hpp) against td_target, and the minimum over
// target critics is the elementwise one (TD3's clipped double Q; one critic for DDPG).
#pragma once

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

// Fills noise (A x B, its shape as given) with clip(sigma * N(0, 1), -clip, clip) in Scalar, the
// standard normals drawn column by column from rng; with sigma == 0 sets it to zero and draws
// nothing. Requires sigma >= 0 and clip >= 0 (std::invalid_argument otherwise, nothing drawn).
template <typename Scalar>
void sample_target_noise(double sigma, double clip, Rng& rng, Eigen::Ref<Matrix<Scalar>> noise) {
  require(sigma >= 0 && clip >= 0, "sample_target_noise",
          "the noise's scale and clip must be non-negative");
  if (sigma == 0) {
    noise.setZero();
    return;
  }
  fill_standard_normal(noise, rng);
  const auto s = static_cast<Scalar>(sigma), c = static_cast<Scalar>(clip);
  noise.array() = (s * noise.array()).max(-c).min(c);
}

// out (A x B) = clip(target_action + noise, -1, 1): the target policy's action at s' with its
// smoothing noise, in the agents' action range. out may be a block (e.g. the action rows of a
// critic's input); it must not alias the inputs unless elementwise (as here, allowed).
template <typename Scalar>
void smoothed_target_action(const ConstMatrixRef<Scalar>& target_action,
                            const ConstMatrixRef<Scalar>& noise, Eigen::Ref<Matrix<Scalar>> out) {
  const char* where = "smoothed_target_action";
  require_shape(where, "noise", noise, target_action.rows(), target_action.cols());
  require_shape(where, "output", out.rows(), out.cols(), target_action.rows(),
                target_action.cols());
  out.array() = (target_action.array() + noise.array()).max(Scalar(-1)).min(Scalar(1));
}

// out (1 x B) = reward + gamma * (1 - terminated) * next_q: the TD target without an entropy term
// (TD3, DDPG); `terminated` (0 or 1) alone stops bootstrapping. All inputs are 1 x B.
template <typename Scalar>
void td_target(const ConstMatrixRef<Scalar>& reward, const ConstMatrixRef<Scalar>& terminated,
               const ConstMatrixRef<Scalar>& next_q, Scalar gamma, Matrix<Scalar>& out) {
  const Index batch = reward.cols();
  const char* where = "td_target";
  require_shape(where, "reward", reward, 1, batch);
  require_shape(where, "terminated", terminated, 1, batch);
  require_shape(where, "next_q", next_q, 1, batch);
  out.resize(1, batch);
  out.array() = reward.array() + gamma * (Scalar(1) - terminated.array()) * next_q.array();
}

// The deterministic policy gradient's loss -mean(q) over the B samples of Q(s, pi(s)) (1 x B);
// d_q (1 x B, resized) receives its gradient, the constant -1 / B, to be sent back through the
// critic into the action (GradMode::kInputOnly) and on into the actor. A contiguous q (a critic's
// output) is summed as Eigen sums a Matrix (vectorised), so the loss has the bits of -q.mean() on
// the critic's own output; a strided q is summed in order.
template <typename Scalar>
Scalar deterministic_actor_loss(const ConstMatrixRef<Scalar>& q, Matrix<Scalar>* d_q = nullptr) {
  const Index batch = q.cols();
  require_shape("deterministic_actor_loss", "q", q, 1, batch);
  require(batch > 0, "deterministic_actor_loss", "an empty batch");
  if (d_q) d_q->setConstant(1, batch, Scalar(-1) / static_cast<Scalar>(batch));
  if (q.outerStride() == 1)
    return -Eigen::Map<const Eigen::Array<Scalar, Eigen::Dynamic, 1>>(q.data(), batch).mean();
  return -q.mean();
}

}  // namespace simba
