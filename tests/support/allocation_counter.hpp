// Counts heap allocations made inside a measured region, for tests of the no-allocation rule.
//
// Two sources are counted:
//   - every replaceable global operator new (plain, array, nothrow, aligned), which is how
//     std::string, std::vector and friends allocate;
//   - Eigen's own heap allocations (Matrix storage, GEMM packing buffers), which call std::malloc
//     directly and so bypass operator new. Eigen reports them through EIGEN_RUNTIME_NO_MALLOC: once
//     Eigen::internal::set_is_malloc_allowed(false), each allocation fails an eigen_assert, which
//     this header routes to a counter instead of aborting (in every build type: eigen_assert is
//     defined here, so NDEBUG does not silence it). Any other failed Eigen assertion aborts.
//
// Requirements: include this header before any Eigen or simba header (it configures Eigen), and
// in exactly one translation unit of a program (it defines the replacement operators).
// To find the call that allocates: `break simba_test::on_counted_allocation` in gdb.
#pragma once

#ifdef EIGEN_WORLD_VERSION
#error "support/allocation_counter.hpp must be included before any Eigen header"
#endif

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

namespace simba_test {

struct AllocationCounts {
  long operator_new = 0;  // calls of a global operator new
  long eigen_heap = 0;    // heap allocations by Eigen (std::malloc, bypassing operator new)
  long total() const { return operator_new + eigen_heap; }
};

namespace detail {

inline std::atomic<bool> armed{false};
inline std::atomic<long> operator_new_calls{0};
inline std::atomic<long> eigen_heap_calls{0};

}  // namespace detail

// Called once per counted allocation, from the allocating thread; a place for a breakpoint.
[[gnu::noinline]] inline void on_counted_allocation() { asm volatile(""); }

inline void count_operator_new() {
  if (!detail::armed.load(std::memory_order_relaxed)) return;
  detail::operator_new_calls.fetch_add(1, std::memory_order_relaxed);
  on_counted_allocation();
}

// Target of eigen_assert. Eigen's malloc check is the only assertion expected to fail.
inline void eigen_assert_hook(bool ok, const char* expression, const char* file, int line) {
  if (ok) return;
  if (std::strstr(expression, "heap allocation is forbidden") != nullptr) {
    detail::eigen_heap_calls.fetch_add(1, std::memory_order_relaxed);
    on_counted_allocation();
    return;
  }
  std::fprintf(stderr, "%s:%d: Eigen assertion failed: %s\n", file, line, expression);
  std::abort();
}

}  // namespace simba_test

#define EIGEN_RUNTIME_NO_MALLOC
#define eigen_assert(x) \
  ::simba_test::eigen_assert_hook(static_cast<bool>(x), #x, __FILE__, __LINE__)

#include <Eigen/Core>

namespace simba_test {

// Runs f() and returns the allocations it made. Not reentrant; f may use Eigen's threads.
template <typename F>
AllocationCounts count_allocations(F&& f) {
  struct Disarm {
    ~Disarm() {
      detail::armed.store(false);
      Eigen::internal::set_is_malloc_allowed(true);
    }
  };
  detail::operator_new_calls.store(0);
  detail::eigen_heap_calls.store(0);
  {
    Disarm disarm;
    Eigen::internal::set_is_malloc_allowed(false);
    detail::armed.store(true);
    f();
  }
  return {detail::operator_new_calls.load(), detail::eigen_heap_calls.load()};
}

// The harness the allocation tests share (no_allocation_test.cpp, v2_no_allocation_test.cpp,
// offpolicy_no_allocation_test.cpp).

// "N operator new, M Eigen heap", for failure messages.
inline std::string describe(const AllocationCounts& c) {
  return std::to_string(c.operator_new) + " operator new, " + std::to_string(c.eigen_heap) +
         " Eigen heap";
}

// Restores Eigen's thread count on scope exit.
class EigenThreads {
 public:
  explicit EigenThreads(int n) : saved_(Eigen::nbThreads()) { Eigen::setNbThreads(n); }
  ~EigenThreads() { Eigen::setNbThreads(saved_); }
  EigenThreads(const EigenThreads&) = delete;
  EigenThreads& operator=(const EigenThreads&) = delete;

 private:
  int saved_;
};

// Warm-up step, then the allocations of one more step. `net` has float step() (the step's loss
// or objective) and store() (its parameter store); checks the measured step trained.
template <typename Network>
AllocationCounts steady_state_step_allocations(Network& net) {
  net.step();
  const auto before = net.store().values();  // a copy
  float result = 0;
  const AllocationCounts counts = count_allocations([&] { result = net.step(); });
  EXPECT_TRUE(std::isfinite(result));
  EXPECT_GT((net.store().values() - before).cwiseAbs().maxCoeff(), 0.0f)
      << "the measured step did not change the parameters";
  return counts;
}

namespace detail {

inline void* allocate(std::size_t size) {
  count_operator_new();
  return std::malloc(size == 0 ? 1 : size);
}

inline void* allocate_aligned(std::size_t size, std::align_val_t alignment) {
  count_operator_new();
  const auto align = static_cast<std::size_t>(alignment);
  // std::aligned_alloc wants a size that is a positive multiple of the alignment.
  const std::size_t rounded = (size == 0 ? align : (size + align - 1) / align * align);
  return std::aligned_alloc(align, rounded);
}

inline void* throw_if_null(void* p) {
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

}  // namespace detail
}  // namespace simba_test

// Replacement global allocation functions ([new.delete]); deallocation goes to std::free, which
// accepts both std::malloc and std::aligned_alloc memory.
void* operator new(std::size_t size) {
  return simba_test::detail::throw_if_null(simba_test::detail::allocate(size));
}
void* operator new[](std::size_t size) {
  return simba_test::detail::throw_if_null(simba_test::detail::allocate(size));
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  return simba_test::detail::allocate(size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return simba_test::detail::allocate(size);
}
void* operator new(std::size_t size, std::align_val_t alignment) {
  return simba_test::detail::throw_if_null(simba_test::detail::allocate_aligned(size, alignment));
}
void* operator new[](std::size_t size, std::align_val_t alignment) {
  return simba_test::detail::throw_if_null(simba_test::detail::allocate_aligned(size, alignment));
}
void* operator new(std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return simba_test::detail::allocate_aligned(size, alignment);
}
void* operator new[](std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return simba_test::detail::allocate_aligned(size, alignment);
}

// GCC 12 inlines these replacements into callers of operator new and then reports free() on a
// pointer from operator new (-Wmismatched-new-delete); the pair is matched here by construction,
// since every replacement operator new above allocates with malloc / aligned_alloc.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
