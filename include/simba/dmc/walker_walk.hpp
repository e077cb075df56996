// DMC walker-walk (dm_control suite/walker.py, move_speed 1), on share/simba/dmc/walker.xml.
//
// Observation (24), keys sorted as the SimBa authors' wrapper sorts them: height = [torso frame
// z] (1), orientations = [xx, xz] of bodies torso, right_thigh, right_leg, right_foot, left_thigh,
// left_leg, left_foot (14), velocity = qvel (9). Action (6): hip, knee, ankle motors of the right
// then the left leg, [-1, 1]. Reward: stand * (5 move + 1) / 6 with stand = (3 standing + upright)
// / 4, standing = tolerance(torso z, (1.2, inf), margin 0.6) (gaussian), upright = (1 + torso zz) /
// 2, move = tolerance(vx, (1, inf), margin 0.5, linear, 0.5) = clip(vx, 0, 1), vx the x component
// of torso_subtreelinvel. Initial state: randomize_limited_and_rotational_joints (rooty U(-pi,
// pi), the legs U(range), rootz and rootx 0), qvel 0. dt 0.0025, Euler, 10 substeps.
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "simba/core/random.hpp"
#include "simba/dmc/dmc_env.hpp"
#include "simba/dmc/model.hpp"
#include "simba/dmc/physics.hpp"
#include "simba/dmc/tolerance.hpp"

namespace simba::dmc {

struct WalkerWalkTask : StatelessEpisode {
  static constexpr const char* kName = "dmc:walker-walk";
  static constexpr const char* kModelFile = "walker.xml";
  static constexpr int kObservationDim = 24;
  static constexpr int kSubSteps = 10;
  static constexpr double kStandHeight = 1.2;
  static constexpr double kWalkSpeed = 1.0;

  static std::shared_ptr<mjModel> load(const std::string& model_dir) {
    return load_model(kModelFile, model_dir);
  }
  explicit WalkerWalkTask(const mjModel* m)
      : torso(require_id(m, mjOBJ_BODY, "torso")),
        speed_sensor(m->sensor_adr[require_id(m, mjOBJ_SENSOR, "torso_subtreelinvel")]) {
    if (m->nbody != 8 || m->nv != 9)
      throw std::runtime_error("dmc: walker.xml must have 7 bodies and 9 dofs");
  }

  void initialize_episode(const mjModel* m, mjData* d, Rng& rng) const {
    randomize_limited_and_rotational_joints(m, d, rng);
  }
  // The reward of a state: torso frame height, torso zz, centre-of-mass x velocity.
  static double reward_of(double height, double torso_zz, double vx) {
    const double standing = tolerance(height, {kStandHeight, kInf}, kStandHeight / 2.0);
    const double upright = (1.0 + torso_zz) / 2.0;
    const double stand = (3.0 * standing + upright) / 4.0;
    const double move = tolerance(vx, {kWalkSpeed, kInf}, kWalkSpeed / 2.0, Sigmoid::kLinear, 0.5);
    return stand * (5.0 * move + 1.0) / 6.0;
  }
  double reward(const mjModel*, const mjData* d) const {
    return reward_of(d->xpos[3 * torso + 2], body_xmat(d, torso, 8), d->sensordata[speed_sensor]);
  }
  void write_observation(const mjModel* m, const mjData* d, double* out) const {
    *out++ = d->xpos[3 * torso + 2];      // height
    for (int b = 1; b < m->nbody; ++b) {  // orientations
      *out++ = body_xmat(d, b, 0);
      *out++ = body_xmat(d, b, 2);
    }
    for (int i = 0; i < m->nv; ++i) *out++ = d->qvel[i];  // velocity
  }

  int torso, speed_sensor;
};

using WalkerWalk = DmcEnv<WalkerWalkTask>;

}  // namespace simba::dmc
