#include "simba/models/heads.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::ValueHead<float>;
template class simba::ValueHead<double>;
template class simba::TanhGaussianHead<float>;
template class simba::TanhGaussianHead<double>;

namespace simba {
namespace heads_test {
namespace {

using testing::random_matrix;

// ---------------------------------------------------------------------------------- ValueHead

struct ValueFixture {
  ValueFixture() : head(store, "q", 6) {
    store.allocate();
    Rng rng(1);
    head.reset_parameters(rng);
    store.values() += 0.1 * random_matrix(store.size(), 1, rng);
  }
  ParameterStore<double> store;
  ValueHead<double> head;
};

TEST(ValueHead, OrthogonalUnitRowAndZeroBias) {
  ParameterStore<double> store;
  ValueHead<double> head(store, "q", 32);
  store.allocate();
  Rng rng(2);
  head.reset_parameters(rng);
  EXPECT_EQ(store.group(0).name, "q.weight");
  EXPECT_EQ(store.group(0).rows, 1);
  EXPECT_EQ(store.group(0).cols, 32);
  EXPECT_NEAR(store.value(0).norm(), 1.0, 1e-12);  // 1 x 32, wide: W W^T = 1
  EXPECT_EQ(store.value(1)(0, 0), 0.0);
  Eigen::MatrixXd z = random_matrix(32, 5, rng);
  EXPECT_EQ(head.forward(z).rows(), 1);
  EXPECT_EQ(head.forward(z).cols(), 5);
  EXPECT_LT((head.predict(z) - store.value(0) * z).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(ValueHead, GradientsMatchFiniteDifferences) {
  ValueFixture f;
  Rng rng(3);
  const auto report =
      testing::check_layer_gradients(f.head, &f.store, random_matrix(6, 4, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  const auto input_only = testing::check_layer_gradients(f.head, &f.store, random_matrix(6, 4, rng),
                                                         rng, GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_LE(testing::accumulation_error(f.head, f.store, random_matrix(6, 4, rng), rng), 1e-12);
}

TEST(ValueHead, ShapeErrorsNameLayerAndShapes) {
  ValueFixture f;
  testing::expect_invalid_argument([&] { f.head.forward(Eigen::MatrixXd::Zero(5, 2)); },
                                   {"ValueHead 'q'", "5x2", "6xB"});
  testing::expect_invalid_argument([&] { f.head.predict(Eigen::MatrixXd::Zero(7, 2)); },
                                   {"ValueHead 'q'", "7x2", "6xB"});
  f.head.forward(Eigen::MatrixXd::Zero(6, 3));
  testing::expect_invalid_argument([&] { f.head.backward(Eigen::MatrixXd::Zero(2, 3)); },
                                   {"ValueHead 'q'", "2x3", "1x3"});
}

TEST(ValueHead, FloatRuns) {
  ValueFixture f;
  ParameterStore<float> store;
  ValueHead<float> head(store, "q", 6);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(4);
  const Eigen::MatrixXd z = random_matrix(6, 3, rng);
  EXPECT_LT(
      (head.forward(z.cast<float>()).cast<double>() - f.head.forward(z)).cwiseAbs().maxCoeff(),
      1e-5);
  EXPECT_EQ(head.backward(Eigen::MatrixXf::Ones(1, 3)).rows(), 6);
}

// --------------------------------------------------------------------------- TanhGaussianHead

constexpr Index kIn = 5, kActions = 3, kBatch = 4;

struct PolicyFixture {
  PolicyFixture() : head(store, "pi", kIn, kActions) {
    store.allocate();
    Rng rng(5);
    head.reset_parameters(rng);
    store.values() += 0.3 * random_matrix(store.size(), 1, rng);
  }
  ParameterStore<double> store;
  TanhGaussianHead<double> head;
};

// The reference formula term by term, with the naive log(1 - tanh(x)^2); fine for moderate x.
Eigen::RowVectorXd naive_log_prob(const Eigen::MatrixXd& mean, const Eigen::MatrixXd& log_std,
                                  const Eigen::MatrixXd& x) {
  const double pi = 3.14159265358979323846;
  const Eigen::ArrayXXd std_dev = log_std.array().exp();
  const Eigen::ArrayXXd gaussian =
      -0.5 * ((x - mean).array() / std_dev).square() - log_std.array() - 0.5 * std::log(2 * pi);
  return (gaussian - (1.0 - x.array().tanh().square()).log()).matrix().colwise().sum();
}

TEST(TanhGaussianHead, GroupsAndInit) {
  PolicyFixture f;
  EXPECT_EQ(f.store.group(0).name, "pi.mean.weight");
  EXPECT_EQ(f.store.group(2).name, "pi.log_std.weight");
  ParameterStore<double> store;
  TanhGaussianHead<double> head(store, "pi", 16, 2);
  store.allocate();
  Rng rng(6);
  head.reset_parameters(rng);
  for (const Index id : {0, 2}) {
    const Eigen::MatrixXd w = store.value(id);  // 2 x 16, wide: rows orthonormal
    EXPECT_LT((w * w.transpose() - Eigen::MatrixXd::Identity(2, 2)).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_EQ(store.value(id + 1).cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(TanhGaussianHead, ForwardMatchesTheReferenceFormulas) {
  PolicyFixture f;
  Rng rng(7);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const Eigen::MatrixXd noise = random_matrix(kActions, kBatch, rng);
  const Eigen::MatrixXd action = f.head.forward(z, noise);

  const auto& s = f.store;
  const Eigen::MatrixXd mean = (s.value(0) * z).colwise() + Eigen::VectorXd(s.value(1).col(0));
  const Eigen::MatrixXd raw = (s.value(2) * z).colwise() + Eigen::VectorXd(s.value(3).col(0));
  const Eigen::MatrixXd log_std = (-10.0 + 6.0 * (1.0 + raw.array().tanh())).matrix();
  const Eigen::MatrixXd x = mean + (log_std.array().exp() * noise.array()).matrix();
  EXPECT_LT((f.head.mean() - mean).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.head.log_std() - log_std).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((action - Eigen::MatrixXd(x.array().tanh())).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(f.head.action(), action);
  EXPECT_LT((f.head.log_prob() - naive_log_prob(mean, log_std, x)).cwiseAbs().maxCoeff(), 1e-10);

  const auto sample = f.head.sample(z, noise);  // the cache-free path agrees
  EXPECT_LT((sample.action - action).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((sample.log_prob - f.head.log_prob()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((f.head.deterministic(z) - Eigen::MatrixXd(mean.array().tanh())).cwiseAbs().maxCoeff(),
            1e-15);
}

TEST(TanhGaussianHead, LogStdStaysInRange) {
  PolicyFixture f;
  f.store.value(3).setConstant(1e3);  // raw = +huge: log_std -> 2
  const Eigen::MatrixXd z = Eigen::MatrixXd::Zero(kIn, 1);
  f.head.forward(z, Eigen::MatrixXd::Zero(kActions, 1));
  EXPECT_NEAR(f.head.log_std().maxCoeff(), 2.0, 1e-12);
  f.store.value(3).setConstant(-1e3);
  f.head.forward(z, Eigen::MatrixXd::Zero(kActions, 1));
  EXPECT_NEAR(f.head.log_std().minCoeff(), -10.0, 1e-12);
}

TEST(TanhGaussianHead, LogProbIsStableForSaturatedActions) {
  // |x| = 30: tanh(x) rounds to +-1, so the naive log(1 - tanh^2) is -inf; the stable form gives
  // log(1 - tanh(x)^2) = 2 (log 2 - |x| - log1p(exp(-2|x|))) ~ 2 log 2 - 60.
  for (const double sign : {1.0, -1.0}) {
    ParameterStore<float> store;
    TanhGaussianHead<float> head(store, "pi", 2, 1);
    store.allocate();
    store.value(1)(0, 0) = static_cast<float>(30.0 * sign);  // mean bias
    store.value(3)(0, 0) = -1e3f;                            // log_std = -10
    head.forward(Eigen::MatrixXf::Zero(2, 1), Eigen::MatrixXf::Zero(1, 1));
    ASSERT_TRUE(std::isfinite(head.log_prob()(0, 0)));
    const double expected =
        -(-10.0) - 0.5 * std::log(2 * 3.14159265358979323846) - (2 * std::log(2.0) - 60.0);
    EXPECT_NEAR(head.log_prob()(0, 0), expected, 1e-4 * std::abs(expected));
  }
}

TEST(TanhGaussianHead, DensityOfTheActionIntegratesToOne) {
  // One action dimension with mean 0.3 and std 0.5: the squashed density over (-1, 1) must
  // integrate to 1 (this fixes the sign of the tanh correction).
  ParameterStore<double> store;
  TanhGaussianHead<double> head(store, "pi", 1, 1);
  store.allocate();
  const double mean = 0.3, log_std = std::log(0.5);
  store.value(1)(0, 0) = mean;
  store.value(3)(0, 0) = std::atanh((log_std + 10.0) / 6.0 - 1.0);
  const Index n = 200001;
  const Eigen::ArrayXd a = Eigen::ArrayXd::LinSpaced(n, -1.0, 1.0).segment(1, n - 2);
  const Eigen::MatrixXd noise = ((a.atanh() - mean) / 0.5).matrix().transpose();
  head.forward(Eigen::MatrixXd::Zero(1, n - 2), noise);
  EXPECT_LT((head.action().row(0).transpose().array() - a).abs().maxCoeff(), 1e-9);
  const double da = 2.0 / (n - 1);
  EXPECT_NEAR(head.log_prob().array().exp().sum() * da, 1.0, 1e-6);
}

// Checks dZ and the parameter gradients of L = sum(dA .* action) + sum(dL .* log_prob) at fixed
// noise, through the shared checker: the output is [action; log_prob], (A + 1) x B.
testing::GradientCheckReport check_policy(PolicyFixture& f, bool action_grad, bool log_prob_grad,
                                          GradMode mode = GradMode::kParamsAndInput) {
  Rng rng(8);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const Eigen::MatrixXd noise = random_matrix(kActions, kBatch, rng);
  Eigen::MatrixXd dy = random_matrix(kActions + 1, kBatch, rng);
  if (!action_grad) dy.topRows(kActions).setZero();
  if (!log_prob_grad) dy.bottomRows(1).setZero();
  const auto forward = [&](const Eigen::MatrixXd& in) -> Eigen::MatrixXd {
    Eigen::MatrixXd out(kActions + 1, in.cols());
    out.topRows(kActions) = f.head.forward(in, noise);
    out.bottomRows(1) = f.head.log_prob();
    return out;
  };
  const auto backward = [&](const Eigen::MatrixXd& g) -> Eigen::MatrixXd {
    return f.head.backward(g.topRows(kActions), g.bottomRows(1), mode);
  };
  return testing::check_gradients(forward, backward, z, dy, &f.store, mode);
}

TEST(TanhGaussianHead, GradientsMatchFiniteDifferencesForBothUpstreams) {
  for (const auto& [action_grad, log_prob_grad] :
       {std::pair<bool, bool>{true, true}, {true, false}, {false, true}}) {
    PolicyFixture f;
    const auto report = check_policy(f, action_grad, log_prob_grad);
    EXPECT_LE(report.max_error(), 1e-6)
        << "dAction " << action_grad << " dLogProb " << log_prob_grad << ": " << report.describe();
    EXPECT_EQ(report.params_checked, f.store.size());
  }
}

TEST(TanhGaussianHead, InputOnlyLeavesParameterGradientsUntouched) {
  PolicyFixture f;
  const auto report = check_policy(f, true, true, GradMode::kInputOnly);
  EXPECT_LE(report.input_error, 1e-6) << report.describe();
  EXPECT_TRUE(report.params_untouched);
}

TEST(TanhGaussianHead, GradientsAccumulate) {
  PolicyFixture f;
  Rng rng(9);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const Eigen::MatrixXd noise = random_matrix(kActions, kBatch, rng);
  const Eigen::MatrixXd da = random_matrix(kActions, kBatch, rng);
  const Eigen::MatrixXd dl = random_matrix(1, kBatch, rng);
  f.store.zero_grad();
  f.head.forward(z, noise);
  f.head.backward(da, dl);
  const Eigen::VectorXd once = f.store.grads();
  f.head.forward(z, noise);
  f.head.backward(da, dl);
  EXPECT_LT((f.store.grads() - 2.0 * once).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(once.cwiseAbs().minCoeff(), 0.0);
}

TEST(TanhGaussianHead, ShapeErrorsNameLayerAndShapes) {
  PolicyFixture f;
  const Eigen::MatrixXd noise = Eigen::MatrixXd::Zero(kActions, 2);
  testing::expect_invalid_argument([&] { f.head.forward(Eigen::MatrixXd::Zero(4, 2), noise); },
                                   {"TanhGaussianHead 'pi'", "4x2", "5xB"});
  testing::expect_invalid_argument(
      [&] { f.head.forward(Eigen::MatrixXd::Zero(kIn, 2), Eigen::MatrixXd::Zero(kActions, 3)); },
      {"TanhGaussianHead 'pi'", "noise", "3x3", "3x2"});
  testing::expect_invalid_argument(
      [&] { f.head.sample(Eigen::MatrixXd::Zero(kIn, 2), Eigen::MatrixXd::Zero(2, 2)); },
      {"TanhGaussianHead 'pi'", "2x2", "3x2"});
  testing::expect_invalid_argument([&] { f.head.deterministic(Eigen::MatrixXd::Zero(6, 1)); },
                                   {"TanhGaussianHead 'pi'", "6x1", "5xB"});
  f.head.forward(Eigen::MatrixXd::Zero(kIn, 2), noise);
  testing::expect_invalid_argument(
      [&] { f.head.backward(Eigen::MatrixXd::Zero(kActions, 3), Eigen::MatrixXd::Zero(1, 2)); },
      {"TanhGaussianHead 'pi'", "3x3", "3x2"});
  testing::expect_invalid_argument(
      [&] { f.head.backward(Eigen::MatrixXd::Zero(kActions, 2), Eigen::MatrixXd::Zero(2, 2)); },
      {"TanhGaussianHead 'pi'", "2x2", "1x2"});
}

TEST(TanhGaussianHead, FloatMatchesDouble) {
  PolicyFixture f;
  ParameterStore<float> store;
  TanhGaussianHead<float> head(store, "pi", kIn, kActions);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(10);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const Eigen::MatrixXd noise = random_matrix(kActions, kBatch, rng);
  const Eigen::MatrixXd da = random_matrix(kActions, kBatch, rng);
  const Eigen::MatrixXd dl = random_matrix(1, kBatch, rng);
  const Eigen::MatrixXf action = head.forward(z.cast<float>(), noise.cast<float>());
  EXPECT_LT((action.cast<double>() - f.head.forward(z, noise)).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((head.log_prob().cast<double>() - f.head.log_prob()).cwiseAbs().maxCoeff(), 1e-4);
  f.store.zero_grad();
  const Eigen::MatrixXf dz = head.backward(da.cast<float>(), dl.cast<float>());
  EXPECT_LT((dz.cast<double>() - f.head.backward(da, dl)).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-4);
}

}  // namespace
}  // namespace heads_test
}  // namespace simba
