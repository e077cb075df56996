// Checkpoint section for an AdamW optimiser's state (moments and step count): a section writer and
// a staged reader that validates the section against the target without touching it (see
// core/network_checkpoint.hpp).
//
// Section contents (tagged values, see core/checkpoint.hpp): string scalar type, layout (as in
// the parameters section), i64 step count, exp_avg array, exp_avg_sq array.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/types.hpp"
#include "simba/optim/adamw.hpp"

namespace simba {

template <typename Scalar>
struct AdamWState {
  Vector<Scalar> exp_avg, exp_avg_sq;
  std::int64_t step = 0;
};

// Moments and step count. Hyperparameters and the decay mask are not saved: they come from the
// code that builds the optimiser.
template <typename Scalar>
void write_adamw_state(CheckpointWriter& w, const std::string& section,
                       const AdamW<Scalar>& optimizer, const AdamWState<Scalar>& s) {
  w.begin_section(section);
  detail::write_scalar_type_and_layout(w, optimizer.store());
  w.write_i64(s.step);
  w.write_array(s.exp_avg);
  w.write_array(s.exp_avg_sq);
}

template <typename Scalar>
void write_adamw(CheckpointWriter& w, const std::string& section, const AdamW<Scalar>& optimizer) {
  w.begin_section(section);
  detail::write_scalar_type_and_layout(w, optimizer.store());
  w.write_i64(optimizer.step_count());
  w.write_array(optimizer.exp_avg());
  w.write_array(optimizer.exp_avg_sq());
}

template <typename Scalar>
AdamWState<Scalar> adamw_state(const AdamW<Scalar>& optimizer) {
  return {optimizer.exp_avg(), optimizer.exp_avg_sq(), optimizer.step_count()};
}

// The optimiser state of `section`, checked against the target's parameter layout,
// AdamW::validate_state and the step bound kMaxCheckpointCount (kLayout otherwise). The target is
// not modified; apply with target.set_state(s.exp_avg, s.exp_avg_sq, s.step).
template <typename Scalar>
AdamWState<Scalar> read_adamw(const CheckpointReader& reader, const std::string& section,
                              const AdamW<Scalar>& target) {
  SectionReader r = reader.section(section);
  detail::check_scalar_type_and_layout(r, target.store());
  AdamWState<Scalar> s;
  s.step = r.read_count("the step count");
  const Index n = target.store().size();
  s.exp_avg.resize(n);
  s.exp_avg_sq.resize(n);
  r.read_array(s.exp_avg.data(), static_cast<std::size_t>(n));
  r.read_array(s.exp_avg_sq.data(), static_cast<std::size_t>(n));
  r.expect_end();
  try {
    target.validate_state(s.exp_avg, s.exp_avg_sq, s.step);
  } catch (const std::invalid_argument& e) {
    r.fail(e.what());
  }
  return s;
}

// An AdamW section in a description (core/checkpoint_archive.hpp).
template <typename Scalar>
void describe_adamw(CheckpointOutArchive& a, const std::string& section, AdamWState<Scalar>& s,
                    const AdamW<Scalar>& target) {
  write_adamw_state(a.writer(), a.name(section), target, s);
}
template <typename Scalar>
void describe_adamw(CheckpointInArchive& a, const std::string& section, AdamWState<Scalar>& s,
                    const AdamW<Scalar>& target) {
  a.finish();
  s = read_adamw(a.reader(), a.name(section), target);
}

}  // namespace simba
