// One contiguous parameter vector and one gradient vector per network, cut into named groups.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "simba/core/types.hpp"

namespace simba {

// A named slice of a ParameterStore, viewed as a rows x cols column-major matrix.
struct ParameterGroup {
  std::string name;  // e.g. "block0.fc1.weight"
  Index rows = 0;
  Index cols = 0;
  Index offset = 0;  // first element in the flat vectors
  Index size() const { return rows * cols; }
};

// Upper bound on a group's rows, its cols and a store's total number of parameters: 2^31 - 1.
// Eigen hands dimensions to BLAS (SIMBA_USE_BLAS) as 32-bit ints, and the bound keeps every
// size product in declare() far from signed overflow; at this bound a double store's values and
// gradients take 32 GiB. Exceeding it is refused with std::invalid_argument naming the group,
// before any arithmetic on the sizes and before anything is allocated.
inline constexpr Index kMaxParameters = Index{std::numeric_limits<std::int32_t>::max()};

// Throws std::invalid_argument("<where>: <what> = a x b exceeds the limit ...") unless
// a, b >= 0 and a * b <= kMaxParameters; returns a * b. For sizes computed from user input (hidden
// widths times expansion factors) before they reach a store.
inline Index checked_size_product(Index a, Index b, const std::string& where, const char* what) {
  if (a < 0 || b < 0)
    throw std::invalid_argument(where + ": " + what + " has a negative factor (" +
                                std::to_string(a) + " x " + std::to_string(b) + ")");
  if (a > kMaxParameters || b > kMaxParameters || (a != 0 && b > kMaxParameters / a))
    throw std::invalid_argument(where + ": " + what + " = " + std::to_string(a) + " x " +
                                std::to_string(b) + " exceeds the limit of " +
                                std::to_string(kMaxParameters) + " parameters");
  return a * b;
}

// The groups, values and gradients of one network. It lives on the heap, owned by a
// ParameterStore, so its address is stable when the store moves: layers keep a pointer to it
// (through Parameter below) and stay valid across moves of the store or of the network that owns
// it. Users reach it through ParameterStore; its members mirror the store's.
template <typename Scalar>
class ParameterTable {
 public:
  using Id = std::size_t;

  Id declare(std::string name, Index rows, Index cols) {
    if (allocated_)
      throw std::logic_error("ParameterStore: declare('" + name + "') after allocate()");
    if (rows < 0 || cols < 0)
      throw std::invalid_argument("ParameterStore: group '" + name + "' has a negative dimension");
    // Every bound is checked by division or comparison first: rows * cols and size_ + n cannot
    // overflow below.
    if (rows > kMaxParameters || cols > kMaxParameters ||
        (rows != 0 && cols > kMaxParameters / rows) || rows * cols > kMaxParameters - size_)
      throw std::invalid_argument("ParameterStore: group '" + name + "' (" + std::to_string(rows) +
                                  " x " + std::to_string(cols) + ") would take the network past " +
                                  std::to_string(size_) + " + that, over the limit of " +
                                  std::to_string(kMaxParameters) + " parameters");
    for (const auto& g : groups_)
      if (g.name == name)
        throw std::invalid_argument("ParameterStore: group '" + name + "' declared twice");
    groups_.push_back({
        std::move(name),
        rows,
        cols,
        size_,
    });
    size_ += rows * cols;
    return groups_.size() - 1;
  }

  void allocate() {
    if (allocated_) return;
    // size_ <= kMaxParameters, so the bytes fit in size_t wherever Index is 64-bit; the check is
    // for 32-bit targets.
    constexpr auto kMaxBytes = std::numeric_limits<std::size_t>::max();
    if (static_cast<std::size_t>(size_) > kMaxBytes / (2 * sizeof(Scalar)))
      throw std::length_error("ParameterStore: " + std::to_string(size_) +
                              " parameters and their gradients do not fit in memory");
    values_ = Vector<Scalar>::Zero(size_);
    grads_ = Vector<Scalar>::Zero(size_);
    allocated_ = true;
  }

  bool allocated() const { return allocated_; }
  Index size() const { return size_; }
  const std::vector<ParameterGroup>& groups() const { return groups_; }
  const ParameterGroup& group(Id id) const { return groups_.at(id); }

