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

// C (m x n) = op(A) op(B) (+ C when accumulating), column-major, as the layers call them:
// forward Y = W X (NN), weight gradient dW += dY X^T (NT), input gradient dX = W^T dY (TN).
enum class Op { kNN, kNT, kTN };

struct Gemm {
  std::string name;
  Op op;
  Index m, n, k;
  bool accumulate;
  double flops() const { return 2.0 * static_cast<double>(m) * static_cast<double>(n) * k; }
};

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

using Layers = std::vector<std::pair<Index, Index>>;  // Linear layers (in, out), forward order

// The forward products of a network made of these Linear layers, at the given batch.
inline std::vector<Gemm> forward_gemms(const Layers& layers, Index batch) {
  std::vector<Gemm> gemms;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto [in, out] = layers[i];
    gemms.push_back({"fwd" + std::to_string(i), Op::kNN, out, batch, in, false});
  }
  return gemms;
}

// The backward products: with `weights`, every weight gradient and every input gradient but the
// first layer's (training the network); without, every input gradient including the first's (a
// frozen network differentiated to its input, as SAC's actor loss goes through the critic).
inline std::vector<Gemm> backward_gemms(const Layers& layers, Index batch, bool weights) {
  std::vector<Gemm> gemms;
  for (std::size_t i = layers.size(); i-- > 0;) {
    const auto [in, out] = layers[i];
    if (weights) gemms.push_back({"dw" + std::to_string(i), Op::kNT, out, in, batch, true});
    if (i > 0 || !weights)
      gemms.push_back({"dx" + std::to_string(i), Op::kTN, in, batch, out, false});
  }
  return gemms;
}

// The GEMMs of one forward+backward of a network, as counted in bench_support.hpp. Parallel heads
// are listed one after the other; their shapes, hence their costs, are the same as in the network.
inline std::vector<Gemm> network_gemms(const Layers& layers, Index batch) {
  std::vector<Gemm> gemms = forward_gemms(layers, batch);
  for (Gemm& g : backward_gemms(layers, batch, true)) gemms.push_back(std::move(g));
  return gemms;
}

// The GEMMs of one Sac::update with one critic, as bench_support.hpp's sac_update_flops counts
// them: the actor step (actor forward, critic forward, critic backward to its input, actor
// backward), then the critic step (actor forward on s', target forward, critic forward and
// backward). The target's products have the critic's shapes.
inline std::vector<Gemm> sac_update_gemms(const Layers& actor, const Layers& critic, Index batch) {
  std::vector<Gemm> gemms;
  auto add = [&](std::vector<Gemm> part) {
    for (Gemm& g : part) gemms.push_back(std::move(g));
  };
  add(forward_gemms(actor, batch));
  add(forward_gemms(critic, batch));
  add(backward_gemms(critic, batch, false));
  add(backward_gemms(actor, batch, true));
  add(forward_gemms(actor, batch));
  add(forward_gemms(critic, batch));
  add(network_gemms(critic, batch));
  return gemms;
}

// Linear layers of a SimBa encoder(in, hidden, blocks) and `heads` heads hidden -> head_out.
inline Layers simba_layers(Index in, Index hidden, Index blocks, Index heads, Index head_out) {
  Layers layers{{in, hidden}};
  for (Index b = 0; b < blocks; ++b) {
    layers.push_back({hidden, 4 * hidden});
    layers.push_back({4 * hidden, hidden});
  }
  for (Index h = 0; h < heads; ++h) layers.push_back({hidden, head_out});
  return layers;
}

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
