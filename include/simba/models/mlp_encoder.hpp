// The paper's MLP baseline encoder (docs/conventions.md#simba-network).
#pragma once

#include <cmath>
#include <string>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/layers/sequential.hpp"
#include "simba/models/encoder.hpp"

namespace simba {

// layers x (Linear -> ReLU): input_dim -> hidden -> ... -> hidden, no LayerNorm, no skip path.
//   Parameters: `<name>.fc0.*`, `<name>.fc1.*`, ... (orthogonal, gain sqrt(2); biases 0).
//   forward(X: input_dim x B) -> Z: hidden x B; backward(dZ: hidden x B) -> dX: input_dim x B.
// The layers are listed once, in the constructor; meets the layer shape (layers/layer.hpp).
template <typename Scalar>
class MlpEncoder : public Encoder<Scalar> {
 public:
  MlpEncoder(ParameterStore<Scalar>& store, std::string name, Index input_dim, Index hidden,
             Index layers)
      : label_("MlpEncoder '" + name + "'"), layers_(store, std::move(name)) {
    require(layers > 0, label_, "the number of layers must be positive");
    require(hidden > 0, label_, "hidden width must be positive");
    // Every layer after the first holds a hidden x hidden weight: refuse a count that cannot fit
    // before building any of them.
    const Index per_layer = checked_size_product(hidden, hidden, label_, "hidden * hidden");
    if (layers - 1 > kMaxParameters / per_layer)
      throw std::invalid_argument(label_ + ": " + std::to_string(layers) + " layers of " +
                                  std::to_string(per_layer) + " weights exceed the limit of " +
                                  std::to_string(kMaxParameters) + " parameters");
    for (Index l = 0; l < layers; ++l) {
      const std::string i = std::to_string(l);
      layers_.template add<Linear<Scalar>>("fc" + i, l == 0 ? input_dim : hidden, hidden,
                                           Init::orthogonal(std::sqrt(2.0)));
      layers_.template add<ReLU<Scalar>>("relu" + i, hidden);
    }
  }

  const std::string& name() const override { return layers_.name(); }
  Index input_dim() const override { return layers_.input_dim(); }
  Index output_dim() const override { return layers_.output_dim(); }
  Index num_layers() const { return static_cast<Index>(layers_.size() / 2); }

  void reset_parameters(Rng& rng) override { layers_.reset_parameters(rng); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) override;

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const override;

  // predict into the last layer's inference buffer: allocation-free in steady state, not
  // thread-safe (layers/layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) override;

 private:
  const Matrix<Scalar>& backward_impl(const ConstMatrixRef<Scalar>& dy, GradMode mode) override;

  std::string label_;
  Sequential<Scalar> layers_;  // fc0, relu0, fc1, relu1, ...
  Index batch_ = 0;            // batch size of the last forward
};

template <typename Scalar>
const Matrix<Scalar>& MlpEncoder<Scalar>::forward(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, input_dim(), kAnyDim);
  batch_ = x.cols();
  return layers_.forward(x);
}

template <typename Scalar>
Matrix<Scalar> MlpEncoder<Scalar>::predict(const ConstMatrixRef<Scalar>& x) const {
  require_shape(label_, "input", x, input_dim(), kAnyDim);
  return layers_.predict(x);
}

template <typename Scalar>
const Matrix<Scalar>& MlpEncoder<Scalar>::infer(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, input_dim(), kAnyDim);
  return layers_.infer(x);
}

template <typename Scalar>
const Matrix<Scalar>& MlpEncoder<Scalar>::backward_impl(const ConstMatrixRef<Scalar>& dy,
                                                        GradMode mode) {
  require_shape(label_, "output gradient", dy, output_dim(), batch_);
  return layers_.backward(dy, mode);
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class MlpEncoder<float>;
extern template class MlpEncoder<double>;
#endif

static_assert(is_layer_v<MlpEncoder<float>> && is_layer_v<MlpEncoder<double>>);

}  // namespace simba
