// AdamW against PyTorch's algorithm written out by hand, weight-decay masks, state restore,
// configuration checks and the no-allocation guarantee of step().

// GCC 12 sees std::vector's inlined ::operator new / ::operator delete pairs end in the counter's
// std::malloc / std::free and reports a mismatch that is not one.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
// Must precede every other include: it configures Eigen's allocation checks.
#include "support/allocation_counter.hpp"
// (the comment keeps clang-format from sorting the line above below the others)

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/layers/linear.hpp"
#include "simba/optim/adamw.hpp"

namespace simba {
namespace adamw_test {
namespace {

// Two Linear layers, 3 -> 4 -> 2: groups fc1.weight (4x3), fc1.bias, fc2.weight (2x4), fc2.bias.
template <typename S>
struct TinyNet {
  explicit TinyNet(std::uint64_t seed) : fc1(store, "fc1", 3, 4), fc2(store, "fc2", 4, 2) {
    store.allocate();
    Rng rng(seed);
    fc1.reset_parameters(rng);
    fc2.reset_parameters(rng);
    // Non-zero biases, so that decaying or exempting them is visible.
    for (const char* bias : {"fc1.bias", "fc2.bias"}) {
      auto b = store.value(store.find(bias));
      fill_uniform(b, rng, -1.0, 1.0);
    }
  }
  ParameterStore<S> store;
  Linear<S> fc1, fc2;
};

// Per-element decay flags of a store given per-group flags.
template <typename S>
std::vector<bool> element_mask(const ParameterStore<S>& store, const std::vector<bool>& groups) {
  std::vector<bool> mask(static_cast<std::size_t>(store.size()));
  for (std::size_t k = 0; k < store.groups().size(); ++k) {
    const auto& g = store.groups()[k];
    for (Index i = g.offset; i < g.offset + g.size(); ++i)
      mask[static_cast<std::size_t>(i)] = groups[k];
  }
  return mask;
}

// PyTorch's _single_tensor_adam with decoupled weight decay, one tensor operation per line, each
// applied to the whole vector in turn, as torch.optim.AdamW executes them; Python floats are
// doubles and are rounded to S where they meet a tensor.
template <typename S>
struct TorchFormAdamW {
  AdamWConfig c;
  std::vector<bool> decay;
  std::vector<S> exp_avg, exp_avg_sq;
  int step_t = 0;

  void step(std::vector<S>& param, const std::vector<S>& grad) {
    const std::size_t n = param.size();
    if (exp_avg.empty()) exp_avg.assign(n, S(0)), exp_avg_sq.assign(n, S(0));
    step_t += 1;
    // param.mul_(1 - lr * weight_decay)
    if (c.weight_decay != 0) {
      const S factor = static_cast<S>(1 - c.lr * c.weight_decay);
      for (std::size_t i = 0; i < n; ++i)
        if (decay[i]) param[i] = param[i] * factor;
    }
    // exp_avg.lerp_(grad, 1 - beta1): ATen's lerp is self + w * (end - self) for |w| < 0.5,
    // else end - (end - self) * (1 - w).
    const S w = static_cast<S>(1 - c.beta1);
    for (std::size_t i = 0; i < n; ++i)
      exp_avg[i] = std::abs(w) < S(0.5) ? exp_avg[i] + w * (grad[i] - exp_avg[i])
                                        : grad[i] - (grad[i] - exp_avg[i]) * (S(1) - w);
    // exp_avg_sq.mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
    for (std::size_t i = 0; i < n; ++i) exp_avg_sq[i] = exp_avg_sq[i] * static_cast<S>(c.beta2);
    const S value = static_cast<S>(1 - c.beta2);
    for (std::size_t i = 0; i < n; ++i) exp_avg_sq[i] = exp_avg_sq[i] + value * grad[i] * grad[i];
    // bias_correction1 = 1 - beta1 ** step, ...; step_size = lr / bias_correction1;
    // bias_correction2_sqrt = bias_correction2 ** 0.5
    const double step = step_t;
    const double bias_correction1 = 1 - std::pow(c.beta1, step);
    const double bias_correction2 = 1 - std::pow(c.beta2, step);
    const double step_size = c.lr / bias_correction1;
    const double bias_correction2_sqrt = std::pow(bias_correction2, 0.5);
    // denom = (exp_avg_sq.sqrt() / bias_correction2_sqrt).add_(eps)
    std::vector<S> denom(n);
    for (std::size_t i = 0; i < n; ++i) denom[i] = std::sqrt(exp_avg_sq[i]);
    for (std::size_t i = 0; i < n; ++i) denom[i] = denom[i] / static_cast<S>(bias_correction2_sqrt);
    for (std::size_t i = 0; i < n; ++i) denom[i] = denom[i] + static_cast<S>(c.eps);
    // param.addcdiv_(exp_avg, denom, value=-step_size): self + value * t1 / t2
    const S neg_step = static_cast<S>(-step_size);
    for (std::size_t i = 0; i < n; ++i) param[i] = param[i] + neg_step * exp_avg[i] / denom[i];
  }
};

// The algorithm box of the torch.optim.AdamW documentation, in double, in its own operation order.
struct TextbookAdamW {
  AdamWConfig c;
  std::vector<bool> decay;
  std::vector<double> m, v;
  int t = 0;

