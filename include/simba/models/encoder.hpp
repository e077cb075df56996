// The interface SAC uses to hold a SimBa or an MLP encoder chosen at run time.
#pragma once

#include <string>

#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

// A trainable map from input_dim() x B to output_dim() x B with the layer contract: forward()
// caches what backward() needs and returns a buffer owned by the encoder (valid until the next
// forward); predict() const keeps no cache; backward(dY) returns dX and adds parameter gradients
// into the encoder's ParameterStore unless mode is kInputOnly; infer() is predict into a buffer
// owned by the encoder (apart from forward's), allocation-free in steady state. Every encoder meets
// the layer shape (layers/layer.hpp); this base lets a network hold one chosen at run time.
template <typename Scalar>
class Encoder {
 public:
  using scalar_type = Scalar;

  virtual ~Encoder() = default;

  virtual const std::string& name() const = 0;
  virtual Index input_dim() const = 0;
  virtual Index output_dim() const = 0;
  virtual void reset_parameters(Rng& rng) = 0;
  virtual const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) = 0;
  virtual Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const = 0;
  // The library's encoders override this with an allocation-free pass. The default, for an
  // encoder written before infer() existed, copies predict()'s result: correct, but it allocates.
  virtual const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) {
    inference_ = predict(x);
    return inference_;
  }

  // Non-virtual so the default argument is the same whichever type the call names.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    return backward_impl(dy, mode);
  }

 protected:
  Encoder() = default;
  // Encoders view a store: never copied (that would alias the weights); derived classes move.
  Encoder(const Encoder&) = delete;
  Encoder& operator=(const Encoder&) = delete;
  Encoder(Encoder&&) noexcept = default;
  Encoder& operator=(Encoder&&) noexcept = default;

  virtual const Matrix<Scalar>& backward_impl(const ConstMatrixRef<Scalar>& dy, GradMode mode) = 0;

 private:
  Matrix<Scalar> inference_;  // the default infer()'s result
};

}  // namespace simba
