#include "simba/layers/running_norm.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::RunningNorm<float>;
template class simba::RunningNorm<double>;

namespace simba {
namespace running_norm_test {
namespace {

using testing::random_matrix;

// Samples of 4 features with different means and scales. The initial statistics act as a prior
// pseudo-sample of weight 1e-4 at mean 0, which shifts the variance by about 1e-4 * mean^2 / n:
// negligible (< 2e-7 relative at n = 2000) for the first three features, but not for the last
// (mean -50, std 0.01), which only the exact comparisons use.
constexpr Index kFeatures = 4, kPriorNegligible = 3;
Eigen::MatrixXd samples(Index n = 10000) {
  Rng rng(42);
  Eigen::MatrixXd x = random_matrix(kFeatures, n, rng);
  x.row(0) = x.row(0) * 2.0 + Eigen::RowVectorXd::Constant(n, 3.0);
  x.row(1) = x.row(1) * 0.5 - Eigen::RowVectorXd::Constant(n, 2.0);
  x.row(2) = x.row(2).array().exp();  // skewed
  x.row(3) = x.row(3) * 0.01 - Eigen::RowVectorXd::Constant(n, 50.0);
  return x;
}

double max_relative_difference(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return ((a - b).array().abs() / b.array().abs().max(1e-300)).maxCoeff();
}

TEST(RunningNorm, InitialStatistics) {
  RunningNorm<double> norm("rsnorm", 4);
  EXPECT_EQ(norm.mean(), Eigen::VectorXd::Zero(4));
  EXPECT_EQ(norm.var(), Eigen::VectorXd::Ones(4));
  EXPECT_EQ(norm.count(), 1e-4);
  EXPECT_EQ(norm.eps(), 1e-8);
}

TEST(RunningNorm, MatchesTwoPassStatisticsInAnyChunking) {
  const Eigen::MatrixXd x = samples();
  const Index n = x.cols();
  const Eigen::VectorXd mean = x.rowwise().mean();
  const Eigen::VectorXd var = (x.colwise() - mean).array().square().rowwise().mean();  // biased

  RunningNorm<double> one_at_a_time("rsnorm", kFeatures), chunked("rsnorm", kFeatures),
      whole("rsnorm", kFeatures);
  for (Index j = 0; j < n; ++j) one_at_a_time.update(x.col(j));
  const std::vector<Index> chunks = {1, 7, 250, 3, 1000, 2, 4096, 641};
  Index start = 0;
  for (std::size_t c = 0; start < n; ++c) {
    const Index size = std::min(chunks[c % chunks.size()], n - start);
    chunked.update(x.middleCols(start, size));
    start += size;
  }
  whole.update(x);

  for (const auto* norm : {&one_at_a_time, &chunked, &whole}) {
    EXPECT_NEAR(norm->count(), n + 1e-4, 1e-9);
    // The prior (mean 0, var 1, weight 1e-4) moves the statistics by about 1e-8 relative; an
    // unbiased variance would differ by 1e-4.
    const auto easy = [](const Eigen::VectorXd& v) { return v.head(kPriorNegligible); };
    EXPECT_LT(max_relative_difference(easy(norm->mean()), easy(mean)), 1e-6);
    EXPECT_LT(max_relative_difference(easy(norm->var()), easy(var)), 1e-6);
    // Exactly: the prior is one more (weighted) sample group.
    const double c0 = 1e-4, total = c0 + n;
    const Eigen::VectorXd exact_mean = mean * (n / total);
    const Eigen::VectorXd exact_var =
        (Eigen::VectorXd::Constant(kFeatures, c0) + var * n + mean.cwiseAbs2() * (c0 * n / total)) /
        total;
    EXPECT_LT(max_relative_difference(norm->mean(), exact_mean), 1e-10);
    EXPECT_LT(max_relative_difference(norm->var(), exact_var), 1e-10);
  }
  EXPECT_LT(max_relative_difference(chunked.mean(), one_at_a_time.mean()), 1e-10);
  EXPECT_LT(max_relative_difference(chunked.var(), one_at_a_time.var()), 1e-10);
}

TEST(RunningNorm, OneAtATimeIsThePapersRecurrence) {
  // Paper eq. 3-4: mu_t = mu + delta / t, var_t = (t - 1) / t * (var + delta^2 / t).
  const Eigen::MatrixXd x = samples(2000).topRows(kPriorNegligible);
  Eigen::VectorXd mu = Eigen::VectorXd::Zero(x.rows()), var = Eigen::VectorXd::Ones(x.rows());
  RunningNorm<double> norm("rsnorm", x.rows());
  for (Index t = 1; t <= x.cols(); ++t) {
    const Eigen::VectorXd delta = x.col(t - 1) - mu;
    mu += delta / static_cast<double>(t);
    var = (var + delta.cwiseAbs2() / static_cast<double>(t)) * ((t - 1.0) / t);
    norm.update(x.col(t - 1));
  }
  EXPECT_LT(max_relative_difference(norm.mean(), mu), 1e-6);
  EXPECT_LT(max_relative_difference(norm.var(), var), 1e-6);
}

TEST(RunningNorm, RejectsNonFiniteValuesAndLeavesStatisticsUnchanged) {
  RunningNorm<double> norm("rsnorm", 4);
  norm.update(samples(10));
  const Eigen::VectorXd mean = norm.mean(), var = norm.var();
  const double count = norm.count();
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity()}) {
    Eigen::MatrixXd batch = Eigen::MatrixXd::Ones(4, 5);
    batch(2, 3) = bad;
    batch(3, 4) = bad;  // a later bad value is not the one reported
    try {
      norm.update(batch);
      ADD_FAILURE() << "no exception for " << bad;
    } catch (const std::domain_error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("row 2"), std::string::npos) << message;
      EXPECT_NE(message.find("column 3"), std::string::npos) << message;
      EXPECT_NE(message.find("RunningNorm"), std::string::npos) << message;
    }
    EXPECT_EQ(norm.mean(), mean);
    EXPECT_EQ(norm.var(), var);
    EXPECT_EQ(norm.count(), count);
  }
  testing::expect_invalid_argument([&] { norm.update(Eigen::MatrixXd::Ones(3, 2)); },
                                   {"RunningNorm", "3x2", "4xB"});
  EXPECT_EQ(norm.count(), count);
  norm.update(Eigen::MatrixXd(4, 0));  // empty: nothing to fold in
  EXPECT_EQ(norm.count(), count);
}

