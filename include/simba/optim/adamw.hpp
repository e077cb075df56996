// AdamW: Adam with decoupled weight decay (Loshchilov and Hutter, ICLR 2019), as torch.optim.AdamW.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "simba/core/denormals.hpp"
#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/types.hpp"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace simba {

namespace detail {

// out[i] = sqrt(in[i]) for i < n, correctly rounded, with SSE/AVX/AVX-512 where compiled in.
// Neither std::sqrt in a loop (its errno path keeps GCC from vectorising unless -fno-math-errno)
// nor Eigen's sqrt (under EIGEN_FAST_MATH, Eigen's AVX-512 float and double square roots are
// Newton-refined reciprocal estimates, not correctly rounded) would do.
inline void exact_sqrt(const float* in, float* out, Index n) {
  Index i = 0;
#if defined(__AVX512F__)
  for (; i + 16 <= n; i += 16) _mm512_storeu_ps(out + i, _mm512_sqrt_ps(_mm512_loadu_ps(in + i)));
#elif defined(__AVX__)
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(out + i, _mm256_sqrt_ps(_mm256_loadu_ps(in + i)));
#elif defined(__SSE2__)
  for (; i + 4 <= n; i += 4) _mm_storeu_ps(out + i, _mm_sqrt_ps(_mm_loadu_ps(in + i)));
#endif
  for (; i < n; ++i) out[i] = std::sqrt(in[i]);
}

inline void exact_sqrt(const double* in, double* out, Index n) {
  Index i = 0;
#if defined(__AVX512F__)
  for (; i + 8 <= n; i += 8) _mm512_storeu_pd(out + i, _mm512_sqrt_pd(_mm512_loadu_pd(in + i)));
#elif defined(__AVX__)
  for (; i + 4 <= n; i += 4) _mm256_storeu_pd(out + i, _mm256_sqrt_pd(_mm256_loadu_pd(in + i)));
#elif defined(__SSE2__)
  for (; i + 2 <= n; i += 2) _mm_storeu_pd(out + i, _mm_sqrt_pd(_mm_loadu_pd(in + i)));
#endif
  for (; i < n; ++i) out[i] = std::sqrt(in[i]);
}

}  // namespace detail

struct AdamWConfig {
  double lr = 1e-4;
  double beta1 = 0.9, beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 1e-2;  // 0 gives plain Adam
  // step() runs in a FlushDenormalsScope (core/denormals.hpp): moments that decay into the
  // subnormal range become zero instead of costing microcode assists on every later step. false
  // keeps IEEE gradual underflow, as PyTorch does by default.
  bool flush_denormals = true;
};

// Throws std::invalid_argument unless lr >= 0, 0 <= beta1, beta2 < 1, eps > 0 and
// weight_decay >= 0, all finite.
inline void validate(const AdamWConfig& c) {
  const char* where = "AdamW";
  require(std::isfinite(c.lr) && c.lr >= 0, where, "lr must be finite and >= 0");
  require(c.beta1 >= 0 && c.beta1 < 1, where, "beta1 must be in [0, 1)");
  require(c.beta2 >= 0 && c.beta2 < 1, where, "beta2 must be in [0, 1)");
  require(std::isfinite(c.eps) && c.eps > 0, where, "eps must be finite and > 0");
  require(std::isfinite(c.weight_decay) && c.weight_decay >= 0, where,
          "weight_decay must be finite and >= 0");
}

