// The squashed-Gaussian maths shared by the policy heads (TanhGaussianHead, SimbaV2's
// HyperTanhGaussianHead): log_std from a raw pre-activation, the reparameterised tanh sample, its
// log-density and their backward pass. No parameters, no layers: the heads bring the mean and raw.
#pragma once

#include <cmath>

#include "simba/core/types.hpp"

namespace simba {

// An action and its log-density, as returned by the policy heads' sample().
template <typename Scalar>
struct TanhGaussianSample {
  Matrix<Scalar> action;    // A x B, in (-1, 1)
  Matrix<Scalar> log_prob;  // 1 x B
};

// For mean, raw (A x B) and caller-given standard normal noise (A x B), per element:
//   log_std = log_std_min + 0.5 (log_std_max - log_std_min) (1 + tanh(raw)),
//   x = mean + exp(log_std) * noise, action = tanh(x),
//   log_prob = sum_i [log N(x_i; mean_i, std_i) - 2 (log 2 - x_i - softplus(-2 x_i))] (1 x B),
// the second term being log(1 - tanh(x_i)^2) written so it neither overflows nor cancels; it is
// computed on the kept pre-tanh x, not on atanh(action).
template <typename Scalar>
struct SquashedGaussian {
  // What forward keeps for backward (and what the heads expose).
  struct Cache {
    Matrix<Scalar> tanh_raw, log_std, std, pre_tanh, action, log_prob;
  };

  static void forward(const ConstMatrixRef<Scalar>& mean, const ConstMatrixRef<Scalar>& raw,
                      const ConstMatrixRef<Scalar>& noise, double log_std_min, double log_std_max,
                      Cache& c) {
    const Scalar min = Scalar(log_std_min);
    const Scalar half_range = Scalar(0.5 * (log_std_max - log_std_min));
    const Scalar log_2 = Scalar(std::log(2.0));
    const Scalar half_log_2pi = Scalar(0.5 * std::log(2.0 * 3.14159265358979323846));
    c.tanh_raw = raw.array().tanh().matrix();
    c.log_std = (min + half_range * (Scalar(1) + c.tanh_raw.array())).matrix();
    c.std = c.log_std.array().exp().matrix();
    c.pre_tanh = (mean.array() + c.std.array() * noise.array()).matrix();
    c.action = c.pre_tanh.array().tanh().matrix();
    const auto x = c.pre_tanh.array();
    const auto softplus_m2x =
        (Scalar(-2) * x).max(Scalar(0)) + (Scalar(-2) * x.abs()).exp().log1p();
    c.log_prob = (Scalar(-0.5) * noise.array().square() - c.log_std.array() - half_log_2pi -
                  Scalar(2) * (log_2 - x - softplus_m2x))
                     .matrix()
                     .colwise()
                     .sum();
  }

  // Gradients wrt mean and raw (written into d_mean, d_raw, resized to A x B) of a loss whose
  // gradients wrt the action and the log-density of the forward that filled `c` (with `noise`)
  // are given. With a = tanh(x): d log_prob / dx_i = 2 a_i (the derivative of -log(1 - a_i^2)),
  // dx/dmean = 1, dx/dlog_std = std .* noise, and d log_prob / dlog_std_i has the extra -1 of
  // -log std_i (the Gaussian term's (x - mean) / std is the noise, a constant).
  static void backward(const Cache& c, const ConstMatrixRef<Scalar>& noise,
                       const ConstMatrixRef<Scalar>& d_action,
                       const ConstMatrixRef<Scalar>& d_log_prob, double log_std_min,
                       double log_std_max, Matrix<Scalar>& d_mean, Matrix<Scalar>& d_raw) {
    const Index rows = c.action.rows(), batch = c.action.cols();
    d_mean.resize(rows, batch);
    d_raw.resize(rows, batch);
    const Scalar half_range = Scalar(0.5 * (log_std_max - log_std_min));
    for (Index j = 0; j < batch; ++j) {
      const auto a = c.action.col(j).array();
      const Scalar dl = d_log_prob(0, j);
      d_mean.col(j).array() =
          d_action.col(j).array() * (Scalar(1) - a.square()) + Scalar(2) * dl * a;
      d_raw.col(j).array() =
          (d_mean.col(j).array() * c.std.col(j).array() * noise.col(j).array() - dl) * half_range *
          (Scalar(1) - c.tanh_raw.col(j).array().square());
    }
  }
};

}  // namespace simba
