// One description per configuration struct, and what follows from it.
//
// Each configuration (SacConfig, Td3Config, SimbaV2SacConfig, PpoConfig, and the network structs
// they hold) has one function next to it,
//   template <class C, class V> void describe_config(C& config, V&& visit)   (C: the struct or
//                                                                            const the struct)
// that calls visit(const FieldInfo&, member&) once per field, in declaration order. A FieldInfo
// says everything the library knows about a field in one place: its key (the checkpoint key:
// "gamma", "actor.hidden"), its kind (architecture: defines the networks or the saved state's
// layout, so a checkpoint must match it; training: may differ on load, and the difference is
// reported), its bound, and a line of help. A nested struct (a network, SimbaV2's support) is
// described by its own describe_config and listed with describe_group(), which prefixes its keys.
//
// Derived from the description, so none of them can forget a field:
//   validate_fields(c, where)      every field's bound (the simple, per-field part of each
//                                  validate(); cross-field checks stay written out beside it),
//   config_fields_text(c, text)    the checkpoint's (key, text) list, in declaration order,
//   is_training_field<Config>(key) a key's kind, for loading checkpoints,
//   field_info<Config>(key)        one field's description (the CLI takes its ranges from it).
// An unset std::optional field is valid (resolve() fills it in) and has the text "unset".
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/error.hpp"

namespace simba {

// An agent configuration as (name, text) pairs, in declaration order (the checkpoint's
// configuration section, summary files, config_differences()).
using ConfigFields = std::vector<std::pair<std::string, std::string>>;

// Whether a field must match when a checkpoint is loaded (kArchitecture: the networks, the number
// of critics, SimbaV2's support) or only steers training (kTraining: rates, optimiser constants,
// discount, noise, batch, buffer, warm-up, replay ratio, rollout and loss settings, seed).
enum class FieldKind { kArchitecture, kTraining };

// The constraint on one field's value, as validate() checks it and messages and --help print it.
// kAtLeast is meant for integers (it admits +inf); every other bound refuses NaN.
struct FieldBound {
  enum class Type {
    kNone,          // anything (a seed, a bool)
    kFinite,        // finite
    kFiniteNonneg,  // finite and >= 0
    kPositive,      // finite and > 0
    kClosed,        // in [lo, hi]
    kHalfOpen,      // in [lo, hi)
    kOpen,          // in (lo, hi)
    kAtLeast,       // >= lo
    kEither,        // lo or hi
    kTextEither     // the text a or the text b
  };
  Type type = Type::kNone;
  double lo = 0, hi = 0;
  const char* a = nullptr;
  const char* b = nullptr;

  static constexpr FieldBound none() { return {}; }
  static constexpr FieldBound finite() { return {Type::kFinite, 0, 0, nullptr, nullptr}; }
  static constexpr FieldBound finite_nonneg() {
    return {Type::kFiniteNonneg, 0, 0, nullptr, nullptr};
  }
  static constexpr FieldBound positive() { return {Type::kPositive, 0, 0, nullptr, nullptr}; }
  static constexpr FieldBound in(double lo, double hi) {
    return {Type::kClosed, lo, hi, nullptr, nullptr};
  }
  static constexpr FieldBound half_open(double lo, double hi) {
    return {Type::kHalfOpen, lo, hi, nullptr, nullptr};
  }
  static constexpr FieldBound open(double lo, double hi) {
    return {Type::kOpen, lo, hi, nullptr, nullptr};
  }
  static constexpr FieldBound at_least(double lo) {
    return {Type::kAtLeast, lo, 0, nullptr, nullptr};
  }
  static constexpr FieldBound either(double x, double y) {
    return {Type::kEither, x, y, nullptr, nullptr};
  }
  static constexpr FieldBound either(const char* x, const char* y) {
    return {Type::kTextEither, 0, 0, x, y};
  }
};

// One field: `group` is "" for a field of the configuration itself, else the nested struct's key
// ("actor"); `name` the field's own name. key() is the checkpoint key.
struct FieldInfo {
  const char* group;
  const char* name;
  FieldKind kind;
  FieldBound bound;
  const char* help;