// AdamW over the flat value and gradient vectors of an allocated ParameterStore; the store must
// outlive the optimiser. Moments are two more flat vectors of the store's size. step() applies one
// update from the gradients currently in the store (it neither reads nor clears anything else).
//
// Each element follows torch.optim.AdamW's single-tensor path (amsgrad, maximize, foreach, fused
// all off) operation for operation, every operation rounded to Scalar, with hyperparameter
// scalars computed in double and rounded to Scalar as PyTorch does when it passes a Python float
// to a tensor op. With t the step count after increment and w = 1 - beta1:
//   p  = p * (1 - lr * wd)                      only for groups that decay
//   m  = m + w * (g - m)          if |w| < 0.5  (torch's lerp_(g, w), whose formula switches at
//   m  = g - (g - m) * (1 - w)    otherwise      0.5 for accuracy)
//   v  = v * beta2 + ((1 - beta2) * g) * g      (mul_(beta2).addcmul_(g, g, 1 - beta2))
//   denom = sqrt(v) / pow(1 - beta2^t, 0.5) + eps
//   p  = p - (lr / (1 - beta1^t) * m) / denom   (addcdiv_(m, denom, -step_size))
// The library is compiled without FMA contraction, so these formulas are reproduced exactly.
// PyTorch's vectorised CPU kernels fuse the lerp into an FMA, so a given PyTorch build can differ
// from this in the last bit of m. Non-finite gradients propagate, as in PyTorch.
//
// Weight decay applies to every group by default (as in SimBa); set_decay / set_decay_if exempt
// groups. step() makes one pass over memory (in L1-sized chunks, vectorised) and allocates nothing.
// With flush_denormals (the default) step() flushes subnormal values to zero, in the hardware where
// it can and in the stored moments otherwise; a result differs from PyTorch's only where PyTorch
// would compute with a number below 1.18e-38 (float).
template <typename Scalar>
class AdamW {
 public:
  AdamW(ParameterStore<Scalar>& store, AdamWConfig config = {})
      : store_(&store.table()), config_(config) {
    validate(config_);
    require(store.allocated(), "AdamW", "the parameter store must be allocated first");
    exp_avg_ = Vector<Scalar>::Zero(store.size());
    exp_avg_sq_ = Vector<Scalar>::Zero(store.size());
    decay_.assign(store.groups().size(), 1);
  }

  void step();

  // Steps taken: the t of the bias corrections. Counts step() calls since construction or reset(),
  // from the value set_state() restored.
  std::int64_t step_count() const { return step_; }
  const Vector<Scalar>& exp_avg() const { return exp_avg_; }
  const Vector<Scalar>& exp_avg_sq() const { return exp_avg_sq_; }
  const AdamWConfig& config() const { return config_; }
  // The parameters it updates: the store's heap-held table, which stays put when the store (or the
  // network owning it) moves, so an optimiser follows its network through a move.
  const ParameterTable<Scalar>& store() const { return *store_; }

  double lr() const { return config_.lr; }
  void set_lr(double lr) {
    AdamWConfig c = config_;
    c.lr = lr;
    validate(c);
    config_ = c;
  }

  // Whether the group called `group_name` (std::invalid_argument if none) receives weight decay.
  void set_decay(const std::string& group_name, bool decay) {
    decay_[index_of(group_name)] = decay;
  }
  bool decays(const std::string& group_name) const { return decay_[index_of(group_name)] != 0; }

  // Sets every group's decay to pred(group), e.g. decay matrices only:
  //   set_decay_if([](const ParameterGroup& g) { return g.cols > 1; });
  template <typename Predicate>
  void set_decay_if(Predicate pred) {
    const auto& groups = store_->groups();
    for (std::size_t k = 0; k < groups.size(); ++k) decay_[k] = pred(groups[k]) ? 1 : 0;
  }

  // Zero moments and step count, as freshly constructed.
  void reset();

  // Throws std::invalid_argument unless (exp_avg, exp_avg_sq, step) is a state set_state accepts:
  // both of the store's size, exp_avg finite, exp_avg_sq finite and >= 0, step >= 0.
  void validate_state(const Vector<Scalar>& exp_avg, const Vector<Scalar>& exp_avg_sq,
                      std::int64_t step) const;

  // Restores moments and step count (e.g. from a checkpoint) after validate_state; on error the
  // optimiser is unchanged.
  void set_state(const Vector<Scalar>& exp_avg, const Vector<Scalar>& exp_avg_sq,
                 std::int64_t step);

 private:
  std::size_t index_of(const std::string& group_name) const {
    const auto& groups = store_->groups();
    for (std::size_t k = 0; k < groups.size(); ++k)
      if (groups[k].name == group_name) return k;
    throw std::invalid_argument("AdamW: no parameter group named '" + group_name + "'");
  }

  ParameterTable<Scalar>* store_;
  AdamWConfig config_;
  Vector<Scalar> exp_avg_, exp_avg_sq_;
  std::vector<unsigned char> decay_;  // per group, in store order
  std::int64_t step_ = 0;
};

