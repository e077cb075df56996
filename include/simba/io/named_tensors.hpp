// A network's weights as named tensors, and loading them back by name (docs/weights.md).
//
// Names: a tensor is named after its ParameterStore group (e.g. "actor.encoder.block0.fc1.weight"),
// with one documented exception: a group whose last component is "scale" (LayerNorm's learnt
// scale) is the tensor "<...>.weight", PyTorch's name for it, so every affine and normalisation
// parameter follows one weight/bias scheme. The store (and so every checkpoint) keeps the name
// "scale"; only this view renames it, so checkpoints written before keep loading.
// Shapes and layout: a group with one column whose last component is not "weight" (a bias, a
// LayerNorm scale, a Scaler, a log-std or log-alpha vector) is a vector [rows]; every other group
// is a matrix [rows, cols], a Linear or HyperDense weight being [out, in] as in PyTorch. Elements
// are in C order (row-major); the store keeps matrices column-major, so a matrix is transposed in
// memory on the way out and back in (the values W(i, j) are the same).
// RSNorm statistics (a RunningNorm, which lives outside the store): "<norm name>.mean" and
// "<norm name>.var", F64 [dim], and "<norm name>.count", F64 [] (a scalar).
//
// Loading (load_named_tensors) works as PyTorch's load_state_dict: strict by default (every target
// tensor given, nothing else given), or lenient with a report of missing and unexpected names;
// shapes must match in both modes. Everything is checked and converted into a staged copy first and
// assigned only when all of it is valid, so a refused load leaves the store and the statistics
// exactly as they were.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/types.hpp"
#include "simba/io/tensor.hpp"
#include "simba/layers/running_norm.hpp"

namespace simba {

// Name rules "from prefix" -> "to prefix". map_name applies the rule with the longest matching
// `from` (an empty `from` matches every name); a name no rule matches is kept. check_name_map
// refuses two rules with the same `from` (std::invalid_argument); renamed() and the loaders call
// it.
using NameMap = std::vector<std::pair<std::string, std::string>>;

inline void check_name_map(const NameMap& map) {
  for (std::size_t i = 0; i < map.size(); ++i)
    for (std::size_t j = i + 1; j < map.size(); ++j)
      if (map[i].first == map[j].first)
        throw std::invalid_argument("NameMap: two rules for the prefix '" + map[i].first + "'");
}

inline std::string map_name(const std::string& name, const NameMap& map) {
  const std::pair<std::string, std::string>* best = nullptr;
  for (const auto& rule : map) {
    if (name.compare(0, rule.first.size(), rule.first) == 0 &&
        (best == nullptr || rule.first.size() > best->first.size()))
      best = &rule;
  }
  if (best == nullptr) return name;
  return best->second + name.substr(best->first.size());
}

// The rules the other way round (to -> from): the export map of an import map.
inline NameMap inverted(const NameMap& map) {
  NameMap out;
  for (const auto& rule : map) out.emplace_back(rule.second, rule.first);
  return out;
}

// `tensors` with every name passed through map_name. Throws WeightsError kName (source
// "<tensors>") when two tensors end up with one name.
inline std::vector<NamedTensor> renamed(std::vector<NamedTensor> tensors, const NameMap& map) {
  check_name_map(map);
  std::map<std::string, std::string> seen;  // new name -> old name
  for (auto& t : tensors) {
    std::string to = map_name(t.name, map);
    const auto [it, fresh] = seen.emplace(to, t.name);
    if (!fresh)
      throw WeightsError(WeightsErrorKind::kName, "<tensors>",
                         "'" + it->second + "' and '" + t.name + "' both map to '" + to + "'");
    t.name = std::move(to);
  }
  return tensors;
}

// The tensor name of a store group: the group's name, with a last component "scale" shown as
// "weight" (see the top of this header).
inline std::string tensor_name_of(const std::string& group_name) {
  static const std::string kScale = ".scale";
  if (group_name.size() > kScale.size() &&
      group_name.compare(group_name.size() - kScale.size(), kScale.size(), kScale) == 0)
    return group_name.substr(0, group_name.size() - kScale.size()) + ".weight";
  return group_name;
}

// The tensor shape of a store group: [rows] for a one-column group not called "*.weight" (or
// "weight"), else [rows, cols].
inline std::vector<std::int64_t> tensor_shape_of(const ParameterGroup& g) {
  static const std::string kWeight = "weight";
  const auto dot = g.name.find_last_of('.');
  const std::string last = dot == std::string::npos ? g.name : g.name.substr(dot + 1);
  if (g.cols == 1 && last != kWeight) return {static_cast<std::int64_t>(g.rows)};
  return {static_cast<std::int64_t>(g.rows), static_cast<std::int64_t>(g.cols)};
}

namespace detail {

// Where a tensor of a load goes: a store group, or one of a RunningNorm's statistics.
struct TensorTarget {
  enum class Field { kGroup, kMean, kVar, kCount };
  std::string name;
  std::vector<std::int64_t> shape;
  Field field = Field::kGroup;
  std::size_t group = 0;
};

template <typename Scalar>
std::vector<TensorTarget> store_targets(const ParameterStore<Scalar>& store) {
  std::vector<TensorTarget> targets;
  const auto& groups = store.groups();
  for (std::size_t i = 0; i < groups.size(); ++i)
    targets.push_back({tensor_name_of(groups[i].name), tensor_shape_of(groups[i]),
                       TensorTarget::Field::kGroup, i});
  return targets;
}

template <typename NormScalar>
void append_norm_targets(std::vector<TensorTarget>& targets, const RunningNorm<NormScalar>& norm) {
  const auto dim = static_cast<std::int64_t>(norm.input_dim());
  targets.push_back({norm.name() + ".mean", {dim}, TensorTarget::Field::kMean, 0});
  targets.push_back({norm.name() + ".var", {dim}, TensorTarget::Field::kVar, 0});
  targets.push_back({norm.name() + ".count", {}, TensorTarget::Field::kCount, 0});
}

// name -> index into targets; WeightsError kName if two targets share a name (a store with both
// "x.scale" and "x.weight", or a norm named like a group).
inline std::map<std::string, std::size_t> index_targets(const std::vector<TensorTarget>& targets) {
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < targets.size(); ++i)
    if (!index.emplace(targets[i].name, i).second)
      throw WeightsError(WeightsErrorKind::kName, "<target>",
                         "two of the target's tensors are called '" + targets[i].name + "'");
  return index;
}

inline std::string name_list(const std::vector<std::string>& names) {
  constexpr std::size_t kShown = 8;
  std::string s;
  for (std::size_t i = 0; i < names.size() && i < kShown; ++i)
    s += (i > 0 ? ", '" : "'") + names[i] + "'";
  if (names.size() > kShown) s += " and " + std::to_string(names.size() - kShown) + " more";
  return s;
}

// The group's values in C order as a tensor of `dtype`.
template <typename Scalar>
NamedTensor group_tensor(const ParameterStore<Scalar>& store, std::size_t id, DType dtype) {
  const ParameterGroup& g = store.group(id);
  NamedTensor t{tensor_name_of(g.name), tensor_shape_of(g), dtype, {}};
  t.data.resize(static_cast<std::size_t>(g.size()) * dtype_size(dtype));
  const auto m = store.value(id);
  std::size_t k = 0;
  for (Index i = 0; i < g.rows; ++i)
    for (Index j = 0; j < g.cols; ++j) set_tensor_element(t, k++, static_cast<double>(m(i, j)));
  return t;
}

}  // namespace detail

