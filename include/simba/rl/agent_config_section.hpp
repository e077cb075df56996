// The "config" section of an agent checkpoint in its generic form: scalar type, dimensions and
// every configuration field as (key, text) pairs, written and compared on load. The format of
// td3_checkpoint.hpp's and agent_checkpoint.hpp's config sections, for agents written since.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/types.hpp"

namespace simba {

using ConfigFields = std::vector<std::pair<std::string, std::string>>;

// Section layout: string scalar type, i64 obs_dim, i64 act_dim, u64 n, n x (string key, string
// value).
template <typename Scalar>
void write_agent_config(CheckpointWriter& w, const std::string& section, Index obs_dim,
                        Index act_dim, const ConfigFields& fields) {
  w.begin_section(section);
  w.write_string(detail::scalar_type_name<Scalar>());
  w.write_i64(static_cast<std::int64_t>(obs_dim));
  w.write_i64(static_cast<std::int64_t>(act_dim));
  w.write_u64(fields.size());
  for (const auto& [key, value] : fields) {
    w.write_string(key);
    w.write_string(value);
  }
}

// Throws CheckpointError (kLayout) naming the first difference between the file's section and the
// given agent description: scalar type, dimensions, a field's name or value, a missing or extra
// field.
template <typename Scalar>
void check_agent_config(const CheckpointReader& reader, const std::string& section, Index obs_dim,
                        Index act_dim, const ConfigFields& expected) {
  SectionReader r = reader.section(section);
  const std::string type = r.read_string();
  if (type != detail::scalar_type_name<Scalar>())
    r.fail("the file holds a " + type + " agent, this agent is " +
           detail::scalar_type_name<Scalar>());
  const std::int64_t file_obs = r.read_i64(), file_act = r.read_i64();
  if (file_obs != obs_dim || file_act != act_dim)
    r.fail("the file's agent has observation/action dimensions " + std::to_string(file_obs) + "/" +
           std::to_string(file_act) + ", this agent " + std::to_string(obs_dim) + "/" +
           std::to_string(act_dim));
  const std::uint64_t n = r.read_u64();
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::string key = r.read_string(), value = r.read_string();
    if (k >= expected.size()) r.fail("unknown configuration field '" + key + "' in the file");
    const auto& [want_key, want_value] = expected[static_cast<std::size_t>(k)];
    if (key != want_key)
      r.fail("configuration field " + std::to_string(k) + " is '" + key + "' in the file, '" +
             want_key + "' expected");
    if (value != want_value)
      r.fail("configuration differs: " + key + " is " + value + " in the file, " + want_value +
             " in this agent");
  }
  if (n < expected.size())
    r.fail("configuration field '" + expected[static_cast<std::size_t>(n)].first +
           "' is missing from the file");
  r.expect_end();
}

}  // namespace simba
