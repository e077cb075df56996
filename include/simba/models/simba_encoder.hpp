// The SimBa encoder (REFERENCE.md section 1).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/residual_block.hpp"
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
template <typename Scalar>
class SimbaEncoder final : public Encoder<Scalar> {
 public:
  SimbaEncoder(ParameterStore<Scalar>& store, const std::string& name, Index input_dim,
               Index hidden, Index blocks, SimbaEncoderOptions options = {})
      : name_(name),
        label_("SimbaEncoder '" + name + "'"),
        embed_(store, name + ".embed", input_dim, hidden, Init::orthogonal(1.0)) {
    require(blocks >= 0, label_, "the number of blocks must be non-negative");
    blocks_.reserve(static_cast<std::size_t>(blocks));
    for (Index b = 0; b < blocks; ++b)
      blocks_.emplace_back(store, name + ".block" + std::to_string(b), hidden, options.expansion,
                           options.pre_layer_norm, options.residual);
    if (options.post_layer_norm) ln_.emplace(store, name + ".ln", hidden);
  }

  Index input_dim() const override { return embed_.input_dim(); }
  Index output_dim() const override { return embed_.output_dim(); }
  Index num_blocks() const { return static_cast<Index>(blocks_.size()); }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) override {
    embed_.reset_parameters(rng);
    for (auto& block : blocks_) block.reset_parameters(rng);
    if (ln_) ln_->reset_parameters(rng);
  }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) override {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    const Matrix<Scalar>* h = &embed_.forward(x);
    for (auto& block : blocks_) h = &block.forward(*h);
    if (ln_) h = &ln_->forward(*h);
    batch_ = x.cols();
    return *h;
  }

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const override {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    Matrix<Scalar> h = embed_.predict(x);
    for (const auto& block : blocks_) h = block.predict(h);
    if (ln_) h = ln_->predict(h);
    return h;
  }

 private:
  const Matrix<Scalar>& backward_impl(const ConstMatrixRef<Scalar>& dy, GradMode mode) override {
    require_shape(label_, "output gradient", dy, output_dim(), batch_);
    if (blocks_.empty() && !ln_) return embed_.backward(dy, mode);
    const Matrix<Scalar>* g = nullptr;
    if (ln_) g = &ln_->backward(dy, mode);
    for (auto it = blocks_.rbegin(); it != blocks_.rend(); ++it)
      g = g ? &it->backward(*g, mode) : &it->backward(dy, mode);
    return embed_.backward(*g, mode);
  }

  std::string name_;
  std::string label_;
  Linear<Scalar> embed_;
  std::vector<ResidualBlock<Scalar>> blocks_;
  std::optional<LayerNorm<Scalar>> ln_;
  Index batch_ = 0;
};

}  // namespace simba
