// Fourier simplicity-bias score (paper section 4.1 and appendix B, after Neural Redshift, Teney et
// al. 2024): evaluate a function of two inputs on a grid, take the 2-D DFT of the resulting image,
// bin the magnitudes by radial frequency and measure the normalised mean frequency c(f); the score
// of an architecture is the mean of 1 / c(f) over random initialisations.
#pragma once

#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <unsupported/Eigen/FFT>
#include <utility>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

// Which part of the spectrum of a real image is binned by radial frequency.
//   kNonNegativeQuadrant (Neural Redshift): frequencies (i, j) with 0 <= i <= rows/2 and
//     0 <= j <= cols/2 (integer division), i.e. rfft2's output cut to its first rows/2 + 1 rows.
//     A real image's spectrum is conjugate-symmetric, so this sees every axis-aligned and every
//     "diagonal" (i, j same sign) component once, but none of the "anti-diagonal" ones (i and j of
//     opposite sign): a plane wave cos(a x - b y) with a, b > 0 has no energy in this region.
//   kHalfPlane: every conjugate pair (i, j) / (-i, -j) counted once, with signed i in
//     (-rows/2, rows/2] and 0 <= j <= cols/2; on the self-conjugate columns j = 0 and j = cols/2
//     (cols even) only i >= 0. Radial frequency is round(sqrt(i^2 + j^2)) with |i|.
// Both bin into k = 0 .. k_max with k_max = round(sqrt((rows/2)^2 + (cols/2)^2)).
enum class SpectrumRegion { kNonNegativeQuadrant, kHalfPlane };

// Where and how a function is sampled, and how its spectrum is reduced.
struct SimplicityConfig {
  Index grid_size = 300;  // points per axis (the paper's 300 x 300 = 90,000 inputs)
  double low = -100.0;    // both axes span [low, high], endpoints included (torch.linspace)
  double high = 100.0;
  // Grid points per call of the function. Chunks whose activations stay in cache are fastest: for
  // a width-64 SimBa, 1024 points per call ran several times faster than 9000.
  Index batch_size = 1024;
  SpectrumRegion region = SpectrumRegion::kNonNegativeQuadrant;
  // A function whose non-DC magnitude sum in the region is at most flat_tolerance times the sum of
  // |DFT| over the whole spectrum (DC included), or whose spectrum is zero, counts as having no
  // non-DC energy: complexity 0 (a constant; or, in the quadrant, a sum of anti-diagonal waves).
  double flat_tolerance = 1e-9;
};

// The analysis of one function: its image, radial spectrum and complexity.
struct FunctionSpectrum {
  Matrix<double> image;   // grid_size x grid_size, image(r, c) = f(x_c, y_r) (see grid_points)
  Vector<double> radial;  // radial(k) = sum of |DFT| over the region's frequencies in bin k;
                          // radial(0) is the DC magnitude |sum of the image|, kept for inspection
  double complexity = 0;  // c(f) in [0, 1]: see spectral_complexity
};

// Mean and spread of 1 / c(f) over initialisations.
struct SimplicityEstimate {
  std::vector<double> complexities;  // c(f) of each initialisation, in order
  double score = 0;    // s(f) = mean of 1 / c(f); +infinity if some c(f) is 0 (a constant function)
  double std_dev = 0;  // sample standard deviation of 1 / c(f) (n - 1 divisor; NaN if n < 2)
  double ci95 = 0;     // half-width of the 95% Student-t confidence interval of the mean
};

