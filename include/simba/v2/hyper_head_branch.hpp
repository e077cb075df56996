// The two-layer output branch of SimbaV2's heads: y = W2 (Scaler(W1 z)) + b
// (docs/conventions.md#simbav2-heads).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/gemm.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/v2/hyper_dense.hpp"
#include "simba/v2/scaler.hpp"

namespace simba {

// y = W2 (s .* (W1 z)) + b, no activation between: W1 HyperDense(input_dim, hidden), s a Scaler
// with init = scale = 1, W2 HyperDense(hidden, output_dim), b a bias starting at zero.
//   Parameters: `<name>.w1.weight`, `<name>.scaler.value`, `<name>.w2.weight`, `<name>.bias`.
//   forward(Z: input_dim x B) -> Y: output_dim x B; backward(dY: output_dim x B) -> dZ:
//   input_dim x B, adding parameter gradients unless kInputOnly. project() re-normalises W1's and
//   W2's rows (the bias and the scaler are never projected).
// Meets the layer shape (layers/layer.hpp).
template <typename Scalar>
class HyperHeadBranch {
 public:
  using scalar_type = Scalar;

  HyperHeadBranch(ParameterStore<Scalar>& store, std::string name, Index input_dim, Index hidden,
                  Index output_dim)
      : name_(std::move(name)),
        label_("HyperHeadBranch '" + name_ + "'"),
        w1_(store, name_ + ".w1", input_dim, hidden),
        scaler_(store, name_ + ".scaler", hidden, 1.0, 1.0),
        w2_(store, name_ + ".w2", hidden, output_dim) {
    bias_ = store.parameter(name_ + ".bias", output_dim, 1);
  }

  Index input_dim() const { return w1_.input_dim(); }
  Index output_dim() const { return w2_.output_dim(); }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) {
    w1_.reset_parameters(rng);
    scaler_.reset_parameters(rng);
    w2_.reset_parameters(rng);
    bias().setZero();
  }
  void project() {
    w1_.project();
    w2_.project();
  }

  // The sub-layers and the bias, whose parameters are `<name>.w1.weight`, `<name>.scaler.value`,
  // `<name>.w2.weight` and `<name>.bias`.
  HyperDense<Scalar>& w1() { return w1_; }
  const HyperDense<Scalar>& w1() const { return w1_; }
  Scaler<Scalar>& scaler() { return scaler_; }
  const Scaler<Scalar>& scaler() const { return scaler_; }
  HyperDense<Scalar>& w2() { return w2_; }
  const HyperDense<Scalar>& w2() const { return w2_; }
  MatrixMap<Scalar> bias() { return bias_.value(); }
  ConstMatrixMap<Scalar> bias() const { return bias_.value(); }

  // The last forward()'s output y (output_dim x B), forward's own buffer.
  const Matrix<Scalar>& output() const { return output_; }

  // Fused (evaluate()): the products go straight to gemm (no copies of their inputs), the scaler
  // is done in place on W1's output and the bias is added into W2's. The sublayers' expressions
  // in order.
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    z_ = z;
    evaluate(z_, h_, s_, output_);
    batch_ = z.cols();
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    Matrix<Scalar> h, s, y;
    evaluate(z, h, s, y);
    return y;
  }

  // predict's result in buffers owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layers/layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    evaluate(z, inference_h_, inference_s_, inference_);
    return inference_;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, output_dim(), batch_);
    const bool params = mode == GradMode::kParamsAndInput;
    if (params) {
      bias_.grad().col(0) += dy.rowwise().sum();
      gemm::multiply_add_transposed_rhs(gemm::view(dy), gemm::view(s_),
                                        gemm::mutable_view(w2_.weight_grad()));
    }
    d_hidden_.resize(w1_.output_dim(), batch_);
    gemm::multiply_transposed_lhs(gemm::view(w2_.weight()), gemm::view(dy),
                                  gemm::mutable_view(d_hidden_));
    {
      const auto gain = scaler_.value().col(0);
      const Scalar factor = scaler_.factor();
      auto d_gain = scaler_.value_grad().col(0);
      for (Index j = 0; j < batch_; ++j) {
        auto d = d_hidden_.col(j);
        if (params) d_gain += factor * d.cwiseProduct(h_.col(j));
        d = factor * d.cwiseProduct(gain);
      }
    }
    if (params)
      gemm::multiply_add_transposed_rhs(gemm::view(d_hidden_), gemm::view(z_),
                                        gemm::mutable_view(w1_.weight_grad()));
    input_grad_.resize(input_dim(), batch_);
    gemm::multiply_transposed_lhs(gemm::view(w1_.weight()), gemm::view(d_hidden_),
                                  gemm::mutable_view(input_grad_));
    return input_grad_;
  }

 private:
  // The layer's maths, shared by forward, predict and infer: W1 z into h, the scaled hidden
  // s .* h * factor into s, y = W2 s + b into y (all sized here).
  void evaluate(const ConstMatrixRef<Scalar>& z, Matrix<Scalar>& h, Matrix<Scalar>& s,
                Matrix<Scalar>& y) const {
    const Index batch = z.cols();
    h.resize(w1_.output_dim(), batch);
    gemm::multiply(gemm::view(w1_.weight()), gemm::view(z), gemm::mutable_view(h));
    s.resize(w1_.output_dim(), batch);
    const auto gain = scaler_.value().col(0);
    const Scalar factor = scaler_.factor();
    for (Index j = 0; j < batch; ++j) s.col(j) = factor * h.col(j).cwiseProduct(gain);
    y.resize(output_dim(), batch);
    gemm::multiply(gemm::view(w2_.weight()), gemm::view(s), gemm::mutable_view(y));
    y.colwise() += bias().col(0);
  }

  std::string name_;
  std::string label_;
  HyperDense<Scalar> w1_;
  Scaler<Scalar> scaler_;
  HyperDense<Scalar> w2_;
  Parameter<Scalar> bias_;
  // Training caches: the input, W1's output, the scaled hidden, the output.
  Matrix<Scalar> z_, h_, s_, output_, d_hidden_, input_grad_;
  // infer()'s buffers: the same quantities as forward's, kept apart.
  Matrix<Scalar> inference_h_, inference_s_, inference_;
  Index batch_ = 0;  // batch size of the last forward
};

static_assert(is_layer_v<HyperHeadBranch<float>> && is_layer_v<HyperHeadBranch<double>>);

}  // namespace simba
