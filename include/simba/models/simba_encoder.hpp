// The SimBa encoder (docs/conventions.md#simba-network).
#pragma once

#include <string>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/residual_block.hpp"
#include "simba/layers/sequential.hpp"
#include "simba/models/encoder.hpp"

namespace simba {

// The defaults are SimBa; the flags build the paper's ablations.
struct SimbaEncoderOptions {
  Index expansion = 4;          // hidden width of each block's bottleneck, in multiples of hidden
  bool pre_layer_norm = true;   // LayerNorm at the start of each block's branch
  bool post_layer_norm = true;  // LayerNorm after the last block
  bool residual = true;         // skip path in each block
};

// x -> Linear(input_dim, hidden) -> blocks x ResidualBlock(hidden) -> LayerNorm(hidden) -> z.
//   Parameters: `<name>.embed.*` (orthogonal, gain 1), `<name>.block0.*`, `<name>.block1.*`, ...,
//   `<name>.ln.*` (only with post_layer_norm).
//   forward(X: input_dim x B) -> Z: hidden x B; backward(dZ: hidden x B) -> dX: input_dim x B.
// The layers are listed once, in the constructor; meets the layer shape (layers/layer.hpp).
template <typename Scalar>
class SimbaEncoder : public Encoder<Scalar> {
 public:
  SimbaEncoder(ParameterStore<Scalar>& store, std::string name, Index input_dim, Index hidden,
               Index blocks, SimbaEncoderOptions options = {})
      : label_("SimbaEncoder '" + name + "'"), layers_(store, std::move(name)) {
    require(blocks >= 0, label_, "the number of blocks must be non-negative");
    require(hidden > 0 && options.expansion > 0, label_,
            "hidden width and expansion must be positive");
    // Each block holds hidden x (expansion * hidden) weights (twice): refuse a count that cannot
    // fit before building any of them.
    const Index per_block =
        checked_size_product(checked_size_product(hidden, hidden, label_, "hidden * hidden"),
                             options.expansion, label_, "one block's fc1 weight");
    if (blocks > kMaxParameters / per_block)
      throw std::invalid_argument(label_ + ": " + std::to_string(blocks) + " blocks of " +
                                  std::to_string(per_block) + " weights exceed the limit of " +
                                  std::to_string(kMaxParameters) + " parameters");
    layers_.template add<Linear<Scalar>>("embed", input_dim, hidden, Init::orthogonal(1.0));
    for (Index b = 0; b < blocks; ++b)
      layers_.template add<ResidualBlock<Scalar>>("block" + std::to_string(b), hidden,
                                                  options.expansion, options.pre_layer_norm,
                                                  options.residual);
    if (options.post_layer_norm) layers_.template add<LayerNorm<Scalar>>("ln", hidden);
    num_blocks_ = blocks;
  }

  const std::string& name() const override { return layers_.name(); }
  Index input_dim() const override { return layers_.input_dim(); }
  Index output_dim() const override { return layers_.output_dim(); }
  Index num_blocks() const { return num_blocks_; }

  void reset_parameters(Rng& rng) override { layers_.reset_parameters(rng); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) override;

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const override;

  // predict into the last layer's inference buffer: allocation-free in steady state, not
  // thread-safe (layers/layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) override;

 private:
  const Matrix<Scalar>& backward_impl(const ConstMatrixRef<Scalar>& dy, GradMode mode) override;

  std::string label_;
  Sequential<Scalar> layers_;  // embed, block0, ..., [ln]
  Index num_blocks_ = 0;
  Index batch_ = 0;  // batch size of the last forward
};

template <typename Scalar>
const Matrix<Scalar>& SimbaEncoder<Scalar>::forward(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, input_dim(), kAnyDim);
  batch_ = x.cols();
  return layers_.forward(x);
}

template <typename Scalar>
Matrix<Scalar> SimbaEncoder<Scalar>::predict(const ConstMatrixRef<Scalar>& x) const {
  require_shape(label_, "input", x, input_dim(), kAnyDim);
  return layers_.predict(x);
}

template <typename Scalar>
const Matrix<Scalar>& SimbaEncoder<Scalar>::infer(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, input_dim(), kAnyDim);
  return layers_.infer(x);
}

template <typename Scalar>
const Matrix<Scalar>& SimbaEncoder<Scalar>::backward_impl(const ConstMatrixRef<Scalar>& dy,
                                                          GradMode mode) {
  require_shape(label_, "output gradient", dy, output_dim(), batch_);
  return layers_.backward(dy, mode);
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class SimbaEncoder<float>;
extern template class SimbaEncoder<double>;
#endif

static_assert(is_layer_v<SimbaEncoder<float>> && is_layer_v<SimbaEncoder<double>>);

}  // namespace simba
