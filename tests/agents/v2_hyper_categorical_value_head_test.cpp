#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

#include "simba/v2/hyper_categorical_value_head.hpp"
#include "support/gradient_check.hpp"
#include "support/infer_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::HyperCategoricalValueHead<float>;
template class simba::HyperCategoricalValueHead<double>;

namespace simba {
namespace v2_hyper_categorical_value_head_test {
namespace {

using testing::random_matrix;

constexpr Index kIn = 4, kBatch = 3;
const CategoricalSupport kSmall{7, -2.0, 1.0};

struct Fixture {
  explicit Fixture(CategoricalSupport support = kSmall) : head(store, "q", kIn, support) {
    store.allocate();
    Rng rng(1);
    head.reset_parameters(rng);
    store.values() += 0.3 * random_matrix(store.size(), 1, rng);
  }
  ParameterStore<double> store;
  HyperCategoricalValueHead<double> head;
};

TEST(HyperCategoricalValueHead, TheReferenceSupport) {
  ParameterStore<float> store;
  HyperCategoricalValueHead<float> head(store, "q", 8);
  store.allocate();
  EXPECT_EQ(head.atoms(), 101);
  EXPECT_EQ(head.output_dim(), 101);
  EXPECT_EQ(store.group(store.find("q.w2.weight")).rows, 101);
  EXPECT_EQ(store.group(store.find("q.w1.weight")).rows, 8);
  EXPECT_EQ(head.support()(0), -5.0f);
  EXPECT_EQ(head.support()(50), 0.0f);
  EXPECT_EQ(head.support()(100), 5.0f);
  EXPECT_NEAR(head.support()(37), -5.0f + 0.1f * 37.0f, 1e-6);
}

TEST(HyperCategoricalValueHead, ForwardIsLogSoftmaxAndExpectedValue) {
  Fixture f;
  Rng rng(2);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const auto& s = f.store;
  const Eigen::MatrixXd h = (s.value(0) * z).array().colwise() * Eigen::ArrayXd(s.value(1).col(0));
  const Eigen::MatrixXd logits = (s.value(2) * h).colwise() + Eigen::VectorXd(s.value(3).col(0));
  const Eigen::VectorXd support = Eigen::VectorXd::LinSpaced(7, -2.0, 1.0);
  const Eigen::MatrixXd log_p = f.head.forward(z);
  for (Index j = 0; j < kBatch; ++j) {
    const Eigen::ArrayXd e = logits.col(j).array().exp();
    const Eigen::VectorXd p = (e / e.sum()).matrix();
    EXPECT_LT((log_p.col(j) - Eigen::VectorXd(p.array().log())).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_LT((f.head.probs().col(j) - p).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_NEAR(f.head.q()(0, j), p.dot(support), 1e-14);
  }
  EXPECT_EQ(f.head.predict(z), log_p);
  EXPECT_EQ(f.head.predict_q(z), f.head.q());
}

TEST(HyperCategoricalValueHead, LargeLogitsStayFinite) {
  ParameterStore<float> store;
  HyperCategoricalValueHead<float> head(store, "q", 2, kSmall);
  store.allocate();
  auto bias = store.value(store.find("q.bias"));
  bias(6, 0) = 1e4f;  // every other logit is 0: p = one-hot on the last atom
  bias(0, 0) = 5e3f;
  head.forward(Eigen::MatrixXf::Zero(2, 1));
  EXPECT_TRUE(head.log_probs().allFinite());
  EXPECT_EQ(head.log_probs()(6, 0), 0.0f);
  EXPECT_EQ(head.log_probs()(0, 0), -5e3f);
  EXPECT_EQ(head.q()(0, 0), 1.0f);
}

// L = sum(dLogP .* log_p) + sum(dQ .* Q); the output is [log_p; Q].
testing::GradientCheckReport check(Fixture& f, bool log_p_grad, bool q_grad, bool one_upstream,
                                   GradMode mode = GradMode::kParamsAndInput) {
  Rng rng(3);
  const Index atoms = f.head.atoms();
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  Eigen::MatrixXd dy = random_matrix(atoms + 1, kBatch, rng);
  if (!log_p_grad) dy.topRows(atoms).setZero();
  if (!q_grad) dy.bottomRows(1).setZero();
  const auto forward = [&](const Eigen::MatrixXd& in) -> Eigen::MatrixXd {
    Eigen::MatrixXd out(atoms + 1, in.cols());
    out.topRows(atoms) = f.head.forward(in);
    out.bottomRows(1) = f.head.q();
    return out;
  };
  const auto backward = [&](const Eigen::MatrixXd& g) -> Eigen::MatrixXd {
    if (one_upstream) return f.head.backward(g.topRows(atoms), mode);
    return f.head.backward(g.topRows(atoms), g.bottomRows(1), mode);
  };
  return testing::check_gradients(forward, backward, z, dy, &f.store, mode);
}

TEST(HyperCategoricalValueHead, GradientsMatchFiniteDifferences) {
  for (const auto& [log_p_grad, q_grad] :
       {std::pair<bool, bool>{true, true}, {true, false}, {false, true}}) {
    Fixture f;
    const auto report = check(f, log_p_grad, q_grad, false);
    EXPECT_LE(report.max_error(), 1e-6)
        << "dLogP " << log_p_grad << " dQ " << q_grad << ": " << report.describe();
    EXPECT_EQ(report.params_checked, f.store.size());
  }
  Fixture f;
  const auto layer_shape = check(f, true, false, true);  // backward(dLogP) alone
  EXPECT_LE(layer_shape.max_error(), 1e-6) << layer_shape.describe();
  const auto input_only = check(f, true, true, false, GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  Rng rng(4);
  EXPECT_LE(testing::accumulation_error(f.head, f.store, random_matrix(kIn, kBatch, rng), rng),
            1e-12);
}

TEST(HyperCategoricalValueHead, ErrorsNameLayerAndShapes) {
  Fixture f;
  testing::expect_invalid_argument([&] { f.head.forward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"HyperCategoricalValueHead 'q'", "3x2", "4xB"});
  testing::expect_invalid_argument([&] { f.head.predict_q(Eigen::MatrixXd::Zero(5, 2)); },
                                   {"HyperCategoricalValueHead 'q'", "5x2", "4xB"});
  f.head.forward(Eigen::MatrixXd::Zero(kIn, 2));
  testing::expect_invalid_argument([&] { f.head.backward(Eigen::MatrixXd::Zero(6, 2)); },
                                   {"HyperCategoricalValueHead 'q'", "6x2", "7x2"});
  testing::expect_invalid_argument(
      [&] { f.head.backward(Eigen::MatrixXd::Zero(7, 2), Eigen::MatrixXd::Zero(1, 3)); },
      {"HyperCategoricalValueHead 'q'", "Q gradient", "1x3", "1x2"});
  ParameterStore<float> store;
  testing::expect_invalid_argument(
      [&] {
        HyperCategoricalValueHead<float>(store, "a", 4, CategoricalSupport{1, -1.0, 1.0});
      },
      {"HyperCategoricalValueHead 'a'", "2 atoms"});
  testing::expect_invalid_argument(
      [&] {
        HyperCategoricalValueHead<float>(store, "b", 4, CategoricalSupport{5, 1.0, 1.0});
      },
      {"HyperCategoricalValueHead 'b'", "min < max"});
}

TEST(HyperCategoricalValueHead, FloatMatchesDouble) {
  Fixture f;
  ParameterStore<float> store;
  HyperCategoricalValueHead<float> head(store, "q", kIn, kSmall);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(5);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const Eigen::MatrixXd dlp = random_matrix(7, kBatch, rng), dq = random_matrix(1, kBatch, rng);
  EXPECT_LT(
      (head.forward(z.cast<float>()).cast<double>() - f.head.forward(z)).cwiseAbs().maxCoeff(),
      1e-5);
  EXPECT_LT((head.q().cast<double>() - f.head.q()).cwiseAbs().maxCoeff(), 1e-5);
  f.store.zero_grad();
  const Eigen::MatrixXf dz = head.backward(dlp.cast<float>(), dq.cast<float>());
  EXPECT_LT((dz.cast<double>() - f.head.backward(dlp, dq)).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((store.grads().cast<double>() - f.store.grads()).cwiseAbs().maxCoeff(), 1e-4);
}

// infer() (layers/layer.hpp): predict's bits at two batch sizes, forward's caches untouched;
// inferred_q() is predict_q's.
TEST(HyperCategoricalValueHead, InferIsPredictBitForBit) {
  Fixture f;
  Rng rng(9);
  testing::expect_infer_matches_predict(f.head, rng);
  ParameterStore<float> store;
  HyperCategoricalValueHead<float> head(store, "q", kIn, kSmall);
  store.allocate();
  head.reset_parameters(rng);
  store.values() += 0.3f * random_matrix(store.size(), 1, rng).cast<float>();
  testing::expect_infer_matches_predict(head, rng);
  for (const Index batch : {1, 4}) {
    const Matrix<float> z = random_matrix(kIn, batch, rng).cast<float>();
    EXPECT_TRUE(testing::same_bits(head.infer(z), head.predict(z)));
    EXPECT_TRUE(testing::same_bits(head.inferred_q(), head.predict_q(z)));
  }
}

}  // namespace
}  // namespace v2_hyper_categorical_value_head_test
}  // namespace simba
