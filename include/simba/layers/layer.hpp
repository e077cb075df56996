// The one shape every layer and composite meets, and its compile-time check simba::is_layer_v.
#pragma once

#include <string>
#include <type_traits>
#include <utility>

#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

// A layer L (class template over Scalar) is a trainable map from input_dim() x B to
// output_dim() x B (features x batch, one column per sample) with:
//
//   using scalar_type = Scalar;
//   L(ParameterStore<Scalar>& store, std::string name, sizes..., options...)
//       Construction declares the layer's parameter groups in `store`, in a fixed order, named
//       `<name>.<group>` (a composite passes `<name>.<child>` to its children). The store must
//       not be allocated yet; the layer keeps Parameter views that stay valid when the store (or
//       the object owning it) moves. Parameter-free layers (ReLU, RunningNorm, a user's Tanh)
//       declare nothing and may also offer L(std::string name, sizes...).
//   const std::string& name() const;  Index input_dim() const;  Index output_dim() const;
//   void reset_parameters(Rng& rng);   initial values, drawing only from rng
//   const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x);
//       Training: returns the output in a buffer owned by the layer (valid until its next forward)
//       and keeps in the layer what backward needs; the buffers are resized only when the batch
//       changes, so a steady-state forward allocates nothing.
//   Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const;
//       The same function as forward, without caches: safe to call from several threads. Write the
//       maths once in a private const function that both call (forward = predict + keeping what
//       backward needs).
//   const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x);          (optional)
//       predict's result (the same bits) in a buffer owned by the layer, kept apart from
//       forward's caches and resized only when the batch changes: acting (Sac::act at batch 1)
//       between training steps allocates nothing. Not thread-safe; valid until the next infer().
//       Sequential calls it where a layer has it and copies predict's result otherwise.
//   const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy, GradMode mode);
//       After a forward on a batch of the same size: returns dL/dx in a layer-owned buffer and
//       ADDS dL/dparameters into the store's gradients, unless mode is GradMode::kInputOnly, when
//       the store's gradients are left untouched bit for bit.
//   Shapes are checked at every entry point (std::invalid_argument naming the layer).
//   Move-constructible; a layer with parameters is not copyable (its Parameter views are
//   move-only), so a copy can never alias another network's weights.
//
// Why the store at construction rather than a separate declare step: a layer is complete as soon
// as it exists (no half-built state whose use must be refused at run time), the store's layout is
// the members' construction order, which checkpoints and the torch-agreement tests depend on, and
// composites build their children in their member list or in a Sequential with the same call.
//
// A model with several inputs (a critic of observation and action) meets the shape on their
// concatenation along the feature axis, in a stated order: input_dim() is the sum of the widths,
// backward returns the gradient wrt the stacked input, whose row blocks are the gradients wrt each
// input (so one backward serves a loss on the parameters and, with kInputOnly, a loss on one
// input). It may add forward(x1, x2) that stacks them into a buffer it owns (models/critic.hpp).
// A model whose passes take more (a policy's noise, a second upstream gradient) is not a layer but
// is still owned and cloned by Network<> (models/network.hpp).
//
// Composition: Sequential (layers/sequential.hpp) lists a model's layers once; forward, predict,
// backward and reset follow from that list. is_layer_v below checks every member except the
// constructor (whose sizes differ per layer); each layer states `static_assert(is_layer_v<...>)`
// next to its definition.

namespace detail {

template <typename T>
using layer_scalar_t = typename T::scalar_type;

template <typename T, typename = void>
struct is_layer_impl : std::false_type {};

template <typename T>
struct is_layer_impl<
    T, std::void_t<layer_scalar_t<T>, decltype(std::declval<const T&>().name()),
                   decltype(std::declval<const T&>().input_dim()),
                   decltype(std::declval<const T&>().output_dim()),
                   decltype(std::declval<T&>().reset_parameters(std::declval<Rng&>())),
                   decltype(std::declval<T&>().forward(
                       std::declval<const ConstMatrixRef<layer_scalar_t<T>>&>())),
                   decltype(std::declval<const T&>().predict(
                       std::declval<const ConstMatrixRef<layer_scalar_t<T>>&>())),
                   decltype(std::declval<T&>().backward(
                       std::declval<const ConstMatrixRef<layer_scalar_t<T>>&>(), GradMode{}))>> {
  using S = layer_scalar_t<T>;
  using In = const ConstMatrixRef<S>&;
  static constexpr bool value =
      std::is_same_v<decltype(std::declval<const T&>().name()), const std::string&> &&
      std::is_convertible_v<decltype(std::declval<const T&>().input_dim()), Index> &&
      std::is_convertible_v<decltype(std::declval<const T&>().output_dim()), Index> &&
      std::is_same_v<decltype(std::declval<T&>().forward(std::declval<In>())), const Matrix<S>&> &&
      std::is_same_v<decltype(std::declval<const T&>().predict(std::declval<In>())), Matrix<S>> &&
      std::is_same_v<decltype(std::declval<T&>().backward(std::declval<In>(), GradMode{})),
                     const Matrix<S>&> &&
      std::is_move_constructible_v<T>;
};

}  // namespace detail

// True when T meets the layer shape above (all but the constructor).
template <typename T>
struct is_layer : std::bool_constant<detail::is_layer_impl<T>::value> {};
template <typename T>
inline constexpr bool is_layer_v = is_layer<T>::value;

}  // namespace simba
