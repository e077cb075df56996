// DMC cheetah-run (dm_control suite/cheetah.py), on share/simba/dmc/cheetah.xml.
//
// Observation (17), keys sorted: position = qpos[1:] (rootz, rooty, the six leg joints; rootx
// dropped), velocity = qvel (9). Action (6): the leg motors, [-1, 1]. Reward: clip(speed / 10, 0,
// 1) = tolerance(speed, (10, inf), margin 10, linear, 0), speed the x component of the
// torso_subtreelinvel sensor (the whole cheetah's centre-of-mass velocity). Initial state: each
// limited joint U(range) in joint order, then 200 physics steps with ctrl 0 (mj_forward first, the
// port the document allows), time reset to 0. dt 0.01, Euler, 1 substep.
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

struct CheetahRunTask : StatelessEpisode {
  static constexpr const char* kName = "dmc:cheetah-run";
  static constexpr const char* kModelFile = "cheetah.xml";
  static constexpr int kObservationDim = 17;
  static constexpr int kSubSteps = 1;
  static constexpr double kRunSpeed = 10.0;
  static constexpr int kSettleSteps = 200;

  static std::shared_ptr<mjModel> load(const std::string& model_dir) {
    return load_model(kModelFile, model_dir);
  }
  explicit CheetahRunTask(const mjModel* m)
      : speed_sensor(m->sensor_adr[require_id(m, mjOBJ_SENSOR, "torso_subtreelinvel")]) {
    if (m->nq != m->njnt || m->nq != 9)
      throw std::runtime_error("dmc: cheetah.xml must have 9 one-dof joints");
  }

  void initialize_episode(const mjModel* m, mjData* d, Rng& rng) const {
    for (int j = 0; j < m->njnt; ++j)
      if (m->jnt_limited[j])
        d->qpos[m->jnt_qposadr[j]] = uniform(rng, m->jnt_range[2 * j], m->jnt_range[2 * j + 1]);
    mj_forward(m, d);
    for (int s = 0; s < kSettleSteps; ++s) mj_step(m, d);
    d->time = 0.0;
  }
  static double reward_of(double speed) {
    return tolerance(speed, {kRunSpeed, kInf}, kRunSpeed, Sigmoid::kLinear, 0.0);
  }
  double reward(const mjModel*, const mjData* d) const {
    return reward_of(d->sensordata[speed_sensor]);
  }
  void write_observation(const mjModel* m, const mjData* d, double* out) const {
    for (int i = 1; i < m->nq; ++i) *out++ = d->qpos[i];  // position
    for (int i = 0; i < m->nv; ++i) *out++ = d->qvel[i];  // velocity
  }

  int speed_sensor;
};

using CheetahRun = DmcEnv<CheetahRunTask>;

}  // namespace simba::dmc
