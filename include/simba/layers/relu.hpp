// Rectified linear unit, elementwise max(x, 0).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parallel.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

// No parameters; meets the layer shape (layers/layer.hpp). forward(X: d x B) -> max(X, 0),
// keeping the output for backward. backward(dY: d x B) -> dY where the output was positive, 0
// elsewhere (the subgradient 0 at 0). Holds no view of a store, so copying it cannot alias.
template <typename Scalar>
class ReLU {
 public:
  using scalar_type = Scalar;

  ReLU(std::string name, Index dim)
      : dim_(dim), name_(std::move(name)), label_("ReLU '" + name_ + "'") {
    require(dim > 0, label_, "dimension must be positive");
  }
  // The layer shape's constructor; declares nothing.
  ReLU(ParameterStore<Scalar>& /*store*/, std::string name, Index dim)
      : ReLU(std::move(name), dim) {}

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  const std::string& name() const { return name_; }

  // No parameters: draws nothing.
  void reset_parameters(Rng& /*rng*/) {}

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x);

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const;

  // predict's result in a buffer owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x);

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode /*mode*/ = GradMode::kParamsAndInput);

 private:
  static void rectify(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y);

  Index dim_;
  std::string name_;
  std::string label_;  // built once: forward/backward must not allocate
  Matrix<Scalar> output_, input_grad_, inference_;
};

template <typename Scalar>
const Matrix<Scalar>& ReLU<Scalar>::forward(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, dim_, kAnyDim);
  rectify(x, output_);
  return output_;
}

template <typename Scalar>
Matrix<Scalar> ReLU<Scalar>::predict(const ConstMatrixRef<Scalar>& x) const {
  require_shape(label_, "input", x, dim_, kAnyDim);
  Matrix<Scalar> y;
  rectify(x, y);
  return y;
}

template <typename Scalar>
const Matrix<Scalar>& ReLU<Scalar>::infer(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, dim_, kAnyDim);
  rectify(x, inference_);
  return inference_;
}

template <typename Scalar>
const Matrix<Scalar>& ReLU<Scalar>::backward(const ConstMatrixRef<Scalar>& dy, GradMode /*mode*/) {
  require_shape(label_, "output gradient", dy, dim_, output_.cols());
  // In column blocks on Eigen's threads (core/parallel.hpp): elementwise, so the same values.
  input_grad_.resize(dim_, dy.cols());
  for_column_blocks(dy.cols(), dim_, [&](Index begin, Index count) {
    input_grad_.middleCols(begin, count) = (output_.middleCols(begin, count).array() > Scalar(0))
                                               .select(dy.middleCols(begin, count), Scalar(0));
  });
  return input_grad_;
}

template <typename Scalar>
void ReLU<Scalar>::rectify(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y) {
  // In column blocks on Eigen's threads (core/parallel.hpp): elementwise, so the same values.
  y.resize(x.rows(), x.cols());
  for_column_blocks(x.cols(), x.rows(), [&](Index begin, Index count) {
    y.middleCols(begin, count) = x.middleCols(begin, count).cwiseMax(Scalar(0));
  });
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class ReLU<float>;
extern template class ReLU<double>;
#endif

static_assert(is_layer_v<ReLU<float>> && is_layer_v<ReLU<double>>);

}  // namespace simba
