// Seeded random numbers. Nothing in simba uses global or time-based randomness: every function that
// draws takes an Rng, so one seed reproduces a run bit for bit. The distributions are written here
// rather than taken from <random>, whose algorithms differ between standard libraries.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include "simba/core/types.hpp"

namespace simba {

using Rng = std::mt19937_64;

// Uniform on [0, 1) with 53 random bits.
inline double uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Uniform on [low, high).
inline double uniform(Rng& rng, double low, double high) {
  return low + (high - low) * uniform01(rng);
}

// Standard normal by the Box-Muller transform; one draw uses exactly two engine outputs and keeps
// no cached value, so the engine state alone is the generator state.
inline double standard_normal(Rng& rng) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  const double u1 = 1.0 - uniform01(rng);  // (0, 1], so the log is finite
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

// Fills m with independent standard normal draws, column by column.
template <typename Derived>
void fill_standard_normal(Eigen::DenseBase<Derived>& m, Rng& rng) {
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      m(i, j) = static_cast<typename Derived::Scalar>(standard_normal(rng));
}

// Fills m with independent uniform draws on [low, high).
template <typename Derived>
void fill_uniform(Eigen::DenseBase<Derived>& m, Rng& rng, double low, double high) {
  for (Index j = 0; j < m.cols(); ++j)
    for (Index i = 0; i < m.rows(); ++i)
      m(i, j) = static_cast<typename Derived::Scalar>(uniform(rng, low, high));
}

// The engine state as text (the standard's portable representation), for checkpoints.
inline std::string rng_state(const Rng& rng) {
  std::ostringstream out;
  out << rng;
  return out.str();
}

// Restores a state written by rng_state; throws std::invalid_argument on malformed text.
inline void set_rng_state(Rng& rng, const std::string& state) {
  std::istringstream in(state);
  Rng parsed;
  in >> parsed;
  if (!in) throw std::invalid_argument("set_rng_state: malformed random engine state");
  rng = parsed;
}

}  // namespace simba