namespace detail {

template <typename F, typename Arg, typename = void>
struct HasPredict : std::false_type {};
template <typename F, typename Arg>
struct HasPredict<F, Arg, std::void_t<decltype(std::declval<F&>().predict(std::declval<Arg>()))>>
    : std::true_type {};

template <typename F, typename = void>
struct Dereferenceable : std::false_type {};
template <typename F>
struct Dereferenceable<F, std::void_t<decltype(*std::declval<F&>())>> : std::true_type {};

// Calls f(x), else f.predict(x), else (*f)(x) / f->predict(x) for a pointer-like f.
template <typename Scalar, typename F>
decltype(auto) call_function(F& f, const Matrix<Scalar>& x) {
  if constexpr (std::is_invocable_v<F&, const Matrix<Scalar>&>) {
    return f(x);
  } else if constexpr (HasPredict<F, const Matrix<Scalar>&>::value) {
    return f.predict(x);
  } else if constexpr (Dereferenceable<F>::value) {
    return call_function<Scalar>(*f, x);
  } else {
    static_assert(std::is_invocable_v<F&, const Matrix<Scalar>&>,
                  "simplicity: the function must be callable as f(X) or f.predict(X) with X a "
                  "2 x B Matrix<Scalar>, or point to such an object");
  }
}

// One-sided 97.5% quantile of Student's t with `dof` degrees of freedom (dof >= 1): a table to 30,
// the Cornish-Fisher expansion beyond (error below 1e-5 there).
inline double student_t_975(Index dof) {
  static constexpr double kTable[30] = {
      12.7062, 4.30265, 3.18245, 2.77645, 2.57058, 2.44691, 2.36462, 2.30600, 2.26216, 2.22814,
      2.20099, 2.17881, 2.16037, 2.14479, 2.13145, 2.11991, 2.10982, 2.10092, 2.09302, 2.08596,
      2.07961, 2.07387, 2.06866, 2.06390, 2.05954, 2.05553, 2.05183, 2.04841, 2.04523, 2.04227};
  if (dof <= 30) return kTable[dof - 1];
  const double z = 1.959963984540054, n = static_cast<double>(dof);
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * n) + (5 * z5 + 16 * z3 + 3 * z) / (96 * n * n) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * n * n * n);
}

inline void require_config(const SimplicityConfig& config) {
  const char* where = "SimplicityConfig";
  require(config.grid_size >= 2, where, "grid_size must be at least 2");
  require(std::isfinite(config.low) && std::isfinite(config.high) && config.low < config.high,
          where, "need finite low < high");
  require(config.batch_size >= 1, where, "batch_size must be positive");
  require(config.flat_tolerance >= 0, where, "flat_tolerance must be non-negative");
}

}  // namespace detail

// The grid as a 2 x grid_size^2 matrix, one point per column, in the image's column-major order:
// column p = r + c * grid_size holds (x_c, y_r), with x_c = low + c * (high - low) / (grid_size -
// 1) and y_r likewise, so a 1 x grid_size^2 output reshapes directly into image(r, c).
template <typename Scalar = double>
Matrix<Scalar> grid_points(const SimplicityConfig& config = {}) {
  detail::require_config(config);
  const Index n = config.grid_size;
  const double step = (config.high - config.low) / static_cast<double>(n - 1);
  auto coordinate = [&](Index i) {
    return i == n - 1 ? config.high : config.low + static_cast<double>(i) * step;
  };
  Matrix<Scalar> points(2, n * n);
  for (Index c = 0; c < n; ++c)
    for (Index r = 0; r < n; ++r) {
      points(0, r + c * n) = static_cast<Scalar>(coordinate(c));
      points(1, r + c * n) = static_cast<Scalar>(coordinate(r));
    }
  return points;
}

// Evaluates f on the grid, batch_size points per call, and returns the grid_size x grid_size image
// (image(r, c) = f(x_c, y_r)). f maps a 2 x B Matrix<Scalar> to a 1 x B Eigen matrix (of any
// scalar type): a callable, an object with predict(X), or a pointer to either. Throws
// std::invalid_argument if an output has the wrong shape or a non-finite value.
template <typename Scalar = double, typename F>
Matrix<double> function_image(F&& f, const SimplicityConfig& config = {}) {
  const Matrix<Scalar> points = grid_points<Scalar>(config);
  const Index n = config.grid_size, total = n * n;
  Matrix<double> image(n, n);
  Matrix<Scalar> chunk;
  for (Index start = 0; start < total; start += config.batch_size) {
    const Index b = std::min(config.batch_size, total - start);
    chunk = points.middleCols(start, b);
    const auto& out = detail::call_function<Scalar>(f, chunk);
    require_shape("function_image", "function output", out.rows(), out.cols(), 1, b);
    for (Index p = 0; p < b; ++p) {
      const double v = static_cast<double>(out(0, p));
      require(std::isfinite(v), "function_image", "function output is not finite");
      image(start + p) = v;
    }
  }
  return image;
}

