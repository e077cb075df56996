// FlushDenormalsScope (core/denormals.hpp): it flushes while it lives, restores the caller's exact
// floating-point state (after nesting and exceptions too), and AdamW's moments leave the subnormal
// range instead of staying there.

#include "simba/core/denormals.hpp"

#include <gtest/gtest.h>

#include <cfenv>
#include <limits>
#include <stdexcept>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/optim/adamw.hpp"

namespace simba {
namespace denormals_test {
namespace {

// Half the smallest normal float, computed at run time so that the compiler cannot fold it.
float half_smallest_normal() {
  volatile float smallest = std::numeric_limits<float>::min();
  return smallest * 0.5f;
}

TEST(FlushDenormalsScope, FlushesWhileItLivesAndRestoresAfter) {
  if (!FlushDenormalsScope::supported) GTEST_SKIP() << "no flush-to-zero control on this CPU";
  ASSERT_FALSE(flushing_denormals()) << "the test process must start with IEEE subnormals";
  EXPECT_GT(half_smallest_normal(), 0.0f);
  {
    const FlushDenormalsScope flush;
    EXPECT_TRUE(flushing_denormals());
    EXPECT_EQ(half_smallest_normal(), 0.0f);
    {
      const FlushDenormalsScope inner;
      EXPECT_TRUE(flushing_denormals());
    }
    EXPECT_TRUE(flushing_denormals()) << "an inner scope must restore the outer scope's state";
  }
  EXPECT_FALSE(flushing_denormals());
  EXPECT_GT(half_smallest_normal(), 0.0f);
}

TEST(FlushDenormalsScope, DisabledScopeChangesNothing) {
  const FlushDenormalsScope off(false);
  EXPECT_FALSE(flushing_denormals());
  EXPECT_GT(half_smallest_normal(), 0.0f);
}

TEST(FlushDenormalsScope, RestoresTheCallersRoundingModeAndStateAfterAnException) {
  ASSERT_EQ(std::fesetround(FE_DOWNWARD), 0);
  try {
    const FlushDenormalsScope flush;
    throw std::runtime_error("leave the scope");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(std::fegetround(), FE_DOWNWARD);
  EXPECT_FALSE(flushing_denormals());
  std::fesetround(FE_TONEAREST);
}

TEST(FlushSubnormals, ZeroesExactlyTheSubnormals) {
  constexpr float kMin = std::numeric_limits<float>::min();
  float x[] = {kMin, -kMin, kMin * 0.5f, -kMin * 0.25f,
               0.0f, 1.0f,  -3.0f,       std::numeric_limits<float>::denorm_min()};
  flush_subnormals(x, 8);
  const float expected[] = {kMin, -kMin, 0.0f, 0.0f, 0.0f, 1.0f, -3.0f, 0.0f};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(x[i], expected[i]) << "element " << i;
}

// One group of n parameters with zero gradients and subnormal moments: the state AdamW reaches
// when gradients have been (nearly) zero for a while.
struct SubnormalState {
  explicit SubnormalState(Index n) {
    store.declare("w", n, 1);
    store.allocate();
    store.values().setConstant(0.5f);
    store.grads().setZero();
  }
  void drive_into_subnormals(AdamW<float>& opt) const {
    const Vector<float> tiny = Vector<float>::Constant(store.size(), half_smallest_normal());
    opt.set_state(tiny, tiny, 100);
  }
  ParameterStore<float> store;
};

TEST(AdamWDenormals, FlushedStepZeroesSubnormalMoments) {
  SubnormalState s(40);
  AdamWConfig config;
  config.weight_decay = 0;
  AdamW<float> opt(s.store, config);
  s.drive_into_subnormals(opt);
  opt.step();
  EXPECT_TRUE((opt.exp_avg().array() == 0.0f).all());
  EXPECT_TRUE((opt.exp_avg_sq().array() == 0.0f).all());
  EXPECT_FALSE(flushing_denormals()) << "step() must restore the caller's state";
}

TEST(AdamWDenormals, OptOutKeepsGradualUnderflowAsPyTorch) {
  SubnormalState s(40);
  AdamWConfig config;
  config.weight_decay = 0;
  config.flush_denormals = false;
  AdamW<float> opt(s.store, config);
  s.drive_into_subnormals(opt);
  opt.step();
  const float m = half_smallest_normal() * 0.9f;  // m * beta1, as torch computes it
  EXPECT_GT(opt.exp_avg()(0), 0.0f);
  EXPECT_EQ(opt.exp_avg()(0), m);
}

// Away from the subnormal range, flushing changes no bit.
TEST(AdamWDenormals, FlushingLeavesNormalRangeStepsBitIdentical) {
  const auto run = [](bool flush) {
    ParameterStore<float> store;
    store.declare("w", 8, 3);
    store.allocate();
    Rng rng(7);
    fill_uniform(store.values(), rng, -1.0, 1.0);
    AdamWConfig config;
    config.flush_denormals = flush;
    AdamW<float> opt(store, config);
    for (int step = 0; step < 5; ++step) {
      fill_uniform(store.grads(), rng, -1.0, 1.0);
      opt.step();
    }
    return Vector<float>(store.values());
  };
  const Vector<float> flushed = run(true), ieee = run(false);
  EXPECT_EQ(flushed, ieee);
}

}  // namespace
}  // namespace denormals_test
}  // namespace simba
