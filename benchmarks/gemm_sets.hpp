// The GEMMs a network's forward+backward performs, runnable through Eigen or OpenBLAS's
// cblas_sgemm: the ceiling each network benchmark is compared against. Where CMake found OpenBLAS
// it defines SIMBA_BENCH_OPENBLAS and links it directly (benchmarks/CMakeLists.txt); without it
// only the Eigen column exists (kHaveOpenBlas is false and run(true) throws).
#pragma once

#ifdef SIMBA_BENCH_OPENBLAS
#include <cblas.h>
#endif

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bench_support.hpp"

namespace simba_bench {

#ifdef SIMBA_BENCH_OPENBLAS
inline constexpr bool kHaveOpenBlas = true;
#else
inline constexpr bool kHaveOpenBlas = false;
#endif

// The GEMM backends this build can time: Eigen always, OpenBLAS where it was found.
inline std::vector<bool> gemm_backends() {
  if (kHaveOpenBlas) return {false, true};
  return {false};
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

  void run(bool openblas) { openblas ? run_openblas() : run_eigen(); }
};

// The GEMMs of one forward+backward of a network made of the Linear layers (in, out) listed in
// forward order, at the given batch: every forward, every weight gradient, and every input
// gradient but the first layer's, as counted in bench_support.hpp. Parallel heads are listed one
// after the other; their shapes, hence their costs, are the same as in the network.
inline std::vector<Gemm> network_gemms(const std::vector<std::pair<Index, Index>>& layers,
                                       Index batch) {
  std::vector<Gemm> gemms;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto [in, out] = layers[i];
    gemms.push_back({"fwd" + std::to_string(i), Op::kNN, out, batch, in, false});
  }
  for (std::size_t i = layers.size(); i-- > 0;) {
    const auto [in, out] = layers[i];
    gemms.push_back({"dw" + std::to_string(i), Op::kNT, out, in, batch, true});
    if (i > 0) gemms.push_back({"dx" + std::to_string(i), Op::kTN, in, batch, out, false});
  }
  return gemms;
}

// Linear layers of a SimBa encoder(in, hidden, blocks) and `heads` heads hidden -> head_out.
inline std::vector<std::pair<Index, Index>> simba_layers(Index in, Index hidden, Index blocks,
                                                         Index heads, Index head_out) {
  std::vector<std::pair<Index, Index>> layers{{in, hidden}};
  for (Index b = 0; b < blocks; ++b) {
    layers.push_back({hidden, 4 * hidden});
    layers.push_back({4 * hidden, hidden});
  }
  for (Index h = 0; h < heads; ++h) layers.push_back({hidden, head_out});
  return layers;
}

// Both Eigen's and OpenBLAS's thread counts.
inline void set_gemm_threads(int threads) {
  set_threads(threads);
#ifdef SIMBA_BENCH_OPENBLAS
  openblas_set_num_threads(threads);
#endif
}

// Times every GEMM of `gemms` in order, per iteration, on `threads` threads; reports their FLOPs.
inline void run_gemm_set(benchmark::State& state, const std::vector<Gemm>& gemms, bool openblas,
                         int threads) {
  set_gemm_threads(threads);
  std::vector<Operands> ops;
  double flops = 0;
  for (const Gemm& g : gemms) {
    ops.emplace_back(g);
    flops += g.flops();
  }
  auto once = [&] {
    for (auto& o : ops) o.run(openblas);
  };
  once();
  for (auto _ : state) {
    once();
    benchmark::ClobberMemory();
  }
  set_flop_counters(state, flops);
}

}  // namespace simba_bench
