// The matrix products of the benchmarked networks and updates, as lists of GEMM shapes: the one
// description both the FLOP counters (bench_support.hpp) and the GEMM-set ceilings
// (gemm_sets.hpp, bench_gemm) use, so the two cannot disagree.
//
// Only matrix products are listed: a product of an m x k and a k x n matrix is 2*m*n*k FLOPs.
// For a Linear layer in -> out on a batch B:
//   forward  Y = W X           (NN)  out x B x in
//   backward dW += dY X^T      (NT)  out x in x B
//            dX = W^T dY       (TN)  in x B x out  (not needed for the first layer of a network
//                                                   trained on data: its input has no gradient)
// Elementwise work (bias, ReLU, LayerNorm, tanh, AdamW, SimbaV2's normalisations and scalers) is
// not listed, so FLOP/s measures how close a network gets to its GEMMs, and the same count serves
// the PyTorch comparison.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "simba/core/types.hpp"

namespace simba_bench {

using simba::Index;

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

inline double total_flops(const std::vector<Gemm>& gemms) {
  double sum = 0;
  for (const Gemm& g : gemms) sum += g.flops();
  return sum;
}

// Linear layers (in, out) in forward order. Parallel heads are listed one after the other: each
// needs its own forward, weight gradient and input gradient, so the products are those of the
// network even though the list reads as a chain.
using Layers = std::vector<std::pair<Index, Index>>;

inline std::vector<Gemm> forward_gemms(const Layers& layers, Index batch) {
  std::vector<Gemm> gemms;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const auto [in, out] = layers[i];
    gemms.push_back({"fwd" + std::to_string(i), Op::kNN, out, batch, in, false});
  }
  return gemms;
}

// With `weights`, every weight gradient and every input gradient but the first layer's (training
// the network); without, every input gradient including the first's (a frozen network
// differentiated to its input, as SAC's actor loss goes through the critic).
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

// One forward+backward that trains the network.
inline std::vector<Gemm> network_gemms(const Layers& layers, Index batch) {
  std::vector<Gemm> gemms = forward_gemms(layers, batch);
  for (Gemm& g : backward_gemms(layers, batch, true)) gemms.push_back(std::move(g));
  return gemms;
}

// One Sac::update with one critic (what the update needs, not what a given implementation happens
// to compute): the actor step (actor forward, critic forward, critic backward to its input with
// its weights frozen, actor backward), then the critic step (actor forward on s', target forward,
// critic forward and backward). The target's products have the critic's shapes.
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

// A SimBa encoder(in, hidden, blocks; expansion 4) and `heads` heads hidden -> head_out:
// the critic is simba_layers(in, h, blocks, 1, 1), the actor (mean and log-std heads)
// simba_layers(obs, h, blocks, 2, action_dim).
inline Layers simba_layers(Index in, Index hidden, Index blocks, Index heads, Index head_out) {
  Layers layers{{in, hidden}};
  for (Index b = 0; b < blocks; ++b) {
    layers.push_back({hidden, 4 * hidden});
    layers.push_back({4 * hidden, hidden});
  }
  for (Index h = 0; h < heads; ++h) layers.push_back({hidden, head_out});
  return layers;
}

// A SimbaV2 encoder(in, hidden, blocks) (its embedder maps in + 1 -> hidden: the shift feature)
// and `heads` two-layer heads hidden -> hidden -> head_out: the critic (categorical head) has one
// with head_out = atoms, the actor (mean and log-std branches) two with head_out = action_dim.
inline Layers simbav2_layers(Index in, Index hidden, Index blocks, Index heads, Index head_out) {
  Layers layers = simba_layers(in + 1, hidden, blocks, 0, 0);
  for (Index h = 0; h < heads; ++h) {
    layers.push_back({hidden, hidden});
    layers.push_back({hidden, head_out});
  }
  return layers;
}

}  // namespace simba_bench
