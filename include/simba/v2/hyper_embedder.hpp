// SimbaV2's input embedding: shift, normalise, HyperDense, Scaler, normalise (REFERENCE_V2.md).
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/v2/hyper_dense.hpp"
#include "simba/v2/hyper_normalize.hpp"
#include "simba/v2/scaler.hpp"

namespace simba {

// The reference's constant feature appended to the input before its normalisation.
inline constexpr double kHyperEmbedShift = 3.0;

// x (input_dim x B, usually RSNorm-normalised) -> z (hidden x B) on the unit sphere:
//   x' = n([x ; shift]),  z = n(Scaler_hidden(HyperDense(input_dim + 1, hidden) x')),
// n the per-column normalisation (v2/hyper_normalize.hpp), the scaler's init = scale =
// sqrt(2 / hidden).
//   Parameters: `<name>.dense.weight` (hidden x (input_dim + 1)), `<name>.scaler.value`.
//   forward(X: input_dim x B) -> Z: hidden x B; backward(dZ: hidden x B) -> dX: input_dim x B,
//   adding parameter gradients unless kInputOnly. project() re-normalises the dense layer's rows.
// Meets the layer shape (layers/layer.hpp).
template <typename Scalar>
class HyperEmbedder {
 public:
  using scalar_type = Scalar;

  HyperEmbedder(ParameterStore<Scalar>& store, std::string name, Index input_dim, Index hidden,
                double shift = kHyperEmbedShift)
      : name_(std::move(name)),
        label_("HyperEmbedder '" + name_ + "'"),
        input_dim_(checked_input_dim(label_, input_dim, hidden, shift)),
        shift_(static_cast<Scalar>(shift)),
        dense_(store, name_ + ".dense", input_dim + 1, hidden),
        scaler_(store, name_ + ".scaler", hidden, std::sqrt(2.0 / static_cast<double>(hidden)),
                std::sqrt(2.0 / static_cast<double>(hidden))),
        input_norm_(name_ + ".input_norm", input_dim + 1),
        output_norm_(name_ + ".output_norm", hidden) {}

  Index input_dim() const { return input_dim_; }
  Index output_dim() const { return dense_.output_dim(); }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) {
    dense_.reset_parameters(rng);
    scaler_.reset_parameters(rng);
  }
  void project() { dense_.project(); }

  HyperDense<Scalar>& dense() { return dense_; }
  Scaler<Scalar>& scaler() { return scaler_; }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, input_dim_, kAnyDim);
    shift(x, shifted_);
    return output_norm_.forward(scaler_.forward(dense_.forward(input_norm_.forward(shifted_))));
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, input_dim_, kAnyDim);
    Matrix<Scalar> shifted;
    shift(x, shifted);
    return output_norm_.predict(scaler_.predict(dense_.predict(input_norm_.predict(shifted))));
  }

  // The shift feature is a constant: its row of the gradient is dropped.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dz,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dz, output_dim(), shifted_.cols());
    const Matrix<Scalar>& d_shifted = input_norm_.backward(
        dense_.backward(scaler_.backward(output_norm_.backward(dz, mode), mode), mode), mode);
    input_grad_ = d_shifted.topRows(input_dim_);
    return input_grad_;
  }

 private:
  static Index checked_input_dim(const std::string& label, Index input_dim, Index hidden,
                                 double shift) {
    require(input_dim > 0 && input_dim < kMaxParameters, label,
            "input dimension must be in [1, " + std::to_string(kMaxParameters - 1) + "]");
    require(hidden > 0, label, "hidden width must be positive");
    require(std::isfinite(shift), label, "shift must be finite");
    return input_dim;
  }

  void shift(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& shifted) const {
    shifted.resize(input_dim_ + 1, x.cols());
    shifted.topRows(input_dim_) = x;
    shifted.row(input_dim_).setConstant(shift_);
  }

  std::string name_;
  std::string label_;
  Index input_dim_;
  Scalar shift_;
  HyperDense<Scalar> dense_;
  Scaler<Scalar> scaler_;
  HyperNormalize<Scalar> input_norm_, output_norm_;
  Matrix<Scalar> shifted_, input_grad_;
};

static_assert(is_layer_v<HyperEmbedder<float>> && is_layer_v<HyperEmbedder<double>>);

}  // namespace simba
