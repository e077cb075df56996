// SimbaV2's C51 pieces as free functions (v2/categorical_cross_entropy.hpp, rl/c51_losses.hpp):
// the cross-entropy's gradients on log-probabilities and on logits against central differences in
// double, the logits form against the critic head's own log-softmax and backward (bit for bit),
// the lower-target choice by hand. The fixture agreement (PyTorch) is in
// v2_torch_agreement_test.cpp (V2TorchAgreement.C51FunctionsReproduceTheCriticLoss).
#include "simba/rl/c51_losses.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "simba/core/random.hpp"
#include "simba/v2/hyper_categorical_value_head.hpp"

namespace simba {
namespace c51_losses_test {
namespace {

using M = Matrix<double>;

M random_matrix(Rng& rng, Index rows, Index cols, double lo, double hi) {
  M m(rows, cols);
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i) m(i, j) = uniform(rng, lo, hi);
  return m;
}

// Columns that sum to one (a target distribution).
M random_distribution(Rng& rng, Index atoms, Index batch) {
  M t = random_matrix(rng, atoms, batch, 0.0, 1.0);
  for (Index j = 0; j < batch; ++j) t.col(j) /= t.col(j).sum();
  return t;
}

TEST(C51Losses, LogSoftmaxColumnsNormalisesEachColumn) {
  Rng rng(1);
  const M logits = random_matrix(rng, 7, 3, -30.0, 30.0);
  M log_p, p;
  log_softmax_columns<double>(logits, log_p, p);
  for (Index j = 0; j < 3; ++j) {
    EXPECT_NEAR(p.col(j).sum(), 1.0, 1e-14) << j;
    // Shift invariance: the same distribution for logits + c.
    M shifted_log_p, shifted_p;
    log_softmax_columns<double>(logits.array() + 1000.0, shifted_log_p, shifted_p);
    EXPECT_LE((shifted_log_p - log_p).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(C51Losses, CrossEntropyGradientWrtLogProbsIsMinusTargetOverB) {
  Rng rng(2);
  const M t = random_distribution(rng, 5, 4);
  const M log_p = random_matrix(rng, 5, 4, -4.0, -0.1);
  M d;
  const double loss = categorical_cross_entropy<double>(t, log_p, &d);
  EXPECT_NEAR(loss, -(t.array() * log_p.array()).sum() / 4, 1e-14);
  const double h = 1e-6;
  for (Index k = 0; k < log_p.size(); ++k) {
    M a = log_p, b = log_p;
    a(k) += h;
    b(k) -= h;
    const double numeric =
        (categorical_cross_entropy<double>(t, a) - categorical_cross_entropy<double>(t, b)) /
        (2 * h);
    EXPECT_NEAR(d(k), numeric, 1e-9) << k;
    EXPECT_EQ(d(k), t(k) * (-1.0 / 4)) << k;
  }
  EXPECT_THROW(categorical_cross_entropy<double>(t, M(5, 3)), std::invalid_argument);
  EXPECT_THROW(categorical_cross_entropy<double>(M(5, 0), M(5, 0)), std::invalid_argument);
}

// The gradient wrt the logits, (p sum t - t) / B, against central differences; with targets that
// do not sum to one (the projection conserves the input's mass only up to rounding).
TEST(C51Losses, CrossEntropyOnLogitsGradientMatchesFiniteDifferences) {
  Rng rng(3);
  const Index atoms = 9, batch = 3;
  M t = random_distribution(rng, atoms, batch);
  t.col(1) *= 0.7;
  const M logits = random_matrix(rng, atoms, batch, -3.0, 3.0);
  M log_p, p, d;
  const double loss = categorical_cross_entropy_logits<double>(t, logits, log_p, p, &d);
  EXPECT_DOUBLE_EQ(loss, categorical_cross_entropy<double>(t, log_p));
  const auto f = [&](const M& x) {
    M lp, pp;
    return categorical_cross_entropy_logits<double>(t, x, lp, pp);
  };
  double worst = 0;
  const double h = 1e-5;
  for (Index k = 0; k < logits.size(); ++k) {
    M a = logits, b = logits;
    a(k) += h;
    b(k) -= h;
    const double numeric = (f(a) - f(b)) / (2 * h);
    worst = std::max(worst, std::abs(d(k) - numeric) / std::max(std::abs(numeric), 1e-3));
  }
  EXPECT_LE(worst, 1e-6);
  for (Index j = 0; j < batch; ++j)
    for (Index i = 0; i < atoms; ++i)
      EXPECT_NEAR(d(i, j), (p(i, j) * t.col(j).sum() - t(i, j)) / batch, 1e-15);
}

// The head's log-probabilities are log_softmax_columns of its logits, and its backward of the
// cross-entropy's gradient hands its branch what categorical_cross_entropy_logits computes: the
// input gradients agree bit for bit.
TEST(C51Losses, CrossEntropyOnLogitsIsWhatTheCriticHeadComputes) {
  ParameterStore<double> store;
  const CategoricalSupport support{11, -2.0, 2.0};
  HyperCategoricalValueHead<double> head(store, "head", 6, support);
  store.allocate();
  Rng rng(4);
  head.reset_parameters(rng);
  const M z = random_matrix(rng, 6, 5, -1.0, 1.0);
  const M t = random_distribution(rng, 11, 5);
  const M log_p_head = head.forward(z);
  M log_p, p, d_logits, d_log_p;
  const double loss =
      categorical_cross_entropy_logits<double>(t, head.logits(), log_p, p, &d_logits);
  EXPECT_EQ(log_p, log_p_head);
  EXPECT_EQ(p, head.probs());
  EXPECT_EQ(loss, categorical_cross_entropy<double>(t, head.log_probs(), &d_log_p));
  const M d_z_head = head.backward(d_log_p, GradMode::kInputOnly);
  const M d_z_branch = head.branch().backward(d_logits, GradMode::kInputOnly);
  EXPECT_EQ(d_z_head, d_z_branch);
}

TEST(C51Losses, FoldLowerCategoricalKeepsTheLowerCriticsDistribution) {
  M probs[3] = {M::Constant(2, 3, 0.5), M(2, 3), M(2, 3)};
  probs[1] << 0.1, 0.2, 0.3, 0.9, 0.8, 0.7;
  probs[2] << 0.4, 0.6, 0.25, 0.6, 0.4, 0.75;
  const M q[3] = {(M(1, 3) << 1.0, 2.0, 3.0).finished(), (M(1, 3) << 0.5, 2.0, 4.0).finished(),
                  (M(1, 3) << 0.7, 1.0, 3.0).finished()};
  M min_q, lower;
  Eigen::Matrix<int, 1, Eigen::Dynamic> argmin;
  for (int i = 0; i < 3; ++i)
    fold_lower_categorical<double>(q[i], probs[i], i, min_q, argmin, lower);
  EXPECT_EQ(min_q, (M(1, 3) << 0.5, 1.0, 3.0).finished());
  EXPECT_EQ(argmin(0, 0), 1);
  EXPECT_EQ(argmin(0, 1), 2);
  EXPECT_EQ(argmin(0, 2), 0) << "a tie keeps the first critic";
  EXPECT_EQ(lower.col(0), probs[1].col(0));
  EXPECT_EQ(lower.col(1), probs[2].col(1));
  EXPECT_EQ(lower.col(2), probs[0].col(2));
  EXPECT_THROW(fold_lower_categorical<double>(q[1], M(3, 3), 1, min_q, argmin, lower),
               std::invalid_argument);
  EXPECT_THROW(fold_lower_categorical<double>(q[1], M(2, 2), 0, min_q, argmin, lower),
               std::invalid_argument);
}

}  // namespace
}  // namespace c51_losses_test
}  // namespace simba
