// DMC cartpole-swingup (dm_control suite/cartpole.py, swing_up=True, sparse=False), on
// share/simba/dmc/cartpole.xml.
//
// Observation (5), keys sorted: position = [cart x, pole zz, pole xz], velocity = [cart velocity,
// pole angular velocity]. Action (1): the cart force / 10 N, [-1, 1]. Reward: upright * centered *
// small_control * small_velocity with upright = (zz + 1) / 2, centered = (1 + tolerance(x, margin
// 2)) / 2, small_control = (4 + tolerance(u, margin 1, quadratic, 0)) / 5 and small_velocity = (1 +
// tolerance(pole angular velocity, margin 5)) / 2 (gaussian, bounds (0, 0)). Initial state, in
// this draw order: slider 0.01 N(0, 1), hinge pi + 0.01 N(0, 1), qvel 0.01 N(0, 1) each. dt 0.01,
// RK4, 1 substep.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <string>

#include "simba/core/random.hpp"
#include "simba/dmc/dmc_env.hpp"
#include "simba/dmc/model.hpp"
#include "simba/dmc/physics.hpp"
#include "simba/dmc/tolerance.hpp"

namespace simba::dmc {

struct CartpoleSwingupTask : StatelessEpisode {
  static constexpr const char* kName = "dmc:cartpole-swingup";
  static constexpr const char* kModelFile = "cartpole.xml";
  static constexpr int kObservationDim = 5;
  static constexpr int kSubSteps = 1;

  static std::shared_ptr<mjModel> load(const std::string& model_dir) {
    return load_model(kModelFile, model_dir);
  }
  explicit CartpoleSwingupTask(const mjModel* m)
      : pole(require_id(m, mjOBJ_BODY, "pole_1")),
        slider_qpos(m->jnt_qposadr[require_id(m, mjOBJ_JOINT, "slider")]),
        hinge_qpos(m->jnt_qposadr[require_id(m, mjOBJ_JOINT, "hinge_1")]),
        hinge_dof(m->jnt_dofadr[require_id(m, mjOBJ_JOINT, "hinge_1")]) {}

  void initialize_episode(const mjModel* m, mjData* d, Rng& rng) const {
    d->qpos[slider_qpos] = 0.01 * standard_normal(rng);
    d->qpos[hinge_qpos] = kPi + 0.01 * standard_normal(rng);
    for (int i = 0; i < m->nv; ++i) d->qvel[i] = 0.01 * standard_normal(rng);
  }
  // The reward of a state: cart x, cos of the pole angle, pole angular velocity, control.
  static double reward_of(double x, double cos_angle, double angular_velocity, double control) {
    const double upright = (cos_angle + 1.0) / 2.0;
    const double centered = (1.0 + tolerance(x, {0.0, 0.0}, 2.0)) / 2.0;
    const double small_control =
        (4.0 + tolerance(control, {0.0, 0.0}, 1.0, Sigmoid::kQuadratic, 0.0)) / 5.0;
    const double small_velocity = (1.0 + tolerance(angular_velocity, {0.0, 0.0}, 5.0)) / 2.0;
    return upright * small_control * small_velocity * centered;
  }
  double reward(const mjModel*, const mjData* d) const {
    return reward_of(d->qpos[slider_qpos], body_xmat(d, pole, 8), d->qvel[hinge_dof], d->ctrl[0]);
  }
  void write_observation(const mjModel* m, const mjData* d, double* out) const {
    out[0] = d->qpos[slider_qpos];  // position: cart x, zz, xz
    out[1] = body_xmat(d, pole, 8);
    out[2] = body_xmat(d, pole, 2);
    for (int i = 0; i < m->nv; ++i) out[3 + i] = d->qvel[i];  // velocity
  }

  int pole, slider_qpos, hinge_qpos, hinge_dof;
};

using CartpoleSwingup = DmcEnv<CartpoleSwingupTask>;

}  // namespace simba::dmc
