// The GEMMs a network's forward+backward performs, runnable through Eigen, OpenBLAS's
// cblas_sgemm or oneDNN's dnnl_sgemm: the ceiling each network benchmark is compared against.
// Where CMake found OpenBLAS (oneDNN) it defines SIMBA_BENCH_OPENBLAS (SIMBA_BENCH_ONEDNN) and
// links it directly (benchmarks/CMakeLists.txt), whatever SIMBA_USE_BLAS and SIMBA_USE_ONEDNN say;
// without them only the Eigen column exists (gemm_backends() lists what this build has; running a
// missing backend throws).
#pragma once

#ifdef SIMBA_BENCH_OPENBLAS
#include <cblas.h>
#endif
#ifdef SIMBA_BENCH_ONEDNN
#include <dnnl.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#endif

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bench_support.hpp"
#include "simba/core/gemm_bf16.hpp"

namespace simba_bench {

#ifdef SIMBA_BENCH_OPENBLAS
inline constexpr bool kHaveOpenBlas = true;
#else
inline constexpr bool kHaveOpenBlas = false;
#endif
#ifdef SIMBA_BENCH_ONEDNN
inline constexpr bool kHaveOneDnn = true;
#else
inline constexpr bool kHaveOneDnn = false;
#endif

// Eigen's own products (raw expressions, not simba::gemm: in a SIMBA_USE_BLAS build they go to
// OpenBLAS too), cblas_sgemm, dnnl_sgemm (row-major, called on the transposes as
// simba/core/gemm_onednn.hpp does), and simba's bf16 products (simba/core/gemm_bf16.hpp: the
// inputs' conversion to bf16 included), in SIMBA_USE_ONEDNN builds on a CPU where set_bf16 works.
enum class Backend { kEigen, kOpenBlas, kOneDnn, kOneDnnBf16 };

inline std::string backend_name(Backend b) {
  switch (b) {
    case Backend::kEigen:
      return "eigen";
    case Backend::kOpenBlas:
      return "openblas";
    case Backend::kOneDnn:
      return "onednn";
    case Backend::kOneDnnBf16:
      return "onednn_bf16";
  }
  return "?";
}

// The GEMM backends this build can time: Eigen always, OpenBLAS and oneDNN where they were found.
inline std::vector<Backend> gemm_backends() {
  std::vector<Backend> backends{Backend::kEigen};
  if (kHaveOpenBlas) backends.push_back(Backend::kOpenBlas);
  if (kHaveOneDnn) backends.push_back(Backend::kOneDnn);
#ifdef SIMBA_USE_ONEDNN
  std::string why;
  if (simba::gemm::set_bf16(true, &why)) backends.push_back(Backend::kOneDnnBf16);
  simba::gemm::set_bf16(false);
#endif
  return backends;
}

// The operands of one GEMM, allocated once.
struct Operands {
  Gemm g;
  Mat a, b, c;
  explicit Operands(const Gemm& gemm) : g(gemm) {
    const bool ta = g.op == Op::kTN, tb = g.op == Op::kNT;
    a = random_matrix(ta ? g.k : g.m, ta ? g.m : g.k, 31);
    b = random_matrix(tb ? g.n : g.k, tb ? g.k : g.n, 32);
    c = Mat::Zero(g.m, g.n);
  }

  void run_eigen() {
    switch (g.op) {
      case Op::kNN:
        if (g.accumulate)
          c.noalias() += a * b;
        else
          c.noalias() = a * b;
        break;
      case Op::kNT:
        if (g.accumulate)
          c.noalias() += a * b.transpose();
        else
          c.noalias() = a * b.transpose();
        break;
      case Op::kTN:
        if (g.accumulate)
          c.noalias() += a.transpose() * b;
        else
          c.noalias() = a.transpose() * b;
        break;
    }
  }

