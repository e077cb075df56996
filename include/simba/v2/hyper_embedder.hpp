// SimbaV2's input embedding: shift, normalise, HyperDense, Scaler, normalise
// (docs/conventions.md#simbav2-encoder).
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/gemm.hpp"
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
                std::sqrt(2.0 / static_cast<double>(hidden))) {}

  Index input_dim() const { return input_dim_; }
  Index output_dim() const { return dense_.output_dim(); }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) {
    dense_.reset_parameters(rng);
    scaler_.reset_parameters(rng);
  }
  void project() { dense_.project(); }

  // The sub-layers, whose parameters are `<name>.dense.weight` and `<name>.scaler.value`.
  HyperDense<Scalar>& dense() { return dense_; }
  const HyperDense<Scalar>& dense() const { return dense_; }
  Scaler<Scalar>& scaler() { return scaler_; }
  const Scaler<Scalar>& scaler() const { return scaler_; }

  // Fused (evaluate()): the product goes straight to gemm; the input's normalisation is done in
  // place, and the scaler and the output's normalisation are one pass per column. The sublayers'
  // expressions in their order, so the values are those of running them one by one.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, input_dim_, kAnyDim);
    evaluate(x, shifted_, dense_out_, output_, &r_in_, &c_in_, &r_out_, &c_out_);
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, input_dim_, kAnyDim);
    Matrix<Scalar> shifted, dense_out, z;
    evaluate(x, shifted, dense_out, z, nullptr, nullptr, nullptr, nullptr);
    return z;
  }

  // predict's result in buffers owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layers/layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, input_dim_, kAnyDim);
    evaluate(x, inference_shifted_, inference_dense_, inference_, nullptr, nullptr, nullptr,
             nullptr);
    return inference_;
  }

  // The shift feature is a constant: its row of the gradient is dropped. Fused as the forward.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dz,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dz, output_dim(), shifted_.cols());
    const Index batch = dz.cols();
    const bool params = mode == GradMode::kParamsAndInput;
    d_dense_.resize(output_dim(), batch);
    {
      const auto gain = scaler_.value().col(0);
      const Scalar factor = scaler_.factor();
      auto d_gain = scaler_.value_grad().col(0);
      for (Index j = 0; j < batch; ++j) {
        auto d = d_dense_.col(j);
        const Scalar projection = c_out_(j) * output_.col(j).dot(dz.col(j));
        d = r_out_(j) * (dz.col(j) - projection * output_.col(j));
        if (params) d_gain += factor * d.cwiseProduct(dense_out_.col(j));
        d = factor * d.cwiseProduct(gain);
      }
    }
    if (params)
      gemm::multiply_add_transposed_rhs(gemm::view(d_dense_), gemm::view(shifted_),
                                        gemm::mutable_view(dense_.weight_grad()));
    d_shifted_.resize(input_dim_ + 1, batch);
    gemm::multiply_transposed_lhs(gemm::view(dense_.weight()), gemm::view(d_dense_),
                                  gemm::mutable_view(d_shifted_));
    detail::hyper_normalize_backward<Scalar>(shifted_, r_in_, c_in_, d_shifted_, d_shifted_);
    input_grad_ = d_shifted_.topRows(input_dim_);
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

  // The layer's maths, shared by forward, predict and infer: the shifted input normalised in place
  // into `shifted`, the dense layer's output into `dense_out`, z into `z` (all sized here); the
  // norms' factors (1 / max(norm, eps) and 1 where the floor did not apply, per column) into
  // r_in, c_in (the input's) and r_out, c_out (the output's) when given.
  void evaluate(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& shifted, Matrix<Scalar>& dense_out,
                Matrix<Scalar>& z, Vector<Scalar>* r_in, Vector<Scalar>* c_in,
                Vector<Scalar>* r_out, Vector<Scalar>* c_out) const {
    const Index batch = x.cols();
    shift(x, shifted);
    if (r_in) r_in->resize(batch);
    if (c_in) c_in->resize(batch);
    detail::hyper_normalize_columns<Scalar>(shifted, shifted, r_in, c_in);
    dense_out.resize(output_dim(), batch);
    gemm::multiply(gemm::view(dense_.weight()), gemm::view(shifted), gemm::mutable_view(dense_out));
    z.resize(output_dim(), batch);
    if (r_out) r_out->resize(batch);
    if (c_out) c_out->resize(batch);
    const auto gain = scaler_.value().col(0);
    const Scalar factor = scaler_.factor();
    const Scalar eps = Scalar(kHyperNormEps);
    for (Index j = 0; j < batch; ++j) {
      auto y = z.col(j);
      y = factor * dense_out.col(j).cwiseProduct(gain);
      const Scalar norm = y.norm();
      const bool clamped = !(norm > eps);
      const Scalar r = Scalar(1) / (clamped ? eps : norm);
      y *= r;
      if (r_out) (*r_out)(j) = r;
      if (c_out) (*c_out)(j) = clamped ? Scalar(0) : Scalar(1);
    }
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
  // Training caches: the normalised shifted input (in place), the dense output, the output and
  // the norms' factors.
  Matrix<Scalar> shifted_, dense_out_, output_, d_dense_, d_shifted_, input_grad_;
  Vector<Scalar> r_in_, c_in_, r_out_, c_out_;
  // infer()'s buffers: the same quantities as forward's first three, kept apart.
  Matrix<Scalar> inference_shifted_, inference_dense_, inference_;
};

static_assert(is_layer_v<HyperEmbedder<float>> && is_layer_v<HyperEmbedder<double>>);

}  // namespace simba
