// A MuJoCo simulation as a value: a compiled model shared read-only between copies and a simulation
// state (mjData) of its own, deep-copied with the object. Plus the pieces of dm_control's stepping
// and initialisation that every task uses.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "simba/core/random.hpp"
#include "simba/dmc/model.hpp"

namespace simba::dmc {

inline constexpr double kPi = 3.141592653589793;

class Physics {
 public:
  explicit Physics(ModelPtr model) : model_(std::move(model)) {
    if (!model_) throw std::invalid_argument("dmc::Physics: null model");
    data_ = mj_makeData(model_.get());
    if (data_ == nullptr) throw std::runtime_error("dmc::Physics: mj_makeData failed");
  }
  Physics(const Physics& other) : model_(other.model_) {
    data_ = mj_makeData(model_.get());
    if (data_ == nullptr) throw std::runtime_error("dmc::Physics: mj_makeData failed");
    mj_copyData(data_, model_.get(), other.data_);
  }
  // In place (no allocation) when both share the model.
  Physics& operator=(const Physics& other) {
    if (this == &other) return *this;
    if (model_ != other.model_) {
      Physics copy(other);
      swap(copy);
      return *this;
    }
    mj_copyData(data_, model_.get(), other.data_);
    return *this;
  }
  Physics(Physics&& other) noexcept
      : model_(std::move(other.model_)), data_(std::exchange(other.data_, nullptr)) {}
  Physics& operator=(Physics&& other) noexcept {
    swap(other);
    return *this;
  }
  ~Physics() {
    if (data_ != nullptr) mj_deleteData(data_);
  }
  void swap(Physics& other) noexcept {
    std::swap(model_, other.model_);
    std::swap(data_, other.data_);
  }

  const mjModel* model() const { return model_.get(); }
  const ModelPtr& shared_model() const { return model_; }
  mjData* data() { return data_; }
  const mjData* data() const { return data_; }

 private:
  ModelPtr model_;
  mjData* data_ = nullptr;
};

// dm_control's suite/utils/randomizers.randomize_limited_and_rotational_joints for hinge and slide
// joints, in model order: a limited joint gets U(range), an unlimited hinge U(-pi, pi), an
// unlimited slide keeps its value. Ball and free joints (used by no task here) throw
// std::logic_error.
inline void randomize_limited_and_rotational_joints(const mjModel* m, mjData* d, Rng& rng) {
  for (int j = 0; j < m->njnt; ++j) {
    const int type = m->jnt_type[j];
    const int adr = m->jnt_qposadr[j];
    const bool limited = m->jnt_limited[j] != 0;
    if (type == mjJNT_HINGE) {
      d->qpos[adr] = limited ? uniform(rng, m->jnt_range[2 * j], m->jnt_range[2 * j + 1])
                             : uniform(rng, -kPi, kPi);
    } else if (type == mjJNT_SLIDE) {
      if (limited) d->qpos[adr] = uniform(rng, m->jnt_range[2 * j], m->jnt_range[2 * j + 1]);
    } else {
      throw std::logic_error(
          "dmc: randomize_limited_and_rotational_joints supports hinge and "
          "slide joints only");
    }
  }
}

// One dm_control control step (rl/control.py with mujoco/engine.py, legacy step): ctrl = action
// (not clipped; MuJoCo clamps the force to ctrlrange), n_sub_steps x mj_step, then mj_step1 so that
// positions, velocities and their sensors describe the new state (acceleration-stage sensors,
// touch, keep the value of the last substep's forward pass).
inline void control_step(const mjModel* m, mjData* d, const double* action, int n_sub_steps) {
  for (int i = 0; i < m->nu; ++i) d->ctrl[i] = action[i];
  for (int s = 0; s < n_sub_steps; ++s) mj_step(m, d);
  mj_step1(m, d);
}

// Entry k (0..8, row-major: xx=0, xy=1, xz=2, ..., zz=8) of body `body`'s world orientation.
inline double body_xmat(const mjData* d, int body, int k) { return d->xmat[9 * body + k]; }

}  // namespace simba::dmc
