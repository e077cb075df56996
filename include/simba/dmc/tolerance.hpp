// dm_control's reward shaping, rewards.tolerance (dm_control/utils/rewards.py), for one value.
// Needs no MuJoCo.
//
//   tolerance(x, {lo, hi}, margin, sigmoid, value_at_margin)
//
// is 1 when lo <= x <= hi (bounds inclusive; either may be infinite). Outside, with margin 0 it is
// 0; with margin > 0 it is sigmoid(d, value_at_margin) for the distance d = (lo - x) / margin below
// the bounds or (x - hi) / margin above them, a function that falls from 1 at d = 0 to
// value_at_margin at d = 1:
//   gaussian      exp(-(d s)^2 / 2),  s = sqrt(-2 ln v)          (= v^(d^2))
//   hyperbolic    1 / cosh(d s),       s = acosh(1 / v)
//   long_tail     1 / ((d s)^2 + 1),   s = sqrt(1 / v - 1)
//   reciprocal    1 / (|d| s + 1),     s = 1 / v - 1
//   cosine        (1 + cos(pi t)) / 2 if |t| < 1 else 0,  t = d acos(2 v - 1) / pi
//   linear        1 - t if |t| < 1 else 0,                t = d (1 - v)
//   quadratic     1 - t^2 if |t| < 1 else 0,              t = d sqrt(1 - v)
//   tanh_squared  1 - tanh(d s)^2,     s = atanh(sqrt(1 - v))
// Refusals, as dm_control's ValueError: lo > hi, margin < 0 (std::invalid_argument), and
// value_at_margin outside (0, 1), or [0, 1) for cosine, linear and quadratic
// (std::invalid_argument; checked whenever margin > 0, inside the bounds too, as dm_control
// evaluates the sigmoid then). A NaN x is outside the bounds.
#pragma once

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace simba::dmc {

enum class Sigmoid {
  kGaussian,
  kHyperbolic,
  kLongTail,
  kReciprocal,
  kCosine,
  kLinear,
  kQuadratic,
  kTanhSquared
};

struct Bounds {
  double lower = 0.0;
  double upper = 0.0;
};

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// Throws std::invalid_argument unless value_at_1 lies in (0, 1), or [0, 1) for cosine, linear and
// quadratic.
inline void check_value_at_margin(double value_at_1, Sigmoid sigmoid) {
  const bool allows_zero =
      sigmoid == Sigmoid::kCosine || sigmoid == Sigmoid::kLinear || sigmoid == Sigmoid::kQuadratic;
  const bool valid = allows_zero ? (value_at_1 >= 0.0 && value_at_1 < 1.0)
                                 : (value_at_1 > 0.0 && value_at_1 < 1.0);
  if (!valid)
    throw std::invalid_argument(std::string("dmc::tolerance: value_at_margin must be in ") +
                                (allows_zero ? "[0, 1)" : "(0, 1)") + " for this sigmoid, got " +
                                std::to_string(value_at_1));
}

// The sigmoid at distance d >= 0 (d = 1 gives value_at_1).
inline double sigmoid_value(double d, double value_at_1, Sigmoid sigmoid) {
  constexpr double kPi = 3.141592653589793;
  check_value_at_margin(value_at_1, sigmoid);
  switch (sigmoid) {
    case Sigmoid::kGaussian: {
      const double s = std::sqrt(-2.0 * std::log(value_at_1));
      return std::exp(-0.5 * (d * s) * (d * s));
    }
    case Sigmoid::kHyperbolic: {
      const double s = std::acosh(1.0 / value_at_1);
      return 1.0 / std::cosh(d * s);
    }
    case Sigmoid::kLongTail: {
      const double s = std::sqrt(1.0 / value_at_1 - 1.0);
      return 1.0 / ((d * s) * (d * s) + 1.0);
    }
    case Sigmoid::kReciprocal: {
      const double s = 1.0 / value_at_1 - 1.0;
      return 1.0 / (std::abs(d) * s + 1.0);
    }
    case Sigmoid::kCosine: {
      const double t = d * (std::acos(2.0 * value_at_1 - 1.0) / kPi);
      return std::abs(t) < 1.0 ? (1.0 + std::cos(kPi * t)) / 2.0 : 0.0;
    }
    case Sigmoid::kLinear: {
      const double t = d * (1.0 - value_at_1);
      return std::abs(t) < 1.0 ? 1.0 - t : 0.0;
    }
    case Sigmoid::kQuadratic: {
      const double t = d * std::sqrt(1.0 - value_at_1);
      return std::abs(t) < 1.0 ? 1.0 - t * t : 0.0;
    }
    case Sigmoid::kTanhSquared: {
      const double s = std::atanh(std::sqrt(1.0 - value_at_1));
      const double t = std::tanh(d * s);
      return 1.0 - t * t;
    }
  }
  throw std::invalid_argument("dmc::tolerance: unknown sigmoid");
}

inline double tolerance(double x, Bounds bounds = {}, double margin = 0.0,
                        Sigmoid sigmoid = Sigmoid::kGaussian, double value_at_margin = 0.1) {
  if (bounds.lower > bounds.upper)
    throw std::invalid_argument("dmc::tolerance: lower bound " + std::to_string(bounds.lower) +
                                " exceeds upper bound " + std::to_string(bounds.upper));
  if (margin < 0.0)
    throw std::invalid_argument("dmc::tolerance: margin must be non-negative, got " +
                                std::to_string(margin));
  // dm_control evaluates the sigmoid (and so checks value_at_margin) whenever margin > 0.
  if (margin > 0.0) check_value_at_margin(value_at_margin, sigmoid);
  const bool in_bounds = bounds.lower <= x && x <= bounds.upper;
  if (in_bounds) return 1.0;
  if (margin == 0.0) return 0.0;
  const double d = (x < bounds.lower ? bounds.lower - x : x - bounds.upper) / margin;
  return sigmoid_value(d, value_at_margin, sigmoid);
}

}  // namespace simba::dmc
