// simba::gemm::set_bf16 (simba/core/gemm_bf16.hpp): the switch's answer in every build, the bf16
// products against a long double loop within bf16's error bound, the oneDNN implementation that
// runs them, and (printed, not asserted beyond a loose bound) the per-layer error of a SimBa
// critic's forward and backward at the paper's sizes, bf16 against float.
#include "simba/core/gemm_bf16.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "simba/core/gemm.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/residual_block.hpp"
#include "simba/models/value_head.hpp"

namespace simba {
namespace gemm_bf16_test {
namespace {

// Turns bf16 on for a scope (if available) and off again at its end, so that no other test of
// the program runs in bf16.
class Bf16Scope {
 public:
  Bf16Scope() : on_(gemm::set_bf16(true, &reason_)) {}
  ~Bf16Scope() { gemm::set_bf16(false); }
  Bf16Scope(const Bf16Scope&) = delete;
  Bf16Scope& operator=(const Bf16Scope&) = delete;
  bool on() const { return on_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string reason_;
  bool on_;
};

TEST(GemmBf16, SwitchSaysWhetherItIsInEffect) {
  std::string why = "unchanged";
  EXPECT_FALSE(gemm::set_bf16(false, &why));
  EXPECT_EQ(why, "");
  EXPECT_FALSE(gemm::bf16_enabled());
  const bool on = gemm::set_bf16(true, &why);
  EXPECT_EQ(on, gemm::bf16_enabled());
#ifdef SIMBA_USE_ONEDNN
  const auto isa = static_cast<unsigned>(dnnl::get_effective_cpu_isa());
  const auto bf16 = static_cast<unsigned>(dnnl::cpu_isa::avx512_core_bf16);
  if ((isa & bf16) == bf16) {
    EXPECT_TRUE(on) << why;
  } else {
    EXPECT_FALSE(on);
  }
#else
  EXPECT_FALSE(on);
#endif
  if (on) {
    EXPECT_EQ(why, "");
  } else {
    EXPECT_NE(why, "");
    std::printf("bf16 unavailable: %s\n", why.c_str());
  }
  EXPECT_FALSE(gemm::set_bf16(false));
  EXPECT_FALSE(gemm::bf16_enabled());
}

#ifdef SIMBA_USE_ONEDNN
TEST(GemmBf16, RoundsToNearestEven) {
  using gemm::onednn::bf16::to_bf16;
  EXPECT_EQ(to_bf16(1.0f), 0x3f80);
  EXPECT_EQ(to_bf16(-2.0f), 0xc000);
  // 1 + 2^-8 is halfway between 1 and 1 + 2^-7: ties to the even 1.
  EXPECT_EQ(to_bf16(1.0f + 1.0f / 256), 0x3f80);
  EXPECT_EQ(to_bf16(1.0f + 3.0f / 256), 0x3f82);  // halfway, ties up to the even 0x3f82
  EXPECT_EQ(to_bf16(1.0f + 1.0f / 256 + 1.0f / 65536), 0x3f81);  // above halfway
  EXPECT_EQ(to_bf16(std::nanf("")) & 0x7fc0, 0x7fc0);
}
#endif

enum class Op { kMultiply, kAddTransposedRhs, kTransposedLhs };

// One product in bf16 against a long double loop on the unrounded inputs. Each input rounds to
// bf16 with relative error <= 2^-8 (8 significant bits), so each term a b with error <= 2^-7 |a b|
// (plus the float accumulation, (k + 1) 2^-24 of the sum of |a b|): |error| <= 2^-7 sum |a||b|
// bounds every entry. Typical errors, random in sign, are about sqrt(k) 2^-8 rms(|a b|), far below.
// Returns the largest error relative to sum |a||b|, to check that bf16 was really used.
double check_bf16(Op op, Index m, Index n, Index k, Index pad) {
  std::mt19937 rng(static_cast<unsigned>(m * 131 + n * 17 + k + pad));
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const bool ta = op == Op::kTransposedLhs, tb = op == Op::kAddTransposedRhs;
  auto random = [&](Index r, Index c) {
    Matrix<float> x(r, c);
    for (Index j = 0; j < c; ++j)
      for (Index i = 0; i < r; ++i) x(i, j) = u(rng);
    return x;
  };
  const Matrix<float> a = random(ta ? k : m, ta ? m : k), b = random(tb ? n : k, tb ? k : n);
  Matrix<float> c_storage = random(m + pad, n + pad);
  const Matrix<float> c0 = c_storage;
  auto c = c_storage.topLeftCorner(m, n);
  switch (op) {
    case Op::kMultiply:
      gemm::multiply<float>(gemm::view(a), gemm::view(b), gemm::mutable_view(c));
      break;
    case Op::kAddTransposedRhs:
      gemm::multiply_add_transposed_rhs<float>(gemm::view(a), gemm::view(b), gemm::mutable_view(c));
      break;
    case Op::kTransposedLhs:
      gemm::multiply_transposed_lhs<float>(gemm::view(a), gemm::view(b), gemm::mutable_view(c));
      break;
  }
  double worst = 0;
  for (Index j = 0; j < n; ++j)
    for (Index i = 0; i < m; ++i) {
      long double sum = tb ? c0(i, j) : 0, magnitude = tb ? std::fabs(c0(i, j)) : 0;
      for (Index p = 0; p < k; ++p) {
        const long double x = ta ? a(p, i) : a(i, p), y = tb ? b(j, p) : b(p, j);
        sum += x * y;
        magnitude += std::fabs(x * y);
      }
      const long double error = std::fabs(c(i, j) - sum);
      EXPECT_LE(error, (1.0L / 128 + (k + 2) * std::ldexp(1.0L, -24)) * magnitude + 1e-30L)
          << "op " << static_cast<int>(op) << " m=" << m << " n=" << n << " k=" << k << " at (" << i
          << ", " << j << ")";
      if (magnitude > 0) worst = std::max(worst, static_cast<double>(error / magnitude));
    }
  // Padding rows and columns of C untouched.
  EXPECT_TRUE(c_storage.bottomRows(pad) == c0.bottomRows(pad));
  EXPECT_TRUE(c_storage.rightCols(pad) == c0.rightCols(pad));
  return worst;
}

TEST(GemmBf16, ProductsAreWithinTheBf16Bound) {
  Bf16Scope scope;
  if (!scope.on()) GTEST_SKIP() << scope.reason();
  struct Shape {
    Index m, n, k;
  };
  for (const Shape s : {Shape{1, 1, 1}, Shape{3, 5, 1}, Shape{7, 3, 11}, Shape{64, 100, 64},
                        Shape{91, 37, 130}, Shape{130, 70, 257}, Shape{4, 6, 0}}) {
    for (Index pad : {0, 3}) {
      for (Op op : {Op::kMultiply, Op::kAddTransposedRhs, Op::kTransposedLhs}) {
        const double worst = check_bf16(op, s.m, s.n, s.k, pad);
        // Float products would be within (k + 1) 2^-24: bf16 must show its rounding.
        if (s.k >= 11) {
          EXPECT_GT(worst, 1e-4) << "m=" << s.m << " n=" << s.n << " k=" << s.k;
        }
      }
    }
  }
  // The same shapes again: served by the cached primitives.
  EXPECT_GT(check_bf16(Op::kMultiply, 64, 100, 64, 0), 1e-4);
}

#ifdef SIMBA_USE_ONEDNN
TEST(GemmBf16, RunsAnOptimisedKernel) {
  Bf16Scope scope;
  if (!scope.on()) GTEST_SKIP() << scope.reason();
  // The critic's shapes (d_in 91, hidden 512, expansion 4, batch 256), as C^T = S W: forward,
  // weight gradient (accumulating), input gradient.
  using gemm::onednn::bf16::Op;
  struct Case {
    const char* name;
    Op op;
    Index m, n, k;
  };
  for (const Case c : {Case{"embed_fwd", Op::kMultiply, 512, 256, 91},
                       Case{"fc1_fwd", Op::kMultiply, 2048, 256, 512},
                       Case{"fc1_dw", Op::kAddTransposedRhs, 2048, 512, 256},
                       Case{"fc1_dx", Op::kTransposedLhs, 512, 256, 2048},
                       Case{"fc2_dx", Op::kTransposedLhs, 2048, 256, 512}}) {
    const std::string impl = gemm::onednn::bf16::implementation(c.op, c.m, c.n, c.k, c.m);
    std::printf("bf16 matmul %s (%ldx%ldx%ld): %s\n", c.name, static_cast<long>(c.m),
                static_cast<long>(c.n), static_cast<long>(c.k), impl.c_str());
    EXPECT_NE(impl.rfind("ref", 0), 0u) << c.name << ": " << impl;
  }
}
#endif

// A SimBa critic (embed, 2 residual blocks, LayerNorm, value head) at the paper's sizes, run
// layer by layer in float and in bf16 from the same parameters and input; prints each layer's
// output error relative to the float output's norm, forward and backward (input gradient of each
// layer and the parameter gradient). Asserts only a loose bound (5%): bf16 changes results at the
// 1% level by design; the printed figures are the measurement.
TEST(GemmBf16, CriticLayerErrors) {
  Bf16Scope scope;
  if (!scope.on()) GTEST_SKIP() << scope.reason();
  gemm::set_bf16(false);
  const Index d_in = 91, hidden = 512, batch = 256;
  ParameterStore<float> store;
  Linear<float> embed(store, "embed", d_in, hidden);
  ResidualBlock<float> block0(store, "block0", hidden), block1(store, "block1", hidden);
  LayerNorm<float> ln(store, "ln", hidden);
  ValueHead<float> head(store, "head", hidden);
  store.allocate();
  Rng rng(7);
  embed.reset_parameters(rng);
  block0.reset_parameters(rng);
  block1.reset_parameters(rng);
  ln.reset_parameters(rng);
  head.reset_parameters(rng);
  Matrix<float> x(d_in, batch);
  fill_standard_normal(x, rng);
  Matrix<float> dq(1, batch);
  fill_standard_normal(dq, rng);

  const char* names[] = {"embed", "block0", "block1", "ln", "head"};
  auto run = [&](std::vector<Matrix<float>>& outs, std::vector<Matrix<float>>& grads,
                 Vector<float>& param_grads) {
    outs.clear();
    outs.reserve(5);  // the layers keep views of their inputs: no reallocation
    grads.clear();
    grads.reserve(5);
    store.grads().setZero();
    outs.push_back(embed.forward(x));
    outs.push_back(block0.forward(outs.back()));
    outs.push_back(block1.forward(outs.back()));
    outs.push_back(ln.forward(outs.back()));
    outs.push_back(head.forward(outs.back()));
    grads.push_back(head.backward(dq, GradMode::kParamsAndInput));  // dL/d(ln output)
    grads.push_back(ln.backward(grads.back(), GradMode::kParamsAndInput));
    grads.push_back(block1.backward(grads.back(), GradMode::kParamsAndInput));
    grads.push_back(block0.backward(grads.back(), GradMode::kParamsAndInput));
    grads.push_back(embed.backward(grads.back(), GradMode::kParamsAndInput));
    param_grads = store.grads();
  };
  std::vector<Matrix<float>> outs_f32, grads_f32, outs_bf16, grads_bf16;
  Vector<float> pg_f32, pg_bf16;
  run(outs_f32, grads_f32, pg_f32);
  ASSERT_TRUE(gemm::set_bf16(true));
  run(outs_bf16, grads_bf16, pg_bf16);
  // Each layer's own error: its bf16 forward from the float input, its bf16 backward from the
  // float forward's caches and the float upstream gradient.
  std::vector<Matrix<float>> outs_own, grads_own;
  outs_own.push_back(embed.forward(x));
  outs_own.push_back(block0.forward(outs_f32[0]));
  outs_own.push_back(block1.forward(outs_f32[1]));
  outs_own.push_back(ln.forward(outs_f32[2]));
  outs_own.push_back(head.forward(outs_f32[3]));
  gemm::set_bf16(false);
  std::vector<Matrix<float>> outs_again, grads_again;
  Vector<float> pg_again;
  run(outs_again, grads_again, pg_again);  // the float forward's caches again
  gemm::set_bf16(true);
  grads_own.clear();
  grads_own.push_back(head.backward(dq, GradMode::kInputOnly));
  grads_own.push_back(ln.backward(grads_f32[0], GradMode::kInputOnly));
  grads_own.push_back(block1.backward(grads_f32[1], GradMode::kInputOnly));
  grads_own.push_back(block0.backward(grads_f32[2], GradMode::kInputOnly));
  grads_own.push_back(embed.backward(grads_f32[3], GradMode::kInputOnly));
  gemm::set_bf16(false);
  auto relative = [](const auto& got, const auto& want) {
    return static_cast<double>((got - want).norm() / want.norm());
  };
  std::printf(
      "critic 91-512x2-1, batch 256, bf16 vs float, ||bf16 - f32|| / ||f32|| (through the "
      "network; the layer's own, from float inputs)\n");
  for (std::size_t i = 0; i < outs_f32.size(); ++i) {
    const double e = relative(outs_bf16[i], outs_f32[i]);
    const double own = relative(outs_own[i], outs_f32[i]);
    std::printf("  forward  %-7s output          %.3e  %.3e\n", names[i], e, own);
    EXPECT_LT(e, 0.05) << names[i];
  }
  const char* grad_names[] = {"head", "ln", "block1", "block0", "embed"};
  for (std::size_t i = 0; i < grads_f32.size(); ++i) {
    const double e = relative(grads_bf16[i], grads_f32[i]);
    const double own = relative(grads_own[i], grads_f32[i]);
    std::printf("  backward %-7s input gradient  %.3e  %.3e\n", grad_names[i], e, own);
    EXPECT_LT(e, 0.2) << grad_names[i];
  }
  const double e = relative(pg_bf16, pg_f32);
  std::printf("  backward all parameter gradients %.3e\n", e);
  EXPECT_LT(e, 0.2);
}

}  // namespace
}  // namespace gemm_bf16_test
}  // namespace simba
