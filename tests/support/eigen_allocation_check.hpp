// Detects Eigen heap allocations at run time, for the environments' no-allocation tests: with
// EIGEN_RUNTIME_NO_MALLOC and allocation switched off, Eigen's allocation check fails its
// assertion, which throws here in every build type. Include it before any other header (it
// configures Eigen), in a test program that needs only Eigen's allocations counted (the counting
// operator new of support/allocation_counter.hpp covers everything else).
#pragma once

#ifdef EIGEN_WORLD_VERSION
#error "support/eigen_allocation_check.hpp must be included before any Eigen header"
#endif

#include <stdexcept>
#define EIGEN_RUNTIME_NO_MALLOC
#define eigen_assert(x)                                                \
  do {                                                                 \
    if (!(x)) throw std::runtime_error("Eigen assertion failed: " #x); \
  } while (false)
#include <Eigen/Core>

namespace simba_test {

// Runs f() with Eigen's heap allocation forbidden; returns 1 if f allocated (the first allocation
// throws out of f), 0 otherwise.
template <typename F>
int count_eigen_allocations(F&& f) {
  Eigen::internal::set_is_malloc_allowed(false);
  int allocations = 0;
  try {
    f();
  } catch (const std::runtime_error&) {
    allocations = 1;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  return allocations;
}

}  // namespace simba_test