// Issue 23 item 8: a finite batch whose square overflows (1e200 in double) made the variance
// infinite without a word (and the normalisation of that feature 0 from then on). Such a batch is
// refused before the statistics change, naming the row and the statistic.
TEST(RunningNorm, RefusesABatchThatWouldMakeTheStatisticsNonFinite) {
  RunningNorm<double> norm("rsnorm", 4);
  norm.update(samples(10));
  const Eigen::VectorXd mean = norm.mean(), var = norm.var();
  const double count = norm.count();
  Eigen::MatrixXd batch = Eigen::MatrixXd::Ones(4, 3);
  batch(1, 2) = 1e200;
  const auto expect_refused = [&](const auto& call) {
    try {
      call();
      ADD_FAILURE() << "a batch with 1e200 was folded in";
    } catch (const std::domain_error& e) {
      EXPECT_EQ(std::string(e.what()),
                "RunningNorm 'rsnorm': the batch would make the variance of row 1 non-finite "
                "(inf; the batch's values in that row reach 1e+200); statistics unchanged");
    }
    EXPECT_EQ(norm.mean(), mean);
    EXPECT_EQ(norm.var(), var);
    EXPECT_EQ(norm.count(), count);
  };
  expect_refused([&] { norm.update(batch); });
  // check_update runs the same checks and changes nothing either way.
  expect_refused([&] { norm.check_update(batch); });
  norm.check_update(samples(3));
  EXPECT_EQ(norm.count(), count);
  // A mean that would overflow (two values at the largest double) is refused too.
  RunningNorm<double> fresh("rsnorm", 4);
  Eigen::MatrixXd huge = Eigen::MatrixXd::Zero(4, 2);
  huge(0, 0) = huge(0, 1) = std::numeric_limits<double>::max();
  try {
    fresh.update(huge);
    ADD_FAILURE() << "an overflowing mean was folded in";
  } catch (const std::domain_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "RunningNorm 'rsnorm': the batch would make the mean of row 0 non-finite (inf; "
              "the batch's values in that row reach 1.79769e+308); statistics unchanged");
  }
  EXPECT_EQ(fresh.count(), RunningNorm<double>::kInitialCount);
  // A large value that does not overflow is still accepted.
  norm.update(Eigen::MatrixXd::Constant(4, 1, 1e150));
  EXPECT_TRUE(norm.var().allFinite());
}

struct FittedNorm {
  FittedNorm() : norm("rsnorm", kFeatures) { norm.update(samples(500)); }
  RunningNorm<double> norm;
};

TEST(RunningNorm, NormalisesDenormalisesAndPredictAgrees) {
  FittedNorm f;
  Rng rng(3);
  const Eigen::MatrixXd x = samples(500).leftCols(7) + random_matrix(kFeatures, 7, rng);
  const Eigen::ArrayXd std_dev = (f.norm.var().array() + 1e-8).sqrt();
  const Eigen::MatrixXd expected =
      ((x.colwise() - f.norm.mean()).array().colwise() / std_dev).matrix();
  EXPECT_LT((f.norm.forward(x) - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.norm.predict(x) - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.norm.denormalize(expected) - x).cwiseAbs().maxCoeff(), 1e-10);
  // Large values are not clipped.
  Eigen::MatrixXd far = f.norm.mean();
  far(0) += 1e3 * std_dev(0);
  EXPECT_NEAR(f.norm.predict(far)(0), 1e3, 1e-6);
}

