#include "simba/models/gaussian_policy_head.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "simba/models/tanh_gaussian_head.hpp"
#include "support/gradient_check.hpp"
#include "support/shape_error.hpp"

// Every member compiles for both scalar types.
template class simba::GaussianPolicyHead<float>;
template class simba::GaussianPolicyHead<double>;

namespace simba {
namespace gaussian_policy_head_test {
namespace {

using testing::random_matrix;

constexpr Index kIn = 5, kActions = 3, kBatch = 4;
constexpr double kPi = 3.14159265358979323846;

struct Fixture {
  explicit Fixture(PolicySquash squash) : head(store, "pi", kIn, kActions, squash) {
    store.allocate();
    Rng rng(21);
    head.reset_parameters(rng);
    store.values() += 0.3 * random_matrix(store.size(), 1, rng);
  }
  ParameterStore<double> store;
  GaussianPolicyHead<double> head;
};

// Squashed actions strictly inside (-1, 1), away from the clamp.
Eigen::MatrixXd inner_actions(Index rows, Index cols, Rng& rng) {
  return (0.9 * random_matrix(rows, cols, rng).array().tanh()).matrix();
}

// The head's outputs stacked as one function for the gradient checker: row 0 log_prob, row 1
// entropy (2 x B); the upstream gradient's rows are the two upstreams.
testing::GradientCheckReport check(Fixture& f, const Eigen::MatrixXd& z,
                                   const Eigen::MatrixXd& action, Rng& rng, GradMode mode) {
  const Eigen::MatrixXd dy = random_matrix(2, z.cols(), rng);
  return testing::check_gradients(
      [&](const Eigen::MatrixXd& in) -> Eigen::MatrixXd {
        f.head.forward(in, action);
        Eigen::MatrixXd out(2, in.cols());
        out.row(0) = f.head.log_prob();
        out.row(1) = f.head.entropy();
        return out;
      },
      [&](const Eigen::MatrixXd& g) -> Eigen::MatrixXd {
        return f.head.backward(g.row(0), g.row(1), mode);
      },
      z, dy, &f.store, mode);
}

TEST(GaussianPolicyHead, GroupsMatchTanhGaussianHead) {
  Fixture f(PolicySquash::kTanh);
  ParameterStore<double> sac_store;
  TanhGaussianHead<double> sac_head(sac_store, "pi", kIn, kActions);
  sac_store.allocate();
  ASSERT_EQ(f.store.groups().size(), sac_store.groups().size());
  for (std::size_t g = 0; g < sac_store.groups().size(); ++g) {
    EXPECT_EQ(f.store.groups()[g].name, sac_store.groups()[g].name);
    EXPECT_EQ(f.store.groups()[g].rows, sac_store.groups()[g].rows);
    EXPECT_EQ(f.store.groups()[g].cols, sac_store.groups()[g].cols);
  }
  EXPECT_EQ(f.store.group(0).name, "pi.mean.weight");
  EXPECT_EQ(f.store.group(2).name, "pi.log_std.weight");
}

TEST(GaussianPolicyHead, UnsquashedIsTheGaussianDensityAndEntropy) {
  Fixture f(PolicySquash::kNone);
  Rng rng(22);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const Eigen::MatrixXd a = 2.0 * random_matrix(kActions, kBatch, rng);
  const Eigen::MatrixXd lp = f.head.forward(z, a);
  const auto& s = f.store;
  const Eigen::MatrixXd mean = (s.value(0) * z).colwise() + Eigen::VectorXd(s.value(1).col(0));
  const Eigen::MatrixXd raw = (s.value(2) * z).colwise() + Eigen::VectorXd(s.value(3).col(0));
  const Eigen::ArrayXXd log_std = -10.0 + 6.0 * (1.0 + raw.array().tanh());
  const Eigen::ArrayXXd sd = log_std.exp();
  // Term by term in log space (the densities underflow at these log_std).
  const Eigen::MatrixXd expected =
      (-0.5 * ((a - mean).array() / sd).square() - log_std - 0.5 * std::log(2 * kPi))
          .matrix()
          .colwise()
          .sum();
  EXPECT_LT((lp - expected).cwiseAbs().maxCoeff(), 1e-10 * expected.cwiseAbs().maxCoeff());
  const Eigen::MatrixXd entropy =
      (log_std + 0.5 * std::log(2 * kPi * std::exp(1.0))).matrix().colwise().sum();
  EXPECT_LT((f.head.entropy() - entropy).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.head.mean() - mean).cwiseAbs().maxCoeff(), 1e-15);
  const auto scores = f.head.predict(z, a);  // the cache-free path gives the same bits
  EXPECT_EQ(scores.log_prob, lp);
  EXPECT_EQ(scores.entropy, f.head.entropy());
  EXPECT_EQ(f.head.log_prob(z, a), lp);
  EXPECT_EQ(f.head.deterministic(z), mean);
  const Eigen::MatrixXd noise = random_matrix(kActions, kBatch, rng);
  EXPECT_LT((f.head.sample(z, noise) - (mean.array() + sd * noise.array()).matrix())
                .cwiseAbs()
                .maxCoeff(),
            1e-14);
}

TEST(GaussianPolicyHead, SquashedAgreesWithTanhGaussianHeadOnItsOwnSamples) {
  Fixture f(PolicySquash::kTanh);
  ParameterStore<double> sac_store;
  TanhGaussianHead<double> sac_head(sac_store, "pi", kIn, kActions);
  sac_store.allocate();
  sac_store.values() = f.store.values();
  Rng rng(23);
  const Eigen::MatrixXd z = 0.3 * random_matrix(kIn, 16, rng);
  const Eigen::MatrixXd noise = 0.3 * random_matrix(kActions, 16, rng);
  const Eigen::MatrixXd a = sac_head.forward(z, noise);
  ASSERT_LT(sac_head.action().cwiseAbs().maxCoeff(), 0.999);  // atanh well conditioned here
  f.head.forward(z, a);
  EXPECT_LT((f.head.log_prob() - sac_head.log_prob()).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_EQ(f.head.sample(z, noise), a);
  EXPECT_EQ(f.head.deterministic(z), sac_head.deterministic(z));
}

// infer_deterministic and infer_sample give deterministic's and sample's bits, for both squashes
// and for a batch size that changes between calls.
TEST(GaussianPolicyHead, InferIsBitIdenticalToTheCacheFreePath) {
  for (const auto squash : {PolicySquash::kTanh, PolicySquash::kNone}) {
    Fixture f(squash);
    Rng rng(29);
    for (const Index batch : {Index{1}, Index{9}, Index{4}}) {
      const Eigen::MatrixXd z = random_matrix(kIn, batch, rng);
      const Eigen::MatrixXd noise = random_matrix(kActions, batch, rng);
      EXPECT_EQ(f.head.infer_deterministic(z), f.head.deterministic(z)) << batch;
      EXPECT_EQ(f.head.infer_sample(z, noise), f.head.sample(z, noise)) << batch;
    }
    EXPECT_THROW(f.head.infer_sample(random_matrix(kIn, 3, rng), random_matrix(kActions, 2, rng)),
                 std::invalid_argument);
    EXPECT_THROW(f.head.infer_deterministic(random_matrix(kIn + 1, 3, rng)), std::invalid_argument);
  }
}

TEST(GaussianPolicyHead, SquashedActionsAtTheBoundAreClamped) {
  ParameterStore<float> store;
  GaussianPolicyHead<float> head(store, "pi", 2, 2);
  store.allocate();
  Eigen::MatrixXf a(2, 1);
  a << 1.0f, -1.0f;  // tanh of a float reaches +-1
  head.forward(Eigen::MatrixXf::Zero(2, 1), a);
  EXPECT_TRUE(std::isfinite(head.log_prob()(0, 0)));
  ParameterStore<double> dstore;
  GaussianPolicyHead<double> dhead(dstore, "pi", 2, 2);
  dstore.allocate();
  const double bound = 1.0 - GaussianPolicyHead<double>::kActionEpsilon;
  Eigen::MatrixXd clamped(2, 1);
  clamped << bound, -bound;
  dhead.forward(Eigen::MatrixXd::Zero(2, 1), a.cast<double>());
  const double at_one = dhead.log_prob()(0, 0);
  dhead.forward(Eigen::MatrixXd::Zero(2, 1), clamped);
  EXPECT_EQ(at_one, dhead.log_prob()(0, 0));
}

TEST(GaussianPolicyHead, GradientsMatchFiniteDifferencesInBothForms) {
  for (const PolicySquash squash : {PolicySquash::kTanh, PolicySquash::kNone}) {
    Fixture f(squash);
    Rng rng(24);
    const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
    const Eigen::MatrixXd a = squash == PolicySquash::kTanh
                                  ? inner_actions(kActions, kBatch, rng)
                                  : Eigen::MatrixXd(random_matrix(kActions, kBatch, rng));
    const auto report = check(f, z, a, rng, GradMode::kParamsAndInput);
    EXPECT_LE(report.max_error(), 1e-6) << report.describe();
    EXPECT_EQ(report.params_checked, f.store.size());
    const auto input_only = check(f, z, a, rng, GradMode::kInputOnly);
    EXPECT_LE(input_only.input_error, 1e-6) << input_only.describe();
    EXPECT_TRUE(input_only.params_untouched);
  }
}

TEST(GaussianPolicyHead, GradientsAccumulate) {
  Fixture f(PolicySquash::kTanh);
  Rng rng(25);
  const Eigen::MatrixXd z = random_matrix(kIn, kBatch, rng);
  const Eigen::MatrixXd a = inner_actions(kActions, kBatch, rng);
  const Eigen::MatrixXd dl = random_matrix(1, kBatch, rng), dh = random_matrix(1, kBatch, rng);
  f.store.zero_grad();
  f.head.forward(z, a);
  f.head.backward(dl, dh);
  const Eigen::VectorXd once = f.store.grads();
  f.head.forward(z, a);
  f.head.backward(dl, dh);
  EXPECT_LT((f.store.grads() - 2.0 * once).cwiseAbs().maxCoeff(),
            1e-12 * once.cwiseAbs().maxCoeff());
}

TEST(GaussianPolicyHead, ShapeAndActionErrorsNameTheHead) {
  Fixture f(PolicySquash::kTanh);
  const Eigen::MatrixXd z = Eigen::MatrixXd::Zero(kIn, 2);
  testing::expect_invalid_argument(
      [&] { f.head.forward(Eigen::MatrixXd::Zero(4, 2), Eigen::MatrixXd::Zero(kActions, 2)); },
      {"GaussianPolicyHead 'pi'", "input", "4x2", "5xB"});
  testing::expect_invalid_argument([&] { f.head.forward(z, Eigen::MatrixXd::Zero(kActions, 3)); },
                                   {"GaussianPolicyHead 'pi'", "action", "3x3", "3x2"});
  testing::expect_invalid_argument(
      [&] { f.head.predict(z, Eigen::MatrixXd::Constant(kActions, 2, 1.5)); },
      {"GaussianPolicyHead 'pi'", "[-1, 1]"});
  testing::expect_invalid_argument(
      [&] { f.head.forward(z, Eigen::MatrixXd::Constant(kActions, 2, std::nan(""))); },
      {"GaussianPolicyHead 'pi'", "NaN"});
  testing::expect_invalid_argument([&] { f.head.sample(z, Eigen::MatrixXd::Zero(2, 2)); },
                                   {"GaussianPolicyHead 'pi'", "noise", "2x2", "3x2"});
  Fixture g(PolicySquash::kNone);
  testing::expect_invalid_argument(
      [&] { g.head.forward(z, Eigen::MatrixXd::Constant(kActions, 2, INFINITY)); },
      {"GaussianPolicyHead 'pi'", "finite"});
  f.head.forward(z, Eigen::MatrixXd::Zero(kActions, 2));
  testing::expect_invalid_argument(
      [&] { f.head.backward(Eigen::MatrixXd::Zero(1, 3), Eigen::MatrixXd::Zero(1, 2)); },
      {"GaussianPolicyHead 'pi'", "log-prob gradient", "1x3", "1x2"});
  testing::expect_invalid_argument(
      [&] { f.head.backward(Eigen::MatrixXd::Zero(1, 2), Eigen::MatrixXd::Zero(2, 2)); },
      {"GaussianPolicyHead 'pi'", "entropy gradient", "2x2", "1x2"});
}

TEST(GaussianPolicyHead, FloatMatchesDouble) {
  Fixture f(PolicySquash::kTanh);
  ParameterStore<float> store;
  GaussianPolicyHead<float> head(store, "pi", kIn, kActions);
  store.allocate();
  store.values() = f.store.values().cast<float>();
  Rng rng(26);
  const Eigen::MatrixXd z = random_matrix(kIn, 3, rng);
  const Eigen::MatrixXd a = inner_actions(kActions, 3, rng);
  const Eigen::MatrixXd lp = f.head.forward(z, a);
  EXPECT_LT(
      (head.forward(z.cast<float>(), a.cast<float>()).cast<double>() - lp).cwiseAbs().maxCoeff(),
      1e-4 * std::max(1.0, lp.cwiseAbs().maxCoeff()));
  EXPECT_EQ(head.backward(Eigen::MatrixXf::Ones(1, 3), Eigen::MatrixXf::Zero(1, 3)).rows(), kIn);
}

// ------------------------------------------------------------------------- PyTorch fixture

// tests/data/gaussian_head_fixture.txt, written by tests/data/make_gaussian_head_fixture.py:
// lines "name rows cols values..." (column-major).
std::map<std::string, Eigen::MatrixXd> read_fixture() {
  std::ifstream in(std::string(SIMBA_TEST_DATA_DIR) + "/gaussian_head_fixture.txt");
  EXPECT_TRUE(in.good()) << "gaussian_head_fixture.txt is missing";
  std::map<std::string, Eigen::MatrixXd> m;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string name;
    Index rows = 0, cols = 0;
    fields >> name >> rows >> cols;
    Eigen::MatrixXd v(rows, cols);
    for (Index k = 0; k < v.size(); ++k) fields >> v(k);
    EXPECT_FALSE(fields.fail()) << "bad fixture line for " << name;
    m[name] = v;
  }
  return m;
}

void expect_close(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& expected,
                  const std::string& what) {
  ASSERT_EQ(actual.rows(), expected.rows()) << what;
  ASSERT_EQ(actual.cols(), expected.cols()) << what;
  for (Index k = 0; k < expected.size(); ++k)
    EXPECT_LE(std::abs(actual(k) - expected(k)), 1e-10 * std::max(1.0, std::abs(expected(k))))
        << what << "(" << k << "): " << actual(k) << " vs PyTorch " << expected(k);
}

TEST(GaussianPolicyHead, SquashedLogProbMatchesPyTorch) {
  auto fx = read_fixture();
  ASSERT_EQ(fx.count("dentropy_dz"), 1u);
  const Eigen::MatrixXd& z = fx["z"];
  const Eigen::MatrixXd& action = fx["action"];
  for (const PolicySquash squash : {PolicySquash::kTanh, PolicySquash::kNone}) {
    ParameterStore<double> store;
    GaussianPolicyHead<double> head(store, "pi", z.rows(), action.rows(), squash);
    store.allocate();
    store.value(0) = fx["Wm"];
    store.value(1) = fx["bm"];
    store.value(2) = fx["Ws"];
    store.value(3) = fx["bs"];
    head.forward(z, action);
    expect_close(head.entropy(), fx["entropy"], "entropy");
    if (squash == PolicySquash::kNone) {
      expect_close(head.log_prob(), fx["unsquashed_log_prob"], "unsquashed log_prob");
      continue;
    }
    expect_close(head.log_prob(), fx["log_prob"], "log_prob");
    const Eigen::MatrixXd ones = Eigen::MatrixXd::Ones(1, z.cols());
    const Eigen::MatrixXd zeros = Eigen::MatrixXd::Zero(1, z.cols());
    for (const std::string of : {"dlog_prob_d", "dentropy_d"}) {
      store.zero_grad();
      head.forward(z, action);
      const bool lp = of == "dlog_prob_d";
      const Eigen::MatrixXd dz = head.backward(lp ? ones : zeros, lp ? zeros : ones);
      expect_close(dz, fx[of + "z"], of + "z");
      expect_close(store.grad(0), fx[of + "Wm"], of + "Wm");
      expect_close(store.grad(1), fx[of + "bm"], of + "bm");
      expect_close(store.grad(2), fx[of + "Ws"], of + "Ws");
      expect_close(store.grad(3), fx[of + "bs"], of + "bs");
    }
  }
}

}  // namespace
}  // namespace gaussian_policy_head_test
}  // namespace simba