  void step(std::vector<double>& theta, const std::vector<double>& g) {
    const std::size_t n = theta.size();
    if (m.empty()) m.assign(n, 0.0), v.assign(n, 0.0);
    ++t;
    for (std::size_t i = 0; i < n; ++i) {
      if (decay[i]) theta[i] = theta[i] - c.lr * c.weight_decay * theta[i];
      m[i] = c.beta1 * m[i] + (1 - c.beta1) * g[i];
      v[i] = c.beta2 * v[i] + (1 - c.beta2) * g[i] * g[i];
      const double m_hat = m[i] / (1 - std::pow(c.beta1, t));
      const double v_hat = v[i] / (1 - std::pow(c.beta2, t));
      theta[i] = theta[i] - c.lr * m_hat / (std::sqrt(v_hat) + c.eps);
    }
  }
};

template <typename S>
std::vector<S> to_std(const Vector<S>& v) {
  return std::vector<S>(v.data(), v.data() + v.size());
}

// Fills the store's gradients with fresh normal draws, scaled per group so that the moments see
// gradients of very different magnitudes (the eps term matters for the smallest).
template <typename S>
void random_grads(ParameterStore<S>& store, Rng& rng) {
  fill_standard_normal(store.grads(), rng);
  const double scale[] = {1.0, 1e-3, 10.0, 1e-7};
  for (std::size_t k = 0; k < store.groups().size(); ++k) {
    const auto& g = store.groups()[k];
    store.grads().segment(g.offset, g.size()) *= static_cast<S>(scale[k % 4]);
  }
}

template <typename S>
bool bit_equal(const std::vector<S>& a, const Vector<S>& b) {
  return static_cast<Index>(a.size()) == b.size() &&
         std::memcmp(a.data(), b.data(), a.size() * sizeof(S)) == 0;
}

// Runs our AdamW and the torch-form reference side by side for `steps` steps and requires
// bit-identical parameters and moments after every step.
template <typename S>
void expect_torch_form_bit_exact(ParameterStore<S>& store, const AdamWConfig& config,
                                 const std::vector<bool>& group_decay, int steps) {
  AdamW<S> opt(store, config);
  for (std::size_t k = 0; k < group_decay.size(); ++k)
    opt.set_decay(store.groups()[k].name, group_decay[k]);
  TorchFormAdamW<S> ref{config, element_mask(store, group_decay), {}, {}, 0};
  std::vector<S> param = to_std(store.values());
  Rng rng(11);
  for (int t = 1; t <= steps; ++t) {
    random_grads(store, rng);
    ref.step(param, to_std(store.grads()));
    opt.step();
    ASSERT_EQ(opt.step_count(), t);
    ASSERT_TRUE(bit_equal(param, store.values())) << "parameters differ after step " << t;
    ASSERT_TRUE(bit_equal(ref.exp_avg, opt.exp_avg())) << "exp_avg differs after step " << t;
    ASSERT_TRUE(bit_equal(ref.exp_avg_sq, opt.exp_avg_sq())) << "exp_avg_sq differs, step " << t;
  }
}

template <typename S>
void expect_torch_form_bit_exact(const AdamWConfig& config, const std::vector<bool>& group_decay,
                                 int steps) {
  TinyNet<S> net(7);
  expect_torch_form_bit_exact(net.store, config, group_decay, steps);
}

const std::vector<bool> kAllDecay = {true, true, true, true};
const std::vector<bool> kBiasesExempt = {true, false, true, false};

TEST(AdamWTest, MatchesTorchFormBitForBitInDouble) {
  AdamWConfig c;
  c.lr = 0.05;
  c.weight_decay = 0.2;
  expect_torch_form_bit_exact<double>(c, kAllDecay, 12);
}

TEST(AdamWTest, MatchesTorchFormBitForBitInFloat) {
  AdamWConfig c;
  c.lr = 0.05;
  c.weight_decay = 0.2;
  expect_torch_form_bit_exact<float>(c, kAllDecay, 12);
}

TEST(AdamWTest, MatchesTorchFormWithoutDecayAndWithMask) {
  AdamWConfig adam;
  adam.lr = 0.01;
  adam.weight_decay = 0.0;
  expect_torch_form_bit_exact<double>(adam, kAllDecay, 8);
  expect_torch_form_bit_exact<float>(adam, kAllDecay, 8);
  AdamWConfig c;
  c.lr = 0.03;
  c.weight_decay = 0.5;
  expect_torch_form_bit_exact<double>(c, kBiasesExempt, 8);
  expect_torch_form_bit_exact<float>(c, kBiasesExempt, 8);
}

TEST(AdamWTest, MatchesTorchFormOnTheLargeWeightLerpBranch) {
  // 1 - beta1 = 0.7 >= 0.5 takes ATen lerp's other formula.
  AdamWConfig c;
  c.lr = 0.02;
  c.beta1 = 0.3;
  c.beta2 = 0.6;
  c.eps = 1e-3;
  expect_torch_form_bit_exact<double>(c, kAllDecay, 8);
  expect_torch_form_bit_exact<float>(c, kBiasesExempt, 8);
}

TEST(AdamWTest, MatchesTorchFormAcrossChunkAndVectorBoundaries) {
  // Group sizes around the step's 256-element chunks and the 2- to 16-wide vector tails.
  const auto run = [](auto scalar) {
    using S = decltype(scalar);
    ParameterStore<S> store;
    store.declare("a", 37, 29);  // 1073 elements
    store.declare("b", 3, 1);
    store.declare("c", 256, 1);
    store.declare("d", 257, 2);
    store.allocate();
    Rng rng(21);
    fill_standard_normal(store.values(), rng);
    AdamWConfig c;
    c.lr = 0.05;
    c.weight_decay = 0.2;
    expect_torch_form_bit_exact(store, c, {true, false, true, false}, 6);
  };
  run(0.0);
  run(0.0f);
}

// Our AdamW against the documentation's formulas in their own order, to 1e-12.
void expect_textbook(const AdamWConfig& config, const std::vector<bool>& group_decay,
                     bool by_pred) {
  TinyNet<double> net(3);
  AdamW<double> opt(net.store, config);
  if (by_pred) {
    // Same mask as group_decay, set through the predicate.
    opt.set_decay_if([&](const ParameterGroup& g) { return group_decay[net.store.find(g.name)]; });
  } else {
    for (std::size_t k = 0; k < group_decay.size(); ++k)
      opt.set_decay(net.store.groups()[k].name, group_decay[k]);
  }
  TextbookAdamW ref{config, element_mask(net.store, group_decay), {}, {}, 0};
  std::vector<double> theta = to_std(net.store.values());
  Rng rng(5);
  for (int t = 1; t <= 10; ++t) {
    random_grads(net.store, rng);
    ref.step(theta, to_std(net.store.grads()));
    opt.step();
    for (Index i = 0; i < net.store.size(); ++i) {
      const double tol = 1e-12 * std::max(1.0, std::abs(theta[static_cast<std::size_t>(i)]));
      ASSERT_NEAR(net.store.values()[i], theta[static_cast<std::size_t>(i)], tol)
          << "element " << i << ", step " << t;
      ASSERT_NEAR(opt.exp_avg()[i], ref.m[static_cast<std::size_t>(i)], 1e-12);
      ASSERT_NEAR(opt.exp_avg_sq()[i], ref.v[static_cast<std::size_t>(i)], 1e-12);
    }
  }
}

TEST(AdamWTest, MatchesDocumentedAlgorithmWithDecay) {
  AdamWConfig c;
  c.lr = 0.05;
  c.weight_decay = 0.2;
  expect_textbook(c, kAllDecay, false);
}

TEST(AdamWTest, MatchesDocumentedAlgorithmWithoutDecay) {
  AdamWConfig c;
  c.lr = 0.05;
  c.weight_decay = 0.0;
  expect_textbook(c, kAllDecay, false);
}

TEST(AdamWTest, MatchesDocumentedAlgorithmWithMaskedGroups) {
  AdamWConfig c;
  c.lr = 0.05;
  c.weight_decay = 0.5;
  expect_textbook(c, kBiasesExempt, false);
  expect_textbook(c, kBiasesExempt, true);
  expect_textbook(c, {false, true, false, false}, true);
}

TEST(AdamWTest, MaskExemptsExactlyTheNamedGroup) {
  AdamWConfig c;
  c.lr = 0.05;
  c.weight_decay = 0.2;
  TinyNet<double> a(1), b(1);
  AdamW<double> opt_a(a.store, c), opt_b(b.store, c);
  EXPECT_TRUE(opt_b.decays("fc2.bias"));
  opt_b.set_decay("fc2.bias", false);
  EXPECT_FALSE(opt_b.decays("fc2.bias"));
  EXPECT_TRUE(opt_b.decays("fc2.weight"));
  Rng rng(2);
  random_grads(a.store, rng);
  b.store.grads() = a.store.grads();
  opt_a.step();
  opt_b.step();
  for (const auto& g : a.store.groups()) {
    const auto id = a.store.find(g.name);
    if (g.name == "fc2.bias")
      EXPECT_NE(a.store.value(id), b.store.value(id)) << g.name;
    else
      EXPECT_EQ(a.store.value(id), b.store.value(id)) << g.name;
  }
}

TEST(AdamWTest, FirstStepMovesEachParameterByLrTimesSignOfGradient) {
  // With m_hat = g and v_hat = g^2 after one step, the update is lr * g / (|g| + eps).
  AdamWConfig c;
  c.lr = 1e-3;
  c.weight_decay = 0;
  TinyNet<double> net(4);
  AdamW<double> opt(net.store, c);
  Rng rng(9);
  fill_standard_normal(net.store.grads(), rng);
  const Vector<double> before = net.store.values();
  opt.step();
  for (Index i = 0; i < net.store.size(); ++i) {
    const double g = net.store.grads()[i];
    EXPECT_NEAR(before[i] - net.store.values()[i], c.lr * g / (std::abs(g) + c.eps), 1e-15);
  }
}

template <typename S>
void expect_zero_gradient_decay() {
  AdamWConfig c;
  c.lr = 0.1;
  c.weight_decay = 0.3;
  TinyNet<S> net(6);
  AdamW<S> opt(net.store, c);
  const S factor = static_cast<S>(1 - c.lr * c.weight_decay);
  for (int t = 0; t < 20; ++t) {
    const Vector<S> before = net.store.values();
    opt.step();
    const Vector<S> expected = before * factor;
    ASSERT_EQ(net.store.values(), expected) << "step " << t + 1;
  }
  EXPECT_TRUE((opt.exp_avg().array() == S(0)).all());
  EXPECT_TRUE((opt.exp_avg_sq().array() == S(0)).all());
}

TEST(AdamWTest, ZeroGradientsShrinkParametersByExactlyOneMinusLrWd) {
  expect_zero_gradient_decay<double>();
  expect_zero_gradient_decay<float>();
}

TEST(AdamWTest, BadConfigurationsThrow) {
  ParameterStore<double> store;
  store.declare("w", 2, 2);
  store.allocate();
  const auto bad = [&](auto edit) {
    AdamWConfig c;
    edit(c);
    EXPECT_THROW(validate(c), std::invalid_argument);
    EXPECT_THROW(AdamW<double>(store, c), std::invalid_argument);
  };
  bad([](AdamWConfig& c) { c.lr = -1e-4; });
  bad([](AdamWConfig& c) { c.lr = std::nan(""); });
  bad([](AdamWConfig& c) { c.lr = INFINITY; });
  bad([](AdamWConfig& c) { c.beta1 = 1.0; });
  bad([](AdamWConfig& c) { c.beta1 = -0.1; });
  bad([](AdamWConfig& c) { c.beta2 = 1.0; });
  bad([](AdamWConfig& c) { c.beta2 = std::nan(""); });
  bad([](AdamWConfig& c) { c.eps = 0.0; });
  bad([](AdamWConfig& c) { c.eps = -1e-8; });
  bad([](AdamWConfig& c) { c.weight_decay = -1e-2; });
  AdamWConfig edge;
  edge.lr = 0;
  edge.beta1 = 0;
  edge.beta2 = 0;
  edge.weight_decay = 0;
  EXPECT_NO_THROW(AdamW<double>(store, edge));

  ParameterStore<double> unallocated;
  unallocated.declare("w", 2, 2);
  EXPECT_THROW(AdamW<double>(unallocated, AdamWConfig{}), std::invalid_argument);

  AdamW<double> opt(store, AdamWConfig{});
  EXPECT_THROW(opt.set_lr(-1.0), std::invalid_argument);
  EXPECT_EQ(opt.lr(), 1e-4);
  opt.set_lr(3e-4);
  EXPECT_EQ(opt.lr(), 3e-4);
  EXPECT_EQ(opt.config().lr, 3e-4);
  EXPECT_THROW(opt.set_decay("nope", false), std::invalid_argument);
  EXPECT_THROW(opt.decays("nope"), std::invalid_argument);
}

TEST(AdamWTest, SetLrTakesEffectOnTheNextStep) {
  AdamWConfig c;
  c.weight_decay = 0;
  TinyNet<double> a(8), b(8);
  AdamW<double> opt_a(a.store, c), opt_b(b.store, c);
  Rng rng(3);
  random_grads(a.store, rng);
  b.store.grads() = a.store.grads();
  opt_a.set_lr(2e-3);
  opt_a.step();
  AdamWConfig c2 = c;
  c2.lr = 2e-3;
  AdamW<double> opt_c(b.store, c2);
  opt_c.step();
  EXPECT_EQ(a.store.values(), b.store.values());
}

TEST(AdamWTest, SetStateResumesBitForBit) {
  AdamWConfig c;
  c.lr = 0.02;
  TinyNet<float> a(12), b(12);
  AdamW<float> opt_a(a.store, c), opt_b(b.store, c);
  Rng rng_a(4);
  for (int t = 0; t < 5; ++t) random_grads(a.store, rng_a), opt_a.step();
  // b picks up a's parameters and optimiser state, then both continue on the same gradients.
  b.store.copy_values_from(a.store);
  opt_b.set_state(opt_a.exp_avg(), opt_a.exp_avg_sq(), opt_a.step_count());
  EXPECT_EQ(opt_b.step_count(), 5);
  for (int t = 0; t < 5; ++t) {
    random_grads(a.store, rng_a);
    b.store.grads() = a.store.grads();
    opt_a.step();
    opt_b.step();
  }
  EXPECT_EQ(a.store.values(), b.store.values());
  EXPECT_EQ(opt_a.exp_avg(), opt_b.exp_avg());
  EXPECT_EQ(opt_a.exp_avg_sq(), opt_b.exp_avg_sq());

  opt_b.reset();
  EXPECT_EQ(opt_b.step_count(), 0);
  EXPECT_TRUE((opt_b.exp_avg().array() == 0.0f).all());
}

TEST(AdamWTest, SetStateRejectsInvalidStateAndKeepsTheOldOne) {
  TinyNet<double> net(1);
  AdamW<double> opt(net.store, AdamWConfig{});
  Rng rng(1);
  random_grads(net.store, rng);
  opt.step();
  const Vector<double> m = opt.exp_avg(), v = opt.exp_avg_sq();
  const Index n = net.store.size();
  Vector<double> nan_m = m, negative_v = v, inf_v = v;
  nan_m[3] = std::nan("");
  negative_v[0] = -1e-30;
  inf_v[n - 1] = INFINITY;
  EXPECT_THROW(opt.set_state(Vector<double>::Zero(n - 1), v, 1), std::invalid_argument);
  EXPECT_THROW(opt.set_state(m, Vector<double>::Zero(n + 1), 1), std::invalid_argument);
  EXPECT_THROW(opt.set_state(m, v, -1), std::invalid_argument);
  EXPECT_THROW(opt.set_state(nan_m, v, 1), std::invalid_argument);
  EXPECT_THROW(opt.set_state(m, negative_v, 1), std::invalid_argument);
  EXPECT_THROW(opt.set_state(m, inf_v, 1), std::invalid_argument);
  EXPECT_EQ(opt.exp_avg(), m);
  EXPECT_EQ(opt.exp_avg_sq(), v);
  EXPECT_EQ(opt.step_count(), 1);
}

TEST(AdamWTest, TheAllocationCounterSeesAllocations) {
  // Without this the next test could pass vacuously.
  const auto counts = simba_test::count_allocations([] {
    Vector<double> x = Vector<double>::Zero(1000);
    std::string s(100, 'x');
    EXPECT_EQ(x.size(), static_cast<Index>(s.size()) * 10);
  });
  EXPECT_GT(counts.eigen_heap, 0);
  EXPECT_GT(counts.operator_new, 0);
}

TEST(AdamWTest, StepDoesNotAllocate) {
  TinyNet<float> net(2);
  AdamW<float> opt(net.store, AdamWConfig{});
  opt.set_decay("fc1.bias", false);
  Rng rng(2);
  random_grads(net.store, rng);
  const auto counts = simba_test::count_allocations([&] {
    for (int t = 0; t < 3; ++t) opt.step();
  });
  EXPECT_EQ(counts.total(), 0);
  EXPECT_EQ(opt.step_count(), 3);
}

}  // namespace
}  // namespace adamw_test
}  // namespace simba
