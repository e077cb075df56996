// dmc::tolerance against values computed by hand from dm_control's definitions
// (utils/rewards.py; ENVIRONMENTS_MUJOCO.md section 0).
#include "simba/dmc/tolerance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace {

using simba::dmc::kInf;
using simba::dmc::Sigmoid;
using simba::dmc::tolerance;

constexpr double kTol = 1e-12;

TEST(DmcTolerance, OneInsideTheBoundsInclusive) {
  EXPECT_EQ(tolerance(0.5, {0.0, 1.0}), 1.0);
  EXPECT_EQ(tolerance(0.0, {0.0, 1.0}), 1.0);
  EXPECT_EQ(tolerance(1.0, {0.0, 1.0}), 1.0);
  EXPECT_EQ(tolerance(0.0), 1.0);  // default bounds (0, 0)
  EXPECT_EQ(tolerance(1e300, {10.0, kInf}, 10.0, Sigmoid::kLinear, 0.0), 1.0);
  // Inside the bounds every sigmoid gives 1, whatever the margin.
  EXPECT_EQ(tolerance(0.5, {0.0, 1.0}, 3.0, Sigmoid::kQuadratic, 0.0), 1.0);
}

TEST(DmcTolerance, MarginZeroIsAnIndicator) {
  EXPECT_EQ(tolerance(std::nextafter(1.0, 2.0), {0.0, 1.0}), 0.0);
  EXPECT_EQ(tolerance(-1e-300, {0.0, 1.0}), 0.0);
  EXPECT_EQ(tolerance(0.991, {std::cos(8.0 * M_PI / 180.0), 1.0}), 1.0);  // cos 8 deg = 0.99027
  EXPECT_EQ(tolerance(0.99, {0.995, 1.0}), 0.0);
  // NaN is outside any bounds.
  EXPECT_EQ(tolerance(std::numeric_limits<double>::quiet_NaN(), {-1.0, 1.0}), 0.0);
}

TEST(DmcTolerance, GaussianIsValueAtMarginToTheDistanceSquared) {
  // d = (x - hi) / margin; gaussian = v^(d^2).
  EXPECT_NEAR(tolerance(3.0, {0.0, 1.0}, 2.0), 0.1, kTol);                  // d = 1
  EXPECT_NEAR(tolerance(-2.0, {0.0, 1.0}, 2.0), 0.1, kTol);                 // below: d = (0 - -2)/2
  EXPECT_NEAR(tolerance(5.0, {0.0, 1.0}, 2.0), 1e-4, kTol);                 // d = 2: 0.1^4
  EXPECT_NEAR(tolerance(2.0, {0.0, 1.0}, 2.0), std::pow(0.1, 0.25), kTol);  // d = 1/2
  EXPECT_NEAR(tolerance(3.0, {0.0, 1.0}, 1.0, Sigmoid::kGaussian, 0.5), 0.0625, kTol);  // 0.5^4
  // Walker's standing term: bounds (1.2, inf), margin 0.6; height 0.6 is d = 1.
  EXPECT_NEAR(tolerance(0.6, {1.2, kInf}, 0.6), 0.1, kTol);
}

TEST(DmcTolerance, LinearFallsToZeroAndStaysThere) {
  // The closed forms of the document.
  for (const double v : {-3.0, 0.0, 2.5, 5.0, 9.99, 10.0, 30.0})
    EXPECT_NEAR(tolerance(v, {10.0, kInf}, 10.0, Sigmoid::kLinear, 0.0),
                std::min(std::max(v / 10.0, 0.0), 1.0), kTol)
        << v;
  for (const double v : {-1.0, 0.0, 0.25, 0.75, 1.0, 4.0})
    EXPECT_NEAR(tolerance(v, {1.0, kInf}, 0.5, Sigmoid::kLinear, 0.5),
                std::min(std::max(v, 0.0), 1.0), kTol)
        << v;
  for (const double v : {-1.0, 0.0, 1.0, 3.0})
    EXPECT_NEAR(tolerance(v, {2.0, kInf}, 1.0, Sigmoid::kLinear, 0.5),
                std::min(std::max(v / 2.0, 0.0), 1.0), kTol)
        << v;
  // At the margin with v = 0.5: 0.5; past |t| = 1 it is 0, not negative (d = 4 gives t = 2).
  EXPECT_NEAR(tolerance(2.0, {0.0, 1.0}, 1.0, Sigmoid::kLinear, 0.5), 0.5, kTol);
  EXPECT_EQ(tolerance(5.0, {0.0, 1.0}, 1.0, Sigmoid::kLinear, 0.5), 0.0);
}