// Unnormalised 2-D DFT, X(u, v) = sum_{r, c} x(r, c) exp(-2 pi i (u r / rows + v c / cols)),
// computed as 1-D FFTs (Eigen's FFT module) along every row and then along every column.
inline Eigen::MatrixXcd dft2(const Matrix<double>& image) {
  const Index rows = image.rows(), cols = image.cols();
  require(rows > 0 && cols > 0, "dft2", "image must not be empty");
  Eigen::FFT<double> fft;
  Eigen::MatrixXcd out(rows, cols);
  std::vector<std::complex<double>> in_buf(std::max(rows, cols)), out_buf(std::max(rows, cols));
  for (Index r = 0; r < rows; ++r) {
    for (Index c = 0; c < cols; ++c) in_buf[c] = image(r, c);
    fft.fwd(out_buf.data(), in_buf.data(), cols);
    for (Index c = 0; c < cols; ++c) out(r, c) = out_buf[c];
  }
  for (Index c = 0; c < cols; ++c) {
    for (Index r = 0; r < rows; ++r) in_buf[r] = out(r, c);
    fft.fwd(out_buf.data(), in_buf.data(), rows);
    for (Index r = 0; r < rows; ++r) out(r, c) = out_buf[r];
  }
  return out;
}

// The largest radial bin for a rows x cols spectrum: round(sqrt((rows/2)^2 + (cols/2)^2)).
inline Index max_radial_frequency(Index rows, Index cols) {
  const double i = static_cast<double>(rows / 2), j = static_cast<double>(cols / 2);
  return static_cast<Index>(std::lround(std::sqrt(i * i + j * j)));
}

// Sums DFT magnitudes (a rows x cols matrix, frequency (u, v) at entry (u, v) as dft2 lays them
// out) into radial bins k = round(sqrt(i^2 + j^2)) over `region`; returns k_max + 1 bins.
inline Vector<double> radial_spectrum(
    const Matrix<double>& magnitudes,
    SpectrumRegion region = SpectrumRegion::kNonNegativeQuadrant) {
  const Index rows = magnitudes.rows(), cols = magnitudes.cols();
  require(rows > 0 && cols > 0, "radial_spectrum", "spectrum must not be empty");
  Vector<double> radial = Vector<double>::Zero(max_radial_frequency(rows, cols) + 1);
  auto add = [&](Index u, Index i, Index j) {
    const double k = std::sqrt(static_cast<double>(i * i + j * j));
    radial(static_cast<Index>(std::lround(k))) += magnitudes(u, j);
  };
  for (Index j = 0; j <= cols / 2; ++j) {
    const bool self_conjugate = j == 0 || 2 * j == cols;
    for (Index u = 0; u < rows; ++u) {
      const bool non_negative = u <= rows / 2;  // signed frequency u, else u - rows
      if (region == SpectrumRegion::kNonNegativeQuadrant || self_conjugate) {
        if (non_negative) add(u, u, j);
      } else {
        add(u, non_negative ? u : rows - u, j);
      }
    }
  }
  return radial;
}

// c(f) = (sum_{k>=1} k F(k) / sum_{k>=1} F(k)) / k_max for a radial spectrum F(0..k_max): the mean
// non-DC frequency as a fraction of the largest. The DC term (a constant offset) is ignored. A
// spectrum with no non-DC energy has complexity 0: when sum_{k>=1} F(k) <= flat_tolerance *
// reference, where `reference` is the magnitude scale of the whole spectrum (analyse_function
// passes the sum of |DFT| over all frequencies; 0 means radial.sum()), or when that scale is zero.
inline double spectral_complexity(const Vector<double>& radial, double flat_tolerance = 1e-9,
                                  double reference = 0) {
  require(radial.size() >= 2, "spectral_complexity", "need at least the bins 0 and 1");
  require(radial.allFinite() && (radial.array() >= 0).all(), "spectral_complexity",
          "magnitudes must be finite and non-negative");
  require(flat_tolerance >= 0 && std::isfinite(reference) && reference >= 0, "spectral_complexity",
          "flat_tolerance and reference must be non-negative");
  const Index k_max = radial.size() - 1;
  double weighted = 0, non_dc = 0;
  for (Index k = 1; k <= k_max; ++k) {
    weighted += static_cast<double>(k) * radial(k);
    non_dc += radial(k);
  }
  const double scale = reference > 0 ? reference : radial.sum();
  if (scale == 0 || non_dc <= flat_tolerance * scale) return 0.0;
  return weighted / non_dc / static_cast<double>(k_max);
}

