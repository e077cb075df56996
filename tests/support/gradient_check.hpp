// The one finite-difference gradient checker every layer test uses (DESIGN.md, "Habits").
//
// For a function f of an input X and of the parameters p in a ParameterStore<double>, and a fixed
// random upstream gradient dY, the scalar loss L = sum(dY .* f(X)) has dL/dX = backward(dY) and
// dL/dp = the gradients backward adds into the store. Both are compared with central differences
// of L, element by element; the report gives the worst relative error
//   |analytic - numeric| / max(|analytic|, |numeric|, kErrorFloor)
// (the floor keeps gradients that are zero up to rounding from dominating). Before backward runs
// the store's gradients are filled with random values, so a backward that overwrites instead of
// adding fails, and in kInputOnly mode the check also asserts those values are left bit for bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba::testing {

inline constexpr double kErrorFloor = 1e-3;

struct GradientCheckReport {
  double input_error = 0.0;      // worst relative error over dX
  double param_error = 0.0;      // worst relative error over every parameter gradient
  std::string worst_param;       // where param_error occurs, e.g. "block0.fc1.weight(3,1)"
  Index input_checked = 0;       // number of dX entries compared
  Index params_checked = 0;      // number of parameter gradients compared
  bool params_untouched = true;  // kInputOnly: the store's gradients were not modified

  double max_error() const { return std::max(input_error, param_error); }
  std::string describe() const {
    std::ostringstream out;
    out << "dX error " << input_error << " over " << input_checked << " entries; parameter error "
        << param_error << " over " << params_checked << " entries"
        << (worst_param.empty() ? "" : " (worst at " + worst_param + ")")
        << (params_untouched ? "" : "; parameter gradients were modified");
    return out.str();
  }
};

inline double relative_error(double analytic, double numeric) {
  return std::abs(analytic - numeric) /
         std::max({std::abs(analytic), std::abs(numeric), kErrorFloor});
}

inline Eigen::MatrixXd random_matrix(Index rows, Index cols, Rng& rng) {
  Eigen::MatrixXd m(rows, cols);
  fill_standard_normal(m, rng);
  return m;
}

namespace detail {

inline std::string element_name(const ParameterStore<double>& store, Index flat) {
  for (const auto& g : store.groups())
    if (flat >= g.offset && flat < g.offset + g.size()) {
      const Index k = flat - g.offset;
      return g.name + "(" + std::to_string(k % g.rows) + "," + std::to_string(k / g.rows) + ")";
    }
  return "?";
}

}  // namespace detail

// forward(x) -> Eigen::MatrixXd, the output for input x with the store's current parameters.
// backward(dy) -> Eigen::MatrixXd, dX; called once right after forward(x); adds the parameter
// gradients into `store` (or, for kInputOnly, must leave them alone). `store` may be null for a
// layer without parameters. `step` is the central-difference step.
template <typename Forward, typename Backward>
GradientCheckReport check_gradients(Forward&& forward, Backward&& backward,
                                    const Eigen::MatrixXd& x, const Eigen::MatrixXd& dy,
                                    ParameterStore<double>* store,
                                    GradMode mode = GradMode::kParamsAndInput, double step = 1e-5) {
  GradientCheckReport report;
  Eigen::VectorXd prior_grads;
  if (store != nullptr) {
    Rng rng(0x5eed);
    prior_grads.resize(store->size());
    fill_standard_normal(prior_grads, rng);
    store->grads() = prior_grads;
  }

  const Eigen::MatrixXd y = forward(x);
  if (y.rows() != dy.rows() || y.cols() != dy.cols())
    throw std::logic_error("check_gradients: upstream gradient shape differs from the output's");
  const Eigen::MatrixXd dx = backward(dy);
  if (dx.rows() != x.rows() || dx.cols() != x.cols())
    throw std::logic_error("check_gradients: backward returned a gradient of the wrong shape");
  Eigen::VectorXd param_grads;
  if (store != nullptr) param_grads = store->grads() - prior_grads;

  const auto loss = [&](const Eigen::MatrixXd& input) {
    return (dy.array() * forward(input).array()).sum();
  };
  Eigen::MatrixXd shifted = x;
  for (Index k = 0; k < x.size(); ++k) {
    const double original = shifted(k);
    shifted(k) = original + step;
    const double up = loss(shifted);
    shifted(k) = original - step;
    const double down = loss(shifted);
    shifted(k) = original;
    report.input_error =
        std::max(report.input_error, relative_error(dx(k), (up - down) / (2.0 * step)));
    ++report.input_checked;
  }

  if (store == nullptr) return report;
  if (mode == GradMode::kInputOnly) {
    report.params_untouched = (store->grads().array() == prior_grads.array()).all();
    return report;
  }
  Eigen::VectorXd& values = store->values();
  for (Index k = 0; k < values.size(); ++k) {
    const double original = values(k);
    values(k) = original + step;
    const double up = loss(x);
    values(k) = original - step;
    const double down = loss(x);
    values(k) = original;
    const double error = relative_error(param_grads(k), (up - down) / (2.0 * step));
    if (report.params_checked == 0 || error > report.param_error) {
      report.param_error = error;
      report.worst_param = detail::element_name(*store, k);
    }
    ++report.params_checked;
  }
  return report;
}

// The usual case: a layer with forward(X) and backward(dY, mode). Draws the upstream gradient at
// random (standard normal) for the output shape and checks at input x.
template <typename Layer>
GradientCheckReport check_layer_gradients(Layer& layer, ParameterStore<double>* store,
                                          const Eigen::MatrixXd& x, Rng& rng,
                                          GradMode mode = GradMode::kParamsAndInput) {
  const Eigen::MatrixXd y = layer.forward(x);
  const Eigen::MatrixXd dy = random_matrix(y.rows(), y.cols(), rng);
  return check_gradients(
      [&](const Eigen::MatrixXd& in) -> Eigen::MatrixXd { return layer.forward(in); },
      [&](const Eigen::MatrixXd& g) -> Eigen::MatrixXd { return layer.backward(g, mode); }, x, dy,
      store, mode);
}

// Gradients accumulate: two forward/backward passes on the same data must leave exactly twice the
// gradients of one (up to rounding). Returns the worst |g2 - 2 g1| / max(|g1|, 1).
template <typename Layer>
double accumulation_error(Layer& layer, ParameterStore<double>& store, const Eigen::MatrixXd& x,
                          Rng& rng) {
  const Eigen::MatrixXd y = layer.forward(x);
  const Eigen::MatrixXd dy = random_matrix(y.rows(), y.cols(), rng);
  store.zero_grad();
  layer.backward(dy);
  const Eigen::VectorXd once = store.grads();
  layer.forward(x);
  layer.backward(dy);
  if (once.cwiseAbs().maxCoeff() == 0.0) return 1.0;  // nothing accumulated: a defect
  return ((store.grads() - 2.0 * once).array().abs() / once.array().abs().max(1.0)).maxCoeff();
}

}  // namespace simba::testing
