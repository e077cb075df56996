// refusal(f): the WeightsError that f() throws, for tests that check a refusal's kind and message.
#pragma once

#include <gtest/gtest.h>

#include "simba/io/tensor.hpp"

namespace simba::testing {

// A test failure (and an empty error) if f() throws no WeightsError.
template <typename F>
WeightsError refusal(F f) {
  try {
    f();
  } catch (const WeightsError& e) {
    return e;
  }
  ADD_FAILURE() << "no WeightsError";
  return WeightsError(WeightsErrorKind::kIo, "", "");
}

}  // namespace simba::testing
