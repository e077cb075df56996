// Checkpoint section for a ReplayBuffer: its shape, size, write position and the stored slots.
//
// Section contents (tagged values, see checkpoint.hpp): string scalar type, u64 obs_dim,
// u64 act_dim, u64 capacity, u64 size, u64 position, then the first `size` slots of the storage
// as arrays: observations, actions, next_observations, rewards, terminations, truncations.
// Only stored slots are written, so a checkpoint of a partly filled buffer stays small.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "simba/core/checkpoint.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/types.hpp"
#include "simba/rl/replay_buffer.hpp"

namespace simba {

// What read_replay_buffer() validated: full-capacity storage (unused slots zero), size, position.
template <typename Scalar>
struct ReplayBufferState {
  Matrix<Scalar> obs, action, next_obs, reward, terminated, truncated;
  Index size = 0, position = 0;
};

template <typename Scalar>
void write_replay_buffer(CheckpointWriter& w, const std::string& section,
                         const ReplayBuffer<Scalar>& b) {
  w.begin_section(section);
  w.write_string(detail::scalar_type_name<Scalar>());
  w.write_u64(static_cast<std::uint64_t>(b.obs_dim()));
  w.write_u64(static_cast<std::uint64_t>(b.act_dim()));
  w.write_u64(static_cast<std::uint64_t>(b.capacity()));
  w.write_u64(static_cast<std::uint64_t>(b.size()));
  w.write_u64(static_cast<std::uint64_t>(b.position()));
  // Column-major storage: the first `size` slots are one contiguous prefix of each matrix.
  const auto n = static_cast<std::size_t>(b.size());
  const auto obs_dim = static_cast<std::size_t>(b.obs_dim());
  w.write_array(b.observations().data(), n * obs_dim);
  w.write_array(b.actions().data(), n * static_cast<std::size_t>(b.act_dim()));
  w.write_array(b.next_observations().data(), n * obs_dim);
  w.write_array(b.rewards().data(), n);
  w.write_array(b.terminations().data(), n);
  w.write_array(b.truncations().data(), n);
}

// Reads and validates the section against `target` (not modified): the same scalar type,
// dimensions and capacity, a consistent size and position, finite values and 0/1 flags
// (CheckpointError kLayout otherwise), i.e. everything ReplayBuffer::restore checks.
template <typename Scalar>
ReplayBufferState<Scalar> read_replay_buffer(const CheckpointReader& reader,
                                             const std::string& section,
                                             const ReplayBuffer<Scalar>& target) {
  SectionReader r = reader.section(section);
  const std::string type = r.read_string();
  if (type != detail::scalar_type_name<Scalar>())
    r.fail("scalar type " + type + " in the file, " + detail::scalar_type_name<Scalar>() +
           " expected");
  const std::uint64_t obs_dim = r.read_u64(), act_dim = r.read_u64(), capacity = r.read_u64();
  if (obs_dim != static_cast<std::uint64_t>(target.obs_dim()) ||
      act_dim != static_cast<std::uint64_t>(target.act_dim()) ||
      capacity != static_cast<std::uint64_t>(target.capacity()))
    r.fail("a buffer of " + std::to_string(capacity) + " transitions of observation/action size " +
           std::to_string(obs_dim) + "/" + std::to_string(act_dim) + " in the file, " +
           std::to_string(target.capacity()) + " of " + std::to_string(target.obs_dim()) + "/" +
           std::to_string(target.act_dim()) + " expected");
  const std::uint64_t size = r.read_u64(), position = r.read_u64();
  if (size > capacity || position >= capacity || (size < capacity && position != size))
    r.fail("inconsistent size " + std::to_string(size) + " and position " +
           std::to_string(position) + " for capacity " + std::to_string(capacity));

  ReplayBufferState<Scalar> s;
  s.size = static_cast<Index>(size);
  s.position = static_cast<Index>(position);
  const Index cap = target.capacity(), n = s.size;
  s.obs.setZero(target.obs_dim(), cap);
  s.action.setZero(target.act_dim(), cap);
  s.next_obs.setZero(target.obs_dim(), cap);
  s.reward.setZero(1, cap);
  s.terminated.setZero(1, cap);
  s.truncated.setZero(1, cap);
  const auto read_prefix = [&](Matrix<Scalar>& m) {
    r.read_array(m.data(), static_cast<std::size_t>(m.rows() * n));
  };
  read_prefix(s.obs);
  read_prefix(s.action);
  read_prefix(s.next_obs);
  read_prefix(s.reward);
  read_prefix(s.terminated);
  read_prefix(s.truncated);
  r.expect_end();
  const auto flag = [](Scalar x) { return x == Scalar(0) || x == Scalar(1); };
  for (Index i = 0; i < n; ++i) {
    if (!(s.obs.col(i).allFinite() && s.action.col(i).allFinite() &&
          s.next_obs.col(i).allFinite() && std::isfinite(s.reward(0, i))))
      r.fail("non-finite value in slot " + std::to_string(i));
    if (!flag(s.terminated(0, i)) || !flag(s.truncated(0, i)))
      r.fail("flags must be 0 or 1 (slot " + std::to_string(i) + ")");
  }
  return s;
}

// Assigns a state read_replay_buffer() validated for this buffer; does not throw then.
template <typename Scalar>
void apply_replay_buffer(ReplayBuffer<Scalar>& b, const ReplayBufferState<Scalar>& s) {
  b.restore(s.obs, s.action, s.next_obs, s.reward, s.terminated, s.truncated, s.size, s.position);
}

}  // namespace simba
