// The SimbaV2 encoder (docs/conventions.md#simbav2-encoder).
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/models/encoder.hpp"
#include "simba/v2/hyper_embedder.hpp"
#include "simba/v2/hyper_lerp_block.hpp"

namespace simba {

// x (input_dim x B, RSNorm-normalised) -> HyperEmbedder(input_dim, hidden) -> blocks x
// HyperLerpBlock(hidden) -> z (hidden x B), every column on the unit sphere; no final LayerNorm.
//   Parameters: `<name>.embed.*`, `<name>.block0.*`, `<name>.block1.*`, ...
//   forward(X: input_dim x B) -> Z: hidden x B; backward(dZ: hidden x B) -> dX: input_dim x B,
//   adding parameter gradients unless kInputOnly. project() re-normalises every HyperDense weight
//   vector (the owner calls it after each optimiser step, never on a target network).
// Meets the layer shape (layers/layer.hpp); an Encoder, so a network can hold it at run time.
template <typename Scalar>
class SimbaV2Encoder : public Encoder<Scalar> {
 public:
  SimbaV2Encoder(ParameterStore<Scalar>& store, std::string name, Index input_dim, Index hidden,
                 Index blocks, Index expansion = 4)
      : name_(std::move(name)),
        label_("SimbaV2Encoder '" + name_ + "'"),
        embed_(store, name_ + ".embed", input_dim,
               checked_hidden(label_, hidden, blocks, expansion)) {
    blocks_.reserve(static_cast<std::size_t>(blocks));
    for (Index b = 0; b < blocks; ++b)
      blocks_.emplace_back(store, name_ + ".block" + std::to_string(b), hidden, blocks, expansion);
  }

  const std::string& name() const override { return name_; }
  Index input_dim() const override { return embed_.input_dim(); }
  Index output_dim() const override { return embed_.output_dim(); }
  Index num_blocks() const { return static_cast<Index>(blocks_.size()); }

  // The sub-layers: the embedder (`<name>.embed.*`) and block i (`<name>.block<i>.*`, i in
  // [0, num_blocks()); std::out_of_range otherwise).
  HyperEmbedder<Scalar>& embed() { return embed_; }
  const HyperEmbedder<Scalar>& embed() const { return embed_; }
  HyperLerpBlock<Scalar>& block(Index i) { return blocks_.at(static_cast<std::size_t>(i)); }
  const HyperLerpBlock<Scalar>& block(Index i) const {
    return blocks_.at(static_cast<std::size_t>(i));
  }

  void reset_parameters(Rng& rng) override {
    embed_.reset_parameters(rng);
    for (auto& b : blocks_) b.reset_parameters(rng);
  }
  void project() {
    embed_.project();
    for (auto& b : blocks_) b.project();
  }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) override {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    const Matrix<Scalar>* z = &embed_.forward(x);
    for (auto& b : blocks_) z = &b.forward(*z);
    batch_ = x.cols();
    return *z;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const override {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    Matrix<Scalar> z = embed_.predict(x);
    for (const auto& b : blocks_) z = b.predict(z);
    return z;
  }

  // predict's result through the layers' infer(), in the last layer's buffer: allocation-free in
  // steady state, not thread-safe; valid until the next infer().
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) override {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    const Matrix<Scalar>* z = &embed_.infer(x);
    for (auto& b : blocks_) z = &b.infer(*z);
    return *z;
  }

 private:
  const Matrix<Scalar>& backward_impl(const ConstMatrixRef<Scalar>& dz, GradMode mode) override {
    require_shape(label_, "output gradient", dz, output_dim(), batch_);
    if (blocks_.empty()) return embed_.backward(dz, mode);
    const Matrix<Scalar>* g = &blocks_.back().backward(dz, mode);
    for (std::size_t i = blocks_.size() - 1; i-- > 0;) g = &blocks_[i].backward(*g, mode);
    return embed_.backward(*g, mode);
  }

  // Checks the sizes before any layer is built; each block holds 2 * expansion * hidden^2
  // weights: refuse a count that cannot fit.
  static Index checked_hidden(const std::string& label, Index hidden, Index blocks,
                              Index expansion) {
    require(blocks >= 0, label, "the number of blocks must be non-negative");
    require(hidden > 0 && expansion > 0, label, "hidden width and expansion must be positive");
    const Index per_block =
        checked_size_product(checked_size_product(hidden, hidden, label, "hidden * hidden"),
                             expansion, label, "one block's fc1 weight");
    if (blocks > kMaxParameters / per_block)
      throw std::invalid_argument(label + ": " + std::to_string(blocks) + " blocks of " +
                                  std::to_string(per_block) + " weights exceed the limit of " +
                                  std::to_string(kMaxParameters) + " parameters");
    return hidden;
  }

  std::string name_;
  std::string label_;
  HyperEmbedder<Scalar> embed_;
  std::vector<HyperLerpBlock<Scalar>> blocks_;
  Index batch_ = 0;  // batch size of the last forward
};

static_assert(is_layer_v<SimbaV2Encoder<float>> && is_layer_v<SimbaV2Encoder<double>>);

}  // namespace simba
