#include "simba/models/deterministic_tanh_head.hpp"

#include <gtest/gtest.h>

#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::DeterministicTanhHead<float>;
template class simba::DeterministicTanhHead<double>;

namespace simba {
namespace deterministic_tanh_head_test {
namespace {

using testing::random_matrix;

struct Fixture {
  Fixture() : head(store, "pi", 5, 3) {
    store.allocate();
    Rng rng(11);
    head.reset_parameters(rng);
    store.values() += 0.3 * random_matrix(store.size(), 1, rng);
  }
  ParameterStore<double> store;
  DeterministicTanhHead<double> head;
};

TEST(DeterministicTanhHead, GroupsAndOrthogonalInit) {
  ParameterStore<double> store;
  DeterministicTanhHead<double> head(store, "pi", 16, 2);
  store.allocate();
  Rng rng(12);
  head.reset_parameters(rng);
  EXPECT_EQ(store.group(0).name, "pi.weight");
  EXPECT_EQ(store.group(1).name, "pi.bias");
  EXPECT_EQ(head.input_dim(), 16);
  EXPECT_EQ(head.output_dim(), 2);
  const Eigen::MatrixXd w = store.value(0);  // 2 x 16, wide: rows orthonormal
  EXPECT_LT((w * w.transpose() - Eigen::MatrixXd::Identity(2, 2)).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_EQ(store.value(1).cwiseAbs().maxCoeff(), 0.0);
}

TEST(DeterministicTanhHead, ForwardIsTanhOfAffineAndPathsAgree) {
  Fixture f;
  Rng rng(13);
  const Eigen::MatrixXd z = 3.0 * random_matrix(5, 4, rng);
  const Eigen::MatrixXd expected =
      ((f.store.value(0) * z).colwise() + Eigen::VectorXd(f.store.value(1).col(0)))
          .array()
          .tanh()
          .matrix();
  const Eigen::MatrixXd a = f.head.forward(z);
  EXPECT_LT((a - expected).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT(a.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_EQ(f.head.predict(z), a);  // same bits on every path
  EXPECT_EQ(f.head.infer(z), a);
}

TEST(DeterministicTanhHead, GradientsMatchFiniteDifferences) {
  Fixture f;
  Rng rng(14);
  const auto report =
      testing::check_layer_gradients(f.head, &f.store, random_matrix(5, 4, rng), rng);
  EXPECT_LE(report.max_error(), 1e-6) << report.describe();
  EXPECT_EQ(report.params_checked, f.store.size());
  const auto input_only = testing::check_layer_gradients(f.head, &f.store, random_matrix(5, 4, rng),
                                                         rng, GradMode::kInputOnly);
  EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
  EXPECT_TRUE(input_only.params_untouched);
  EXPECT_LE(testing::accumulation_error(f.head, f.store, random_matrix(5, 4, rng), rng), 1e-12);
}

TEST(DeterministicTanhHead, ShapeErrorsNameLayerAndShapes) {
  Fixture f;
  testing::expect_invalid_argument([&] { f.head.forward(Eigen::MatrixXd::Zero(4, 2)); },
                                   {"DeterministicTanhHead 'pi'", "4x2", "5xB"});
  testing::expect_invalid_argument([&] { f.head.predict(Eigen::MatrixXd::Zero(6, 2)); },
                                   {"DeterministicTanhHead 'pi'", "6x2", "5xB"});
  testing::expect_invalid_argument([&] { f.head.infer(Eigen::MatrixXd::Zero(6, 1)); },
                                   {"DeterministicTanhHead 'pi'", "6x1", "5xB"});
  f.head.forward(Eigen::MatrixXd::Zero(5, 3));
  testing::expect_invalid_argument([&] { f.head.backward(Eigen::MatrixXd::Zero(3, 2)); },
                                   {"DeterministicTanhHead 'pi'", "3x2", "3x3"});
}

TEST(DeterministicTanhHead, FloatMatchesDouble) {
  Fixture f;
  ParameterStore<float> store;
  DeterministicTanhHead<float> head(store, "pi", 5, 3);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(15);
  const Eigen::MatrixXd z = random_matrix(5, 3, rng);
  EXPECT_LT(
      (head.forward(z.cast<float>()).cast<double>() - f.head.forward(z)).cwiseAbs().maxCoeff(),
      1e-5);
  EXPECT_EQ(head.backward(Eigen::MatrixXf::Ones(3, 3)).rows(), 5);
}

}  // namespace
}  // namespace deterministic_tanh_head_test
}  // namespace simba