  void run_openblas() {
#ifndef SIMBA_BENCH_OPENBLAS
    throw std::logic_error("gemm_sets: this build has no OpenBLAS (SIMBA_BENCH_OPENBLAS unset)");
#else
    const CBLAS_TRANSPOSE ta = g.op == Op::kTN ? CblasTrans : CblasNoTrans;
    const CBLAS_TRANSPOSE tb = g.op == Op::kNT ? CblasTrans : CblasNoTrans;
    cblas_sgemm(CblasColMajor, ta, tb, static_cast<blasint>(g.m), static_cast<blasint>(g.n),
                static_cast<blasint>(g.k), 1.0f, a.data(), static_cast<blasint>(a.rows()), b.data(),
                static_cast<blasint>(b.rows()), g.accumulate ? 1.0f : 0.0f, c.data(),
                static_cast<blasint>(c.rows()));
#endif
  }

  // Column-major C = op(A) op(B) as row-major C^T = op(B)^T op(A)^T (see gemm_onednn.hpp).
  void run_onednn() {
#ifndef SIMBA_BENCH_ONEDNN
    throw std::logic_error("gemm_sets: this build has no oneDNN (SIMBA_BENCH_ONEDNN unset)");
#else
    const char ta = g.op == Op::kNT ? 'T' : 'N';  // applied to B's memory, read as B^T
    const char tb = g.op == Op::kTN ? 'T' : 'N';  // applied to A's memory, read as A^T
    const dnnl_status_t status =
        dnnl_sgemm(ta, tb, g.n, g.m, g.k, 1.0f, b.data(), b.rows(), a.data(), a.rows(),
                   g.accumulate ? 1.0f : 0.0f, c.data(), c.rows());
    if (status != dnnl_success) throw std::runtime_error("gemm_sets: dnnl_sgemm failed");
#endif
  }

  void run_onednn_bf16() {
#ifndef SIMBA_USE_ONEDNN
    throw std::logic_error("gemm_sets: bf16 needs a SIMBA_USE_ONEDNN build");
#else
    namespace bf16 = simba::gemm::onednn::bf16;
    if (g.accumulate != (g.op == Op::kNT))
      throw std::logic_error("gemm_sets: bf16 has simba::gemm's three products only");
    switch (g.op) {
      case Op::kNN:
        return bf16::multiply(a.data(), a.rows(), b.data(), b.rows(), c.data(), c.rows(), g.m, g.n,
                              g.k);
      case Op::kNT:
        return bf16::multiply_add_transposed_rhs(a.data(), a.rows(), b.data(), b.rows(), c.data(),
                                                 c.rows(), g.m, g.n, g.k);
      case Op::kTN:
        return bf16::multiply_transposed_lhs(a.data(), a.rows(), b.data(), b.rows(), c.data(),
                                             c.rows(), g.m, g.n, g.k);
    }
#endif
  }

  void run(Backend backend) {
    switch (backend) {
      case Backend::kEigen:
        return run_eigen();
      case Backend::kOpenBlas:
        return run_openblas();
      case Backend::kOneDnn:
        return run_onednn();
      case Backend::kOneDnnBf16:
        return run_onednn_bf16();
    }
  }
};

// Eigen's, OpenBLAS's and oneDNN's (OpenMP's) thread counts.
inline void set_gemm_threads(int threads) {
  set_threads(threads);
#ifdef SIMBA_BENCH_OPENBLAS
  openblas_set_num_threads(threads);
#endif
#if defined(SIMBA_BENCH_ONEDNN) && defined(_OPENMP)
  omp_set_num_threads(threads);
#endif
}

// Times every GEMM of `gemms` in order, per iteration, on `threads` threads; reports their FLOPs.
inline void run_gemm_set(benchmark::State& state, const std::vector<Gemm>& gemms, Backend backend,
                         int threads) {
  set_gemm_threads(threads);
  std::vector<Operands> ops;
  double flops = 0;
  for (const Gemm& g : gemms) {
    ops.emplace_back(g);
    flops += g.flops();
  }
  auto once = [&] {
    for (auto& o : ops) o.run(backend);
  };
  once();
  for (auto _ : state) {
    once();
    benchmark::ClobberMemory();
  }
  set_flop_counters(state, flops);
}

}  // namespace simba_bench