  std::string key() const { return *group ? std::string(group) + "." + name : std::string(name); }
};

// Exact text of a double: "%.17g" round-trips, so equal texts mean equal values (the checkpoint
// text of SacConfig's, Td3Config's and PpoConfig's real fields).
inline std::string exact_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

namespace detail {

// Shortest round-tripping text of a double, for messages ("1024", "1e+17", "0.3"), and the
// checkpoint text of SimbaV2SacConfig's real fields.
inline std::string number_text(double v) {
  char buf[40];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

// Selects the describe_config overload of configuration type T (const or not).
template <class C, class T>
using if_config_t = std::enable_if_t<std::is_same_v<std::remove_const_t<C>, T>, int>;

// The visitor of a nested struct's fields: sets their group, then calls the outer visitor.
template <class V>
struct GroupVisitor {
  const char* group;
  V& visit;
  template <class T>
  void operator()(FieldInfo f, T& value) const {
    f.group = group;
    visit(f, value);
  }
};

inline bool admits(const FieldBound& b, double v) {
  using T = FieldBound::Type;
  switch (b.type) {
    case T::kNone:
    case T::kTextEither:
      return true;
    case T::kFinite:
      return std::isfinite(v);
    case T::kFiniteNonneg:
      return std::isfinite(v) && v >= 0;
    case T::kPositive:
      return std::isfinite(v) && v > 0;
    case T::kClosed:
      return v >= b.lo && v <= b.hi;
    case T::kHalfOpen:
      return v >= b.lo && v < b.hi;
    case T::kOpen:
      return v > b.lo && v < b.hi;
    case T::kAtLeast:
      return v >= b.lo;
    case T::kEither:
      return v == b.lo || v == b.hi;
  }
  return false;
}

inline bool admits(const FieldBound& b, const std::string& s) {
  return b.type != FieldBound::Type::kTextEither || s == b.a || s == b.b;
}

// What a message says the value must be: "in [0, 1]", "finite and >= 0", "\"simba\" or \"mlp\"".
inline std::string bound_text(const FieldBound& b) {
  using T = FieldBound::Type;
  const auto n = [](double v) { return number_text(v); };
  switch (b.type) {
    case T::kNone:
      return "anything";
    case T::kFinite:
      return "finite";
    case T::kFiniteNonneg:
      return "finite and >= 0";
    case T::kPositive:
      return "finite and > 0";
    case T::kClosed:
      return "in [" + n(b.lo) + ", " + n(b.hi) + "]";
    case T::kHalfOpen:
      return "in [" + n(b.lo) + ", " + n(b.hi) + ")";
    case T::kOpen:
      return "in (" + n(b.lo) + ", " + n(b.hi) + ")";
    case T::kAtLeast:
      return ">= " + n(b.lo);
    case T::kEither:
      return n(b.lo) + " or " + n(b.hi);
    case T::kTextEither:
      return "\"" + std::string(b.a) + "\" or \"" + b.b + "\"";
  }
  return "";
}

// A value's text in messages.
inline std::string value_text(double v) { return number_text(v); }
inline std::string value_text(const std::string& s) { return "\"" + s + "\""; }
template <class T, std::enable_if_t<std::is_integral_v<T>, int> = 0>
std::string value_text(T v) {
  return std::to_string(v);
}

// Throws std::invalid_argument "`where`[.group]: name must be <bound>, got <value>" unless the
// value is within the field's bound (an unset optional and a bool always are).
template <class T>
void check_field(const std::string& where, const FieldInfo& f, const T& value) {
  if constexpr (is_optional<T>::value) {
    if (value) check_field(where, f, *value);
  } else if constexpr (std::is_same_v<T, bool>) {
    return;
  } else {
    bool ok;
    if constexpr (std::is_arithmetic_v<T>)
      ok = admits(f.bound, static_cast<double>(value));
    else
      ok = admits(f.bound, value);
    if (!ok)
      require(
          false, *f.group ? where + "." + f.group : where,
          std::string(f.name) + " must be " + bound_text(f.bound) + ", got " + value_text(value));
  }
}

// A field's checkpoint text: integers in base 10, bools "true"/"false", reals through
// `real_text`, an unset optional "unset".
template <class T, class RealText>
std::string field_text(const T& value, RealText real_text) {
  if constexpr (is_optional<T>::value) {
    return value ? field_text(*value, real_text) : std::string("unset");
  } else if constexpr (std::is_same_v<T, bool>) {
    return value ? "true" : "false";
  } else if constexpr (std::is_floating_point_v<T>) {
    return real_text(static_cast<double>(value));
  } else if constexpr (std::is_integral_v<T>) {
    return std::to_string(value);
  } else {
    return value;
  }
}

}  // namespace detail

// Lists the fields of a nested struct `sub` (which has its own describe_config) with keys
// `group`.name.
template <class Sub, class V>
void describe_group(const char* group, Sub& sub, V& visit) {
  describe_config(sub, detail::GroupVisitor<V>{group, visit});
}

// Throws std::invalid_argument naming the first field (in declaration order) outside its bound:
// "`where`: name must be <bound>, got <value>" ("`where`.group: ..." for a nested field).
template <class Config>
void validate_fields(const Config& c, const std::string& where) {
  describe_config(
      c, [&](const FieldInfo& f, const auto& value) { detail::check_field(where, f, value); });
}

// Every field as (key, text), in declaration order: the checkpoint's configuration fields. Reals
// are written with real_text (exact_text or detail::number_text: each configuration keeps the
// one its checkpoints have always used).
template <class Config, class RealText>
ConfigFields config_fields_text(const Config& c, RealText real_text) {
  ConfigFields f;
  describe_config(c, [&](const FieldInfo& info, const auto& value) {
    f.emplace_back(info.key(), detail::field_text(value, real_text));
  });
  return f;
}

// The description of the field `key` of Config, or std::nullopt when Config has no such field.
template <class Config>
std::optional<FieldInfo> field_info(const std::string& key) {
  std::optional<FieldInfo> found;
  const Config c{};
  describe_config(c, [&](const FieldInfo& f, const auto&) {
    if (!found && f.key() == key) found = f;
  });
  return found;
}

// Whether `key` is a training field of Config (FieldKind::kTraining): a checkpoint whose value
// differs still loads, and config_differences() reports it. A key Config does not have is not.
template <class Config>
bool is_training_field(const std::string& key) {
  const std::optional<FieldInfo> f = field_info<Config>(key);
  return f && f->kind == FieldKind::kTraining;
}

}  // namespace simba
