// The critic's output layer (docs/conventions.md#actor-and-critic-heads).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/layers/linear.hpp"

namespace simba {

// Q = Linear(input_dim, 1)(Z), orthogonal init with gain 1, bias 0.
//   Parameters: `<name>.weight` (1 x input_dim), `<name>.bias` (1 x 1).
//   forward(Z: input_dim x B) -> Q: 1 x B; backward(dQ: 1 x B) -> dZ: input_dim x B, adding
//   parameter gradients unless kInputOnly. Requires a forward() on a batch of the same size first.
// Meets the layer shape (layers/layer.hpp).
template <typename Scalar>
class ValueHead {
 public:
  using scalar_type = Scalar;

  ValueHead(ParameterStore<Scalar>& store, std::string name, Index input_dim)
      : label_("ValueHead '" + name + "'"),
        linear_(store, std::move(name), input_dim, 1, Init::orthogonal(1.0)) {}

  Index input_dim() const { return linear_.input_dim(); }
  Index output_dim() const { return 1; }
  const std::string& name() const { return linear_.name(); }

  void reset_parameters(Rng& rng) { linear_.reset_parameters(rng); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z);

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& z) const;

  // predict into the layer's inference buffer: allocation-free in steady state, not thread-safe.
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& z);

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dq,
                                 GradMode mode = GradMode::kParamsAndInput);

 private:
  std::string label_;
  Linear<Scalar> linear_;
  Index batch_ = 0;
};

template <typename Scalar>
const Matrix<Scalar>& ValueHead<Scalar>::forward(const ConstMatrixRef<Scalar>& z) {
  require_shape(label_, "input", z, input_dim(), kAnyDim);
  batch_ = z.cols();
  return linear_.forward(z);
}

template <typename Scalar>
Matrix<Scalar> ValueHead<Scalar>::predict(const ConstMatrixRef<Scalar>& z) const {
  require_shape(label_, "input", z, input_dim(), kAnyDim);
  return linear_.predict(z);
}

template <typename Scalar>
const Matrix<Scalar>& ValueHead<Scalar>::infer(const ConstMatrixRef<Scalar>& z) {
  require_shape(label_, "input", z, input_dim(), kAnyDim);
  return linear_.infer(z);
}

template <typename Scalar>
const Matrix<Scalar>& ValueHead<Scalar>::backward(const ConstMatrixRef<Scalar>& dq, GradMode mode) {
  require_shape(label_, "output gradient", dq, 1, batch_);
  return linear_.backward(dq, mode);
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class ValueHead<float>;
extern template class ValueHead<double>;
#endif

static_assert(is_layer_v<ValueHead<float>> && is_layer_v<ValueHead<double>>);

}  // namespace simba
