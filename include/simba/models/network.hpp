// Network<Model>: a model together with the parameter store it views, as one movable value.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <utility>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

namespace detail {

// What Network<Model> holds besides the model: its builder (for clone()) and the store the model
// views. A base so that it is constructed before the model, which registers into the store.
template <typename Model>
struct NetworkStorage {
  using Scalar = typename Model::scalar_type;
  using Builder = std::function<Model(ParameterStore<Scalar>&)>;

  explicit NetworkStorage(std::shared_ptr<const Builder> build)
      : network_build_(std::move(build)) {}

  std::shared_ptr<const Builder> network_build_;
  ParameterStore<Scalar> network_store_;
};

}  // namespace detail

// Owns a ParameterStore and a Model built on it: a Linear, a SimbaEncoder, a Sequential of your
// own layers (anything meeting the layer shape of layers/layer.hpp), or a model that is not a
// layer because its passes take more than one input or gradient (ActorModel with a stochastic
// head, GaussianActorModel). Network<Model> IS the model (it derives from it publicly), so every
// pass and accessor of the model is called on the network directly (actor.forward(obs, noise),
// actor.log_prob(), critic.infer(x)); it adds what owning the store gives:
//   - params(): the store (one contiguous value and gradient vector, for AdamW, Polyak averaging,
//     checkpoints); model(): the model as its own type.
//   - A value: it can be returned from a function and kept in a std::vector; moving it is cheap
//     and noexcept and keeps every layer's view valid (the store's table is on the heap).
//   - Never copied by accident: the copy operations are deleted. clone() is the explicit deep
//     copy: the builder runs again on a fresh store (same names, shapes and order), then the
//     values and gradients are copied; the two networks then change independently. Training
//     caches are not copied (run forward before backward on the clone), nor is state outside the
//     store: a model holding a RunningNorm gets fresh statistics.
// Construction builds the model (it declares its parameters), allocates the store (all values
// zero) and then calls the model's reset_parameters(rng) once: the store's layout is the model's
// declaration order, the initial values its reset order.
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
// A named network type (Actor, Critic) derives from Network<ItsModel> with a constructor from its
// sizes and a converting constructor from Network<ItsModel>&&, so clone() serves it too.
// Model must be a class that is not final; members named params, model or clone of the model are
// hidden by the network's.
template <typename Model>
class Network : private detail::NetworkStorage<Model>, public Model {
  using Storage = detail::NetworkStorage<Model>;

 public:
  using model_type = Model;
  using scalar_type = typename Model::scalar_type;
  using Scalar = scalar_type;
  using Builder = typename Storage::Builder;

  // Builds the model on a fresh store, allocates it and draws the initial values from rng.
  Network(Builder build, Rng& rng)
      : Network(std::make_shared<const Builder>(std::move(build)), nullptr) {
    Model::reset_parameters(rng);
  }

  Network(const Network&) = delete;
  Network& operator=(const Network&) = delete;
  Network(Network&&) noexcept = default;
  Network& operator=(Network&&) noexcept = default;
  ~Network() = default;

  // A deep copy with independent parameters (see above).
  Network clone() const {
    Network copy(this->network_build_, nullptr);
    copy.network_store_.values() = this->network_store_.values();
    copy.network_store_.grads() = this->network_store_.grads();
    return copy;
  }

  Model& model() { return *this; }
  const Model& model() const { return *this; }
  ParameterStore<Scalar>& params() { return this->network_store_; }
  const ParameterStore<Scalar>& params() const { return this->network_store_; }

 private:
  // Built and allocated, parameters zero.
  Network(std::shared_ptr<const Builder> build, std::nullptr_t)
      : Storage(std::move(build)), Model((*this->network_build_)(this->network_store_)) {
    this->network_store_.allocate();
  }
};

// The builder Model(store, args...), with args copied into it: what make_network and the named
// network types pass to Network's constructor.
template <typename Model, typename... Args>
typename Network<Model>::Builder builder_of(Args... args) {
  return [args...](ParameterStore<typename Model::scalar_type>& store) {
    return Model(store, args...);
  };
}

// Network<Model> whose builder is Model(store, args...), with args copied into the builder.
//   auto critic = make_network<SimbaEncoder<float>>(rng, "critic", 20, 128, 2);
template <typename Model, typename... Args>
Network<Model> make_network(Rng& rng, Args... args) {
  static_assert(is_layer_v<Model>, "make_network: Model does not meet the layer shape");
  return Network<Model>(builder_of<Model>(std::move(args)...), rng);
}

}  // namespace simba
