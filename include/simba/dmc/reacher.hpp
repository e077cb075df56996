// DMC reacher-easy and reacher-hard (dm_control suite/reacher.py), on share/simba/dmc/reacher.xml.
//
// Observation (6), keys sorted: position = qpos (shoulder, wrist), to_target = target xy - finger
// xy (world frame), velocity = qvel. Action (2): shoulder and wrist torques / 0.05 N m, [-1, 1].
// Reward: 1 when the finger-to-target distance in the plane is at most the target radius plus
// the finger's 0.01 (0.06 easy, 0.025 hard), else 0 (tolerance with margin 0). Initial state, in
// this order: randomize_limited_and_rotational_joints (shoulder U(-pi, pi), wrist U(+-160 deg)),
// then angle U(0, 2 pi) and radius U(0.05, 0.20), the target at (r sin(angle), r cos(angle)). dt
// 0.02, Euler, 1 substep.
//
// The target's radius is written into the model when it is loaded (0.05 or 0.015), as dm_control
// does at every reset. Its position is the episode's own state (episode_state(), checkpointed)
// instead of a model field: contacts are disabled, so the target geom moves nothing, and the model
// stays shared read-only between copies. The model's target geom therefore stays at the origin.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <cmath>
#include <memory>
#include <string>

#include "simba/core/random.hpp"
#include "simba/dmc/dmc_env.hpp"
#include "simba/dmc/model.hpp"
#include "simba/dmc/physics.hpp"
#include "simba/dmc/tolerance.hpp"

namespace simba::dmc {

template <typename Variant>
struct ReacherTask {
  static constexpr const char* kName = Variant::kName;
  static constexpr const char* kModelFile = "reacher.xml";
  static constexpr int kObservationDim = 6;
  static constexpr int kSubSteps = 1;
  static constexpr double kTargetRadius = Variant::kTargetRadius;

  static std::shared_ptr<mjModel> load(const std::string& model_dir) {
    std::shared_ptr<mjModel> m = load_model(kModelFile, model_dir);
    m->geom_size[3 * require_id(m.get(), mjOBJ_GEOM, "target")] = kTargetRadius;
    return m;
  }
  explicit ReacherTask(const mjModel* m)
      : finger(require_id(m, mjOBJ_GEOM, "finger")),
        radii(m->geom_size[3 * require_id(m, mjOBJ_GEOM, "target")] + m->geom_size[3 * finger]) {}

  void initialize_episode(const mjModel* m, mjData* d, Rng& rng) {
    randomize_limited_and_rotational_joints(m, d, rng);
    const double angle = uniform(rng, 0.0, 2.0 * kPi);
    const double radius = uniform(rng, 0.05, 0.20);
    target_x = radius * std::sin(angle);
    target_y = radius * std::cos(angle);
  }
  double to_target_x(const mjData* d) const { return target_x - d->geom_xpos[3 * finger]; }
  double to_target_y(const mjData* d) const { return target_y - d->geom_xpos[3 * finger + 1]; }
  double reward(const mjModel*, const mjData* d) const {
    return tolerance(std::hypot(to_target_x(d), to_target_y(d)), {0.0, radii});
  }
  void write_observation(const mjModel*, const mjData* d, double* out) const {
    out[0] = d->qpos[0];  // position
    out[1] = d->qpos[1];
    out[2] = to_target_x(d);  // to_target
    out[3] = to_target_y(d);
    out[4] = d->qvel[0];  // velocity
    out[5] = d->qvel[1];
  }
  Eigen::VectorXd episode_state() const { return Eigen::Vector2d(target_x, target_y); }
  void set_episode_state(const Eigen::VectorXd& s) {
    target_x = s[0];
    target_y = s[1];
  }

  int finger;
  double radii;  // target radius + finger radius: the reward's threshold
  double target_x = 0.0, target_y = 0.0;
};

struct ReacherEasyVariant {
  static constexpr const char* kName = "dmc:reacher-easy";
  static constexpr double kTargetRadius = 0.05;
};
struct ReacherHardVariant {
  static constexpr const char* kName = "dmc:reacher-hard";
  static constexpr double kTargetRadius = 0.015;
};

using ReacherEasyTask = ReacherTask<ReacherEasyVariant>;
using ReacherHardTask = ReacherTask<ReacherHardVariant>;
using ReacherEasy = DmcEnv<ReacherEasyTask>;
using ReacherHard = DmcEnv<ReacherHardTask>;

}  // namespace simba::dmc
