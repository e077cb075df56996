// The two-layer output branch of SimbaV2's heads: y = W2 (Scaler(W1 z)) + b (REFERENCE_V2.md).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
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

  MatrixMap<Scalar> bias() { return bias_.value(); }
  ConstMatrixMap<Scalar> bias() const { return bias_.value(); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    output_ = w2_.forward(scaler_.forward(w1_.forward(z)));
    output_.colwise() += bias().col(0);
    batch_ = z.cols();
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    Matrix<Scalar> y = w2_.predict(scaler_.predict(w1_.predict(z)));
    y.colwise() += bias().col(0);
    return y;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, output_dim(), batch_);
    if (mode == GradMode::kParamsAndInput) bias_.grad().col(0) += dy.rowwise().sum();
    return w1_.backward(scaler_.backward(w2_.backward(dy, mode), mode), mode);
  }

 private:
  std::string name_;
  std::string label_;
  HyperDense<Scalar> w1_;
  Scaler<Scalar> scaler_;
  HyperDense<Scalar> w2_;
  Parameter<Scalar> bias_;
  Matrix<Scalar> output_;
  Index batch_ = 0;  // batch size of the last forward
};

static_assert(is_layer_v<HyperHeadBranch<float>> && is_layer_v<HyperHeadBranch<double>>);

}  // namespace simba
