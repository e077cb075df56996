// Argument checks for the public boundary. They run in every build type (Eigen's asserts are not an
// error-reporting strategy) and throw std::invalid_argument naming the layer, the argument and the
// expected and actual shapes.
#pragma once

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "simba/core/types.hpp"

namespace simba {

// A dimension that any value satisfies (usually the batch).
inline constexpr Index kAnyDim = -1;

namespace detail {

inline std::string dim_string(Index d) {
  return d == kAnyDim ? std::string("B") : std::to_string(d);
}

}  // namespace detail

// A value for an error message, as printf's %g writes it: 6 significant digits, "nan", "inf",
// "-inf" (std::to_string would write 1e200 as 201 digits and 1e-9 as 0.000000). A NaN is "nan"
// whatever its sign bit (x86 arithmetic makes negative ones, which %g writes "-nan").
inline std::string number_string(double v) {
  if (std::isnan(v)) return "nan";
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// Throws std::invalid_argument unless rows x cols matches expected_rows x expected_cols
// (kAnyDim matches anything). `where` names the layer, e.g. "Linear 'block0.fc1'".
inline void require_shape(const std::string& where, const char* what, Index rows, Index cols,
                          Index expected_rows, Index expected_cols) {
  const bool rows_ok = expected_rows == kAnyDim || rows == expected_rows;
  const bool cols_ok = expected_cols == kAnyDim || cols == expected_cols;
  if (rows_ok && cols_ok) return;
  throw std::invalid_argument(
      where + ": " + what + " has shape " + std::to_string(rows) + "x" + std::to_string(cols) +
      ", expected " + detail::dim_string(expected_rows) + "x" + detail::dim_string(expected_cols));
}

template <typename Derived>
void require_shape(const std::string& where, const char* what, const Eigen::EigenBase<Derived>& m,
                   Index expected_rows, Index expected_cols) {
  require_shape(where, what, m.rows(), m.cols(), expected_rows, expected_cols);
}

// The same for a `where` given as a C string (a literal): the std::string is built only when the
// check fails, so a passing check allocates nothing (a literal longer than the small-string buffer
// would otherwise be copied to the heap at every call, e.g. "SimbaV2Sac::update").
inline void require_shape(const char* where, const char* what, Index rows, Index cols,
                          Index expected_rows, Index expected_cols) {
  const bool rows_ok = expected_rows == kAnyDim || rows == expected_rows;
  const bool cols_ok = expected_cols == kAnyDim || cols == expected_cols;
  if (rows_ok && cols_ok) return;
  require_shape(std::string(where), what, rows, cols, expected_rows, expected_cols);
}

template <typename Derived>
void require_shape(const char* where, const char* what, const Eigen::EigenBase<Derived>& m,
                   Index expected_rows, Index expected_cols) {
  require_shape(where, what, m.rows(), m.cols(), expected_rows, expected_cols);
}

// Throws std::invalid_argument with `where: message` unless `condition` holds.
inline void require(bool condition, const std::string& where, const std::string& message) {
  if (!condition) throw std::invalid_argument(where + ": " + message);
}

// The same for string literals: the strings are built only when the check fails, so a passing check
// allocates nothing (the std::string overload above constructs its arguments at every call).
inline void require(bool condition, const char* where, const char* message) {
  if (!condition) throw std::invalid_argument(std::string(where) + ": " + message);
}

}  // namespace simba