  Id find(const std::string& name) const {
    for (Id i = 0; i < groups_.size(); ++i)
      if (groups_[i].name == name) return i;
    throw std::out_of_range("ParameterStore: no group named '" + name + "'");
  }

  Vector<Scalar>& values() { return values_; }
  const Vector<Scalar>& values() const { return values_; }
  Vector<Scalar>& grads() { return grads_; }
  const Vector<Scalar>& grads() const { return grads_; }

  MatrixMap<Scalar> value(Id id) { return map(values_, id); }
  ConstMatrixMap<Scalar> value(Id id) const { return cmap(values_, id); }
  MatrixMap<Scalar> grad(Id id) { return map(grads_, id); }
  ConstMatrixMap<Scalar> grad(Id id) const { return cmap(grads_, id); }

 private:
  MatrixMap<Scalar> map(Vector<Scalar>& v, Id id) {
    require_allocated();
    const auto& g = groups_.at(id);
    return MatrixMap<Scalar>(v.data() + g.offset, g.rows, g.cols);
  }
  ConstMatrixMap<Scalar> cmap(const Vector<Scalar>& v, Id id) const {
    require_allocated();
    const auto& g = groups_.at(id);
    return ConstMatrixMap<Scalar>(v.data() + g.offset, g.rows, g.cols);
  }
  void require_allocated() const {
    if (!allocated_) throw std::logic_error("ParameterStore: parameters used before allocate()");
  }

  std::vector<ParameterGroup> groups_;
  Index size_ = 0;
  bool allocated_ = false;
  Vector<Scalar> values_;
  Vector<Scalar> grads_;
};

// A layer's view of one group: the table it lives in and its id. Move-only, so a layer holding one
// cannot be copied into a second live view of the same parameters (copying a layer is a compile
// error; ParameterStore::clone and Network::clone make independent copies). Valid while the table
// lives, whatever happens to the ParameterStore object that owns it.
template <typename Scalar>
class Parameter {
 public:
  using Id = typename ParameterTable<Scalar>::Id;

  Parameter() = default;
  Parameter(ParameterTable<Scalar>& table, Id id) : table_(&table), id_(id) {}
  Parameter(const Parameter&) = delete;
  Parameter& operator=(const Parameter&) = delete;
  Parameter(Parameter&&) noexcept = default;
  Parameter& operator=(Parameter&&) noexcept = default;

  Id id() const { return id_; }
  MatrixMap<Scalar> value() { return table().value(id_); }
  ConstMatrixMap<Scalar> value() const { return std::as_const(table()).value(id_); }
  MatrixMap<Scalar> grad() { return table().grad(id_); }
  ConstMatrixMap<Scalar> grad() const { return std::as_const(table()).grad(id_); }

 private:
  ParameterTable<Scalar>& table() const {
    if (table_ == nullptr) throw std::logic_error("Parameter: not declared in a ParameterStore");
    return *table_;
  }

  ParameterTable<Scalar>* table_ = nullptr;
  Id id_ = 0;
};

// Two phases: layers declare() their groups while the network is built (each layer at its
// construction, in member order, which fixes the layout), then allocate() creates the value and
// gradient vectors (zero-filled) and fixes the layout.
//
// Ownership: the store owns its table on the heap and is a movable, non-copyable handle. Moving it
// (or an object that holds it next to its layers) keeps every layer's view valid; a moved-from
// store is empty and throws std::logic_error on use. clone() is the explicit deep copy (same
// layout, same values and gradients, independent storage); layers are not copied with it: build
// the network again on the clone (Network::clone does both).
//
// Limits: see kMaxParameters.
template <typename Scalar>
class ParameterStore {
 public:
  using Id = typename ParameterTable<Scalar>::Id;

  ParameterStore() : table_(std::make_unique<ParameterTable<Scalar>>()) {}
  ParameterStore(const ParameterStore&) = delete;
  ParameterStore& operator=(const ParameterStore&) = delete;
  ParameterStore(ParameterStore&&) noexcept = default;
  ParameterStore& operator=(ParameterStore&&) noexcept = default;