// The store's groups as tensors, in the store's order, each of the store's dtype (F32 for float,
// F64 for double); `dtype` (a float type) converts them (e.g. to BF16 for a smaller file).
template <typename Scalar>
std::vector<NamedTensor> named_tensors(const ParameterStore<Scalar>& store,
                                       DType dtype = dtype_of<Scalar>()) {
  if (!store.allocated()) throw std::logic_error("named_tensors: the store is not allocated");
  if (!is_float_dtype(dtype))
    throw std::invalid_argument(std::string("named_tensors: ") + dtype_name(dtype) +
                                " is not a float dtype");
  detail::index_targets(detail::store_targets(store));  // refuses colliding names
  std::vector<NamedTensor> out;
  for (std::size_t i = 0; i < store.groups().size(); ++i)
    out.push_back(detail::group_tensor(store, i, dtype));
  return out;
}

// Appends the statistics of `norm` (mean, var, count; F64, the type they are kept in).
template <typename NormScalar>
void append_named_tensors(std::vector<NamedTensor>& out, const RunningNorm<NormScalar>& norm) {
  const Eigen::VectorXd& mean = norm.mean();
  const Eigen::VectorXd& var = norm.var();
  const double count = norm.count();
  const auto dim = static_cast<std::int64_t>(norm.input_dim());
  out.push_back(make_tensor(norm.name() + ".mean", {dim}, mean.data(),
                            static_cast<std::size_t>(mean.size())));
  out.push_back(
      make_tensor(norm.name() + ".var", {dim}, var.data(), static_cast<std::size_t>(var.size())));
  out.push_back(make_tensor(norm.name() + ".count", {}, &count, 1));
}

