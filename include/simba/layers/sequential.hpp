// A chain of layers listed once: forward, predict, backward and reset follow from the list.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

namespace detail {

// Whether L has the optional allocation-free inference call `const Matrix& infer(x)` (layer.hpp).
template <typename L, typename = void>
struct has_infer : std::false_type {};
template <typename L>
struct has_infer<L, std::void_t<decltype(std::declval<L&>().infer(
                        std::declval<const ConstMatrixRef<typename L::scalar_type>&>()))>>
    : std::is_same<decltype(std::declval<L&>().infer(
                       std::declval<const ConstMatrixRef<typename L::scalar_type>&>())),
                   const Matrix<typename L::scalar_type>&> {};

// Type erasure for Sequential: one virtual call per layer per pass (negligible next to a GEMM).
template <typename Scalar>
class AnyLayer {
 public:
  virtual ~AnyLayer() = default;
  virtual const std::string& name() const = 0;
  virtual Index input_dim() const = 0;
  virtual Index output_dim() const = 0;
  virtual void reset_parameters(Rng& rng) = 0;
  virtual const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) = 0;
  virtual Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const = 0;
  virtual const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) = 0;
  virtual const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy, GradMode mode) = 0;
};

template <typename L>
class LayerHolder final : public AnyLayer<typename L::scalar_type> {
 public:
  using Scalar = typename L::scalar_type;
  explicit LayerHolder(L&& layer) : layer_(std::move(layer)) {}
  template <typename... Args>
  explicit LayerHolder(std::in_place_t, Args&&... args) : layer_(std::forward<Args>(args)...) {}

  L& get() { return layer_; }
  const L& get() const { return layer_; }

  const std::string& name() const override { return layer_.name(); }
  Index input_dim() const override { return layer_.input_dim(); }
  Index output_dim() const override { return layer_.output_dim(); }
  void reset_parameters(Rng& rng) override { layer_.reset_parameters(rng); }
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) override {
    return layer_.forward(x);
  }
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const override {
    return layer_.predict(x);
  }
  // A layer without infer() (a user's) gets predict() copied into a buffer: correct, but it
  // allocates predict's result at every call.
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) override {
    if constexpr (has_infer<L>::value) {
      return layer_.infer(x);
    } else {
      inference_ = layer_.predict(x);
      return inference_;
    }
  }
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy, GradMode mode) override {
    return layer_.backward(dy, mode);
  }

 private:
  L layer_;
  Matrix<Scalar> inference_;  // for layers without infer()
};

}  // namespace detail

// layers[n-1](...layers[1](layers[0](x))). A model lists its layers once, in the order of the data
// flow, which is also the order their parameters are declared in the store:
//
//   Sequential<float> net(store, "encoder");
//   net.add<Linear<float>>("fc0", in, hidden);   // declares encoder.fc0.weight, encoder.fc0.bias
//   net.add<ReLU<float>>("relu0", hidden);
//
// add<L>(child, sizes...) constructs L(store, "<name>.<child>", sizes...) (the layer shape of
// layers/layer.hpp) and checks that its input width is the previous layer's output width. The
// store is used only while layers are added: add() before the store is allocated and before it is
// moved (a Sequential built inside a Network's builder is). Afterwards the Sequential is an
// ordinary layer (movable, not copyable).
//   forward returns the last layer's buffer (no copy between layers); backward runs the layers in
//   reverse, each on the previous one's buffer; reset_parameters resets them in list order.
template <typename Scalar>
class Sequential {
 public:
  using scalar_type = Scalar;

  Sequential(ParameterStore<Scalar>& store, std::string name)
      : store_(&store), name_(std::move(name)), label_("Sequential '" + name_ + "'") {}
  Sequential(const Sequential&) = delete;
  Sequential& operator=(const Sequential&) = delete;
  Sequential(Sequential&&) noexcept = default;
  Sequential& operator=(Sequential&&) noexcept = default;

