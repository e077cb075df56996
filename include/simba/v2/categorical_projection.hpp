// SimbaV2's C51 projection of the target atoms onto the critic's fixed support
// (docs/conventions.md#categorical-value-head-and-projection).
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"
#include "simba/v2/hyper_categorical_value_head.hpp"

namespace simba {

namespace detail {

// Throws std::domain_error naming the first (column-major) entry of m that is NaN or infinite.
template <typename Scalar>
void require_finite_projection_input(const char* what, const ConstMatrixRef<Scalar>& m) {
  if (m.allFinite()) return;
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j)))
        throw std::domain_error(std::string("project_categorical: ") + what + "(" +
                                std::to_string(i) + ", " + std::to_string(j) + ") is not finite (" +
                                number_string(static_cast<double>(m(i, j))) +
                                "); nothing was projected");
}

}  // namespace detail

// Projects, for each sample j (column), the target distribution with probabilities
// target_probs(:, j) on the shifted atoms
//   T_i = clip(reward_j + gamma * (1 - terminated_j) * (z_i - entropy_j), min, max)
// (z = the support, entropy_j = alpha * log pi(a'|s') of the next action; pass zeros for none)
// back onto the support z, as the reference does: with b = (T_i - min) / dz, dz = (max - min) /
// (atoms - 1), l = floor(b), u = ceil(b), the mass p_i goes to l with weight (u - b) and to u with
// weight (b - l); when b lands exactly on a support point (l == u) all of it goes to l.
//   target_probs: atoms x B, reward, terminated, entropy: 1 x B; `out` (atoms x B) receives the
//   projected probabilities. `out` must already have that shape (caller's buffer, nothing is
//   allocated) and must not alias target_probs. Each output column sums to the sum of its input
//   column (mass conservation, up to rounding).
// b is computed in double and kept in [0, atoms - 1] (in exact arithmetic the clip already does
// that; the reference's float32 division could land a hair outside, where its one_hot would drop
// the mass). Throws std::invalid_argument for wrong shapes or an out of the wrong size, and
// std::domain_error naming the input and the entry (row, sample) for a NaN or infinite target
// probability, reward, terminated or entropy; both before `out` is written. Finite inputs always
// give atoms in [min, max]: a bootstrap factor gamma (1 - terminated) of 0 contributes 0 even when
// z - entropy overflows, and the support's width must be finite.
template <typename Scalar>
void project_categorical(const CategoricalSupport& support,
                         const ConstMatrixRef<Scalar>& target_probs,
                         const ConstMatrixRef<Scalar>& reward,
                         const ConstMatrixRef<Scalar>& terminated,
                         const ConstMatrixRef<Scalar>& entropy, double gamma,
                         Eigen::Ref<Matrix<Scalar>> out) {
  const char* where = "project_categorical";
  require(support.atoms >= 2 && std::isfinite(support.min) && std::isfinite(support.max) &&
              support.min < support.max && std::isfinite(support.max - support.min),
          where,
          "the support needs at least 2 atoms and finite bounds with min < max (and a finite "
          "width)");
  const Index atoms = support.atoms;
  const Index batch = target_probs.cols();
  require_shape(where, "target probabilities", target_probs, atoms, kAnyDim);
  require_shape(where, "reward", reward, 1, batch);
  require_shape(where, "terminated", terminated, 1, batch);
  require_shape(where, "entropy", entropy, 1, batch);
  require_shape(where, "output", out.rows(), out.cols(), atoms, batch);
  require(std::isfinite(gamma), where, "gamma must be finite");
  // Before any indexing: a NaN atom would be cast to an index.
  detail::require_finite_projection_input<Scalar>("target probabilities", target_probs);
  detail::require_finite_projection_input<Scalar>("reward", reward);
  detail::require_finite_projection_input<Scalar>("terminated", terminated);
  detail::require_finite_projection_input<Scalar>("entropy", entropy);
  const double lo = support.min, hi = support.max;
  const double dz = (hi - lo) / static_cast<double>(atoms - 1);
  const auto last = static_cast<double>(atoms - 1);
  out.setZero();
  for (Index j = 0; j < batch; ++j) {
    const double r = static_cast<double>(reward(0, j));
    const double g = gamma * (1.0 - static_cast<double>(terminated(0, j)));
    const double e = static_cast<double>(entropy(0, j));
    for (Index i = 0; i < atoms; ++i) {
      // The support's atoms as the head defines them: linspace, the last one exactly max.
      const double z = i + 1 == atoms ? hi : lo + dz * static_cast<double>(i);
      const double t = std::clamp(r + (g == 0 ? 0.0 : g * (z - e)), lo, hi);
      const double b = std::clamp((t - lo) / dz, 0.0, last);
      const double l = std::floor(b), u = std::ceil(b);
      const double p = static_cast<double>(target_probs(i, j));
      const auto li = static_cast<Index>(l), ui = static_cast<Index>(u);
      if (li == ui) {
        out(li, j) += static_cast<Scalar>(p);
      } else {
        out(li, j) += static_cast<Scalar>(p * (u - b));
        out(ui, j) += static_cast<Scalar>(p * (b - l));
      }
    }
  }
}

}  // namespace simba
