// SimbaV2's feature normalisation n(x) = x / max(||x||_2, eps) per sample
// (docs/conventions.md#simbav2).
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

// The reference's floor on the norm: a zero column stays zero instead of becoming NaN.
inline constexpr double kHyperNormEps = 1e-8;

namespace detail {

// y.col(j) = x.col(j) * inv_norm(j), inv_norm(j) = 1 / max(||x.col(j)||, eps); y sized by the
// caller, and may be x itself. When `unclamped` is given, it receives 1 where the norm exceeded
// eps (the column was put on the sphere) and 0 where the floor applied (a plain scaling).
template <typename Scalar, typename In, typename Out>
void hyper_normalize_columns(const In& x, Out& y, Vector<Scalar>* inv_norm,
                             Vector<Scalar>* unclamped) {
  const Scalar eps = Scalar(kHyperNormEps);
  for (Index j = 0; j < x.cols(); ++j) {
    const Scalar norm = x.col(j).norm();
    const bool clamped = !(norm > eps);
    const Scalar r = Scalar(1) / (clamped ? eps : norm);
    y.col(j) = x.col(j) * r;
    if (inv_norm) (*inv_norm)(j) = r;
    if (unclamped) (*unclamped)(j) = clamped ? Scalar(0) : Scalar(1);
  }
}

// The backward of hyper_normalize_columns, from its output y and the kept factors: per column,
//   dx = r (dy - c y (y . dy)),  r = 1 / max(||x||, eps), c = 1 unless the floor applied
// (the Jacobian of x / ||x|| is (I - y y^T) / ||x||; under the floor n is linear, x / eps).
// dx is sized by the caller, and may be dy itself.
template <typename Scalar, typename Y, typename DY, typename DX>
void hyper_normalize_backward(const Y& y, const Vector<Scalar>& inv_norm,
                              const Vector<Scalar>& unclamped, const DY& dy, DX& dx) {
  for (Index j = 0; j < y.cols(); ++j) {
    const Scalar projection = unclamped(j) * y.col(j).dot(dy.col(j));
    dx.col(j) = inv_norm(j) * (dy.col(j) - projection * y.col(j));
  }
}

}  // namespace detail

// n(x) = x / max(||x||_2, 1e-8) for every column (sample) over its `dim` features: the output
// columns lie on the unit sphere (a column of norm at most 1e-8 is only scaled by 1e8).
//   No parameters; meets the layer shape (layers/layer.hpp). forward(X: dim x B) -> Y: dim x B,
//   keeping Y and 1 / max(||x||, eps) per column; backward(dY: dim x B) -> dX: dim x B (both modes
//   alike: nothing to add). Holds no view of a store.
template <typename Scalar>
class HyperNormalize {
 public:
  using scalar_type = Scalar;

  HyperNormalize(std::string name, Index dim)
      : dim_(dim), name_(std::move(name)), label_("HyperNormalize '" + name_ + "'") {
    require(dim > 0, label_, "dimension must be positive");
  }
  // The layer shape's constructor; declares nothing.
  HyperNormalize(ParameterStore<Scalar>& /*store*/, std::string name, Index dim)
      : HyperNormalize(std::move(name), dim) {}

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  const std::string& name() const { return name_; }

  // No parameters: draws nothing.
  void reset_parameters(Rng& /*rng*/) {}

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    output_.resize(dim_, x.cols());
    inv_norm_.resize(x.cols());
    unclamped_.resize(x.cols());
    detail::hyper_normalize_columns<Scalar>(x, output_, &inv_norm_, &unclamped_);
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, dim_, kAnyDim);
    Matrix<Scalar> y(dim_, x.cols());
    detail::hyper_normalize_columns<Scalar>(x, y, nullptr, nullptr);
    return y;
  }

  // predict's result in a buffer owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layers/layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    inference_.resize(dim_, x.cols());
    detail::hyper_normalize_columns<Scalar>(x, inference_, nullptr, nullptr);
    return inference_;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode /*mode*/ = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, dim_, output_.cols());
    input_grad_.resize(dim_, dy.cols());
    detail::hyper_normalize_backward<Scalar>(output_, inv_norm_, unclamped_, dy, input_grad_);
    return input_grad_;
  }

 private:
  Index dim_;
  std::string name_;
  std::string label_;  // built once: forward/backward must not allocate
  Matrix<Scalar> output_, input_grad_, inference_;
  Vector<Scalar> inv_norm_, unclamped_;
};

static_assert(is_layer_v<HyperNormalize<float>> && is_layer_v<HyperNormalize<double>>);

}  // namespace simba
