// DMC finger-spin (dm_control suite/finger.py), on share/simba/dmc/finger.xml.
//
// Observation (9), keys sorted as the SimBa authors' wrapper sorts them: position = [proximal,
// distal, tip x - spinner x, tip z - spinner z] (4, from the jointpos and framepos sensors), touch
// = log1p of the touchtop and touchbottom sensors (2; acceleration-stage, so one physics substep
// behind the positions, as in dm_control), velocity = [proximal, distal, hinge velocity] (3).
// Action (2): proximal and distal motors (gears 30, 15), [-1, 1]. Reward: 1 when the hinge
// velocity is at most -15 rad/s, else 0. Initial state: up to 1000 draws of
// randomize_limited_and_rotational_joints (proximal and distal U(+-110 deg), hinge U(-pi, pi)),
// each followed by mj_forward, until no contact remains (std::runtime_error after 1000). The spin
// task's hinge damping, 0.03, is written into the model when it is loaded (dm_control sets it at
// every reset). dt 0.01, Euler, elliptic cones, 200 iterations, no gravity, 2 substeps.
#pragma once

#include <mujoco/mujoco.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "simba/core/random.hpp"
#include "simba/dmc/dmc_env.hpp"
#include "simba/dmc/model.hpp"
#include "simba/dmc/physics.hpp"
#include "simba/dmc/tolerance.hpp"

namespace simba::dmc {

struct FingerSpinTask : StatelessEpisode {
  static constexpr const char* kName = "dmc:finger-spin";
  static constexpr const char* kModelFile = "finger.xml";
  static constexpr int kObservationDim = 9;
  static constexpr int kSubSteps = 2;
  static constexpr double kSpinVelocity = 15.0;
  static constexpr double kHingeDamping = 0.03;
  static constexpr int kMaxAttempts = 1000;

  static std::shared_ptr<mjModel> load(const std::string& model_dir) {
    std::shared_ptr<mjModel> m = load_model(kModelFile, model_dir);
    m->dof_damping[m->jnt_dofadr[require_id(m.get(), mjOBJ_JOINT, "hinge")]] = kHingeDamping;
    return m;
  }
  static int sensor(const mjModel* m, const char* name) {
    return m->sensor_adr[require_id(m, mjOBJ_SENSOR, name)];
  }
  explicit FingerSpinTask(const mjModel* m)
      : proximal(sensor(m, "proximal")),
        distal(sensor(m, "distal")),
        proximal_velocity(sensor(m, "proximal_velocity")),
        distal_velocity(sensor(m, "distal_velocity")),
        hinge_velocity(sensor(m, "hinge_velocity")),
        tip(sensor(m, "tip")),
        spinner(sensor(m, "spinner")),
        touchtop(sensor(m, "touchtop")),
        touchbottom(sensor(m, "touchbottom")) {}

  void initialize_episode(const mjModel* m, mjData* d, Rng& rng) const {
    for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
      randomize_limited_and_rotational_joints(m, d, rng);
      mj_forward(m, d);
      if (d->ncon == 0) return;
    }
    throw std::runtime_error("dmc:finger-spin: no collision-free initial state in 1000 draws");
  }
  double reward(const mjModel*, const mjData* d) const {
    return d->sensordata[hinge_velocity] <= -kSpinVelocity ? 1.0 : 0.0;
  }
  void write_observation(const mjModel*, const mjData* d, double* out) const {
    const double* s = d->sensordata;
    out[0] = s[proximal];  // position
    out[1] = s[distal];
    out[2] = s[tip] - s[spinner];
    out[3] = s[tip + 2] - s[spinner + 2];
    out[4] = std::log1p(s[touchtop]);  // touch
    out[5] = std::log1p(s[touchbottom]);
    out[6] = s[proximal_velocity];  // velocity
    out[7] = s[distal_velocity];
    out[8] = s[hinge_velocity];
  }

  int proximal, distal, proximal_velocity, distal_velocity, hinge_velocity, tip, spinner, touchtop,
      touchbottom;
};

using FingerSpin = DmcEnv<FingerSpinTask>;

}  // namespace simba::dmc
