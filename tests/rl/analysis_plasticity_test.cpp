#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "simba/analysis/plasticity.hpp"
#include "simba/core/random.hpp"

namespace simba {
namespace analysis_plasticity_test {
namespace {

// A rows x cols matrix U diag(sigma) V^T with orthonormal U, V: its singular values are sigma.
Matrix<double> with_singular_values(Index rows, Index cols, const Vector<double>& sigma,
                                    std::uint64_t seed) {
  Rng rng(seed);
  Matrix<double> a(rows, rows), b(cols, cols);
  fill_standard_normal(a, rng);
  fill_standard_normal(b, rng);
  const Matrix<double> u = Eigen::HouseholderQR<Matrix<double>>(a).householderQ();
  const Matrix<double> v = Eigen::HouseholderQR<Matrix<double>>(b).householderQ();
  const Index r = sigma.size();
  return u.leftCols(r) * sigma.asDiagonal() * v.leftCols(r).transpose();
}

TEST(DormantRatio, CountsUnitsByNormalisedMeanAbsoluteActivation) {
  // Mean |activation| per unit: 0, 1, 2, 0.1 (signs do not matter); layer mean 0.775.
  Matrix<double> f(4, 2);
  f << 0, 0,                                           //
      1, -1,                                           //
      -2, 2,                                           //
      0.05, 0.15;                                      //
  EXPECT_EQ(dormant_count(f, 0.0), 1);                 // only the dead unit
  EXPECT_EQ(dormant_count(f, 0.1), 1);                 // 0.1 / 0.775 = 0.129 > 0.1
  EXPECT_EQ(dormant_count(f, 0.2), 2);                 // ... <= 0.2
  EXPECT_EQ(dormant_count(f, 1.0 / 0.775 - 1e-9), 2);  // unit 1's score is 1 / 0.775
  EXPECT_EQ(dormant_count(f, 1.0 / 0.775 + 1e-9), 3);
  EXPECT_DOUBLE_EQ(dormant_ratio(f), 0.25);
  EXPECT_DOUBLE_EQ(dormant_ratio(f, 0.2), 0.5);
  // Scale-free: multiplying the layer by a constant changes nothing.
  EXPECT_EQ(dormant_count(Matrix<double>(1e-6 * f), 0.2), 2);
}

TEST(DormantRatio, DeadReluUnitsAndAnAllZeroLayer) {
  Rng rng(1);
  Matrix<float> f(10, 32);
  fill_standard_normal(f, rng);
  f = f.cwiseMax(0.0f);  // ReLU features: no unit is dead on 32 samples (almost surely)
  EXPECT_EQ(dormant_count(f, 0.0), 0);
  f.row(2).setZero();
  f.row(7).setZero();
  EXPECT_DOUBLE_EQ(dormant_ratio(f, 0.0), 0.2);
  EXPECT_DOUBLE_EQ(dormant_ratio(Matrix<double>::Zero(5, 3), 0.0), 1.0);
}

TEST(StableRank, ExactlyRankRMatrices) {
  for (Index r : {1, 3, 8}) {
    const Matrix<double> f = with_singular_values(16, 40, Vector<double>::Ones(r), 10 + r);
    EXPECT_EQ(srank(f), r) << r;
    EXPECT_EQ(stable_rank(f, 1e-6), r) << r;
  }
  EXPECT_EQ(srank(Matrix<double>::Zero(4, 6)), 0);
  EXPECT_EQ(stable_rank(Matrix<double>::Zero(4, 6), 0.0), 0);
}

TEST(StableRank, SrankKeepsOneMinusDeltaOfTheSingularValueSum) {
  // sigma = 10, 1, 0.05: sum 11.05; 99% of it is 10.94, reached by 10 + 1 = 11 (k = 2).
  Vector<double> sigma(3);
  sigma << 10, 1, 0.05;
  const Matrix<double> f = with_singular_values(8, 20, sigma, 4);
  const Vector<double> s = feature_singular_values(f);
  ASSERT_EQ(s.size(), 8);
  EXPECT_NEAR(s(0), 10, 1e-10);
  EXPECT_NEAR(s(2), 0.05, 1e-10);
  EXPECT_EQ(srank(f), 2);
  EXPECT_EQ(srank(f, 0.001), 3);  // needs 99.9%: 11 / 11.05 = 99.55% is not enough
  EXPECT_EQ(srank(f, 0.5), 1);
  // The paper's threshold count.
  EXPECT_EQ(stable_rank(f, 0.5), 2);
  EXPECT_EQ(stable_rank(f, 0.01), 3);
  EXPECT_EQ(stable_rank(f, 20.0), 0);
  // Transposing (batch x features) changes no singular value.
  EXPECT_EQ(srank(Matrix<double>(f.transpose())), 2);
}

TEST(FeatureNorm, MeanOfColumnNorms) {
  Matrix<double> f(2, 3);
  f << 3, 0, 1,  //
      4, 0, 0;   //
  EXPECT_DOUBLE_EQ(feature_norm(f), (5.0 + 0.0 + 1.0) / 3.0);
  // Unit columns have norm 1 whatever the dimension.
  Rng rng(2);
  Matrix<float> g(64, 10);
  fill_standard_normal(g, rng);
  g.colwise().normalize();
  EXPECT_NEAR(feature_norm(g), 1.0, 1e-6);
}

TEST(PlasticityMetrics, BundlesTheThreeMetrics) {
  Matrix<double> f = with_singular_values(6, 12, Vector<double>::Ones(2), 9);
  f.row(0).setZero();
  const PlasticityMetrics m = plasticity_metrics(f, {0.0, 0.01});
  EXPECT_DOUBLE_EQ(m.dormant_ratio, dormant_ratio(f, 0.0));
  EXPECT_GE(m.dormant_ratio, 1.0 / 6.0);
  EXPECT_EQ(m.srank, srank(f));
  EXPECT_DOUBLE_EQ(m.feature_norm, feature_norm(f));
  // Works on a block (a layer's output slice) without a copy by the caller.
  EXPECT_DOUBLE_EQ(feature_norm(f.topRows(3)), feature_norm(Matrix<double>(f.topRows(3))));
}

TEST(PlasticityMetrics, RejectsEmptyAndNonFiniteInputAndBadThresholds) {
  EXPECT_THROW(feature_norm(Matrix<double>(0, 4)), std::invalid_argument);
  EXPECT_THROW(dormant_ratio(Matrix<double>(3, 0)), std::invalid_argument);
  Matrix<double> f = Matrix<double>::Ones(3, 3);
  f(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(srank(f), std::invalid_argument);
  EXPECT_THROW(dormant_count(Matrix<double>::Ones(3, 3), -0.1), std::invalid_argument);
  EXPECT_THROW(srank(Matrix<double>::Ones(3, 3), 1.0), std::invalid_argument);
  EXPECT_THROW(stable_rank(Matrix<double>::Ones(3, 3), -1.0), std::invalid_argument);
}

}  // namespace
}  // namespace analysis_plasticity_test
}  // namespace simba
