// Network<Model>: a model together with the parameter store it views, as one movable value.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

// Owns a ParameterStore and a Model (any type meeting the layer shape of layers/layer.hpp: a
// Linear, a SimbaEncoder, a Sequential of your own layers) built on it.
//   - A value: it can be returned from a function and kept in a std::vector; moving it is cheap
//     and noexcept and keeps every layer's view valid (the store's table is on the heap).
//   - Never copied by accident: the copy operations are deleted. clone() is the explicit deep
//     copy: the builder runs again on a fresh store (same names, shapes and order), then the
//     values and gradients are copied; the two networks then change independently. Training
//     caches are not copied (run forward before backward on the clone), nor is state outside the
//     store: a model holding a RunningNorm gets fresh statistics.
//   - forward/predict/backward/reset_parameters/input_dim/output_dim forward to the model.
//
//   auto make = [](ParameterStore<float>& s) {
//     Sequential<float> m(s, "net");
//     m.add<Linear<float>>("fc0", 4, 64);
//     m.add<ReLU<float>>("relu0", 64);
//     return m;
//   };
//   Network<Sequential<float>> online(make, rng);
//   auto target = online.clone();
//
// The builder is kept (shared, immutable) for clone(); capture sizes by value, not by reference.
template <typename Model>
class Network {
 public:
  using scalar_type = typename Model::scalar_type;
  using Scalar = scalar_type;
  using Builder = std::function<Model(ParameterStore<Scalar>&)>;

  // Builds the model on a fresh store, allocates it and draws the initial values from rng.
  Network(Builder build, Rng& rng)
      : Network(std::make_shared<const Builder>(std::move(build)), nullptr) {
    model_.reset_parameters(rng);
  }

  Network(const Network&) = delete;
  Network& operator=(const Network&) = delete;
  Network(Network&&) noexcept = default;
  Network& operator=(Network&&) noexcept = default;

  // A deep copy with independent parameters (see above).
  Network clone() const {
    Network copy(build_, nullptr);
    copy.store_.values() = store_.values();
    copy.store_.grads() = store_.grads();
    return copy;
  }

  Model& model() { return model_; }
  const Model& model() const { return model_; }
  ParameterStore<Scalar>& params() { return store_; }
  const ParameterStore<Scalar>& params() const { return store_; }

  const std::string& name() const { return model_.name(); }
  Index input_dim() const { return model_.input_dim(); }
  Index output_dim() const { return model_.output_dim(); }
  void reset_parameters(Rng& rng) { model_.reset_parameters(rng); }
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) { return model_.forward(x); }
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const { return model_.predict(x); }
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return model_.backward(dy, mode);
  }

 private:
  Network(std::shared_ptr<const Builder> build, std::nullptr_t)
      : build_(std::move(build)), model_((*build_)(store_)) {
    store_.allocate();
  }

  std::shared_ptr<const Builder> build_;
  ParameterStore<Scalar> store_;  // declared before model_: the model declares into it
  Model model_;
};

// Network<Model> whose builder is Model(store, args...), with args copied into the builder.
//   auto critic = make_network<SimbaEncoder<float>>(rng, "critic", 20, 128, 2);
template <typename Model, typename... Args>
Network<Model> make_network(Rng& rng, Args... args) {
  static_assert(is_layer_v<Model>, "make_network: Model does not meet the layer shape");
  return Network<Model>(
      [args...](ParameterStore<typename Model::scalar_type>& store) {
        return Model(store, args...);
      },
      rng);
}

}  // namespace simba
