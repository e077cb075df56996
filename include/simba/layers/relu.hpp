// Rectified linear unit, elementwise max(x, 0).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"

namespace simba {

// No parameters. forward(X: d x B) -> max(X, 0), keeping the output for backward.
// backward(dY: d x B) -> dY where the output was positive, 0 elsewhere (the subgradient 0 at 0).
template <typename Scalar>
class ReLU {
 public:
  explicit ReLU(Index dim, std::string name = "relu")
      : dim_(dim), name_(std::move(name)), label_("ReLU '" + name_ + "'") {
    require(dim > 0, label_, "dimension must be positive");
  }

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    output_ = x.cwiseMax(Scalar(0));
    return output_;
  }

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, dim_, kAnyDim);
    return x.cwiseMax(Scalar(0));
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode /*mode*/ = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, dim_, output_.cols());
    input_grad_ = (output_.array() > Scalar(0)).select(dy, Scalar(0));
    return input_grad_;
  }

 private:
  Index dim_;
  std::string name_;
  std::string label_;  // built once: forward/backward must not allocate
  Matrix<Scalar> output_, input_grad_;
};

}  // namespace simba
