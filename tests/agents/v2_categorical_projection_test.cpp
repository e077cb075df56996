#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>
#include <string>

#include "simba/core/random.hpp"
#include "simba/v2/categorical_cross_entropy.hpp"
#include "simba/v2/categorical_projection.hpp"

namespace simba {
namespace v2_categorical_projection_test {
namespace {

// 5 atoms on [-2, 2]: spacing 1, so every atom and every b below is exact in binary.
const CategoricalSupport kDyadic{5, -2.0, 2.0};

Eigen::MatrixXd row(double v) { return Eigen::MatrixXd::Constant(1, 1, v); }

Eigen::MatrixXd project(const CategoricalSupport& s, const Eigen::MatrixXd& p, double r,
                        double term, double entropy, double gamma) {
  Eigen::MatrixXd out(s.atoms, 1);
  project_categorical<double>(s, p, row(r), row(term), row(entropy), gamma, out);
  return out;
}

TEST(CategoricalProjection, ConservesMassOnRandomBatches) {
  Rng rng(3);
  const CategoricalSupport s;  // the reference's 101 atoms on [-5, 5]
  const Index batch = 64;
  Eigen::MatrixXd logits(s.atoms, batch);
  fill_standard_normal(logits, rng);
  Eigen::MatrixXd p = (2.0 * logits).array().exp();
  for (Index j = 0; j < batch; ++j) p.col(j) /= p.col(j).sum();
  Eigen::MatrixXd r(1, batch), term(1, batch), ent(1, batch);
  fill_standard_normal(r, rng);
  fill_standard_normal(ent, rng);
  r *= 4.0;  // some targets clip at either end
  for (Index j = 0; j < batch; ++j) term(0, j) = j % 3 == 0 ? 1.0 : 0.0;
  Eigen::MatrixXd out(s.atoms, batch);
  project_categorical<double>(s, p, r, term, ent, 0.99, out);
  for (Index j = 0; j < batch; ++j) {
    EXPECT_NEAR(out.col(j).sum(), 1.0, 1e-12) << "column " << j;
    EXPECT_GE(out.col(j).minCoeff(), 0.0);
  }
  // Also for unnormalised input: the output's column sums are the input's.
  const Eigen::MatrixXd half = 0.5 * p;
  project_categorical<double>(s, half, r, term, ent, 0.99, out);
  for (Index j = 0; j < batch; ++j) EXPECT_NEAR(out.col(j).sum(), 0.5, 1e-12);
}

TEST(CategoricalProjection, AtomOnASupportPointKeepsAllItsMass) {
  // gamma 0 (or terminated): every atom goes to T = r = 1, b = 3 exactly: all mass at atom 3.
  Eigen::MatrixXd p(5, 1);
  p << 0.1, 0.2, 0.3, 0.15, 0.25;
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(5, 1);
  expected(3) = 1.0;
  EXPECT_EQ(project(kDyadic, p, 1.0, 0.0, 0.0, 0.0), expected);
  EXPECT_EQ(project(kDyadic, p, 1.0, 1.0, 0.0, 0.99), expected);
  // r = 0, gamma 1, no entropy: every atom lands on itself, the projection is the identity.
  EXPECT_EQ(project(kDyadic, p, 0.0, 0.0, 0.0, 1.0), p);
  // The same on the reference's support (spacing 0.1, inexact in binary): identity to rounding.
  const CategoricalSupport s;
  Eigen::MatrixXd q = Eigen::MatrixXd::Constant(s.atoms, 1, 1.0 / 101.0);
  q(7) += 0.2;
  q /= q.sum();
  EXPECT_LT((project(s, q, 0.0, 0.0, 0.0, 1.0) - q).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(CategoricalProjection, ClipsAtBothEnds) {
  Eigen::MatrixXd p(5, 1);
  p << 0.1, 0.2, 0.3, 0.15, 0.25;
  Eigen::MatrixXd top = Eigen::MatrixXd::Zero(5, 1), bottom = top;
  top(4) = 1.0;
  bottom(0) = 1.0;
  EXPECT_EQ(project(kDyadic, p, 10.0, 0.0, 0.0, 0.9), top);
  EXPECT_EQ(project(kDyadic, p, -10.0, 0.0, 0.0, 0.9), bottom);
  // A large entropy term pushes every atom below v_min.
  EXPECT_EQ(project(kDyadic, p, 0.0, 0.0, 100.0, 0.9), bottom);
  // Partly clipped, by hand: T = z + 1.5 = (-0.5, 0.5, 1.5, 2.5 -> 2, 3.5 -> 2), b = T + 2 =
  // (1.5, 2.5, 3.5, 4, 4): atom 1 gets 0.05, atom 2 0.05 + 0.1, atom 3 0.1 + 0.15,
  // atom 4 0.15 + 0.15 + 0.25.
  Eigen::MatrixXd expected(5, 1);
  expected << 0.0, 0.05, 0.15, 0.25, 0.55;
  EXPECT_LT((project(kDyadic, p, 1.5, 0.0, 0.0, 1.0) - expected).cwiseAbs().maxCoeff(), 1e-15);
  // Partly clipped below: T = z - 1.5 = (-3.5 -> -2, -2.5 -> -2, -1.5, -0.5, 0.5), b = (0, 0, 0.5,
  // 1.5, 2.5).
  expected << 0.1 + 0.2 + 0.15, 0.15 + 0.075, 0.075 + 0.125, 0.125, 0.0;
  EXPECT_LT((project(kDyadic, p, -1.5, 0.0, 0.0, 1.0) - expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(CategoricalProjection, MatchesAHandComputedTargetWithEntropy) {
  // Uniform p = 0.2, r = 0, gamma 0.5, entropy term 1: T = 0.5 (z - 1) = (-1.5, -1, -0.5, 0, 0.5),
  // b = T + 2 = (0.5, 1, 1.5, 2, 2.5).
  const Eigen::MatrixXd p = Eigen::MatrixXd::Constant(5, 1, 0.2);
  Eigen::MatrixXd expected(5, 1);
  expected << 0.1, 0.4, 0.4, 0.1, 0.0;
  EXPECT_LT((project(kDyadic, p, 0.0, 0.0, 1.0, 0.5) - expected).cwiseAbs().maxCoeff(), 1e-15);
  // terminated: T = r = 0.25 for every atom, b = 2.25: 0.75 to atom 2 and 0.25 to atom 3.
  expected << 0.0, 0.0, 0.75, 0.25, 0.0;
  EXPECT_LT((project(kDyadic, p, 0.25, 1.0, 1.0, 0.5) - expected).cwiseAbs().maxCoeff(), 1e-15);
  // Columns are independent: a batch of the two equals the two single columns.
  Eigen::MatrixXd pb(5, 2), rb(1, 2), tb(1, 2), eb(1, 2), out(5, 2);
  pb << p, p;
  rb << 0.0, 0.25;
  tb << 0.0, 1.0;
  eb << 1.0, 1.0;
  project_categorical<double>(kDyadic, pb, rb, tb, eb, 0.5, out);
  EXPECT_EQ(out.col(0), project(kDyadic, p, 0.0, 0.0, 1.0, 0.5));
  EXPECT_EQ(out.col(1), project(kDyadic, p, 0.25, 1.0, 1.0, 0.5));
}

TEST(CategoricalProjection, FloatAgreesWithDouble) {
  Eigen::MatrixXd p(5, 1);
  p << 0.1, 0.2, 0.3, 0.15, 0.25;
  Eigen::MatrixXf out(5, 1);
  const Eigen::MatrixXf pf = p.cast<float>();
  project_categorical<float>(kDyadic, pf, Eigen::MatrixXf::Constant(1, 1, 1.5f),
                             Eigen::MatrixXf::Zero(1, 1), Eigen::MatrixXf::Zero(1, 1), 1.0, out);
  EXPECT_LT((out.cast<double>() - project(kDyadic, p, 1.5, 0.0, 0.0, 1.0)).cwiseAbs().maxCoeff(),
            1e-7);
}

TEST(CategoricalProjection, RejectsWrongShapes) {
  const Eigen::MatrixXd p = Eigen::MatrixXd::Constant(5, 2, 0.2);
  const Eigen::MatrixXd one = Eigen::MatrixXd::Zero(1, 2);
  Eigen::MatrixXd out(5, 2), small(4, 2);
  EXPECT_THROW(project_categorical<double>(kDyadic, p, one, one, one, 0.9, small),
               std::invalid_argument);
  EXPECT_THROW(
      project_categorical<double>(kDyadic, p, Eigen::MatrixXd::Zero(1, 3), one, one, 0.9, out),
      std::invalid_argument);
  EXPECT_THROW(
      project_categorical<double>(kDyadic, Eigen::MatrixXd::Zero(4, 2), one, one, one, 0.9, out),
      std::invalid_argument);
  EXPECT_THROW(project_categorical<double>(CategoricalSupport{1, 0, 1}, p, one, one, one, 0.9, out),
               std::invalid_argument);
}

// Issue 23 item 3: a NaN or infinite target input used to be clamped (NaN stays NaN) and cast to
// an atom index (an assertion abort with Eigen's asserts, silent mass at a wrong atom, or a write
// out of bounds). Each is refused before anything is written, naming the input and the sample.
TEST(CategoricalProjection, RefusesNonFiniteInputsNamingTheInputAndTheSample) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::MatrixXd p = Eigen::MatrixXd::Constant(5, 3, 0.2);
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(1, 3);
  const auto expect_refused = [&](const Eigen::MatrixXd& probs, const Eigen::MatrixXd& reward,
                                  const Eigen::MatrixXd& term, const Eigen::MatrixXd& entropy,
                                  const std::string& expected) {
    Eigen::MatrixXd out = Eigen::MatrixXd::Constant(5, 3, 7.0);
    try {
      project_categorical<double>(kDyadic, probs, reward, term, entropy, 0.9, out);
      ADD_FAILURE() << "no throw, expected: " << expected;
    } catch (const std::domain_error& e) {
      EXPECT_EQ(std::string(e.what()), expected);
    }
    EXPECT_EQ(out, Eigen::MatrixXd::Constant(5, 3, 7.0)) << "the output was written";
  };
  Eigen::MatrixXd bad = zero;
  bad(0, 1) = nan;
  expect_refused(p, bad, zero, zero,
                 "project_categorical: reward(0, 1) is not finite (nan); nothing was projected");
  expect_refused(p, zero, zero, bad,
                 "project_categorical: entropy(0, 1) is not finite (nan); nothing was projected");
  expect_refused(p, zero, bad, zero,
                 "project_categorical: terminated(0, 1) is not finite (nan); nothing was "
                 "projected");
  bad(0, 1) = 0;
  bad(0, 2) = -inf;
  expect_refused(p, zero, zero, bad,
                 "project_categorical: entropy(0, 2) is not finite (-inf); nothing was projected");
  Eigen::MatrixXd bad_p = p;
  bad_p(3, 2) = nan;
  expect_refused(bad_p, zero, zero, zero,
                 "project_categorical: target probabilities(3, 2) is not finite (nan); nothing "
                 "was projected");
  // Finite but extreme inputs still project (clipped to the support's ends), conserving mass.
  Eigen::MatrixXd big = zero;
  big(0, 0) = 1e308;
  big(0, 1) = -1e308;
  Eigen::MatrixXd out(5, 3);
  project_categorical<double>(kDyadic, p, big, zero, big, 1.0, out);
  for (Index j = 0; j < 3; ++j) EXPECT_NEAR(out.col(j).sum(), 1.0, 1e-12);
}

TEST(CategoricalCrossEntropy, IsTheMeanOverTheBatch) {
  Eigen::MatrixXd t(2, 2), lp(2, 2);
  t << 1.0, 0.5, 0.0, 0.5;
  lp << -1.0, -2.0, -3.0, -4.0;
  // column 0: 1; column 1: 0.5 * 2 + 0.5 * 4 = 3; mean 2.
  EXPECT_DOUBLE_EQ(categorical_cross_entropy<double>(t, lp), 2.0);
}

}  // namespace
}  // namespace v2_categorical_projection_test
}  // namespace simba
