// SimbaV2's residual block: an MLP on the sphere, mixed into the stream by a learnt LERP
// (docs/conventions.md#simbav2-encoder).
#pragma once

#include <cmath>
#include <initializer_list>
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
               1.0 / std::sqrt(static_cast<double>(dim_))) {}

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  Index hidden_dim() const { return hidden_; }
  const std::string& name() const { return name_; }

  // The sub-layers, whose parameters are `<name>.fc1.weight`, `<name>.scaler.value`,
  // `<name>.fc2.weight` and `<name>.alpha.value` (the LERP's rate a).
  HyperDense<Scalar>& fc1() { return fc1_; }
  const HyperDense<Scalar>& fc1() const { return fc1_; }
  Scaler<Scalar>& scaler() { return scaler_; }
  const Scaler<Scalar>& scaler() const { return scaler_; }
  HyperDense<Scalar>& fc2() { return fc2_; }
  const HyperDense<Scalar>& fc2() const { return fc2_; }
  Scaler<Scalar>& alpha() { return alpha_; }
  const Scaler<Scalar>& alpha() const { return alpha_; }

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

  // Fused (evaluate()): the two products go straight to gemm, and every elementwise step between
  // them is one pass (scaler, ReLU and offset over fc1's output; n, the LERP and n again per
  // column, while the column is in cache). The sublayers' expressions in their order, so the
  // values are identical to running the sublayers one by one.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, dim_, kAnyDim);
    z_ = z;
    evaluate(z_, h1_, u_, v_, output_, &r_branch_, &c_branch_, &r_out_, &c_out_);
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, dim_, kAnyDim);
    Matrix<Scalar> h1, u, v, y;
    evaluate(z, h1, u, v, y, nullptr, nullptr, nullptr, nullptr);
    return y;
  }

  // predict's result in buffers owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layers/layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, dim_, kAnyDim);
    evaluate(z, inference_h1_, inference_u_, inference_v_, inference_, nullptr, nullptr, nullptr,
             nullptr);
    return inference_;
  }

  // With dw the gradient at w = z + a .* (v - z): dz = dw - d(v - z) + (the branch's dz), where
  // d(v - z) = a .* dw goes back through n, fc2, the ReLU mask, the scaler and fc1. The mask is
  // u > 1e-8, which is s > 0 except where s + 1e-8 rounds to 1e-8 (s below 1e-8 * epsilon).
  // Fused as the forward: per column the two normalisations' and the LERP's backward (and the
  // alpha gradient) in one pass; over fc2's input gradient the mask and the scaler's backward (and
  // its gradient) in one pass, in place. The sublayers' expressions in their order.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, dim_, output_.cols());
    const Index batch = dy.cols();
    const bool params = mode == GradMode::kParamsAndInput;
    input_grad_.resize(dim_, batch);
    d_branch_.resize(dim_, batch);
    {
      const auto gain = alpha_.value().col(0);
      const Scalar factor = alpha_.factor();
      auto d_gain = alpha_.value_grad().col(0);
      for (Index j = 0; j < batch; ++j) {
        // dw = n's backward at the output; kept in input_grad_ until dz is formed.
        auto dw = input_grad_.col(j);
        normalize_backward_column(output_.col(j), r_out_(j), c_out_(j), dy.col(j), dw);
        if (params) d_gain += factor * dw.cwiseProduct(v_.col(j) - z_.col(j));
        // d(v - z) = factor * (dw .* a), kept in d_branch_, then through n(fc2 u) in place.
        auto dd = d_branch_.col(j);
        dd = factor * dw.cwiseProduct(gain);
        dw -= dd;
        normalize_backward_column(v_.col(j), r_branch_(j), c_branch_(j), dd, dd);
      }
    }
    if (params)
      gemm::multiply_add_transposed_rhs(gemm::view(d_branch_), gemm::view(u_),
                                        gemm::mutable_view(fc2_.weight_grad()));
    du_.resize(hidden_, batch);
    gemm::multiply_transposed_lhs(gemm::view(fc2_.weight()), gemm::view(d_branch_),
                                  gemm::mutable_view(du_));
    {
      const auto gain = scaler_.value().col(0);
      const Scalar factor = scaler_.factor();
      auto d_gain = scaler_.value_grad().col(0);
      for (Index j = 0; j < batch; ++j) {
        auto d = du_.col(j);
        d = (u_.col(j).array() > Scalar(kHyperReluOffset)).select(d, Scalar(0));
        if (params) d_gain += factor * d.cwiseProduct(h1_.col(j));
        d = factor * d.cwiseProduct(gain);
      }
    }
    if (params)
      gemm::multiply_add_transposed_rhs(gemm::view(du_), gemm::view(z_),
                                        gemm::mutable_view(fc1_.weight_grad()));
    dz_branch_.resize(dim_, batch);
    gemm::multiply_transposed_lhs(gemm::view(fc1_.weight()), gemm::view(du_),
                                  gemm::mutable_view(dz_branch_));
    input_grad_ += dz_branch_;
    return input_grad_;
  }

 private:
  static Index checked_dim(const std::string& label, Index dim, Index num_blocks, Index expansion) {
    require(dim > 0, label, "dimension must be positive");
    require(num_blocks >= 1, label, "the encoder's number of blocks must be at least 1");
    require(expansion > 0, label, "expansion must be positive");
    return dim;
  }

  // hyper_normalize_columns / hyper_normalize_backward for one column (the same expressions).
  template <typename In, typename Out>
  static void normalize_column(const In& x, Out&& y, Scalar& inv_norm, Scalar& unclamped) {
    const Scalar eps = Scalar(kHyperNormEps);
    const Scalar norm = x.norm();
    const bool clamped = !(norm > eps);
    inv_norm = Scalar(1) / (clamped ? eps : norm);
    y = x * inv_norm;
    unclamped = clamped ? Scalar(0) : Scalar(1);
  }
  template <typename Y, typename DY, typename DX>
  static void normalize_backward_column(const Y& y, Scalar inv_norm, Scalar unclamped, const DY& dy,
                                        DX&& dx) {
    const Scalar projection = unclamped * y.dot(dy);
    dx = inv_norm * (dy - projection * y);
  }

  // The layer's maths, shared by forward, predict and infer: fc1's output into h1, u, v = n(fc2 u)
  // and the output y (all sized here); the norms' factors (1 / max(norm, eps) and 1 where the
  // floor did not apply, per column) of the branch's and the output's normalisations into
  // r_branch, c_branch, r_out, c_out when given.
  void evaluate(const ConstMatrixRef<Scalar>& z, Matrix<Scalar>& h1, Matrix<Scalar>& u,
                Matrix<Scalar>& v, Matrix<Scalar>& y, Vector<Scalar>* r_branch,
                Vector<Scalar>* c_branch, Vector<Scalar>* r_out, Vector<Scalar>* c_out) const {
    const Index batch = z.cols();
    h1.resize(hidden_, batch);
    gemm::multiply(gemm::view(fc1_.weight()), gemm::view(z), gemm::mutable_view(h1));
    // u = max(factor * (h1 .* s), 0) + 1e-8, the Scaler's and the offset ReLU's expressions.
    u.resize(hidden_, batch);
    {
      const auto gain = scaler_.value().col(0);
      const Scalar factor = scaler_.factor();
      for (Index j = 0; j < batch; ++j)
        u.col(j) = ((factor * h1.col(j).cwiseProduct(gain)).array().max(Scalar(0)) +
                    Scalar(kHyperReluOffset))
                       .matrix();
    }
    v.resize(dim_, batch);
    gemm::multiply(gemm::view(fc2_.weight()), gemm::view(u), gemm::mutable_view(v));
    y.resize(dim_, batch);
    for (Vector<Scalar>* f : {r_branch, c_branch, r_out, c_out})
      if (f) f->resize(batch);
    const auto gain = alpha_.value().col(0);
    const Scalar factor = alpha_.factor();
    for (Index j = 0; j < batch; ++j) {
      Scalar r = 0, c = 0;
      // v = n(fc2 u), in place.
      normalize_column(v.col(j), v.col(j), r, c);
      if (r_branch) (*r_branch)(j) = r;
      if (c_branch) (*c_branch)(j) = c;
      // w = z + a .* (v - z), then y = n(w).
      auto out = y.col(j);
      out = z.col(j) + factor * (v.col(j) - z.col(j)).cwiseProduct(gain);
      normalize_column(out, out, r, c);
      if (r_out) (*r_out)(j) = r;
      if (c_out) (*c_out)(j) = c;
    }
  }

  std::string name_;
  std::string label_;
  Index dim_;
  Index hidden_;
  HyperDense<Scalar> fc1_;
  Scaler<Scalar> scaler_;
  HyperDense<Scalar> fc2_;
  Scaler<Scalar> alpha_;
  // Training caches: the input, fc1's output, u, v = n(fc2 u), the output and the norms' factors.
  Matrix<Scalar> z_, h1_, u_, v_, output_;
  Vector<Scalar> r_branch_, c_branch_, r_out_, c_out_;
  Matrix<Scalar> d_branch_, du_, dz_branch_, input_grad_;
  // infer()'s buffers: the same quantities as forward's, kept apart.
  Matrix<Scalar> inference_h1_, inference_u_, inference_v_, inference_;
};

static_assert(is_layer_v<HyperLerpBlock<float>> && is_layer_v<HyperLerpBlock<double>>);

}  // namespace simba
