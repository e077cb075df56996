// Replay buffer for off-policy RL: a ring of preallocated transition columns with uniform sampling
// into preallocated batch matrices.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

// Uniform integer in [0, n) without modulo bias (rejection of the engine's top partial range).
// Throws std::invalid_argument for n <= 0 (an empty range), before drawing from the engine.
inline Index uniform_index(Rng& rng, Index n) {
  if (n <= 0)
    throw std::invalid_argument("uniform_index: the range [0, " + std::to_string(n) +
                                ") is empty; n must be positive");
  const std::uint64_t range = static_cast<std::uint64_t>(n);
  const std::uint64_t limit =
      std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % range;
  std::uint64_t draw = rng();
  while (draw >= limit) draw = rng();
  return static_cast<Index>(draw % range);
}

// A ring buffer of `capacity` transitions (obs, action, reward, next_obs, terminated, truncated),
// stored column-wise in Scalar (float for training). Observations are stored raw (unnormalised).
//   add(...) writes one transition at position(), overwriting the oldest once full, so the buffer
//   always holds the newest min(added, capacity) transitions.
//   sample(B, rng, batch) draws B indices uniformly with replacement from the stored transitions
//   into a preallocated Batch: obs, next_obs (obs_dim x B), action (act_dim x B), reward,
//   terminated, truncated (1 x B, flags as 0/1). Nothing is allocated unless B changes.
//   The storage accessors and restore() let a checkpoint save and reload the buffer exactly.
// Storage is allocated in full by the constructor (capacity * (2 obs_dim + act_dim + 3) scalars).
// Limits, checked before any arithmetic: capacity <= kMaxCapacity, obs_dim and act_dim <=
// kMaxDim, and the storage's bytes <= kMaxBytes; std::invalid_argument names the value and the
// limit. If the system cannot provide storage within those limits, ReplayBufferAllocationError (a
// std::bad_alloc) says how many bytes were asked for.
class ReplayBufferAllocationError : public std::bad_alloc {
 public:
  explicit ReplayBufferAllocationError(std::string message) : message_(std::move(message)) {}
  const char* what() const noexcept override { return message_.c_str(); }

 private:
  std::string message_;
};

template <typename Scalar>
class ReplayBuffer {
 public:
  static constexpr Index kMaxCapacity = Index{1} << 30;
  static constexpr Index kMaxDim = Index{1} << 24;
  static constexpr Index kMaxBytes = Index{1} << 50;  // 1 PiB, beyond any machine's memory
  struct Batch {
    Matrix<Scalar> obs;       // obs_dim x B
    Matrix<Scalar> action;    // act_dim x B
    Matrix<Scalar> next_obs;  // obs_dim x B
    RowVector<Scalar> reward;
    RowVector<Scalar> terminated;  // 1 where the transition ended in an absorbing state
    RowVector<Scalar> truncated;   // 1 where the episode was cut by the time limit

    Index size() const { return reward.cols(); }
  };

  ReplayBuffer(Index capacity, Index obs_dim, Index act_dim)
      : capacity_(capacity), obs_dim_(obs_dim), act_dim_(act_dim) {
    require(capacity > 0 && capacity <= kMaxCapacity, kName,
            "capacity must be in [1, " + std::to_string(kMaxCapacity) + "], got " +
                std::to_string(capacity));
    require(obs_dim > 0 && act_dim > 0 && obs_dim <= kMaxDim && act_dim <= kMaxDim, kName,
            "obs_dim and act_dim must be in [1, " + std::to_string(kMaxDim) + "], got " +
                std::to_string(obs_dim) + " and " + std::to_string(act_dim));
    // Both factors are bounded above, so the column size cannot overflow; the product is compared
    // by division so that it is never formed when it would exceed the limit.
    const Index column_bytes = (2 * obs_dim + act_dim + 3) * static_cast<Index>(sizeof(Scalar));
    require(capacity <= kMaxBytes / column_bytes, kName,
            "capacity " + std::to_string(capacity) + " x " + std::to_string(column_bytes) +
                " bytes per transition exceeds the limit of " + std::to_string(kMaxBytes) +
                " bytes");
    try {
      obs_.setZero(obs_dim, capacity);
      action_.setZero(act_dim, capacity);
      next_obs_.setZero(obs_dim, capacity);
      reward_.setZero(capacity);
      terminated_.setZero(capacity);
      truncated_.setZero(capacity);
    } catch (const std::bad_alloc&) {
      throw ReplayBufferAllocationError(std::string(kName) + ": cannot allocate " +
                                        std::to_string(capacity * column_bytes) +
                                        " bytes for capacity " + std::to_string(capacity) + " (" +
                                        std::to_string(column_bytes) + " bytes per transition)");
    }
  }