  // Constructs L(store, "<name>.<child>", args...) at the end of the chain; returns it.
  template <typename L, typename... Args>
  L& add(const std::string& child, Args&&... args) {
    static_assert(is_layer_v<L>, "Sequential::add: L does not meet the layer shape (layer.hpp)");
    static_assert(std::is_same_v<typename L::scalar_type, Scalar>, "Sequential: scalar mismatch");
    if (store_->allocated())
      throw std::logic_error(label_ + ": add('" + child + "') after the store was allocated");
    auto holder = std::make_unique<detail::LayerHolder<L>>(
        std::in_place, *store_, name_ + "." + child, std::forward<Args>(args)...);
    L& layer = holder->get();
    append(std::move(holder));
    return layer;
  }

  // Appends an already constructed layer (for one built on this Sequential's store by the caller).
  template <typename L>
  L& push_back(L&& layer) {
    static_assert(is_layer_v<std::decay_t<L>>, "Sequential::push_back: not a layer");
    static_assert(!std::is_lvalue_reference_v<L>, "Sequential::push_back: pass an rvalue");
    auto holder = std::make_unique<detail::LayerHolder<std::decay_t<L>>>(std::move(layer));
    auto& ref = holder->get();
    append(std::move(holder));
    return ref;
  }

  const std::string& name() const { return name_; }
  std::size_t size() const { return layers_.size(); }
  bool empty() const { return layers_.empty(); }
  Index input_dim() const { return front().input_dim(); }
  Index output_dim() const { return back().output_dim(); }

  // The i-th layer as its concrete type; std::invalid_argument if it is not an L.
  template <typename L>
  L& layer(std::size_t i) {
    auto* holder = dynamic_cast<detail::LayerHolder<L>*>(layers_.at(i).get());
    if (!holder) throw std::invalid_argument(label_ + ": layer " + std::to_string(i) + " is not L");
    return holder->get();
  }
  template <typename L>
  const L& layer(std::size_t i) const {
    return const_cast<Sequential*>(this)->template layer<L>(i);
  }

  void reset_parameters(Rng& rng) {
    for (auto& l : layers_) l->reset_parameters(rng);
  }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    const Matrix<Scalar>* h = &layers_.front()->forward(x);
    for (std::size_t i = 1; i < layers_.size(); ++i) h = &layers_[i]->forward(*h);
    batch_ = x.cols();
    return *h;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    Matrix<Scalar> h = layers_.front()->predict(x);
    for (std::size_t i = 1; i < layers_.size(); ++i) h = layers_[i]->predict(h);
    return h;
  }

  // predict's result in the last layer's inference buffer (each layer infers on the previous
  // one's): allocation-free in steady state when every layer has infer(); not thread-safe.
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, input_dim(), kAnyDim);
    const Matrix<Scalar>* h = &layers_.front()->infer(x);
    for (std::size_t i = 1; i < layers_.size(); ++i) h = &layers_[i]->infer(*h);
    return *h;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, output_dim(), batch_);
    const Matrix<Scalar>* g = &layers_.back()->backward(dy, mode);
    for (std::size_t i = layers_.size() - 1; i-- > 0;) g = &layers_[i]->backward(*g, mode);
    return *g;
  }

 private:
  void append(std::unique_ptr<detail::AnyLayer<Scalar>> layer) {
    if (!layers_.empty() && layer->input_dim() != layers_.back()->output_dim())
      throw std::invalid_argument(label_ + ": layer '" + layer->name() + "' takes " +
                                  std::to_string(layer->input_dim()) + " features, but '" +
                                  layers_.back()->name() + "' gives " +
                                  std::to_string(layers_.back()->output_dim()));
    layers_.push_back(std::move(layer));
  }
  const detail::AnyLayer<Scalar>& front() const {
    if (layers_.empty()) throw std::logic_error(label_ + ": has no layers");
    return *layers_.front();
  }
  const detail::AnyLayer<Scalar>& back() const {
    if (layers_.empty()) throw std::logic_error(label_ + ": has no layers");
    return *layers_.back();
  }

  ParameterStore<Scalar>* store_;  // for add() only
  std::string name_;
  std::string label_;
  std::vector<std::unique_ptr<detail::AnyLayer<Scalar>>> layers_;
  Index batch_ = 0;  // batch size of the last forward
};

static_assert(is_layer_v<Sequential<float>> && is_layer_v<Sequential<double>>);

}  // namespace simba
