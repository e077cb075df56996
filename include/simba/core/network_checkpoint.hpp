// Checkpoint sections for a network: its ParameterStore, optionally its RunningNorm and its AdamW
// state. Each object has a section writer and a staged reader that validates a section against
// the object without touching it, so that a loader (save_network / load_network below, or an
// agent's own) can read and validate everything first and then assign, leaving every object
// unchanged when a load is refused.
//
// Section contents (tagged values, see checkpoint.hpp):
//   parameters    string scalar type ("float32" / "float64"), layout, values array
//   adamw         string scalar type, layout, i64 step count, exp_avg array, exp_avg_sq array
//   running norm  u64 dim, f64 count, f64 array mean, f64 array var
// where a layout is u64 group count, then per group: string name, u64 rows, u64 cols.
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "simba/core/checkpoint.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/optim/adamw.hpp"

namespace simba {

namespace detail {

template <typename Scalar>
constexpr const char* scalar_type_name() {
  static_assert(std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>,
                "checkpoints hold float or double networks");
  return std::is_same_v<Scalar, float> ? "float32" : "float64";
}

template <typename Scalar>
void require_allocated_store(const ParameterStore<Scalar>& store, const char* where) {
  if (!store.allocated())
    throw std::logic_error(std::string(where) + ": the parameter store is not allocated");
}

template <typename Scalar>
void write_scalar_type_and_layout(CheckpointWriter& w, const ParameterStore<Scalar>& store) {
  w.write_string(scalar_type_name<Scalar>());
  w.write_u64(store.groups().size());
  for (const auto& g : store.groups()) {
    w.write_string(g.name);
    w.write_u64(static_cast<std::uint64_t>(g.rows));
    w.write_u64(static_cast<std::uint64_t>(g.cols));
  }
}

inline std::string describe_group(const std::string& name, std::uint64_t rows, std::uint64_t cols) {
  return "'" + name + "' " + std::to_string(rows) + "x" + std::to_string(cols);
}

// Reads what write_scalar_type_and_layout wrote and throws kLayout, naming the first mismatching
// group, unless it is the target's scalar type and layout.
template <typename Scalar>
void check_scalar_type_and_layout(SectionReader& r, const ParameterStore<Scalar>& target) {
  const std::string type = r.read_string();
  if (type != scalar_type_name<Scalar>())
    r.fail("scalar type " + type + " in the file, " + scalar_type_name<Scalar>() + " expected");
  const std::uint64_t file_groups = r.read_u64();
  const auto& groups = target.groups();
  for (std::uint64_t k = 0; k < file_groups; ++k) {
    const std::string name = r.read_string();
    const std::uint64_t rows = r.read_u64();
    const std::uint64_t cols = r.read_u64();
    if (k >= groups.size())
      r.fail("group " + std::to_string(k) + " is " + describe_group(name, rows, cols) +
             " in the file; the network has only " + std::to_string(groups.size()) + " groups");
    const auto& g = groups[static_cast<std::size_t>(k)];
    if (name != g.name || rows != static_cast<std::uint64_t>(g.rows) ||
        cols != static_cast<std::uint64_t>(g.cols))
      r.fail("group " + std::to_string(k) + " is " + describe_group(name, rows, cols) +
             " in the file, " + describe_group(g.name, g.rows, g.cols) + " in the network");
  }
  if (file_groups < groups.size()) {
    const auto& g = groups[static_cast<std::size_t>(file_groups)];
    r.fail("the file has " + std::to_string(file_groups) + " groups; group " +
           std::to_string(file_groups) + " of the network, " +
           describe_group(g.name, g.rows, g.cols) + ", is missing");
  }
}

}  // namespace detail

// ---- ParameterStore --------------------------------------------------------------------------

template <typename Scalar>
void write_parameters(CheckpointWriter& w, const std::string& section,
                      const ParameterStore<Scalar>& store) {
  detail::require_allocated_store(store, "write_parameters");
  w.begin_section(section);
  detail::write_scalar_type_and_layout(w, store);
  w.write_array(store.values());
}

// The parameter values of `section`, after checking that the scalar type and layout are the
// target's (kLayout otherwise). The target is not modified; assign with target.values() = result.
template <typename Scalar>
Vector<Scalar> read_parameters(const CheckpointReader& reader, const std::string& section,
                               const ParameterStore<Scalar>& target) {
  detail::require_allocated_store(target, "read_parameters");
  SectionReader r = reader.section(section);
  detail::check_scalar_type_and_layout(r, target);
  Vector<Scalar> values(target.size());
  r.read_array(values.data(), static_cast<std::size_t>(values.size()));
  r.expect_end();
  return values;
}

// ---- RunningNorm -----------------------------------------------------------------------------

struct RunningNormStatistics {
  Eigen::VectorXd mean, var;
  double count = 0;
};

template <typename Scalar>
void write_running_norm(CheckpointWriter& w, const std::string& section,
                        const RunningNorm<Scalar>& norm) {
  w.begin_section(section);
  w.write_u64(static_cast<std::uint64_t>(norm.mean().size()));
  w.write_f64(norm.count());
  w.write_array(norm.mean());
  w.write_array(norm.var());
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

// ---- AdamW -----------------------------------------------------------------------------------

template <typename Scalar>
struct AdamWState {
  Vector<Scalar> exp_avg, exp_avg_sq;
  std::int64_t step = 0;
};

// Moments and step count. Hyperparameters and the decay mask are not saved: they come from the
// code that builds the optimiser.
template <typename Scalar>
void write_adamw(CheckpointWriter& w, const std::string& section, const AdamW<Scalar>& optimizer) {
  w.begin_section(section);
  detail::write_scalar_type_and_layout(w, optimizer.store());
  w.write_i64(optimizer.step_count());
  w.write_array(optimizer.exp_avg());
  w.write_array(optimizer.exp_avg_sq());
}

// The optimiser state of `section`, checked against the target's parameter layout and
// AdamW::validate_state (kLayout otherwise). The target is not modified; apply with
// target.set_state(s.exp_avg, s.exp_avg_sq, s.step).
template <typename Scalar>
AdamWState<Scalar> read_adamw(const CheckpointReader& reader, const std::string& section,
                              const AdamW<Scalar>& target) {
  SectionReader r = reader.section(section);
  detail::check_scalar_type_and_layout(r, target.store());
  AdamWState<Scalar> s;
  s.step = r.read_i64();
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

// ---- Whole network ---------------------------------------------------------------------------

// Section names used by save_network / load_network.
inline constexpr const char* kParametersSection = "parameters";
inline constexpr const char* kRunningNormSection = "running_norm";
inline constexpr const char* kAdamWSection = "adamw";

// Saves the parameters, and the statistics and optimiser state when given, atomically to `path`.
template <typename Scalar>
void save_network(const std::string& path, const ParameterStore<Scalar>& params,
                  const RunningNorm<Scalar>* norm = nullptr,
                  const AdamW<Scalar>* optimizer = nullptr) {
  CheckpointWriter w;
  write_parameters(w, kParametersSection, params);
  if (norm != nullptr) write_running_norm(w, kRunningNormSection, *norm);
  if (optimizer != nullptr) write_adamw(w, kAdamWSection, *optimizer);
  w.save(path);
}

// Loads what save_network wrote. Sections for the objects given must be present (kLayout
// otherwise); other sections are ignored. Everything is read and validated before anything is
// assigned: when CheckpointError is thrown, params, norm and optimizer are unchanged. The
// optimiser must be the one over `params` (std::invalid_argument otherwise).
template <typename Scalar>
void load_network(const std::string& path, ParameterStore<Scalar>& params,
                  RunningNorm<Scalar>* norm = nullptr, AdamW<Scalar>* optimizer = nullptr) {
  if (optimizer != nullptr && &optimizer->store() != &params)
    throw std::invalid_argument("load_network: the optimiser is not the one over these parameters");
  const CheckpointReader reader(path);
  Vector<Scalar> values = read_parameters(reader, kParametersSection, params);
  RunningNormStatistics stats;
  if (norm != nullptr) stats = read_running_norm(reader, kRunningNormSection, *norm);
  AdamWState<Scalar> state;
  if (optimizer != nullptr) state = read_adamw(reader, kAdamWSection, *optimizer);

  // Everything is validated, so nothing below throws; values has the store's size, so the
  // assignment copies without reallocating and the layers' views stay valid.
  params.values() = values;
  if (norm != nullptr) norm->set_statistics(stats.mean, stats.var, stats.count);
  if (optimizer != nullptr) optimizer->set_state(state.exp_avg, state.exp_avg_sq, state.step);
}

}  // namespace simba
