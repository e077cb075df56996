// Opt-in bfloat16 products for simba/core/gemm.hpp's float functions (oneDNN builds only).
//
//   std::string why;
//   bool on = simba::gemm::set_bf16(true, &why);  // false, with the reason in `why`, if
//   unavailable
//
// When on, every float product (multiply, multiply_add_transposed_rhs, multiply_transposed_lhs)
// rounds its two inputs to bfloat16 (8 significant bits, round to nearest even) and multiplies
// them with oneDNN's matmul primitive, accumulating and writing in float: outputs, gradients and
// the master weights stay float, only the products' inputs lose precision (relative error about
// sqrt(k) 2^-8 of |A||B| per entry, see tests/nn/gemm_bf16_test.cpp). Double products never use it.
// Off by default; the switch is process-wide and meant to be set once at start-up, before products
// run on other threads.
//
// Available when the program is built with SIMBA_USE_ONEDNN and oneDNN finds AVX512_BF16 or AMX
// on the CPU (dnnl::get_effective_cpu_isa(), which DNNL_MAX_CPU_ISA can lower) and an optimised
// (not reference) bf16 matmul kernel for it; otherwise set_bf16(true) returns false, says why, and
// products stay float.
//
// Steady state: primitives are created once per (m, n, k, ldc, accumulate) and cached, per calling
// thread, with their inputs' bf16 buffers and a user scratchpad (dnnl::scratchpad_mode::user) that
// only grow; later calls of a seen shape create nothing and allocate nothing in simba. oneDNN
// itself does: dnnl_primitive_execute calls operator new about 6 times per product (its execution
// context; oneDNN 2.6.3, 19 for three critic-shape products on 1 thread, no malloc or
// posix_memalign besides; the C++ execute() would add a 7th, the vector it copies its argument map
// into, which run() avoids), so a bf16 step is not allocation-free.
//
// Kernels (oneDNN 2.6.3, Zen 5): brg:avx512_core_bf16 when C is dense (ldc = m, what the layers
// pass); gemm:jit when C is a block of a larger matrix (ldc > m). Never ref, else set_bf16 refuses.
#pragma once

#include <atomic>
#include <string>

#ifdef SIMBA_USE_ONEDNN
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <dnnl.hpp>
#include <stdexcept>
#include <vector>

#include "simba/core/gemm_onednn.hpp"
#include "simba/core/types.hpp"
#endif

