// Linear layer: Y = W X + b.
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/gemm.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parallel.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

// Affine map from `in` to `out` features. Meets the layer shape (layers/layer.hpp).
//   Parameters: `<name>.weight` (out x in), `<name>.bias` (out x 1), in the store given.
//   forward(X: in x B) -> Y: out x B, keeping a copy of X for backward.
//   backward(dY: out x B) -> dX: in x B; adds dL/dW and dL/db into the store's gradients unless
//   mode is kInputOnly. Requires a forward() on a batch of the same size first.
template <typename Scalar>
class Linear {
 public:
  using scalar_type = Scalar;

  Linear(ParameterStore<Scalar>& store, std::string name, Index in, Index out,
         Init init = Init::orthogonal(1.0))
      : name_(std::move(name)), label_("Linear '" + name_ + "'"), in_(in), out_(out), init_(init) {
    require(in > 0 && out > 0, label_, "dimensions must be positive");
    weight_ = store.parameter(name_ + ".weight", out, in);
    bias_ = store.parameter(name_ + ".bias", out, 1);
  }
  Linear(const Linear&) = delete;
  Linear& operator=(const Linear&) = delete;
  Linear(Linear&&) noexcept = default;
  Linear& operator=(Linear&&) noexcept = default;

  Index input_dim() const { return in_; }
  Index output_dim() const { return out_; }
  const std::string& name() const { return name_; }

  // Weight from the layer's Init, bias zero.
  void reset_parameters(Rng& rng);

  MatrixMap<Scalar> weight() { return weight_.value(); }
  ConstMatrixMap<Scalar> weight() const { return weight_.value(); }
  MatrixMap<Scalar> bias() { return bias_.value(); }
  ConstMatrixMap<Scalar> bias() const { return bias_.value(); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x);

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const;

  // predict's result in a buffer owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x);

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput);

 private:
  // The layer's maths, shared by forward and predict: y = W x + b.
  void affine(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y) const;

  std::string name_;
  std::string label_;  // built once: forward/backward must not allocate
  Index in_, out_;
  Init init_;
  Parameter<Scalar> weight_, bias_;
  Matrix<Scalar> input_, output_, input_grad_, inference_;
};

template <typename Scalar>
void Linear<Scalar>::reset_parameters(Rng& rng) {
  auto w = weight();
  apply_init(init_, w, rng);
  bias().setZero();
}

template <typename Scalar>
const Matrix<Scalar>& Linear<Scalar>::forward(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, in_, kAnyDim);
  // The copy for backward in column blocks on Eigen's threads (core/parallel.hpp): the same values.
  input_.resize(in_, x.cols());
  for_column_blocks(x.cols(), in_, [&](Index begin, Index count) {
    input_.middleCols(begin, count) = x.middleCols(begin, count);
  });
  affine(x, output_);
  return output_;
}

template <typename Scalar>
Matrix<Scalar> Linear<Scalar>::predict(const ConstMatrixRef<Scalar>& x) const {
  require_shape(label_, "input", x, in_, kAnyDim);
  Matrix<Scalar> y;
  affine(x, y);
  return y;
}

template <typename Scalar>
const Matrix<Scalar>& Linear<Scalar>::infer(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, in_, kAnyDim);
  affine(x, inference_);
  return inference_;
}

template <typename Scalar>
const Matrix<Scalar>& Linear<Scalar>::backward(const ConstMatrixRef<Scalar>& dy, GradMode mode) {
  require_shape(label_, "output gradient", dy, out_, input_.cols());
  if (mode == GradMode::kParamsAndInput) {
    gemm::multiply_add_transposed_rhs(gemm::view(dy), gemm::view(input_),
                                      gemm::mutable_view(weight_.grad()));
    bias_.grad().col(0) += dy.rowwise().sum();
  }
  input_grad_.resize(in_, dy.cols());
  gemm::multiply_transposed_lhs(gemm::view(weight()), gemm::view(dy),
                                gemm::mutable_view(input_grad_));
  return input_grad_;
}

template <typename Scalar>
void Linear<Scalar>::affine(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y) const {
  y.resize(out_, x.cols());
  gemm::multiply(gemm::view(weight()), gemm::view(x), gemm::mutable_view(y));
  // The bias in column blocks on Eigen's threads, each on the columns its GEMM thread may have
  // just written (core/parallel.hpp); each column's sums are the serial ones.
  const auto b = bias().col(0);
  for_column_blocks(y.cols(), out_,
                    [&](Index begin, Index count) { y.middleCols(begin, count).colwise() += b; });
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class Linear<float>;
extern template class Linear<double>;
#endif

static_assert(is_layer_v<Linear<float>> && is_layer_v<Linear<double>>);

}  // namespace simba