// The store's tensors followed by the statistics of `norm`. Throws WeightsError kName if a
// statistic's name is a group's.
template <typename Scalar, typename NormScalar>
std::vector<NamedTensor> named_tensors(const ParameterStore<Scalar>& store,
                                       const RunningNorm<NormScalar>& norm,
                                       DType dtype = dtype_of<Scalar>()) {
  std::vector<NamedTensor> out = named_tensors(store, dtype);
  std::vector<detail::TensorTarget> targets = detail::store_targets(store);
  detail::append_norm_targets(targets, norm);
  detail::index_targets(targets);
  append_named_tensors(out, norm);
  return out;
}

struct LoadOptions {
  // Every target tensor must be given and nothing else (WeightsError kName otherwise). When
  // false, targets not given keep their values and unexpected tensors are ignored; both are
  // reported.
  bool strict = true;
  // Applied to the source's names before they are matched (map_name): e.g. {"", "actor."} loads a
  // PyTorch actor's "encoder.embed.weight" into "actor.encoder.embed.weight".
  NameMap name_map;
  // F64 tensors into a float store, rounded to nearest. Off by default, so that a double-precision
  // export is not rounded without being asked; F32, F16 and BF16 always load (exactly) into either
  // store, and into the statistics (kept in double).
  bool allow_narrowing = false;
};

// What a load did. Names of the target (after the name map) except `unexpected`, which names the
// source's tensors as given.
struct LoadReport {
  std::vector<std::string> loaded;      // in the source's order
  std::vector<std::string> missing;     // target tensors not given (they kept their values)
  std::vector<std::string> unexpected;  // source tensors that match no target (ignored)
};