namespace simba {
namespace gemm {

namespace detail {
inline std::atomic<bool>& bf16_flag() {
  static std::atomic<bool> on{false};
  return on;
}
}  // namespace detail

// Whether float products currently run in bfloat16.
inline bool bf16_enabled() { return detail::bf16_flag().load(std::memory_order_relaxed); }

#ifdef SIMBA_USE_ONEDNN
namespace onednn {
namespace bf16 {

using Bf16 = std::uint16_t;

// Round to nearest even, as oneDNN's own conversion; NaN stays a (quiet) NaN.
inline Bf16 to_bf16(float x) {
  std::uint32_t u;
  std::memcpy(&u, &x, sizeof u);
  if ((u & 0x7fffffffu) > 0x7f800000u) return static_cast<Bf16>((u >> 16) | 0x0040u);
  u += 0x7fffu + ((u >> 16) & 1u);
  return static_cast<Bf16>(u >> 16);
}

inline const dnnl::engine& cpu_engine() {
  static const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

// Which of gemm.hpp's products (they differ in the operands' orientation).
enum class Op { kMultiply, kAddTransposedRhs, kTransposedLhs };

// One cached product C^T (n x m, row stride ldc) = S (n x k) W (k x m) [+ C^T for
// kAddTransposedRhs]. S and W are dense bf16 copies of B and A in their own column-major order
// (B^T or B, A^T or A, as the product needs: the memory descriptors' strides say which), so that
// the conversion reads and writes memory in order and oneDNN does any transposition.
struct Entry {
  Index m, n, k, ldc;
  Op op;
  dnnl::matmul primitive;
  dnnl::memory src, weights, dst, scratchpad;
  // The execution arguments, built once: dnnl::primitive::execute would copy its argument map into
  // a new std::vector on every call, so run() calls the C API with these instead.
  std::vector<dnnl_exec_arg_t> args;
  std::string implementation;
};

// A thread's primitives and buffers (thread_local: products on several threads, e.g. predict
// while acting, need no lock).
struct ThreadState {
  dnnl::stream stream{cpu_engine()};
  std::vector<Entry> entries;
  std::vector<Bf16> src, weights;
  std::vector<unsigned char> scratchpad;
};

inline ThreadState& thread_state() {
  thread_local ThreadState state;
  return state;
}

inline Entry& entry_for(Index m, Index n, Index k, Index ldc, Op op) {
  ThreadState& t = thread_state();
  for (Entry& e : t.entries)
    if (e.m == m && e.n == n && e.k == k && e.ldc == ldc && e.op == op) return e;
  using dt = dnnl::memory::data_type;
  using dims = dnnl::memory::dims;
  // S = B^T from B (k x n, dense): S(j, p) at p + j k; S = B from B (n x k): at j + p n.
  const dims src_strides = op == Op::kAddTransposedRhs ? dims{1, n} : dims{k, 1};
  // W = A^T from A (m x k, dense): W(p, i) at i + p m; W = A from A (k x m): at p + i k.
  const dims weights_strides = op == Op::kTransposedLhs ? dims{1, k} : dims{m, 1};
  const dnnl::memory::desc src_md(dims{n, k}, dt::bf16, src_strides);
  const dnnl::memory::desc weights_md(dims{k, m}, dt::bf16, weights_strides);
  const dnnl::memory::desc dst_md(dims{n, m}, dt::f32, dims{ldc, 1});
  dnnl::primitive_attr attr;
  attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
  if (op == Op::kAddTransposedRhs) {
    dnnl::post_ops ops;
    ops.append_sum(1.0f);
    attr.set_post_ops(ops);
  }
  const dnnl::matmul::primitive_desc pd(dnnl::matmul::desc(src_md, weights_md, dst_md), attr,
                                        cpu_engine());
  Entry e{m, n, k, ldc, op, dnnl::matmul(pd), {}, {}, {}, {}, {}, pd.impl_info_str()};
  const dnnl::engine& engine = cpu_engine();
  e.src = dnnl::memory(src_md, engine, nullptr);
  e.weights = dnnl::memory(weights_md, engine, nullptr);
  e.dst = dnnl::memory(dst_md, engine, nullptr);
  e.args = {{DNNL_ARG_SRC, e.src.get()},
            {DNNL_ARG_WEIGHTS, e.weights.get()},
            {DNNL_ARG_DST, e.dst.get()}};
  const std::size_t scratch_bytes = pd.scratchpad_desc().get_size();
  if (scratch_bytes > 0) {
    e.scratchpad = dnnl::memory(pd.scratchpad_desc(), engine, nullptr);
    e.args.push_back({DNNL_ARG_SCRATCHPAD, e.scratchpad.get()});
    if (t.scratchpad.size() < scratch_bytes) t.scratchpad.resize(scratch_bytes);
  }
  const std::size_t src_size = static_cast<std::size_t>(n * k),
                    weights_size = static_cast<std::size_t>(k * m);
  if (t.src.size() < src_size) t.src.resize(src_size);
  if (t.weights.size() < weights_size) t.weights.resize(weights_size);
  t.entries.push_back(std::move(e));
  return t.entries.back();
}

// Copies a column-major rows x cols float matrix (outer stride ld) into dense bf16, in order.
inline void convert(const float* x, Index rows, Index cols, Index ld, Bf16* out) {
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i) out[i + j * rows] = to_bf16(x[i + j * ld]);
}

// C (m x n) from A (a_rows x a_cols) and B (b_rows x b_cols), column-major, as `op` says.
inline void run(Op op, const float* a, Index a_rows, Index a_cols, Index lda, const float* b,
                Index b_rows, Index b_cols, Index ldb, float* c, Index m, Index n, Index k,
                Index ldc) {
  if (m == 0 || n == 0) return;
  if (k == 0) {
    if (op != Op::kAddTransposedRhs)
      for (Index j = 0; j < n; ++j)
        for (Index i = 0; i < m; ++i) c[i + j * ldc] = 0.0f;
    return;
  }
  Entry& e = entry_for(m, n, k, ldc, op);
  ThreadState& t = thread_state();
  convert(b, b_rows, b_cols, ldb, t.src.data());
  convert(a, a_rows, a_cols, lda, t.weights.data());
  e.src.set_data_handle(t.src.data());
  e.weights.set_data_handle(t.weights.data());
  e.dst.set_data_handle(c);
  if (e.scratchpad) e.scratchpad.set_data_handle(t.scratchpad.data());
  follow_eigen_threads();
  dnnl::error::wrap_c_api(dnnl_primitive_execute(e.primitive.get(), t.stream.get(),
                                                 static_cast<int>(e.args.size()), e.args.data()),
                          "simba::gemm (oneDNN bf16): could not execute the matmul");
  t.stream.wait();
}

// Column-major, as gemm_onednn.hpp's functions.
// C = A B (A: m x k, B: k x n).
inline void multiply(const float* a, Index lda, const float* b, Index ldb, float* c, Index ldc,
                     Index m, Index n, Index k) {
  run(Op::kMultiply, a, m, k, lda, b, k, n, ldb, c, m, n, k, ldc);
}
// C += A B^T (A: m x k, B: n x k).
inline void multiply_add_transposed_rhs(const float* a, Index lda, const float* b, Index ldb,
                                        float* c, Index ldc, Index m, Index n, Index k) {
  run(Op::kAddTransposedRhs, a, m, k, lda, b, n, k, ldb, c, m, n, k, ldc);
}
// C = A^T B (A: k x m, B: k x n).
inline void multiply_transposed_lhs(const float* a, Index lda, const float* b, Index ldb, float* c,
                                    Index ldc, Index m, Index n, Index k) {
  run(Op::kTransposedLhs, a, k, m, lda, b, k, n, ldb, c, m, n, k, ldc);
}

// The name of the oneDNN implementation that runs product `op` with C m x n (outer stride ldc)
// and inner dimension k (creating its primitive on this thread if needed), e.g.
// "brg:avx512_core_bf16".
inline std::string implementation(Op op, Index m, Index n, Index k, Index ldc) {
  return entry_for(m, n, k, ldc, op).implementation;
}

// Empty if bf16 products can run here, else why not.
inline std::string unavailable_reason() {
  const auto isa = static_cast<unsigned>(dnnl::get_effective_cpu_isa());
  const auto needed = static_cast<unsigned>(dnnl::cpu_isa::avx512_core_bf16);
  if ((isa & needed) != needed) {
    return "oneDNN finds no AVX512_BF16 or AMX on this CPU (effective ISA 0x" + [isa] {
      char buffer[16];
      std::snprintf(buffer, sizeof buffer, "%x", isa);
      return std::string(buffer);
    }() + ", see DNNL_MAX_CPU_ISA); products stay float";
  }
  try {
    const std::string impl = implementation(Op::kMultiply, 64, 64, 64, 64);
    if (impl.rfind("ref", 0) == 0) {
      return "oneDNN has only its reference kernel (" + impl +
             ") for bf16 matmul here; products stay float";
    }
  } catch (const dnnl::error& e) {
    return std::string("oneDNN cannot create a bf16 matmul here (") + e.what() +
           "); products stay float";
  }
  return "";
}

}  // namespace bf16
}  // namespace onednn
#endif  // SIMBA_USE_ONEDNN

// Asks for bfloat16 float products (on = true) or float ones (false). Returns whether bf16 is now
// in effect; when asked for and unavailable, returns false and, if `reason` is given, stores why
// (an empty string otherwise). Asking for false always succeeds.
inline bool set_bf16(bool on, std::string* reason = nullptr) {
  std::string why;
  if (on) {
#ifdef SIMBA_USE_ONEDNN
    why = onednn::bf16::unavailable_reason();
#else
    why =
        "simba was built without SIMBA_USE_ONEDNN (bf16 products need oneDNN); products stay "
        "float";
#endif
    if (!why.empty()) on = false;
  }
  detail::bf16_flag().store(on, std::memory_order_relaxed);
  if (reason != nullptr) *reason = why;
  return on;
}

}  // namespace gemm
}  // namespace simba
