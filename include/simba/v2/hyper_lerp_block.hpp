// SimbaV2's residual block: an MLP on the sphere, mixed into the stream by a learnt LERP
// (REFERENCE_V2.md).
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

// The constant added after the block's ReLU, which keeps u from being the zero vector.
inline constexpr double kHyperReluOffset = 1e-8;

// For z (dim x B, columns on the unit sphere) and the encoder's number of blocks L:
//   u = ReLU(Scaler_{e dim}(HyperDense(dim, e dim) z)) + 1e-8,  e = expansion,
//   v = n(HyperDense(e dim, dim) u),
//   y = n(z + a .* (v - z)),  a = Scaler_dim(init 1 / (L + 1), scale 1 / sqrt(dim)),
// the first scaler with init = scale = sqrt(2 / dim) / sqrt(e).
//   Parameters: `<name>.fc1.weight` (e dim x dim), `<name>.scaler.value` (e dim),
//   `<name>.fc2.weight` (dim x e dim), `<name>.alpha.value` (dim).
//   forward(Z: dim x B) -> Y: dim x B; backward(dY: dim x B) -> dZ: dim x B, adding parameter
//   gradients unless kInputOnly. project() re-normalises fc1's and fc2's rows.
// Meets the layer shape (layers/layer.hpp). expansion * dim must be at most kMaxParameters.
template <typename Scalar>
class HyperLerpBlock {
 public:
  using scalar_type = Scalar;

  HyperLerpBlock(ParameterStore<Scalar>& store, std::string name, Index dim, Index num_blocks,
                 Index expansion = 4)
      : name_(std::move(name)),
        label_("HyperLerpBlock '" + name_ + "'"),
        dim_(checked_dim(label_, dim, num_blocks, expansion)),
        hidden_(checked_size_product(dim, expansion, label_, "hidden width dim * expansion")),
        fc1_(store, name_ + ".fc1", dim_, hidden_),
        scaler_(
            store, name_ + ".scaler", hidden_,
            std::sqrt(2.0 / static_cast<double>(dim_)) / std::sqrt(static_cast<double>(expansion)),
            std::sqrt(2.0 / static_cast<double>(dim_)) / std::sqrt(static_cast<double>(expansion))),
        fc2_(store, name_ + ".fc2", hidden_, dim_),
        alpha_(store, name_ + ".alpha", dim_, 1.0 / (static_cast<double>(num_blocks) + 1.0),
               1.0 / std::sqrt(static_cast<double>(dim_))),
        branch_norm_(name_ + ".branch_norm", dim_),
        output_norm_(name_ + ".output_norm", dim_) {}

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  Index hidden_dim() const { return hidden_; }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) {
    fc1_.reset_parameters(rng);
    scaler_.reset_parameters(rng);
    fc2_.reset_parameters(rng);
    alpha_.reset_parameters(rng);
  }
  void project() {
    fc1_.project();
    fc2_.project();
  }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, dim_, kAnyDim);
    const Matrix<Scalar>& s = scaler_.forward(fc1_.forward(z));
    relu_offset(s, u_);
    const Matrix<Scalar>& v = branch_norm_.forward(fc2_.forward(u_));
    diff_ = v - z;
    mixed_ = z + alpha_.forward(diff_);
    return output_norm_.forward(mixed_);
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, dim_, kAnyDim);
    Matrix<Scalar> u;
    relu_offset(scaler_.predict(fc1_.predict(z)), u);
    const Matrix<Scalar> diff = branch_norm_.predict(fc2_.predict(u)) - z;
    return output_norm_.predict(z + alpha_.predict(diff));
  }

  // With dw the gradient at w = z + a .* (v - z): dz = dw - d(v - z) + (the branch's dz), where
  // d(v - z) = a .* dw goes back through n, fc2, the ReLU mask, the scaler and fc1. The mask is
  // u > 1e-8, which is s > 0 except where s + 1e-8 rounds to 1e-8 (s below 1e-8 * epsilon).
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, dim_, mixed_.cols());
    const Matrix<Scalar>& dw = output_norm_.backward(dy, mode);
    const Matrix<Scalar>& d_diff = alpha_.backward(dw, mode);
    input_grad_ = dw - d_diff;
    const Matrix<Scalar>& du = fc2_.backward(branch_norm_.backward(d_diff, mode), mode);
    d_scaled_ = (u_.array() > Scalar(kHyperReluOffset)).select(du, Scalar(0));
    input_grad_ += fc1_.backward(scaler_.backward(d_scaled_, mode), mode);
    return input_grad_;
  }

 private:
  static Index checked_dim(const std::string& label, Index dim, Index num_blocks, Index expansion) {
    require(dim > 0, label, "dimension must be positive");
    require(num_blocks >= 1, label, "the encoder's number of blocks must be at least 1");
    require(expansion > 0, label, "expansion must be positive");
    return dim;
  }

  // u = max(s, 0) + 1e-8.
  static void relu_offset(const Matrix<Scalar>& s, Matrix<Scalar>& u) {
    u = (s.array().max(Scalar(0)) + Scalar(kHyperReluOffset)).matrix();
  }

  std::string name_;
  std::string label_;
  Index dim_;
  Index hidden_;
  HyperDense<Scalar> fc1_;
  Scaler<Scalar> scaler_;
  HyperDense<Scalar> fc2_;
  Scaler<Scalar> alpha_;
  HyperNormalize<Scalar> branch_norm_, output_norm_;
  Matrix<Scalar> u_, diff_, mixed_, d_scaled_, input_grad_;
};

static_assert(is_layer_v<HyperLerpBlock<float>> && is_layer_v<HyperLerpBlock<double>>);

}  // namespace simba
