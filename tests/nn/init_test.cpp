#include "simba/core/init.hpp"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>

namespace simba {
namespace init_test {
namespace {

// Largest |entry| of the Gram matrix minus gain^2 I, on the side that must be orthonormal.
double orthogonality_error(const Eigen::MatrixXd& w, double gain) {
  const Eigen::MatrixXd gram = w.rows() >= w.cols() ? Eigen::MatrixXd(w.transpose() * w)
                                                    : Eigen::MatrixXd(w * w.transpose());
  return (gram - gain * gain * Eigen::MatrixXd::Identity(gram.rows(), gram.cols()))
      .cwiseAbs()
      .maxCoeff();
}

TEST(Init, OrthogonalTallWideAndSquare) {
  for (const double gain : {1.0, std::sqrt(2.0)})
    for (const auto& shape :
         {std::pair<Index, Index>{64, 16}, {16, 64}, {32, 32}, {1, 8}, {8, 1}}) {
      Eigen::MatrixXd w(shape.first, shape.second);
      Rng rng(11);
      init_orthogonal(w, rng, gain);
      EXPECT_LE(orthogonality_error(w, gain), 1e-5)
          << shape.first << "x" << shape.second << " gain " << gain;
    }
}

TEST(Init, OrthogonalIsTheQFactorWithPositiveDiagonalR) {
  // init_orthogonal draws a max x min Gaussian G (column by column) and keeps Q of G = QR with
  // the signs fixed so diag(R) > 0: then Q^T G = R is upper triangular with a positive diagonal.
  // Without the sign fix the diagonal's signs would be random (and Q not Haar-distributed).
  for (const auto& shape : {std::pair<Index, Index>{12, 5}, {5, 12}, {7, 7}}) {
    const Index n = std::max(shape.first, shape.second), m = std::min(shape.first, shape.second);
    Eigen::MatrixXd w(shape.first, shape.second), gaussian(n, m);
    Rng rng(21), same(21);
    init_orthogonal(w, rng, 1.0);
    fill_standard_normal(gaussian, same);
    const Eigen::MatrixXd q = shape.first >= shape.second ? w : Eigen::MatrixXd(w.transpose());
    const Eigen::MatrixXd r = q.transpose() * gaussian;
    EXPECT_LT(r.triangularView<Eigen::StrictlyLower>().toDenseMatrix().cwiseAbs().maxCoeff(),
              1e-10);
    EXPECT_GT(r.diagonal().minCoeff(), 0.0) << shape.first << "x" << shape.second;
  }
}

// The previous implementation, kept here as the reference: Eigen's Householder QR of the same
// Gaussian draw, with the columns' signs fixed by diag(R).
Eigen::MatrixXd reference_orthogonal(Index rows, Index cols, Rng& rng, double gain) {
  const Index n = std::max(rows, cols), m = std::min(rows, cols);
  Eigen::MatrixXd gaussian(n, m);
  fill_standard_normal(gaussian, rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(gaussian);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(n, m);
  for (Index k = 0; k < m; ++k)
    if (qr.matrixQR()(k, k) < 0) q.col(k) = -q.col(k);
  return rows >= cols ? Eigen::MatrixXd(gain * q) : Eigen::MatrixXd(gain * q.transpose());
}

TEST(Init, OrthogonalAgreesWithEigensHouseholderQr) {
  for (const auto& shape :
       {std::pair<Index, Index>{300, 80}, {80, 300}, {64, 64}, {1, 1}, {2, 9}}) {
    Rng rng(5), same(5);
    Eigen::MatrixXd w(shape.first, shape.second);
    init_orthogonal(w, rng, 1.5);
    const Eigen::MatrixXd expected = reference_orthogonal(shape.first, shape.second, same, 1.5);
    EXPECT_LE((w - expected).cwiseAbs().maxCoeff(), 1e-12) << shape.first << "x" << shape.second;
  }
}

TEST(Init, OrthogonalFloat) {
  Eigen::MatrixXf w(48, 20);
  Rng rng(12);
  init_orthogonal(w, rng, 1.0);
  EXPECT_LE(orthogonality_error(w.cast<double>(), 1.0), 1e-5);
}

TEST(Init, OrthogonalIsNotTheSameMatrixForEverySeed) {
  Eigen::MatrixXd a(10, 10), b(10, 10), c(10, 10);
  Rng ra(1), rb(1), rc(2);
  init_orthogonal(a, ra);
  init_orthogonal(b, rb);
  init_orthogonal(c, rc);
  EXPECT_EQ(a, b);
  EXPECT_GT((a - c).cwiseAbs().maxCoeff(), 0.1);
}

TEST(Init, TruncatedHeNormalStatistics) {
  const Index fan_in = 1024;
  Eigen::MatrixXd w(512, fan_in);
  Rng rng(13);
  init_truncated_he_normal(w, rng, fan_in);
  const double target = std::sqrt(2.0 / fan_in);
  const double mean = w.mean();
  const double std_dev = std::sqrt((w.array() - mean).square().mean());
  EXPECT_NEAR(std_dev / target, 1.0, 0.02);
  EXPECT_LT(std::abs(mean), 0.01 * target);
  const double bound = 2.0 * target / kTruncatedNormalStd;
  EXPECT_LE(w.cwiseAbs().maxCoeff(), bound);
  // Truncated, not merely scaled: values reach close to the bound (an untruncated normal of this
  // std would exceed it about 2.1% of the time, i.e. thousands of entries).
  EXPECT_GT(w.cwiseAbs().maxCoeff(), 0.99 * bound);
}

TEST(Init, TruncatedHeNormalUsesFanInAndIsSeeded) {
  Eigen::MatrixXf a(64, 256), b(64, 256), c(64, 256);
  Rng ra(5), rb(5), rc(6);
  Init init = Init::truncated_he_normal();
  apply_init(init, a, ra);  // fan_in = cols
  apply_init(init, b, rb);
  apply_init(init, c, rc);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  const double std_dev = std::sqrt(a.cast<double>().array().square().mean());
  EXPECT_NEAR(std_dev / std::sqrt(2.0 / 256), 1.0, 0.05);
  Rng rng(1);
  EXPECT_THROW(init_truncated_he_normal(a, rng, 0), std::invalid_argument);
}

TEST(Init, ApplyInitDispatches) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Ones(6, 3);
  Rng rng(7);
  apply_init(Init::zeros(), w, rng);
  EXPECT_EQ(w.cwiseAbs().maxCoeff(), 0.0);
  apply_init(Init::orthogonal(3.0), w, rng);
  EXPECT_LE(orthogonality_error(w, 3.0), 1e-5);
}

}  // namespace
}  // namespace init_test
}  // namespace simba