  Index capacity() const { return capacity_; }
  Index obs_dim() const { return obs_dim_; }
  Index act_dim() const { return act_dim_; }
  // Number of stored transitions: min(added, capacity).
  Index size() const { return size_; }
  bool empty() const { return size_ == 0; }
  // Column the next add() writes (the oldest transition once the buffer is full).
  Index position() const { return position_; }

  // Appends one transition; obs and next_obs need obs_dim entries, action act_dim (any Eigen
  // vector expression of any scalar type; converted to Scalar). Throws std::invalid_argument on a
  // wrong size and std::domain_error if a value is not finite in Scalar; nothing is written then.
  template <typename ObsDerived, typename ActDerived, typename NextObsDerived>
  void add(const Eigen::MatrixBase<ObsDerived>& obs, const Eigen::MatrixBase<ActDerived>& action,
           double reward, const Eigen::MatrixBase<NextObsDerived>& next_obs, bool terminated,
           bool truncated) {
    check_vector("obs", obs, obs_dim_);
    check_vector("action", action, act_dim_);
    check_vector("next_obs", next_obs, obs_dim_);
    if (!std::isfinite(static_cast<Scalar>(reward)))
      throw std::domain_error(std::string(kName) + ": reward is not finite in the buffer's scalar");
    // Element loops rather than vectorised casts: GCC 12 with AVX-512 warns (-Warray-bounds, a
    // false positive) on packet loads from small fixed-size sources such as Vector3d.
    for (Index i = 0; i < obs_dim_; ++i) obs_(i, position_) = static_cast<Scalar>(obs.coeff(i));
    for (Index i = 0; i < act_dim_; ++i)
      action_(i, position_) = static_cast<Scalar>(action.coeff(i));
    for (Index i = 0; i < obs_dim_; ++i)
      next_obs_(i, position_) = static_cast<Scalar>(next_obs.coeff(i));
    reward_[position_] = static_cast<Scalar>(reward);
    terminated_[position_] = terminated ? Scalar(1) : Scalar(0);
    truncated_[position_] = truncated ? Scalar(1) : Scalar(0);
    position_ = position_ + 1 == capacity_ ? 0 : position_ + 1;
    if (size_ < capacity_) ++size_;
  }

  // Draws batch_size transitions uniformly with replacement into `out` (resized only when the batch
  // size changes). Throws std::logic_error when the buffer is empty and std::invalid_argument for a
  // non-positive batch size.
  void sample(Index batch_size, Rng& rng, Batch& out) const {
    if (size_ == 0) throw std::logic_error(std::string(kName) + ": sample() from an empty buffer");
    if (batch_size <= 0)
      require(false, kName, "batch size must be positive, got " + std::to_string(batch_size));
    resize_batch(batch_size, out);
    for (Index b = 0; b < batch_size; ++b) {
      const Index i = uniform_index(rng, size_);
      out.obs.col(b) = obs_.col(i);
      out.action.col(b) = action_.col(i);
      out.next_obs.col(b) = next_obs_.col(i);
      out.reward[b] = reward_[i];
      out.terminated[b] = terminated_[i];
      out.truncated[b] = truncated_[i];
    }
  }

  // Raw storage, one column per slot (capacity columns; slots >= size() are unused while the
  // buffer fills). Slot order is the ring's, not the insertion order; use position() and size().
  const Matrix<Scalar>& observations() const { return obs_; }
  const Matrix<Scalar>& actions() const { return action_; }
  const Matrix<Scalar>& next_observations() const { return next_obs_; }
  const RowVector<Scalar>& rewards() const { return reward_; }
  const RowVector<Scalar>& terminations() const { return terminated_; }
  const RowVector<Scalar>& truncations() const { return truncated_; }