  // A deep copy: same groups, values and gradients, independent storage.
  ParameterStore clone() const {
    ParameterStore copy;
    *copy.table_ = table();
    return copy;
  }

  // Declares a rows x cols group; returns its id. Names must be unique, the store not allocated
  // and the sizes within kMaxParameters (std::invalid_argument otherwise, naming the group and the
  // limit).
  Id declare(std::string name, Index rows, Index cols) {
    return table().declare(std::move(name), rows, cols);
  }
  // declare() returning the layer's view of the new group.
  Parameter<Scalar> parameter(std::string name, Index rows, Index cols) {
    const Id id = declare(std::move(name), rows, cols);
    return Parameter<Scalar>(table(), id);
  }

  // Creates the zero-filled value and gradient vectors. Idempotent.
  void allocate() { table().allocate(); }

  bool allocated() const { return table().allocated(); }
  Index size() const { return table().size(); }
  const std::vector<ParameterGroup>& groups() const { return table().groups(); }
  const ParameterGroup& group(Id id) const { return table().group(id); }

  // Id of the group called `name`; throws std::out_of_range if there is none.
  Id find(const std::string& name) const { return table().find(name); }

  Vector<Scalar>& values() { return table().values(); }
  const Vector<Scalar>& values() const { return table().values(); }
  Vector<Scalar>& grads() { return table().grads(); }
  const Vector<Scalar>& grads() const { return table().grads(); }

  MatrixMap<Scalar> value(Id id) { return table().value(id); }
  ConstMatrixMap<Scalar> value(Id id) const { return table().value(id); }
  MatrixMap<Scalar> grad(Id id) { return table().grad(id); }
  ConstMatrixMap<Scalar> grad(Id id) const { return table().grad(id); }

  // memset for float and double (all-zero bytes are +0, the same values as setZero): the programs
  // compile this inline code at -O1 (examples/CMakeLists.txt), where setZero's std::fill stays a
  // scalar store loop, 3% of the CPU of a SAC run with 64-wide MLPs at batch 100.
  void zero_grad() {
    Vector<Scalar>& g = grads();
    if constexpr (std::is_floating_point_v<Scalar>) {
      if (g.size() > 0)
        std::memset(g.data(), 0, static_cast<std::size_t>(g.size()) * sizeof(Scalar));
    } else {
      g.setZero();
    }
  }

  // True when both stores have the same group names and shapes in the same order.
  bool same_layout(const ParameterStore& other) const {
    const auto& a = groups();
    const auto& b = other.groups();
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (a[i].name != b[i].name || a[i].rows != b[i].rows || a[i].cols != b[i].cols) return false;
    return true;
  }

  // values = other.values; layouts must match.
  void copy_values_from(const ParameterStore& other) {
    require_same_layout(other, "copy_values_from");
    values() = other.values();
  }

  // Polyak averaging: values = (1 - tau) * values + tau * other.values; layouts must match.
  void polyak_update_from(const ParameterStore& other, Scalar tau) {
    require_same_layout(other, "polyak_update_from");
    if (!(tau >= Scalar(0) && tau <= Scalar(1)))
      throw std::invalid_argument("ParameterStore::polyak_update_from: tau must be in [0, 1]");
    values() = (Scalar(1) - tau) * values() + tau * other.values();
  }

  // The heap-held table that layers view; its address does not change when the store moves.
  ParameterTable<Scalar>& table() {
    if (!table_) throw std::logic_error("ParameterStore: used after being moved from");
    return *table_;
  }
  const ParameterTable<Scalar>& table() const {
    if (!table_) throw std::logic_error("ParameterStore: used after being moved from");
    return *table_;
  }

 private:
  void require_same_layout(const ParameterStore& other, const char* what) const {
    if (!allocated() || !other.allocated())
      throw std::logic_error(std::string("ParameterStore::") + what + ": store not allocated");
    if (!same_layout(other))
      throw std::invalid_argument(std::string("ParameterStore::") + what +
                                  ": the two networks have different layouts");
  }

  std::unique_ptr<ParameterTable<Scalar>> table_;
};

}  // namespace simba
