// Checkpoint section for a ParameterStore, and the scalar-type and layout description that the
// sections of objects over a store share (optim/adamw_checkpoint.hpp). Like every section, it has
// a writer and a staged reader that validates the section against the object without touching it,
// so that a loader (nn/network_checkpoint.hpp's load_network, or an agent's own) can read and
// validate everything first and then assign, leaving every object unchanged when a load is
// refused. The sections of the other objects live with their types: RunningNorm in
// layers/running_norm_checkpoint.hpp, AdamW in optim/adamw_checkpoint.hpp.
//
// Section contents (tagged values, see checkpoint.hpp):
//   parameters    string scalar type ("float32" / "float64"), layout, values array
// where a layout is u64 group count, then per group: string name, u64 rows, u64 cols.
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/types.hpp"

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

// StoreLike: ParameterStore or the ParameterTable it holds (what an optimiser keeps).
template <template <typename> class StoreLike, typename Scalar>
void write_scalar_type_and_layout(CheckpointWriter& w, const StoreLike<Scalar>& store) {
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
template <template <typename> class StoreLike, typename Scalar>
void check_scalar_type_and_layout(SectionReader& r, const StoreLike<Scalar>& target) {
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

// Throws kLayout naming the group and index of the first non-finite entry of `v` (laid out as the
// target's parameter vector); `what` says which vector it is.
template <typename Scalar>
void require_finite(const SectionReader& r, const Vector<Scalar>& v,
                    const ParameterStore<Scalar>& target, const char* what) {
  if (v.allFinite()) return;
  Index at = 0;
  while (std::isfinite(v[at])) ++at;
  std::string where;
  for (const auto& g : target.groups())
    if (at >= g.offset && at < g.offset + g.size())
      where = " (group '" + g.name + "', element " + std::to_string(at - g.offset) + ")";
  r.fail(std::string("non-finite ") + what + " value" + where);
}

}  // namespace detail

// ---- ParameterStore --------------------------------------------------------------------------

// `values` (the store's size) under the store's scalar type and layout.
template <typename Scalar>
void write_parameter_values(CheckpointWriter& w, const std::string& section,
                            const ParameterStore<Scalar>& store, const Vector<Scalar>& values) {
  detail::require_allocated_store(store, "write_parameters");
  if (values.size() != store.size())
    throw std::invalid_argument("write_parameters: " + std::to_string(values.size()) +
                                " values for a store of " + std::to_string(store.size()));
  w.begin_section(section);
  detail::write_scalar_type_and_layout(w, store);
  w.write_array(values);
}

template <typename Scalar>
void write_parameters(CheckpointWriter& w, const std::string& section,
                      const ParameterStore<Scalar>& store) {
  write_parameter_values(w, section, store, store.values());
}

// The parameter values of `section`, after checking that the scalar type and layout are the
// target's and that every value is finite (kLayout otherwise, naming the first non-finite value's
// group). The target is not modified; assign with target.values() = result.
template <typename Scalar>
Vector<Scalar> read_parameters(const CheckpointReader& reader, const std::string& section,
                               const ParameterStore<Scalar>& target) {
  detail::require_allocated_store(target, "read_parameters");
  SectionReader r = reader.section(section);
  detail::check_scalar_type_and_layout(r, target);
  Vector<Scalar> values(target.size());
  r.read_array(values.data(), static_cast<std::size_t>(values.size()));
  r.expect_end();
  detail::require_finite(r, values, target, "parameter");
  return values;
}

// A parameters section in a description (checkpoint_archive.hpp): writes `values` under the
// target's layout, or reads them with read_parameters' checks.
template <typename Scalar>
void describe_parameters(CheckpointOutArchive& a, const std::string& section,
                         Vector<Scalar>& values, const ParameterStore<Scalar>& target) {
  write_parameter_values(a.writer(), a.name(section), target, values);
}
template <typename Scalar>
void describe_parameters(CheckpointInArchive& a, const std::string& section, Vector<Scalar>& values,
                         const ParameterStore<Scalar>& target) {
  a.finish();
  values = read_parameters(a.reader(), a.name(section), target);
}

}  // namespace simba
