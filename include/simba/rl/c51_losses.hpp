// The pieces of SimbaV2's distributional (C51) SAC critic update as free functions, for an update
// of one's own; SimbaV2Sac::critic_loss is these calls in this order:
//   1. the lower-target choice: fold_lower_categorical over the target critics at (s', a'), which
//      keeps per sample the critic with the lower expected value and its distribution;
//   2. the distributional TD target: project_categorical (v2/categorical_projection.hpp) of that
//      distribution on the atoms clip(r + gamma (1 - terminated) (z - alpha log pi(a'|s'))),
//      a constant;
//   3. the loss: categorical_cross_entropy (v2/categorical_cross_entropy.hpp) of each online
//      critic's log-probabilities at (s, a) against it, its gradient -target / B handed to the
//      critic's backward; categorical_cross_entropy_logits is the same on logits.
// The actor and temperature losses are SAC's (rl/sac_losses.hpp) on the expected values.
// Matrices are column-major, features x B (one column per sample).
#pragma once

#include <Eigen/Core>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/sac_losses.hpp"
#include "simba/v2/categorical_cross_entropy.hpp"
#include "simba/v2/categorical_projection.hpp"

namespace simba {

// fold_lower (rl/sac_losses.hpp) of critic i's expected values q (1 x B), carrying its
// distribution: lower_probs (atoms x B) holds, for each sample, the probabilities (probs, atoms x
// B) of the critic now in argmin. Call it for i = 0, 1, ... in order; i == 0 starts the fold
// (lower_probs = probs), and ties keep the first critic. Nothing is allocated once the outputs
// have their shapes.
template <typename Scalar>
void fold_lower_categorical(const ConstMatrixRef<Scalar>& q, const ConstMatrixRef<Scalar>& probs,
                            int i, Matrix<Scalar>& min_q,
                            Eigen::Matrix<int, 1, Eigen::Dynamic>& argmin,
                            Matrix<Scalar>& lower_probs) {
  const char* where = "fold_lower_categorical";
  require_shape(where, "probabilities", probs, kAnyDim, q.cols());
  if (i > 0)
    require_shape(where, "running lower distribution", lower_probs.rows(), lower_probs.cols(),
                  probs.rows(), probs.cols());
  fold_lower<Scalar>(q, i, min_q, argmin);
  if (i == 0) {
    lower_probs = probs;
    return;
  }
  for (Index j = 0; j < q.cols(); ++j)
    if (argmin(0, j) == i) lower_probs.col(j) = probs.col(j);
}

}  // namespace simba