  // Empties the buffer (keeps the storage).
  void clear() {
    size_ = 0;
    position_ = 0;
  }

  // Replaces the whole state with saved storage (same shapes as the accessors above), size and
  // position, e.g. from a checkpoint. Throws std::invalid_argument on wrong shapes, a size outside
  // [0, capacity], a position outside [0, capacity), a position other than size while not full,
  // flags other than 0/1 or non-finite values in the stored slots; the buffer is unchanged then.
  void restore(const ConstMatrixRef<Scalar>& observations, const ConstMatrixRef<Scalar>& actions,
               const ConstMatrixRef<Scalar>& next_observations,
               const ConstMatrixRef<Scalar>& rewards, const ConstMatrixRef<Scalar>& terminations,
               const ConstMatrixRef<Scalar>& truncations, Index size, Index position) {
    const std::string where = std::string(kName) + "::restore";
    require_shape(where, "observations", observations, obs_dim_, capacity_);
    require_shape(where, "actions", actions, act_dim_, capacity_);
    require_shape(where, "next_observations", next_observations, obs_dim_, capacity_);
    require_shape(where, "rewards", rewards, 1, capacity_);
    require_shape(where, "terminations", terminations, 1, capacity_);
    require_shape(where, "truncations", truncations, 1, capacity_);
    require(size >= 0 && size <= capacity_, where,
            "size " + std::to_string(size) + " outside [0, " + std::to_string(capacity_) + "]");
    require(
        position >= 0 && position < capacity_, where,
        "position " + std::to_string(position) + " outside [0, " + std::to_string(capacity_) + ")");
    require(size == capacity_ || position == size, where,
            "a buffer that is not full has position == size");
    for (Index i = 0; i < size; ++i) {
      require(observations.col(i).allFinite() && actions.col(i).allFinite() &&
                  next_observations.col(i).allFinite() && std::isfinite(rewards(0, i)),
              where, "non-finite value in slot " + std::to_string(i));
      require(is_flag(terminations(0, i)) && is_flag(truncations(0, i)), where,
              "flags must be 0 or 1 (slot " + std::to_string(i) + ")");
    }
    obs_ = observations;
    action_ = actions;
    next_obs_ = next_observations;
    reward_ = rewards;
    terminated_ = terminations;
    truncated_ = truncations;
    size_ = size;
    position_ = position;
  }

 private:
  static constexpr const char* kName = "ReplayBuffer";

  static bool is_flag(Scalar x) { return x == Scalar(0) || x == Scalar(1); }

  // Size check and finiteness in Scalar (a double beyond float's range is rejected for float).
  template <typename Derived>
  static void check_vector(const char* what, const Eigen::MatrixBase<Derived>& v, Index dim) {
    if (v.rows() != dim || v.cols() != 1) require_shape(kName, what, v.rows(), v.cols(), dim, 1);
    for (Index i = 0; i < dim; ++i) {
      if (!std::isfinite(static_cast<Scalar>(v.coeff(i))))
        throw std::domain_error(std::string(kName) + ": " + what + "[" + std::to_string(i) +
                                "] is not finite in the buffer's scalar");
    }
  }

  void resize_batch(Index batch_size, Batch& out) const {
    if (out.obs.rows() != obs_dim_ || out.obs.cols() != batch_size)
      out.obs.resize(obs_dim_, batch_size);
    if (out.action.rows() != act_dim_ || out.action.cols() != batch_size)
      out.action.resize(act_dim_, batch_size);
    if (out.next_obs.rows() != obs_dim_ || out.next_obs.cols() != batch_size)
      out.next_obs.resize(obs_dim_, batch_size);
    if (out.reward.cols() != batch_size) out.reward.resize(batch_size);
    if (out.terminated.cols() != batch_size) out.terminated.resize(batch_size);
    if (out.truncated.cols() != batch_size) out.truncated.resize(batch_size);
  }

  Index capacity_;
  Index obs_dim_;
  Index act_dim_;
  Index size_ = 0;
  Index position_ = 0;
  Matrix<Scalar> obs_;
  Matrix<Scalar> action_;
  Matrix<Scalar> next_obs_;
  RowVector<Scalar> reward_;
  RowVector<Scalar> terminated_;
  RowVector<Scalar> truncated_;
};

}  // namespace simba
