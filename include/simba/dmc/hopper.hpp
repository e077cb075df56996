// DMC hopper-stand and hopper-hop (dm_control suite/hopper.py), on share/simba/dmc/hopper.xml.
//
// Observation (15), keys sorted as the SimBa authors' wrapper sorts them: position = qpos[1:]
// (rootz, rooty, waist, hip, knee, ankle; rootx dropped), touch = log1p of the touch_toe and
// touch_heel sensors, velocity = qvel (7). The touch sensors are acceleration-stage: they hold the
// value of the last physics substep's forward pass, one substep behind the positions, as in
// dm_control. Action (4): waist, hip, knee, ankle motors, [-1, 1]. Reward: standing = 1 when the
// height h = torso COM z - foot COM z lies in [0.6, 2], else 0; stand = standing * (4 + mean_i
// max(0, 1 - u_i^2)) / 5; hop = standing * clip(vx / 2, 0, 1) (tolerance(vx, (2, inf), margin 1,
// linear, 0.5)), vx the x component of torso_subtreelinvel. Initial state:
// randomize_limited_and_rotational_joints (rooty U(-pi, pi), the others U(range), rootx and rootz
// 0), qvel 0. dt 0.005, Euler, 4 substeps.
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

template <bool kHop>
struct HopperTask : StatelessEpisode {
  static constexpr const char* kName = kHop ? "dmc:hopper-hop" : "dmc:hopper-stand";
  static constexpr const char* kModelFile = "hopper.xml";
  static constexpr int kObservationDim = 15;
  static constexpr int kSubSteps = 4;
  static constexpr double kStandHeight = 0.6;
  static constexpr double kHopSpeed = 2.0;

  static std::shared_ptr<mjModel> load(const std::string& model_dir) {
    return load_model(kModelFile, model_dir);
  }
  explicit HopperTask(const mjModel* m)
      : torso(require_id(m, mjOBJ_BODY, "torso")),
        foot(require_id(m, mjOBJ_BODY, "foot")),
        speed_sensor(m->sensor_adr[require_id(m, mjOBJ_SENSOR, "torso_subtreelinvel")]),
        toe_sensor(m->sensor_adr[require_id(m, mjOBJ_SENSOR, "touch_toe")]),
        heel_sensor(m->sensor_adr[require_id(m, mjOBJ_SENSOR, "touch_heel")]) {
    if (m->nq != 7 || m->nv != 7 || m->nu != 4)
      throw std::runtime_error("dmc: hopper.xml must have nq = nv = 7 and nu = 4");
  }

  void initialize_episode(const mjModel* m, mjData* d, Rng& rng) const {
    randomize_limited_and_rotational_joints(m, d, rng);
  }
  double height(const mjData* d) const { return d->xipos[3 * torso + 2] - d->xipos[3 * foot + 2]; }
  double reward(const mjModel* m, const mjData* d) const {
    const double standing = tolerance(height(d), {kStandHeight, 2.0});
    if constexpr (kHop) {
      return standing * tolerance(d->sensordata[speed_sensor], {kHopSpeed, kInf}, kHopSpeed / 2.0,
                                  Sigmoid::kLinear, 0.5);
    } else {
      double small_control = 0.0;
      for (int i = 0; i < m->nu; ++i)
        small_control += tolerance(d->ctrl[i], {0.0, 0.0}, 1.0, Sigmoid::kQuadratic, 0.0);
      small_control /= m->nu;
      return standing * (small_control + 4.0) / 5.0;
    }
  }
  void write_observation(const mjModel* m, const mjData* d, double* out) const {
    for (int i = 1; i < m->nq; ++i) *out++ = d->qpos[i];  // position
    *out++ = std::log1p(d->sensordata[toe_sensor]);       // touch
    *out++ = std::log1p(d->sensordata[heel_sensor]);
    for (int i = 0; i < m->nv; ++i) *out++ = d->qvel[i];  // velocity
  }

  int torso, foot, speed_sensor, toe_sensor, heel_sensor;
};

using HopperStandTask = HopperTask<false>;
using HopperHopTask = HopperTask<true>;
using HopperStand = DmcEnv<HopperStandTask>;
using HopperHop = DmcEnv<HopperHopTask>;

}  // namespace simba::dmc