namespace detail {

struct Assignment {
  std::size_t target;
  const NamedTensor* tensor;
};

// Checks `tensors` against `targets` (names, shapes, dtypes, byte counts) and returns the report
// and the assignments; throws WeightsError (source "<tensors>") for anything that refuses the load.
inline LoadReport plan_load(const std::vector<TensorTarget>& targets,
                            const std::vector<NamedTensor>& tensors, const LoadOptions& options,
                            DType store_dtype, std::vector<Assignment>& assignments) {
  using Kind = WeightsErrorKind;
  static const std::string kSource = "<tensors>";
  check_name_map(options.name_map);
  const std::map<std::string, std::size_t> index = index_targets(targets);
  std::map<std::string, std::string> seen;  // mapped name -> source name
  std::vector<bool> given(targets.size(), false);
  LoadReport report;
  for (const NamedTensor& t : tensors) {
    std::uint64_t bytes = 0;
    if (!checked_byte_count(t.shape, dtype_size(t.dtype), bytes) || bytes != t.data.size())
      throw WeightsError(Kind::kFormat, kSource,
                         "tensor '" + t.name + "' has " + std::to_string(t.data.size()) +
                             " bytes of data, not what " + dtype_name(t.dtype) + " x " +
                             shape_string(t.shape) + " takes");
    const std::string name = map_name(t.name, options.name_map);
    const auto [prev, fresh] = seen.emplace(name, t.name);
    if (!fresh)
      throw WeightsError(Kind::kName, kSource,
                         prev->second == t.name ? "tensor '" + t.name + "' is given twice"
                                                : "tensors '" + prev->second + "' and '" + t.name +
                                                      "' both map to '" + name + "'");
    const auto it = index.find(name);
    if (it == index.end()) {
      report.unexpected.push_back(t.name);
      continue;
    }
    const TensorTarget& target = targets[it->second];
    const std::string label =
        name == t.name ? "'" + name + "'" : "'" + t.name + "' ('" + name + "')";
    if (t.shape != target.shape)
      throw WeightsError(Kind::kShape, kSource,
                         "tensor " + label + " has shape " + shape_string(t.shape) +
                             ", the target's is " + shape_string(target.shape));
    const bool into_store = target.field == TensorTarget::Field::kGroup;
    if (!is_float_dtype(t.dtype))
      throw WeightsError(Kind::kDtype, kSource,
                         "tensor " + label + " is " + dtype_name(t.dtype) +
                             "; only F64, F32, F16 and BF16 load into a float target");
    if (into_store && store_dtype == DType::kF32 && t.dtype == DType::kF64 &&
        !options.allow_narrowing)
      throw WeightsError(Kind::kDtype, kSource,
                         "tensor " + label +
                             " is F64 and the target holds F32 (set LoadOptions::allow_narrowing "
                             "to round it)");
    given[it->second] = true;
    assignments.push_back({it->second, &t});
    report.loaded.push_back(name);
  }
  for (std::size_t i = 0; i < targets.size(); ++i)
    if (!given[i]) report.missing.push_back(targets[i].name);
  if (options.strict && (!report.missing.empty() || !report.unexpected.empty())) {
    std::string detail = "strict load:";
    if (!report.missing.empty())
      detail += " " + std::to_string(report.missing.size()) +
                " missing: " + name_list(report.missing) + ";";
    if (!report.unexpected.empty())
      detail += " " + std::to_string(report.unexpected.size()) +
                " unexpected: " + name_list(report.unexpected) + ";";
    detail.pop_back();
    throw WeightsError(Kind::kName, kSource, detail);
  }
  return report;
}

template <typename Scalar, typename NormScalar>
LoadReport load_into(ParameterStore<Scalar>& store, RunningNorm<NormScalar>* norm,
                     const std::vector<NamedTensor>& tensors, const LoadOptions& options) {
  using Kind = WeightsErrorKind;
  static const std::string kSource = "<tensors>";
  if (!store.allocated()) throw std::logic_error("load_named_tensors: the store is not allocated");
  std::vector<TensorTarget> targets = store_targets(store);
  if (norm != nullptr) append_norm_targets(targets, *norm);
  std::vector<Assignment> assignments;
  LoadReport report = plan_load(targets, tensors, options, dtype_of<Scalar>(), assignments);

  // Stage: every value converted and checked before anything is assigned.
  Vector<Scalar> values = store.values();
  Eigen::VectorXd mean, var;
  double count = 0;
  if (norm != nullptr) {
    mean = norm->mean();
    var = norm->var();
    count = norm->count();
  }
  for (const Assignment& a : assignments) {
    const TensorTarget& target = targets[a.target];
    const NamedTensor& t = *a.tensor;
    switch (target.field) {
      case TensorTarget::Field::kGroup: {
        const ParameterGroup& g = store.group(target.group);
        std::size_t k = 0;
        for (Index i = 0; i < g.rows; ++i)
          for (Index j = 0; j < g.cols; ++j) {
            const double v = tensor_element(t, k++);
            const auto s = static_cast<Scalar>(v);
            if (std::isfinite(v) && !std::isfinite(s))
              throw WeightsError(Kind::kValue, kSource,
                                 "tensor '" + t.name + "': element " + std::to_string(k - 1) +
                                     " = " + number_string(v) + " is beyond float's range");
            values[g.offset + j * g.rows + i] = s;
          }
        break;
      }
      case TensorTarget::Field::kMean:
      case TensorTarget::Field::kVar: {
        Eigen::VectorXd& out = target.field == TensorTarget::Field::kMean ? mean : var;
        for (Index i = 0; i < out.size(); ++i)
          out[i] = tensor_element(t, static_cast<std::size_t>(i));
        break;
      }
      case TensorTarget::Field::kCount:
        count = tensor_element(t, 0);
        break;
    }
  }
  if (norm != nullptr) {
    const std::string& n = norm->name();
    if (!mean.allFinite())
      throw WeightsError(Kind::kValue, kSource, "tensor '" + n + ".mean' must be finite");
    if (!var.allFinite() || !(var.array() >= 0.0).all())
      throw WeightsError(Kind::kValue, kSource,
                         "tensor '" + n + ".var' must be finite and non-negative");
    if (!(std::isfinite(count) && count > 0.0))
      throw WeightsError(
          Kind::kValue, kSource,
          "tensor '" + n + ".count' must be finite and positive, got " + number_string(count));
  }

  // Commit. The store's vector keeps its size (no reallocation: layers' views stay valid) and
  // set_statistics accepts what was checked above.
  store.values() = values;
  if (norm != nullptr) norm->set_statistics(mean, var, count);
  return report;
}

}  // namespace detail

// Loads `tensors` into the store by name (see the top of this header and LoadOptions). Throws
// WeightsError (kFormat, kName, kShape, kDtype, kValue; source "<tensors>") and changes nothing
// when the load is refused; std::logic_error if the store is not allocated.
template <typename Scalar>
LoadReport load_named_tensors(ParameterStore<Scalar>& store,
                              const std::vector<NamedTensor>& tensors,
                              const LoadOptions& options = {}) {
  return detail::load_into<Scalar, Scalar>(store, nullptr, tensors, options);
}

// The same for the store and the statistics of `norm` together ("<norm name>.mean", ".var",
// ".count"): both change, or neither.
template <typename Scalar, typename NormScalar>
LoadReport load_named_tensors(ParameterStore<Scalar>& store, RunningNorm<NormScalar>& norm,
                              const std::vector<NamedTensor>& tensors,
                              const LoadOptions& options = {}) {
  return detail::load_into(store, &norm, tensors, options);
}

}  // namespace simba
