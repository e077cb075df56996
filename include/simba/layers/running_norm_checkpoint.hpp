// Checkpoint section for a RunningNorm's statistics: a section writer and a staged reader that
// validates the section against the target without touching it (see core/network_checkpoint.hpp).
//
// Section contents (tagged values, see core/checkpoint.hpp): u64 dim, f64 count, f64 array mean,
// f64 array var.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/layers/running_norm.hpp"

namespace simba {

struct RunningNormStatistics {
  Eigen::VectorXd mean, var;
  double count = 0;
};

inline void write_running_norm_statistics(CheckpointWriter& w, const std::string& section,
                                          const RunningNormStatistics& s) {
  w.begin_section(section);
  w.write_u64(static_cast<std::uint64_t>(s.mean.size()));
  w.write_f64(s.count);
  w.write_array(s.mean);
  w.write_array(s.var);
}

template <typename Scalar>
RunningNormStatistics running_norm_statistics(const RunningNorm<Scalar>& norm) {
  return {norm.mean(), norm.var(), norm.count()};
}

template <typename Scalar>
void write_running_norm(CheckpointWriter& w, const std::string& section,
                        const RunningNorm<Scalar>& norm) {
  write_running_norm_statistics(w, section, running_norm_statistics(norm));
}

// The statistics of `section`, checked against what RunningNorm::set_statistics accepts for the
// target (same dimension, finite mean, finite var >= 0, finite count > 0; kLayout otherwise). The
// target is not modified.
template <typename Scalar>
RunningNormStatistics read_running_norm(const CheckpointReader& reader, const std::string& section,
                                        const RunningNorm<Scalar>& target) {
  SectionReader r = reader.section(section);
  const std::uint64_t dim = r.read_u64();
  const auto expected = static_cast<std::uint64_t>(target.mean().size());
  if (dim != expected)
    r.fail("dimension " + std::to_string(dim) + " in the file, " + std::to_string(expected) +
           " expected");
  RunningNormStatistics s;
  s.count = r.read_f64();
  s.mean.resize(target.mean().size());
  s.var.resize(target.mean().size());
  r.read_array(s.mean.data(), static_cast<std::size_t>(s.mean.size()));
  r.read_array(s.var.data(), static_cast<std::size_t>(s.var.size()));
  r.expect_end();
  if (!(std::isfinite(s.count) && s.count > 0)) r.fail("count must be finite and positive");
  if (!s.mean.allFinite()) r.fail("mean has non-finite entries");
  if (!(s.var.allFinite() && (s.var.array() >= 0.0).all()))
    r.fail("var must be finite and non-negative");
  return s;
}

// A RunningNorm section in a description (core/checkpoint_archive.hpp).
template <typename Scalar>
void describe_running_norm(CheckpointOutArchive& a, const std::string& section,
                           RunningNormStatistics& s, const RunningNorm<Scalar>&) {
  write_running_norm_statistics(a.writer(), a.name(section), s);
}
template <typename Scalar>
void describe_running_norm(CheckpointInArchive& a, const std::string& section,
                           RunningNormStatistics& s, const RunningNorm<Scalar>& target) {
  a.finish();
  s = read_running_norm(a.reader(), a.name(section), target);
}

}  // namespace simba