template <typename Scalar>
void AdamW<Scalar>::step() {
  const FlushDenormalsScope flush(config_.flush_denormals);
  const bool flush_stored_moments = config_.flush_denormals && !FlushDenormalsScope::supported;
  ++step_;
  const auto t = static_cast<double>(step_);
  const double bc1 = 1.0 - std::pow(config_.beta1, t);
  const double bc2 = 1.0 - std::pow(config_.beta2, t);
  const auto decay = static_cast<Scalar>(1.0 - config_.lr * config_.weight_decay);
  const auto w = static_cast<Scalar>(1.0 - config_.beta1);
  const Scalar one_minus_w = Scalar(1) - w;
  const bool small_weight = std::abs(w) < Scalar(0.5);
  const auto beta2 = static_cast<Scalar>(config_.beta2);
  const auto one_minus_beta2 = static_cast<Scalar>(1.0 - config_.beta2);
  // torch 2.x computes bias_correction2 ** 0.5, which CPython evaluates with pow().
  const auto bc2_sqrt = static_cast<Scalar>(std::pow(bc2, 0.5));
  const auto eps = static_cast<Scalar>(config_.eps);
  const auto step_size = static_cast<Scalar>(config_.lr / bc1);
  const bool any_decay = config_.weight_decay != 0;

  Scalar* p = store_->values().data();
  const Scalar* g = store_->grads().data();
  Scalar* m = exp_avg_.data();
  Scalar* v = exp_avg_sq_.data();
  const auto& groups = store_->groups();
  // Each group is walked in chunks small enough to stay in L1: one pass updates p, m and v,
  // one takes the square roots, one finishes p. Memory is traversed once and every pass
  // vectorises.
  constexpr Index kChunk = 256;
  Scalar root[kChunk];
  for (std::size_t k = 0; k < groups.size(); ++k) {
    // p * 1 == p exactly, so exempt groups multiply by 1 rather than branch inside the loop.
    const Scalar f = any_decay && decay_[k] ? decay : Scalar(1);
    const Index group_end = groups[k].offset + groups[k].size();
    for (Index begin = groups[k].offset; begin < group_end; begin += kChunk) {
      const Index n = std::min(kChunk, group_end - begin);
      Scalar* pc = p + begin;
      const Scalar* gc = g + begin;
      Scalar* mc = m + begin;
      Scalar* vc = v + begin;
      if (small_weight) {
        for (Index i = 0; i < n; ++i) {
          pc[i] = pc[i] * f;
          mc[i] = mc[i] + w * (gc[i] - mc[i]);
          vc[i] = vc[i] * beta2 + one_minus_beta2 * gc[i] * gc[i];
        }
      } else {
        for (Index i = 0; i < n; ++i) {
          pc[i] = pc[i] * f;
          mc[i] = gc[i] - (gc[i] - mc[i]) * one_minus_w;
          vc[i] = vc[i] * beta2 + one_minus_beta2 * gc[i] * gc[i];
        }
      }
      if (flush_stored_moments) {
        flush_subnormals(mc, n);
        flush_subnormals(vc, n);
      }
      detail::exact_sqrt(vc, root, n);
      for (Index i = 0; i < n; ++i) pc[i] = pc[i] - step_size * mc[i] / (root[i] / bc2_sqrt + eps);
    }
  }
}

template <typename Scalar>
void AdamW<Scalar>::reset() {
  exp_avg_.setZero();
  exp_avg_sq_.setZero();
  step_ = 0;
}

template <typename Scalar>
void AdamW<Scalar>::validate_state(const Vector<Scalar>& exp_avg, const Vector<Scalar>& exp_avg_sq,
                                   std::int64_t step) const {
  const std::string where = "AdamW::set_state";
  require_shape(where, "exp_avg", exp_avg, store_->size(), 1);
  require_shape(where, "exp_avg_sq", exp_avg_sq, store_->size(), 1);
  require(step >= 0, where, "step count must be >= 0");
  require(exp_avg.allFinite(), where, "exp_avg has non-finite elements");
  require(exp_avg_sq.allFinite() && (exp_avg_sq.array() >= Scalar(0)).all(), where,
          "exp_avg_sq must be finite and >= 0");
}

template <typename Scalar>
void AdamW<Scalar>::set_state(const Vector<Scalar>& exp_avg, const Vector<Scalar>& exp_avg_sq,
                              std::int64_t step) {
  validate_state(exp_avg, exp_avg_sq, step);
  exp_avg_ = exp_avg;
  exp_avg_sq_ = exp_avg_sq;
  step_ = step;
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class AdamW<float>;
extern template class AdamW<double>;
#endif

}  // namespace simba
