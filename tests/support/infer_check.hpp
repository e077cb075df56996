// The infer() contract (layers/layer.hpp) checked for one layer: predict()'s bits at two batch
// sizes (and back to the first, through the resized buffer), and forward()'s caches left alone
// (a backward after an infer() is the backward of its own forward).
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <initializer_list>

#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "support/gradient_check.hpp"

namespace simba::testing {

// The same shape and the same bytes (so -0 and 0, or two NaNs' payloads, are told apart).
template <typename A, typename B>
::testing::AssertionResult same_bits(const A& a, const B& b) {
  using S = typename A::Scalar;
  if (a.rows() != b.rows() || a.cols() != b.cols())
    return ::testing::AssertionFailure() << "shapes differ: " << a.rows() << "x" << a.cols()
                                         << " against " << b.rows() << "x" << b.cols();
  for (Index j = 0; j < a.cols(); ++j)
    for (Index i = 0; i < a.rows(); ++i) {
      const S x = a(i, j), y = b(i, j);
      if (std::memcmp(&x, &y, sizeof(S)) != 0)
        return ::testing::AssertionFailure() << "(" << i << ", " << j << "): " << x << " vs " << y;
    }
  return ::testing::AssertionSuccess();
}

// For a layer (double or float) with infer(): at batch sizes 1 and 5, then 1 again, infer(x)
// has predict(x)'s bits, with a forward() on a third batch size (3) in between, whose
// backward (input only, so no gradient is added) is unchanged by the infer() calls.
template <typename Layer>
void expect_infer_matches_predict(Layer& layer, Rng& rng) {
  using S = typename Layer::scalar_type;
  const Matrix<S> x_train = random_matrix(layer.input_dim(), 3, rng).template cast<S>();
  const Matrix<S> dy = random_matrix(layer.output_dim(), 3, rng).template cast<S>();
  layer.forward(x_train);
  const Matrix<S> dx_before = layer.backward(dy, GradMode::kInputOnly);
  layer.forward(x_train);
  for (const Index batch : {1, 5, 1}) {
    const Matrix<S> x = random_matrix(layer.input_dim(), batch, rng).template cast<S>();
    const Matrix<S>& y = layer.infer(x);
    EXPECT_TRUE(same_bits(y, layer.predict(x))) << "batch " << batch;
  }
  EXPECT_TRUE(same_bits(layer.backward(dy, GradMode::kInputOnly), dx_before))
      << "infer() changed forward()'s caches";
}

}  // namespace simba::testing
