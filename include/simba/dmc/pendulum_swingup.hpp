// DMC pendulum-swingup (dm_control suite/pendulum.py), on share/simba/dmc/pendulum.xml.
//
// Observation (3), keys sorted: orientation = [pole zz, pole xz] (cos and sin of the angle from
// upright), velocity = [hinge velocity]. Action (1): the hinge torque in N m, [-1, 1]. Reward: 1
// when cos(angle) >= cos(8 deg), else 0 (tolerance with margin 0). Initial state: hinge ~ U(-pi,
// pi), qvel 0. dt 0.02, Euler, 1 substep.
#pragma once

#include <mujoco/mujoco.h>

#include <cmath>
#include <memory>
#include <string>

#include "simba/core/random.hpp"
#include "simba/dmc/dmc_env.hpp"
#include "simba/dmc/model.hpp"
#include "simba/dmc/physics.hpp"
#include "simba/dmc/tolerance.hpp"

namespace simba::dmc {

struct PendulumSwingupTask : StatelessEpisode {
  static constexpr const char* kName = "dmc:pendulum-swingup";
  static constexpr const char* kModelFile = "pendulum.xml";
  static constexpr int kObservationDim = 3;
  static constexpr int kSubSteps = 1;
  // cos(8 degrees) as numpy computes np.cos(np.deg2rad(8)).
  static double cos_bound() { return std::cos(8.0 * kPi / 180.0); }

  static std::shared_ptr<mjModel> load(const std::string& model_dir) {
    return load_model(kModelFile, model_dir);
  }
  explicit PendulumSwingupTask(const mjModel* m)
      : pole(require_id(m, mjOBJ_BODY, "pole")),
        hinge_qpos(m->jnt_qposadr[require_id(m, mjOBJ_JOINT, "hinge")]),
        hinge_dof(m->jnt_dofadr[require_id(m, mjOBJ_JOINT, "hinge")]) {}

  void initialize_episode(const mjModel*, mjData* d, Rng& rng) const {
    d->qpos[hinge_qpos] = uniform(rng, -kPi, kPi);
  }
  double reward(const mjModel*, const mjData* d) const {
    return tolerance(body_xmat(d, pole, 8), {cos_bound(), 1.0});
  }
  void write_observation(const mjModel*, const mjData* d, double* out) const {
    out[0] = body_xmat(d, pole, 8);  // orientation: zz, xz
    out[1] = body_xmat(d, pole, 2);
    out[2] = d->qvel[hinge_dof];  // velocity
  }

  int pole, hinge_qpos, hinge_dof;
};

using PendulumSwingup = DmcEnv<PendulumSwingupTask>;

}  // namespace simba::dmc
