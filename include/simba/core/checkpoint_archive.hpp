// One description per saved type, used both to write and to read it, so that the field lists of
// the writer and the reader cannot drift apart. A type's description is a function template
//
//   template <class Archive> void describe(Archive& a, MyState& s, const Context& c) {
//     a.section("my.state");
//     a.count("steps", s.steps);                  // i64 in [0, kMaxCheckpointCount]
//     a.finite("loss_sum", s.loss_sum);           // f64, finite
//     a.check(s.loss_sum >= 0, "loss_sum must be >= 0");
//     ...
//   }
//
// called with a CheckpointOutArchive (writes each field; checks are no-ops, but a count outside
// its bound is refused as reading would refuse it) or a
// CheckpointInArchive (reads each field into `s` and validates it at once, throwing
// CheckpointError kLayout naming the section and field). Each field's bound or finiteness check
// sits next to the field. The order of calls is the order of the values in the section, so a
// description is also the format's documentation.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "simba/core/checkpoint.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

namespace detail {

// The bound count(what, v, max) enforces for an Int, the same when writing as when reading:
// [0, min(max, the largest Int)].
template <typename Int>
std::int64_t archive_count_limit(std::int64_t max) {
  return std::min<std::int64_t>(max, static_cast<std::int64_t>(std::numeric_limits<Int>::max()));
}

}  // namespace detail

// Writes the fields of descriptions into a CheckpointWriter; section names get `prefix`.
// A count outside the bound that reading enforces is refused when writing too (CheckpointError
// kLayout naming the section and the field), so that no save writes a file its load refuses.
// With check_counts false it is written as it is: for tests that craft such files.
class CheckpointOutArchive {
 public:
  static constexpr bool kReading = false;

  explicit CheckpointOutArchive(CheckpointWriter& w, std::string prefix = "",
                                bool check_counts = true)
      : w_(w), prefix_(std::move(prefix)), check_counts_(check_counts) {}

  CheckpointWriter& writer() { return w_; }
  std::string name(const std::string& section) const { return prefix_ + section; }

  void section(const std::string& section) {
    section_ = name(section);
    w_.begin_section(section_);
  }

  // An integer count as i64, in [0, max] (the same bound as reading, checked here too).
  template <typename Int>
  void count(const char* what, Int& v, std::int64_t max = kMaxCheckpointCount) {
    static_assert(std::is_integral_v<Int>, "count() takes an integer");
    const std::int64_t limit = detail::archive_count_limit<Int>(max);
    const auto value = static_cast<std::int64_t>(v);
    if (check_counts_ && (value < 0 || value > limit))
      throw CheckpointError(CheckpointError::Kind::kLayout, "",
                            "section '" + section_ + "': cannot save " + what + " " +
                                std::to_string(value) + ", outside [0, " + std::to_string(limit) +
                                "]: a checkpoint with it would not load");
    w_.write_i64(value);
  }
  // A finite f64.
  void finite(const char*, double& v) { w_.write_f64(v); }
  // Any f64, NaN and infinities included; add a check() for the values that are allowed.
  void real(const char*, double& v) { w_.write_f64(v); }
  // A bool as u32 0 or 1.
  void flag(const char*, bool& v) { w_.write_u32(v ? 1 : 0); }
  // A random engine state (see SectionReader::read_rng for what is accepted).
  void rng(const char*, Rng& v) { w_.write_string(rng_state(v)); }
  // A finite vector of exactly `size` entries.
  void vector(const char*, Eigen::VectorXd& v, Index) { w_.write_array(v); }
  // A condition the values read so far must meet; nothing to do when writing.
  void check(bool, const std::string&) {}

 private:
  CheckpointWriter& w_;
  std::string prefix_;
  bool check_counts_;
  std::string section_;  // the open section's full name, for messages
};

// Reads the fields of descriptions from a verified CheckpointReader, validating each.
class CheckpointInArchive {
 public:
  static constexpr bool kReading = true;

  explicit CheckpointInArchive(const CheckpointReader& r, std::string prefix = "")
      : r_(r), prefix_(std::move(prefix)) {}

  const CheckpointReader& reader() const { return r_; }
  std::string name(const std::string& section) const { return prefix_ + section; }

  // Ends the previous section (every value must have been read) and opens `section`.
  void section(const std::string& section) {
    finish();
    current_ = r_.section(name(section));
    open_ = true;
  }
  // Ends the last section; call after the description.
  void finish() {
    if (open_) current_.expect_end();
    open_ = false;
  }

  template <typename Int>
  void count(const char* what, Int& v, std::int64_t max = kMaxCheckpointCount) {
    static_assert(std::is_integral_v<Int>, "count() takes an integer");
    v = static_cast<Int>(open().read_count(what, detail::archive_count_limit<Int>(max)));
  }
  void finite(const char* what, double& v) { v = open().read_finite_f64(what); }
  void real(const char*, double& v) { v = open().read_f64(); }
  void flag(const char* what, bool& v) {
    const std::uint32_t x = open().read_u32();
    if (x > 1) current_.fail(std::string(what) + " is " + std::to_string(x) + ", not 0 or 1");
    v = x == 1;
  }
  void rng(const char* what, Rng& v) { v = open().read_rng(what); }
  void vector(const char* what, Eigen::VectorXd& v, Index size) {
    Eigen::VectorXd read = open().read_vector<double>();
    if (read.size() != size)
      current_.fail(std::string(what) + " has " + std::to_string(read.size()) + " entries, " +
                    std::to_string(size) + " expected");
    if (!read.allFinite()) current_.fail(std::string(what) + " has non-finite entries");
    v = std::move(read);
  }
  void check(bool ok, const std::string& message) {
    if (!ok) fail(message);
  }
  // Throws kLayout naming the open section (or the last one read through `reader()`).
  [[noreturn]] void fail(const std::string& message) const {
    if (open_) current_.fail(message);
    throw CheckpointError(CheckpointError::Kind::kLayout, r_.path(), message);
  }

 private:
  SectionReader& open() {
    if (!open_) throw std::logic_error("CheckpointInArchive: field read before section()");
    return current_;
  }

  const CheckpointReader& r_;
  std::string prefix_;
  SectionReader current_{nullptr, 0, "", ""};
  bool open_ = false;
};

}  // namespace simba
