#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "simba/v2/hyper_tanh_gaussian_head.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::HyperTanhGaussianHead<float>;
template class simba::HyperTanhGaussianHead<double>;

namespace simba {
namespace v2_hyper_tanh_gaussian_head_test {
namespace {

using testing::random_matrix;

constexpr Index kIn = 4, kActions = 2, kBatch = 3;

struct Fixture {
  Fixture() : head(store, "pi", kIn, kActions) {
    store.allocate();
    Rng rng(1);
    head.reset_parameters(rng);
    store.values() += 0.3 * random_matrix(store.size(), 1, rng);
  }
  ParameterStore<double> store;
  HyperTanhGaussianHead<double> head;
};

// W2 (s .* (W1 z)) + b from the store's groups `<prefix>.*`.
Eigen::MatrixXd branch(const ParameterStore<double>& s, const std::string& prefix,
                       const Eigen::MatrixXd& z) {
  const Eigen::MatrixXd h = (s.value(s.find(prefix + ".w1.weight")) * z).array().colwise() *
                            Eigen::ArrayXd(s.value(s.find(prefix + ".scaler.value")).col(0));
  return (s.value(s.find(prefix + ".w2.weight")) * h).colwise() +
         Eigen::VectorXd(s.value(s.find(prefix + ".bias")).col(0));
}

TEST(HyperTanhGaussianHead, GroupsAndInit) {
  ParameterStore<double> store;
  HyperTanhGaussianHead<double> head(store, "pi", 6, 2);
  store.allocate();
  Rng rng(2);
  head.reset_parameters(rng);
  std::vector<std::string> names;
  for (const auto& g : store.groups()) names.push_back(g.name);
  EXPECT_EQ(names, (std::vector<std::string>{"pi.mean.w1.weight", "pi.mean.scaler.value",
                                             "pi.mean.w2.weight", "pi.mean.bias",
                                             "pi.log_std.w1.weight", "pi.log_std.scaler.value",
                                             "pi.log_std.w2.weight", "pi.log_std.bias"}));
  EXPECT_EQ(store.group(0).rows, 6);  // W1: h -> h
  EXPECT_EQ(store.group(2).rows, 2);  // W2: h -> |A|
  EXPECT_EQ(store.value(1), Eigen::MatrixXd::Ones(6, 1));
  EXPECT_EQ(store.value(3), Eigen::MatrixXd::Zero(2, 1));
}

TEST(HyperTanhGaussianHead, ForwardMatchesTheReferenceFormulas) {
  Fixture f;
  Rng rng(3);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const Eigen::MatrixXd noise = random_matrix(kActions, kBatch, rng);
  const Eigen::MatrixXd action = f.head.forward(z, noise);
  const Eigen::MatrixXd mean = branch(f.store, "pi.mean", z);
  const Eigen::MatrixXd raw = branch(f.store, "pi.log_std", z);
  const Eigen::MatrixXd log_std = (-10.0 + 12.0 * 0.5 * (1.0 + raw.array().tanh())).matrix();
  const Eigen::MatrixXd x = mean + (log_std.array().exp() * noise.array()).matrix();
  const double pi = 3.14159265358979323846;
  const Eigen::ArrayXXd gaussian =
      -0.5 * noise.array().square() - log_std.array() - 0.5 * std::log(2 * pi);
  const Eigen::MatrixXd log_prob =
      (gaussian - (1.0 - x.array().tanh().square()).log()).matrix().colwise().sum();
  EXPECT_LT((f.head.mean() - mean).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LT((f.head.log_std() - log_std).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.head.pre_tanh() - x).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((action - Eigen::MatrixXd(x.array().tanh())).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.head.log_prob() - log_prob).cwiseAbs().maxCoeff(), 1e-10);
  const auto sample = f.head.sample(z, noise);
  EXPECT_EQ(sample.action, action);
  EXPECT_EQ(sample.log_prob, f.head.log_prob());
  EXPECT_LT((f.head.deterministic(z) - Eigen::MatrixXd(mean.array().tanh())).cwiseAbs().maxCoeff(),
            1e-13);
}

TEST(HyperTanhGaussianHead, LogStdStaysInRange) {
  Fixture f;
  const Eigen::MatrixXd z = Eigen::MatrixXd::Zero(kIn, 1);
  auto bias = f.store.value(f.store.find("pi.log_std.bias"));
  bias.setConstant(1e3);
  f.head.forward(z, Eigen::MatrixXd::Zero(kActions, 1));
  EXPECT_NEAR(f.head.log_std().maxCoeff(), 2.0, 1e-12);
  bias.setConstant(-1e3);
  f.head.forward(z, Eigen::MatrixXd::Zero(kActions, 1));
  EXPECT_NEAR(f.head.log_std().minCoeff(), -10.0, 1e-12);
}

// L = sum(dA .* action) + sum(dL .* log_prob) at fixed noise; the output is [action; log_prob].
testing::GradientCheckReport check(Fixture& f, bool action_grad, bool log_prob_grad,
                                   GradMode mode = GradMode::kParamsAndInput) {
  Rng rng(4);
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

TEST(HyperTanhGaussianHead, GradientsMatchFiniteDifferencesForBothUpstreams) {
  for (const auto& [action_grad, log_prob_grad] :
       {std::pair<bool, bool>{true, true}, {true, false}, {false, true}}) {
    Fixture f;
    const auto report = check(f, action_grad, log_prob_grad);
    EXPECT_LE(report.max_error(), 1e-6)
        << "dAction " << action_grad << " dLogProb " << log_prob_grad << ": " << report.describe();
    EXPECT_EQ(report.params_checked, f.store.size());
  }
  Fixture f;
  const auto input_only = check(f, true, true, GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
}

TEST(HyperTanhGaussianHead, ProjectTouchesOnlyTheHyperDenseWeights) {
  Fixture f;
  const Eigen::VectorXd before = f.store.values();
  f.head.project();
  for (const auto& g : f.store.groups()) {
    const Eigen::MatrixXd w = f.store.value(f.store.find(g.name));
    const bool weight = g.name.find(".weight") != std::string::npos;
    if (weight) {
      EXPECT_LT((w.rowwise().norm().array() - 1.0).abs().maxCoeff(), 1e-14) << g.name;
    } else {
      EXPECT_EQ(w, Eigen::Map<const Eigen::MatrixXd>(before.data() + g.offset, g.rows, g.cols))
          << g.name;
    }
  }
}

TEST(HyperTanhGaussianHead, ShapeErrorsNameLayerAndShapes) {
  Fixture f;
  const Eigen::MatrixXd noise = Eigen::MatrixXd::Zero(kActions, 2);
  testing::expect_invalid_argument([&] { f.head.forward(Eigen::MatrixXd::Zero(3, 2), noise); },
                                   {"HyperTanhGaussianHead 'pi'", "3x2", "4xB"});
  testing::expect_invalid_argument(
      [&] { f.head.sample(Eigen::MatrixXd::Zero(kIn, 2), Eigen::MatrixXd::Zero(3, 2)); },
      {"HyperTanhGaussianHead 'pi'", "noise", "3x2", "2x2"});
  testing::expect_invalid_argument([&] { f.head.deterministic(Eigen::MatrixXd::Zero(5, 1)); },
                                   {"HyperTanhGaussianHead 'pi'", "5x1", "4xB"});
  f.head.forward(Eigen::MatrixXd::Zero(kIn, 2), noise);
  testing::expect_invalid_argument(
      [&] { f.head.backward(Eigen::MatrixXd::Zero(kActions, 3), Eigen::MatrixXd::Zero(1, 2)); },
      {"HyperTanhGaussianHead 'pi'", "2x3", "2x2"});
  testing::expect_invalid_argument(
      [&] { f.head.backward(Eigen::MatrixXd::Zero(kActions, 2), Eigen::MatrixXd::Zero(2, 2)); },
      {"HyperTanhGaussianHead 'pi'", "2x2", "1x2"});
}

TEST(HyperTanhGaussianHead, FloatMatchesDouble) {
  Fixture f;
  ParameterStore<float> store;
  HyperTanhGaussianHead<float> head(store, "pi", kIn, kActions);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(5);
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

// infer_deterministic() and infer_sample() give deterministic()'s and sample()'s bits at two
// batch sizes, and leave forward's caches (and so backward) alone.
TEST(HyperTanhGaussianHead, InferIsDeterministicAndSampleBitForBit) {
  ParameterStore<float> store;
  HyperTanhGaussianHead<float> head(store, "pi", 6, 3);
  store.allocate();
  Rng rng(9);
  head.reset_parameters(rng);
  store.values() += 0.3f * random_matrix(store.size(), 1, rng).cast<float>();
  const Matrix<float> z_train = random_matrix(6, 3, rng).cast<float>();
  const Matrix<float> noise_train = random_matrix(3, 3, rng).cast<float>();
  const Matrix<float> d_action = random_matrix(3, 3, rng).cast<float>();
  const Matrix<float> d_log_prob = random_matrix(1, 3, rng).cast<float>();
  head.forward(z_train, noise_train);
  const Matrix<float> dz_before = head.backward(d_action, d_log_prob, GradMode::kInputOnly);
  head.forward(z_train, noise_train);
  for (const Index batch : {1, 5, 1}) {
    const Matrix<float> z = random_matrix(6, batch, rng).cast<float>();
    const Matrix<float> noise = random_matrix(3, batch, rng).cast<float>();
    EXPECT_TRUE(testing::same_bits(head.infer_deterministic(z), head.deterministic(z))) << batch;
    const auto sample = head.sample(z, noise);
    EXPECT_TRUE(testing::same_bits(head.infer_sample(z, noise), sample.action)) << batch;
    EXPECT_TRUE(testing::same_bits(head.inferred_log_prob(), sample.log_prob)) << batch;
  }
  EXPECT_TRUE(
      testing::same_bits(head.backward(d_action, d_log_prob, GradMode::kInputOnly), dz_before));
  testing::expect_invalid_argument(
      [&] { head.infer_sample(Matrix<float>::Zero(6, 2), Matrix<float>::Zero(3, 1)); },
      {"HyperTanhGaussianHead 'pi'", "3x1", "3x2"});
  testing::expect_invalid_argument([&] { head.infer_deterministic(Matrix<float>::Zero(5, 1)); },
                                   {"HyperTanhGaussianHead 'pi'", "5x1"});
}

}  // namespace
}  // namespace v2_hyper_tanh_gaussian_head_test
}  // namespace simba
