// One contiguous parameter vector and one gradient vector per network, cut into named groups.
#pragma once

#include <stdexcept>
#include <string>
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

// Two phases: layers declare() their groups while the network is built, then allocate() creates the
// value and gradient vectors (zero-filled) and fixes the layout. Layers keep a pointer to their
// store and the ids declare() returned, so a store must not move while layers use it: networks that
// own a store are neither copyable nor movable. To duplicate a network (a target critic), build a
// second one of the same configuration and copy_values_from() the first.
template <typename Scalar>
class ParameterStore {
 public:
  using Id = std::size_t;

  ParameterStore() = default;
  ParameterStore(const ParameterStore&) = delete;
  ParameterStore& operator=(const ParameterStore&) = delete;

  // Declares a rows x cols group; returns its id. Names must be unique and the store not allocated.
  Id declare(std::string name, Index rows, Index cols) {
    if (allocated_)
      throw std::logic_error("ParameterStore: declare('" + name + "') after allocate()");
    if (rows < 0 || cols < 0)
      throw std::invalid_argument("ParameterStore: group '" + name + "' has a negative dimension");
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

  // Creates the zero-filled value and gradient vectors. Idempotent.
  void allocate() {
    if (allocated_) return;
    values_ = Vector<Scalar>::Zero(size_);
    grads_ = Vector<Scalar>::Zero(size_);
    allocated_ = true;
  }

  bool allocated() const { return allocated_; }
  Index size() const { return size_; }
  const std::vector<ParameterGroup>& groups() const { return groups_; }
  const ParameterGroup& group(Id id) const { return groups_.at(id); }

  // Id of the group called `name`; throws std::out_of_range if there is none.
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

  void zero_grad() { grads_.setZero(); }

  // True when both stores have the same group names and shapes in the same order.
  bool same_layout(const ParameterStore& other) const {
    if (groups_.size() != other.groups_.size()) return false;
    for (std::size_t i = 0; i < groups_.size(); ++i) {
      const auto &a = groups_[i], &b = other.groups_[i];
      if (a.name != b.name || a.rows != b.rows || a.cols != b.cols) return false;
    }
    return true;
  }

  // values = other.values; layouts must match.
  void copy_values_from(const ParameterStore& other) {
    require_same_layout(other, "copy_values_from");
    values_ = other.values_;
  }

  // Polyak averaging: values = (1 - tau) * values + tau * other.values; layouts must match.
  void polyak_update_from(const ParameterStore& other, Scalar tau) {
    require_same_layout(other, "polyak_update_from");
    if (!(tau >= Scalar(0) && tau <= Scalar(1)))
      throw std::invalid_argument("ParameterStore::polyak_update_from: tau must be in [0, 1]");
    values_ = (Scalar(1) - tau) * values_ + tau * other.values_;
  }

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
  void require_same_layout(const ParameterStore& other, const char* what) const {
    if (!allocated_ || !other.allocated_)
      throw std::logic_error(std::string("ParameterStore::") + what + ": store not allocated");
    if (!same_layout(other))
      throw std::invalid_argument(std::string("ParameterStore::") + what +
                                  ": the two networks have different layouts");
  }

  std::vector<ParameterGroup> groups_;
  Index size_ = 0;
  bool allocated_ = false;
  Vector<Scalar> values_;
  Vector<Scalar> grads_;
};

}  // namespace simba
