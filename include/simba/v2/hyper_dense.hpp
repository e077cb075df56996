// SimbaV2's HyperDense layer: y = W x, no bias, each output unit's weight vector on the unit
// sphere (docs/conventions.md#simbav2-layers).
#pragma once

#include <algorithm>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/gemm.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/v2/hyper_normalize.hpp"

namespace simba {

// Linear map from `in` to `out` features without a bias, Y = W X. Meets the layer shape
// (layers/layer.hpp).
//   Parameters: `<name>.weight` (out x in): the rows are the output units' weight vectors.
//   reset_parameters: orthogonal (gain 1; rows orthonormal when out <= in, columns when out >= in),
//   then project(): every row scaled to unit L2 norm.
//   project(): rows divided by max(||row||, 1e-8). The owner calls it after every optimiser step
//   of the network holding the layer (never on a target network); it touches nothing else.
//   forward(X: in x B) -> Y: out x B, keeping a copy of X; backward(dY: out x B) -> dX: in x B,
//   adding dL/dW unless kInputOnly. Requires a forward() on a batch of the same size first.
template <typename Scalar>
class HyperDense {
 public:
  using scalar_type = Scalar;

  HyperDense(ParameterStore<Scalar>& store, std::string name, Index in, Index out)
      : name_(std::move(name)), label_("HyperDense '" + name_ + "'"), in_(in), out_(out) {
    require(in > 0 && out > 0, label_, "dimensions must be positive");
    weight_ = store.parameter(name_ + ".weight", out, in);
    row_norms_.resize(out);
  }
  HyperDense(const HyperDense&) = delete;
  HyperDense& operator=(const HyperDense&) = delete;
  HyperDense(HyperDense&&) noexcept = default;
  HyperDense& operator=(HyperDense&&) noexcept = default;

  Index input_dim() const { return in_; }
  Index output_dim() const { return out_; }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) {
    auto w = weight();
    init_orthogonal(w, rng, 1.0);
    project();
  }

  // Every row of W to unit L2 norm. Allocates nothing. In blocks of rows small enough to stay in
  // cache between the two passes (the norms, then the scaling), so W crosses memory once; each
  // row's sum of squares still runs over the columns in order.
  void project() {
    auto w = weight();
    const Scalar eps = Scalar(kHyperNormEps);
    const Index block = std::max<Index>(16, (Index{32768} / in_) / 16 * 16);
    for (Index r0 = 0; r0 < out_; r0 += block) {
      const Index n = std::min(block, out_ - r0);
      auto norms = row_norms_.segment(r0, n);
      norms.setZero();
      for (Index c = 0; c < in_; ++c) norms.array() += w.col(c).segment(r0, n).array().square();
      norms = norms.array().sqrt().max(eps).inverse().matrix();
      for (Index c = 0; c < in_; ++c) w.col(c).segment(r0, n).array() *= norms.array();
    }
  }

  MatrixMap<Scalar> weight() { return weight_.value(); }
  ConstMatrixMap<Scalar> weight() const { return weight_.value(); }
  // dL/dW in the store: for composites that fuse this layer's products with their own passes
  // (HyperLerpBlock, HyperEmbedder, HyperHeadBranch) instead of calling forward/backward.
  MatrixMap<Scalar> weight_grad() { return weight_.grad(); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, in_, kAnyDim);
    input_ = x;
    apply(x, output_);
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, in_, kAnyDim);
    Matrix<Scalar> y;
    apply(x, y);
    return y;
  }

  // predict's result in a buffer owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layers/layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, in_, kAnyDim);
    apply(x, inference_);
    return inference_;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, out_, input_.cols());
    if (mode == GradMode::kParamsAndInput)
      gemm::multiply_add_transposed_rhs(gemm::view(dy), gemm::view(input_),
                                        gemm::mutable_view(weight_.grad()));
    input_grad_.resize(in_, dy.cols());
    gemm::multiply_transposed_lhs(gemm::view(weight()), gemm::view(dy),
                                  gemm::mutable_view(input_grad_));
    return input_grad_;
  }

 private:
  // The layer's maths, shared by forward, predict and infer: y = W x.
  void apply(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y) const {
    y.resize(out_, x.cols());
    gemm::multiply(gemm::view(weight()), gemm::view(x), gemm::mutable_view(y));
  }

  std::string name_;
  std::string label_;  // built once: forward/backward must not allocate
  Index in_, out_;
  Parameter<Scalar> weight_;
  Vector<Scalar> row_norms_;  // project()'s scratch, sized at construction
  Matrix<Scalar> input_, output_, input_grad_, inference_;
};

static_assert(is_layer_v<HyperDense<float>> && is_layer_v<HyperDense<double>>);

}  // namespace simba