TEST(RunningNorm, BackwardDividesByStdAndMatchesFiniteDifferences) {
  FittedNorm f;
  Rng rng(4);
  const Eigen::MatrixXd dy = random_matrix(kFeatures, 4, rng);
  const Eigen::ArrayXd std_dev = (f.norm.var().array() + 1e-8).sqrt();
  EXPECT_LT((f.norm.backward(dy).array() - (dy.array().colwise() / std_dev)).abs().maxCoeff(),
            1e-12);
  // Inputs at the scale of the data, so the step is small relative to the features.
  const Eigen::MatrixXd x = samples(500).rightCols(4);
  const auto report = testing::check_layer_gradients(f.norm, nullptr, x, rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
}

TEST(RunningNorm, SetStatisticsValidatesAndResetRestores) {
  RunningNorm<double> norm("rsnorm", 2);
  const Eigen::Vector2d mean(1.0, -2.0), var(4.0, 0.25);
  norm.set_statistics(mean, var, 10.0);
  EXPECT_EQ(norm.mean(), mean);
  EXPECT_EQ(norm.var(), var);
  EXPECT_EQ(norm.count(), 10.0);
  EXPECT_NEAR(norm.predict(Eigen::Vector2d(3.0, -1.0))(1), 2.0, 1e-6);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(norm.set_statistics(Eigen::Vector3d::Zero(), var, 1.0), std::invalid_argument);
  EXPECT_THROW(norm.set_statistics(mean, Eigen::Vector3d::Ones(), 1.0), std::invalid_argument);
  EXPECT_THROW(norm.set_statistics(Eigen::Vector2d(nan, 0), var, 1.0), std::invalid_argument);
  EXPECT_THROW(norm.set_statistics(mean, Eigen::Vector2d(1, -1), 1.0), std::invalid_argument);
  EXPECT_THROW(norm.set_statistics(mean, var, 0.0), std::invalid_argument);
  EXPECT_THROW(norm.set_statistics(mean, var, nan), std::invalid_argument);
  EXPECT_EQ(norm.mean(), mean);  // unchanged by the rejected calls
  EXPECT_EQ(norm.count(), 10.0);

  norm.reset();
  EXPECT_EQ(norm.mean(), Eigen::VectorXd::Zero(2));
  EXPECT_EQ(norm.var(), Eigen::VectorXd::Ones(2));
  EXPECT_EQ(norm.count(), 1e-4);
  EXPECT_NEAR(norm.predict(Eigen::Vector2d(3.0, -1.0))(0), 3.0, 1e-7);
}

TEST(RunningNorm, ShapeErrorsNameLayerAndShapes) {
  RunningNorm<double> norm("obs", 3, 1e-8);
  testing::expect_invalid_argument([&] { norm.forward(Eigen::MatrixXd::Zero(2, 5)); },
                                   {"RunningNorm 'obs'", "2x5", "3xB"});
  testing::expect_invalid_argument([&] { norm.predict(Eigen::MatrixXd::Zero(4, 1)); },
                                   {"RunningNorm 'obs'", "4x1", "3xB"});
  testing::expect_invalid_argument([&] { norm.denormalize(Eigen::MatrixXd::Zero(4, 1)); },
                                   {"RunningNorm 'obs'", "4x1", "3xB"});
  testing::expect_invalid_argument([&] { norm.backward(Eigen::MatrixXd::Zero(1, 1)); },
                                   {"RunningNorm 'obs'", "1x1", "3xB"});
  EXPECT_THROW(RunningNorm<double>("rsnorm", 0), std::invalid_argument);
}

TEST(RunningNorm, FloatKeepsDoubleStatistics) {
  const Eigen::MatrixXd x = samples(1000);
  RunningNorm<float> f("rsnorm", kFeatures);
  RunningNorm<double> d("rsnorm", kFeatures);
  f.update(x.cast<float>());
  d.update(x.cast<float>().cast<double>());
  EXPECT_LT(max_relative_difference(f.mean(), d.mean()), 1e-12);
  EXPECT_LT(max_relative_difference(f.var(), d.var()), 1e-12);
  const Eigen::MatrixXf y = f.forward(x.leftCols(5).cast<float>());
  EXPECT_LT((y.cast<double>() - d.predict(x.leftCols(5))).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((f.denormalize(y).cast<double>() - x.leftCols(5)).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ(f.backward(Eigen::MatrixXf::Ones(kFeatures, 2)).cols(), 2);
}

}  // namespace
}  // namespace running_norm_test
}  // namespace simba