// Image, radial spectrum and complexity of one function (see function_image for what f may be).
template <typename Scalar = double, typename F>
FunctionSpectrum analyse_function(F&& f, const SimplicityConfig& config = {}) {
  FunctionSpectrum result;
  result.image = function_image<Scalar>(std::forward<F>(f), config);
  const Matrix<double> magnitudes = dft2(result.image).cwiseAbs();
  result.radial = radial_spectrum(magnitudes, config.region);
  result.complexity = spectral_complexity(result.radial, config.flat_tolerance, magnitudes.sum());
  return result;
}

// Score, spread and confidence interval of 1 / c over a list of complexities (at least one).
inline SimplicityEstimate summarise_simplicity(std::vector<double> complexities) {
  require(!complexities.empty(), "summarise_simplicity", "need at least one complexity");
  SimplicityEstimate e;
  e.complexities = std::move(complexities);
  const Index n = static_cast<Index>(e.complexities.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  for (double c : e.complexities) {
    require(std::isfinite(c) && c >= 0, "summarise_simplicity", "complexities must be >= 0");
    if (c == 0) {
      e.score = std::numeric_limits<double>::infinity();
      e.std_dev = e.ci95 = nan;
      return e;
    }
    sum += 1.0 / c;
  }
  e.score = sum / static_cast<double>(n);
  if (n < 2) {
    e.std_dev = e.ci95 = nan;
    return e;
  }
  double squares = 0;
  for (double c : e.complexities) squares += (1.0 / c - e.score) * (1.0 / c - e.score);
  e.std_dev = std::sqrt(squares / static_cast<double>(n - 1));
  e.ci95 = detail::student_t_975(n - 1) * e.std_dev / std::sqrt(static_cast<double>(n));
  return e;
}

// Takes no action; the default observer of estimate_simplicity.
struct IgnoreSpectrum {
  void operator()(Index /*init*/, const FunctionSpectrum& /*spectrum*/) const {}
};

// s(f) over `inits` random initialisations. `factory` makes the i-th function either from an Rng
// (factory(rng), one engine seeded with `seed` and shared by all calls in order) or from an integer
// seed (factory(seed + i)); it returns anything function_image accepts (a callable, an object with
// predict(), or a pointer to one). A factory may also re-initialise a network it keeps and return
// a pointer to it or a lambda around it. observer(i, spectrum) sees each analysis (e.g. to keep an
// image).
template <typename Scalar = double, typename Factory, typename Observer = IgnoreSpectrum>
SimplicityEstimate estimate_simplicity(Factory&& factory, Index inits, std::uint64_t seed,
                                       const SimplicityConfig& config = {},
                                       Observer&& observer = {}) {
  require(inits >= 1, "estimate_simplicity", "need at least one initialisation");
  detail::require_config(config);
  Rng rng(seed);
  std::vector<double> complexities;
  complexities.reserve(static_cast<std::size_t>(inits));
  for (Index i = 0; i < inits; ++i) {
    auto make = [&]() -> decltype(auto) {
      if constexpr (std::is_invocable_v<Factory&, Rng&>)
        return factory(rng);
      else
        return factory(seed + static_cast<std::uint64_t>(i));
    };
    auto&& f = make();
    const FunctionSpectrum spectrum = analyse_function<Scalar>(f, config);
    observer(i, spectrum);
    complexities.push_back(spectrum.complexity);
  }
  return summarise_simplicity(std::move(complexities));
}

}  // namespace simba
