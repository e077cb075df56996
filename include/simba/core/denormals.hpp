// Scoped flush-to-zero: subnormal ("denormal") floating-point numbers treated as zero while a scope
// runs, so that optimiser moments decaying towards zero do not cost microcode assists.
#pragma once

#include <cstdint>
#include <limits>

#include "simba/core/types.hpp"

#if defined(__SSE__) || defined(_M_X64) || (defined(_M_IX86_FP) && _M_IX86_FP >= 1)
#include <xmmintrin.h>
#define SIMBA_DENORMALS_X86 1
#elif defined(__aarch64__) && (defined(__GNUC__) || defined(__clang__))
#define SIMBA_DENORMALS_AARCH64 1
#endif

namespace simba {

// While an object of this type lives, the calling thread runs with subnormal results flushed to
// zero and subnormal inputs read as zero; its destructor restores the thread's previous
// floating-point control state exactly (also when the scope exits by an exception), so callers see
// no change. Scopes nest.
//
// Why: on Intel cores an arithmetic operation with a subnormal input or result takes a microcode
// assist of about a hundred cycles. Adam's moment estimates of parameters whose gradients are
// (nearly) zero decay geometrically into the subnormal range and stay there for thousands of
// steps; measured on an Intel Xeon, AdamW took 28% of a small SAC run with them and 4% without.
// Every value an update can produce in the subnormal range (below 1.18e-38 in float, 2.2e-308 in
// double) is far below anything that changes a parameter, so flushing it changes no learning.
//
// Where: x86 (SSE's MXCSR bits FTZ and DAZ) and AArch64 (FPCR.FZ, which flushes both). Elsewhere
// `supported` is false and the scope does nothing; AdamW then flushes its stored moments explicitly
// (flush_subnormals below), so its state still never stays subnormal.
//
// The state is per thread: worker threads that a BLAS library or OpenMP starts keep their own.
// Used by AdamW::step and Sac::update; user code may open one around its own update.
class FlushDenormalsScope {
 public:
#if defined(SIMBA_DENORMALS_X86) || defined(SIMBA_DENORMALS_AARCH64)
  static constexpr bool supported = true;
#else
  static constexpr bool supported = false;
#endif

  // enabled == false makes the scope a no-op (for callers that let users opt out).
  explicit FlushDenormalsScope(bool enabled = true) : enabled_(enabled) {
    if (!enabled_) return;
#if defined(SIMBA_DENORMALS_X86)
    saved_ = _mm_getcsr();
    _mm_setcsr(static_cast<unsigned>(saved_) | kFlushToZero | kDenormalsAreZero);
#elif defined(SIMBA_DENORMALS_AARCH64)
    std::uint64_t fpcr;
    __asm__ __volatile__("mrs %0, fpcr" : "=r"(fpcr));
    saved_ = fpcr;
    fpcr |= kFlushToZero;
    __asm__ __volatile__("msr fpcr, %0" : : "r"(fpcr));
#endif
  }

  ~FlushDenormalsScope() {
    if (!enabled_) return;
#if defined(SIMBA_DENORMALS_X86)
    _mm_setcsr(static_cast<unsigned>(saved_));
#elif defined(SIMBA_DENORMALS_AARCH64)
    const std::uint64_t fpcr = saved_;
    __asm__ __volatile__("msr fpcr, %0" : : "r"(fpcr));
#endif
  }

  FlushDenormalsScope(const FlushDenormalsScope&) = delete;
  FlushDenormalsScope& operator=(const FlushDenormalsScope&) = delete;

 private:
#if defined(SIMBA_DENORMALS_X86)
  static constexpr unsigned kFlushToZero = 0x8000;     // MXCSR.FZ
  static constexpr unsigned kDenormalsAreZero = 0x40;  // MXCSR.DAZ
#elif defined(SIMBA_DENORMALS_AARCH64)
  static constexpr std::uint64_t kFlushToZero = std::uint64_t{1} << 24;  // FPCR.FZ
#endif
  bool enabled_;
  std::uint64_t saved_ = 0;
};

// Whether the calling thread currently flushes subnormals (both FTZ and DAZ on x86, FZ on
// AArch64); false where FlushDenormalsScope is not supported.
inline bool flushing_denormals() {
#if defined(SIMBA_DENORMALS_X86)
  return (_mm_getcsr() & 0x8040u) == 0x8040u;
#elif defined(SIMBA_DENORMALS_AARCH64)
  std::uint64_t fpcr;
  __asm__ __volatile__("mrs %0, fpcr" : "=r"(fpcr));
  return (fpcr >> 24) & 1u;
#else
  return false;
#endif
}

// x[i] = 0 where |x[i]| is below the smallest normal number of Scalar; other values unchanged.
// The portable way to keep a state out of the subnormal range where no scope is supported.
template <typename Scalar>
void flush_subnormals(Scalar* x, Index n) {
  const Scalar smallest = std::numeric_limits<Scalar>::min();
  for (Index i = 0; i < n; ++i) x[i] = (x[i] < smallest && x[i] > -smallest) ? Scalar(0) : x[i];
}

}  // namespace simba