TEST(DmcTolerance, QuadraticIsOneMinusSquareInsideItsSupport) {
  // max(0, 1 - u^2) for margin 1, v = 0.
  EXPECT_NEAR(tolerance(0.5, {0.0, 0.0}, 1.0, Sigmoid::kQuadratic, 0.0), 0.75, kTol);
  EXPECT_NEAR(tolerance(-0.5, {0.0, 0.0}, 1.0, Sigmoid::kQuadratic, 0.0), 0.75, kTol);
  EXPECT_EQ(tolerance(1.0, {0.0, 0.0}, 1.0, Sigmoid::kQuadratic, 0.0), 0.0);
  EXPECT_EQ(tolerance(-2.0, {0.0, 0.0}, 1.0, Sigmoid::kQuadratic, 0.0), 0.0);  // not -3
  // v = 0.5 at d = 1: t = sqrt(0.5), 1 - t^2 = 0.5.
  EXPECT_NEAR(tolerance(1.0, {0.0, 0.0}, 1.0, Sigmoid::kQuadratic, 0.5), 0.5, kTol);
}

TEST(DmcTolerance, EverySigmoidGivesValueAtMarginAtDistanceOne) {
  for (const Sigmoid s :
       {Sigmoid::kGaussian, Sigmoid::kHyperbolic, Sigmoid::kLongTail, Sigmoid::kReciprocal,
        Sigmoid::kCosine, Sigmoid::kLinear, Sigmoid::kQuadratic, Sigmoid::kTanhSquared})
    for (const double v : {0.1, 0.5, 0.9}) {
      EXPECT_NEAR(tolerance(3.0, {0.0, 1.0}, 2.0, s, v), v, 1e-12) << static_cast<int>(s);
      // Just outside the bounds the value is close to 1.
      EXPECT_NEAR(tolerance(1.0 + 1e-9, {0.0, 1.0}, 2.0, s, v), 1.0, 1e-6) << static_cast<int>(s);
    }
}

TEST(DmcTolerance, OtherSigmoidsAtDistanceTwo) {
  // v = 0.5, d = 2, by hand:
  //   hyperbolic: 1 / cosh(2 acosh 2) = 1 / (2 * 2^2 - 1) = 1/7
  //   long_tail: s = 1, 1 / (4 + 1) = 1/5
  //   reciprocal: s = 1, 1 / (2 + 1) = 1/3
  //   tanh_squared: tanh(2s) = 2 th / (1 + th^2), th = sqrt(0.5): (2 sqrt .5 / 1.5)^2 = 8/9, 1/9
  //   cosine: t = d acos(0) / pi = 1: 0; at d = 1.5, t = 0.75: (1 + cos(0.75 pi)) / 2
  const double x = 5.0;  // bounds (0, 1), margin 2: d = 2
  EXPECT_NEAR(tolerance(x, {0.0, 1.0}, 2.0, Sigmoid::kHyperbolic, 0.5), 1.0 / 7.0, kTol);
  EXPECT_NEAR(tolerance(x, {0.0, 1.0}, 2.0, Sigmoid::kLongTail, 0.5), 0.2, kTol);
  EXPECT_NEAR(tolerance(x, {0.0, 1.0}, 2.0, Sigmoid::kReciprocal, 0.5), 1.0 / 3.0, kTol);
  EXPECT_NEAR(tolerance(x, {0.0, 1.0}, 2.0, Sigmoid::kTanhSquared, 0.5), 1.0 / 9.0, kTol);
  EXPECT_EQ(tolerance(x, {0.0, 1.0}, 2.0, Sigmoid::kCosine, 0.5), 0.0);
  EXPECT_NEAR(tolerance(4.0, {0.0, 1.0}, 2.0, Sigmoid::kCosine, 0.5), (1.0 - std::sqrt(0.5)) / 2.0,
              kTol);
}

TEST(DmcTolerance, RefusesWhatDmControlRefuses) {
  EXPECT_THROW(tolerance(0.0, {1.0, 0.0}), std::invalid_argument);        // lower > upper
  EXPECT_THROW(tolerance(0.0, {0.0, 1.0}, -1.0), std::invalid_argument);  // negative margin
  // value_at_margin in (0, 1), or [0, 1) for cosine, linear and quadratic; checked whenever the
  // margin is positive, inside the bounds too.
  EXPECT_THROW(tolerance(5.0, {0.0, 1.0}, 1.0, Sigmoid::kGaussian, 0.0), std::invalid_argument);
  EXPECT_THROW(tolerance(0.5, {0.0, 1.0}, 1.0, Sigmoid::kGaussian, 0.0), std::invalid_argument);
  EXPECT_THROW(tolerance(5.0, {0.0, 1.0}, 1.0, Sigmoid::kLinear, 1.0), std::invalid_argument);
  EXPECT_THROW(tolerance(5.0, {0.0, 1.0}, 1.0, Sigmoid::kHyperbolic, 1.0), std::invalid_argument);
  EXPECT_NO_THROW(tolerance(5.0, {0.0, 1.0}, 1.0, Sigmoid::kCosine, 0.0));
  EXPECT_NO_THROW(tolerance(5.0, {0.0, 1.0}, 0.0, Sigmoid::kGaussian, 0.0));  // margin 0: unused
}

}  // namespace
