// reacher-easy/hard, hopper-stand/hop and finger-spin: the compiled model against the document's
// tables (ENVIRONMENTS_MUJOCO.md sections 5-7), rewards at hand-computed states, the observation
// layout, the touch sensors' lag, the initial-state draws, determinism and random-policy returns.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>

#include "dmc_support.hpp"
#include "simba/dmc/finger_spin.hpp"
#include "simba/dmc/hopper.hpp"
#include "simba/dmc/reacher.hpp"

namespace {

using namespace simba;
using namespace simba::dmc;
using simba::dmc::testing::deg;
using simba::dmc::testing::random_policy_return;
using simba::dmc::testing::reward_at;

int id(const mjModel* m, mjtObj type, const char* name) { return mj_name2id(m, type, name); }
double body_mass(const mjModel* m, const char* name) {
  return m->body_mass[id(m, mjOBJ_BODY, name)];
}
int dof(const mjModel* m, const char* joint) { return m->jnt_dofadr[id(m, mjOBJ_JOINT, joint)]; }
void expect_range_deg(const mjModel* m, const char* joint, double lo, double hi) {
  const int j = id(m, mjOBJ_JOINT, joint);
  ASSERT_GE(j, 0) << joint;
  EXPECT_EQ(m->jnt_limited[j], 1) << joint;
  EXPECT_NEAR(m->jnt_range[2 * j], deg(lo), 1e-12) << joint;
  EXPECT_NEAR(m->jnt_range[2 * j + 1], deg(hi), 1e-12) << joint;
}
void expect_gears(const mjModel* m, std::initializer_list<double> gears) {
  int a = 0;
  for (const double g : gears) {
    EXPECT_EQ(m->actuator_gear[6 * a], g) << a;
    EXPECT_EQ(m->actuator_ctrllimited[a], 1) << a;
    EXPECT_EQ(m->actuator_ctrlrange[2 * a], -1.0) << a;
    EXPECT_EQ(m->actuator_ctrlrange[2 * a + 1], 1.0) << a;
    ++a;
  }
  EXPECT_EQ(a, m->nu);
}

template <typename Env>
void expect_deterministic_and_500_steps() {
  Env a, b;
  Rng ra(5), rb(5);
  EXPECT_EQ(a.reset(ra), b.reset(rb));
  Rng actions(9);
  Eigen::VectorXd u(a.action_dim());
  for (int t = 1; t <= 500; ++t) {
    for (Index i = 0; i < u.size(); ++i) u[i] = uniform(actions, -1.0, 1.0);
    const envs::StepResult x = a.step(u);
    const envs::StepResult y = b.step(u);
    ASSERT_EQ(a.observation(), b.observation()) << t;
    ASSERT_EQ(x.reward, y.reward) << t;
    ASSERT_EQ(x.truncated, t == 500) << t;
    ASSERT_FALSE(x.terminated);
  }
  EXPECT_EQ(a.env_steps(), 1000);
}

// ---- reacher
// -------------------------------------------------------------------------------------

TEST(DmcReacher, ModelIsTheDocumentsModel) {
  const ReacherEasy easy;
  const ReacherHard hard;
  const mjModel* m = easy.model();
  EXPECT_EQ(m->nq, 2);
  EXPECT_EQ(m->nv, 2);
  EXPECT_EQ(m->nu, 2);
  EXPECT_EQ(m->opt.timestep, 0.02);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_NE(m->opt.disableflags & mjDSBL_CONTACT, 0);
  EXPECT_NEAR(body_mass(m, "arm"), 0.0418879, 1e-7);
  EXPECT_NEAR(body_mass(m, "hand"), 0.0356047, 1e-7);
  EXPECT_NEAR(body_mass(m, "finger"), 0.00418879, 1e-8);
  EXPECT_EQ(m->jnt_limited[id(m, mjOBJ_JOINT, "shoulder")], 0);
  expect_range_deg(m, "wrist", -160, 160);
  for (const char* j : {"shoulder", "wrist"}) {
    EXPECT_EQ(m->dof_damping[dof(m, j)], 0.01) << j;
    EXPECT_EQ(Eigen::Vector3d(m->jnt_axis + 3 * id(m, mjOBJ_JOINT, j)), Eigen::Vector3d(0, 0, 1));
  }
  expect_gears(m, {0.05, 0.05});
  EXPECT_EQ(m->geom_size[3 * id(m, mjOBJ_GEOM, "target")], 0.05);
  EXPECT_EQ(hard.model()->geom_size[3 * id(hard.model(), mjOBJ_GEOM, "target")], 0.015);
  EXPECT_NEAR(easy.task().radii, 0.06, 1e-15);  // target + finger radius
  EXPECT_NEAR(hard.task().radii, 0.025, 1e-15);
}

TEST(DmcReacher, RewardIsOneWithinTargetPlusFingerRadius) {
  ReacherEasy easy;
  ReacherHard hard;
  // Arm straight along x: the finger is at x = 0.12 + 0.12 = 0.24.
  const auto at = [](auto& env, double tx, double ty, std::initializer_list<double> qpos) {
    env.mutable_task().set_episode_state(Eigen::Vector2d(tx, ty));
    return reward_at(env, qpos, {});
  };
  EXPECT_EQ(at(easy, 0.24 + 0.059, 0.0, {0.0, 0.0}), 1.0);
  EXPECT_EQ(at(easy, 0.24 + 0.061, 0.0, {0.0, 0.0}), 0.0);
  EXPECT_EQ(at(hard, 0.24 + 0.024, 0.0, {0.0, 0.0}), 1.0);
  EXPECT_EQ(at(hard, 0.24 + 0.026, 0.0, {0.0, 0.0}), 0.0);
  // Shoulder at 90 degrees: the finger is at (0, 0.24).
  EXPECT_EQ(at(easy, 0.03, 0.24 + 0.03, {M_PI / 2, 0.0}), 1.0);  // 0.0424 away
  EXPECT_EQ(at(easy, 0.05, 0.24 + 0.05, {M_PI / 2, 0.0}), 0.0);  // 0.0707 away
  const Eigen::VectorXd& o = easy.observation();
  EXPECT_EQ(o[0], M_PI / 2);
  EXPECT_NEAR(o[2], 0.05, 1e-12);
  EXPECT_NEAR(o[3], 0.05, 1e-12);
}

TEST(DmcReacher, TargetsLieInTheDocumentsAnnulus) {
  ReacherEasy env;
  Rng rng(6);
  double mean_x = 0.0, mean_y = 0.0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    env.reset(rng);
    const double x = env.task().target_x, y = env.task().target_y;
    const double r = std::hypot(x, y);
    ASSERT_GE(r, 0.05 - 1e-15);
    ASSERT_LT(r, 0.20 + 1e-15);
    ASSERT_LE(std::abs(env.data()->qpos[1]), deg(160));
    ASSERT_EQ(env.data()->qvel[0], 0.0);
    mean_x += x / n;
    mean_y += y / n;
  }
  EXPECT_NEAR(mean_x, 0.0, 0.01);  // uniform angle: centred (standard error 0.002)
  EXPECT_NEAR(mean_y, 0.0, 0.01);
}

TEST(DmcReacher, DeterministicAndRandomPolicyReturns) {
  expect_deterministic_and_500_steps<ReacherEasy>();
  // Measured over seeds 1-6, 40 episodes, action repeat 1: easy 54-85 (the document: 48-67 over
  // 100), hard 9-21.
  ReacherEasy easy(DmcOptions{1, {}});
  ReacherHard hard(DmcOptions{1, {}});
  const double e = random_policy_return(easy, 40, 1);
  const double h = random_policy_return(hard, 40, 1);
  EXPECT_GT(e, 30.0);
  EXPECT_LT(e, 120.0);
  EXPECT_GT(h, 2.0);
  EXPECT_LT(h, 40.0);
}

// ---- hopper
// --------------------------------------------------------------------------------------

TEST(DmcHopper, ModelIsTheDocumentsModel) {
  const HopperHop env;
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 7);
  EXPECT_EQ(m->nv, 7);
  EXPECT_EQ(m->nu, 4);
  EXPECT_EQ(m->opt.timestep, 0.005);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_EQ(m->opt.disableflags & mjDSBL_CONTACT, 0);
  const char* bodies[] = {"torso", "pelvis", "thigh", "calf", "foot"};
  const double masses[] = {4.82838, 3.14133, 1.92684, 1.01788, 1.52472};
  double total = 0.0;
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(body_mass(m, bodies[i]), masses[i], 1e-5) << bodies[i];
    total += body_mass(m, bodies[i]);
  }
  EXPECT_NEAR(total, 12.4392, 1e-4);
  const char* order[] = {"rootx", "rootz", "rooty", "waist", "hip", "knee", "ankle"};
  for (int i = 0; i < 7; ++i) {
    const int j = id(m, mjOBJ_JOINT, order[i]);
    EXPECT_EQ(m->jnt_qposadr[j], i) << order[i];
    EXPECT_EQ(m->dof_damping[i], i < 3 ? 0.0 : 0.05) << order[i];
    EXPECT_EQ(m->dof_armature[i], i < 3 ? 0.0 : 0.2) << order[i];
    EXPECT_EQ(m->jnt_limited[j], i < 3 ? 0 : 1) << order[i];
  }
  expect_range_deg(m, "waist", -30, 30);
  expect_range_deg(m, "hip", -170, 10);
  expect_range_deg(m, "knee", 5, 150);
  expect_range_deg(m, "ankle", -45, 45);
  expect_gears(m, {30, 40, 30, 10});
  EXPECT_EQ(m->sensor_type[0], mjSENS_SUBTREELINVEL);
  EXPECT_EQ(m->sensor_type[1], mjSENS_TOUCH);
  EXPECT_EQ(m->sensor_type[2], mjSENS_TOUCH);
  EXPECT_EQ(m->sensor_adr[id(m, mjOBJ_SENSOR, "touch_toe")], 3);
  EXPECT_EQ(m->sensor_adr[id(m, mjOBJ_SENSOR, "touch_heel")], 4);
  EXPECT_EQ(m->site_size[3 * id(m, mjOBJ_SITE, "touch_toe")], 0.05);
}

TEST(DmcHopper, RewardsAtHandComputedStates) {
  HopperStand stand;
  HopperHop hop;
  // Upright at qpos0: torso COM z 1.0789, foot COM z 0.1, so h = 0.979 in [0.6, 2]: standing.
  EXPECT_NEAR(stand.task().height(stand.data()), 0.0, 1e-12);  // before any forward pass
  EXPECT_NEAR(reward_at(stand, {}, {}, {0, 0, 0, 0}), 1.0, 1e-12);
  EXPECT_NEAR(stand.task().height(stand.data()), 1.0 + 0.0788898 - 0.1, 1e-6);
  // u = 0.5 everywhere: mean (1 - 0.25) = 0.75, (4 + 0.75) / 5.
  EXPECT_NEAR(reward_at(stand, {}, {}, {0.5, 0.5, 0.5, 0.5}), 0.95, 1e-12);
  EXPECT_NEAR(reward_at(stand, {}, {}, {1, 1, 0, 0}), 0.9, 1e-12);
  // Hop: standing * clip(vx / 2, 0, 1), vx the centre-of-mass velocity (a pure translation here).
  EXPECT_NEAR(reward_at(hop, {}, {1.0}), 0.5, 1e-12);
  EXPECT_NEAR(reward_at(hop, {}, {3.0}), 1.0, 1e-12);
  EXPECT_EQ(reward_at(hop, {}, {-1.0}), 0.0);
  // Lying horizontal (rooty 90 degrees): h = 0.045 - 0.0075, not standing, whatever the speed.
  EXPECT_EQ(reward_at(hop, {0.0, 0.0, M_PI / 2}, {3.0}), 0.0);
  EXPECT_EQ(reward_at(stand, {0.0, 0.0, M_PI / 2}, {}, {0, 0, 0, 0}), 0.0);
  // The height is relative: a raised hopper still stands.
  EXPECT_NEAR(reward_at(hop, {0.0, 5.0}, {3.0}), 1.0, 1e-12);
}

TEST(DmcHopper, ObservationIsPositionTouchVelocity) {
  HopperHop env;
  // Raised by 1 m: in the air.
  reward_at(env, {0.5, 1.0, 0.3, 0.1, -0.4, 0.5, 0.2}, {1, 2, 3, 4, 5, 6, 7});
  const Eigen::VectorXd& o = env.observation();
  EXPECT_EQ(env.data()->ncon, 0);
  const double position[] = {1.0, 0.3, 0.1, -0.4, 0.5, 0.2};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(o[i], position[i]) << i;
  EXPECT_EQ(o[6], 0.0);  // in the air: log1p(0)
  EXPECT_EQ(o[7], 0.0);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(o[8 + i], i + 1.0) << i;
}

// The touch entries hold the forward pass of the last physics substep, taken before that substep
// moved the state: reproduced by hand (3 substeps, then mj_forward on a copy), and different from
// a forward pass on the state the positions describe.
TEST(DmcHopper, TouchLagsOneSubstepBehindThePositions) {
  HopperHop env(DmcOptions{1, {}});
  Rng rng(2);
  env.reset(rng);
  const mjModel* m = env.model();
  Rng actions(4);
  Eigen::VectorXd u(4);
  int touching = 0, lagging = 0;
  mjData* scratch = mj_makeData(m);
  for (int t = 0; t < 400; ++t) {
    for (Index i = 0; i < 4; ++i) u[i] = uniform(actions, -1.0, 1.0);
    mj_copyData(scratch, m, env.data());
    for (int i = 0; i < 4; ++i) scratch->ctrl[i] = u[i];
    for (int s = 0; s < 3; ++s) mj_step(m, scratch);
    mj_forward(m, scratch);
    const double toe = scratch->sensordata[3], heel = scratch->sensordata[4];
    const envs::StepResult r = env.step(u);
    ASSERT_FALSE(r.truncated);
    ASSERT_EQ(env.observation()[6], std::log1p(toe)) << t;
    ASSERT_EQ(env.observation()[7], std::log1p(heel)) << t;
    mj_copyData(scratch, m, env.data());
    mj_forward(m, scratch);
    touching += toe + heel > 0.0;
    lagging += scratch->sensordata[3] != toe || scratch->sensordata[4] != heel;
  }
  mj_deleteData(scratch);
  EXPECT_GT(touching, 50);  // the hopper lies on the floor most of the time
  EXPECT_GT(lagging, 50);
}

TEST(DmcHopper, StartsFromRandomJointsAtRest) {
  HopperStand env;
  Rng rng(3);
  const mjModel* m = env.model();
  for (int i = 0; i < 200; ++i) {
    env.reset(rng);
    const mjData* d = env.data();
    ASSERT_EQ(d->qpos[0], 0.0);
    ASSERT_EQ(d->qpos[1], 0.0);
    ASSERT_LE(std::abs(d->qpos[2]), M_PI);
    for (int j = 3; j < 7; ++j) {
      ASSERT_GE(d->qpos[j], m->jnt_range[2 * j]);
      ASSERT_LE(d->qpos[j], m->jnt_range[2 * j + 1]);
    }
    for (int j = 0; j < 7; ++j) ASSERT_EQ(d->qvel[j], 0.0);
  }
}

TEST(DmcHopper, DeterministicAndRandomPolicyReturns) {
  expect_deterministic_and_500_steps<HopperHop>();
  // Measured over seeds 1-6, 10 episodes, action repeat 1: stand 0-2.2 (1.48 for seed 1), hop
  // 0-0.09 (the document: about 0). A reward that forgot `standing` would give hundreds.
  HopperStand stand(DmcOptions{1, {}});
  HopperHop hop(DmcOptions{1, {}});
  const double s = random_policy_return(stand, 10, 1);
  const double h = random_policy_return(hop, 10, 1);
  EXPECT_GT(s, 0.2);
  EXPECT_LT(s, 20.0);
  EXPECT_GE(h, 0.0);
  EXPECT_LT(h, 5.0);
}

// ---- finger-spin
// ---------------------------------------------------------------------------------

TEST(DmcFingerSpin, ModelIsTheDocumentsModel) {
  const FingerSpin env;
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 3);
  EXPECT_EQ(m->nv, 3);
  EXPECT_EQ(m->nu, 2);
  EXPECT_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_EQ(m->opt.cone, mjCONE_ELLIPTIC);
  EXPECT_EQ(m->opt.iterations, 200);
  EXPECT_NE(m->opt.disableflags & mjDSBL_GRAVITY, 0);
  EXPECT_EQ(m->opt.disableflags & mjDSBL_CONTACT, 0);
  EXPECT_NEAR(body_mass(m, "proximal"), 0.833452, 1e-6);
  EXPECT_NEAR(body_mass(m, "distal"), 0.686781, 1e-6);
  EXPECT_NEAR(body_mass(m, "spinner"), 2.45882, 1e-5);
  expect_range_deg(m, "proximal", -110, 110);
  expect_range_deg(m, "distal", -110, 110);
  EXPECT_EQ(m->jnt_limited[id(m, mjOBJ_JOINT, "hinge")], 0);
  EXPECT_NEAR(m->qpos0[0], -M_PI / 2, 1e-12);  // ref -90 degrees
  EXPECT_EQ(m->dof_damping[dof(m, "proximal")], 2.5);
  EXPECT_EQ(m->dof_damping[dof(m, "distal")], 2.5);
  EXPECT_EQ(m->dof_damping[dof(m, "hinge")], 0.03);  // the spin task's, not the file's 0.5
  EXPECT_EQ(m->dof_frictionloss[dof(m, "hinge")], 0.1);
  for (int j = 0; j < 3; ++j)
    EXPECT_EQ(Eigen::Vector3d(m->jnt_axis + 3 * j), Eigen::Vector3d(0, -1, 0)) << j;
  expect_gears(m, {30, 15});
  const double solimp[] = {0.0, 0.9, 0.01, 0.5, 2.0};
  for (int g = 0; g < m->ngeom; ++g)
    for (int k = 0; k < 5; ++k) EXPECT_EQ(m->geom_solimp[mjNIMP * g + k], solimp[k]) << g;
  const int distal = id(m, mjOBJ_GEOM, "distal");
  EXPECT_EQ(m->geom_contype[distal], 0);
  EXPECT_EQ(m->geom_conaffinity[distal], 0);
  const int address[] = {0, 1, 2, 3, 4, 5, 8, 11, 14, 15, 16, 19};
  for (int s = 0; s < 12; ++s) EXPECT_EQ(m->sensor_adr[s], address[s]) << s;
}

TEST(DmcFingerSpin, RewardIsOneAtFifteenRadiansPerSecondClockwise) {
  FingerSpin env;
  EXPECT_EQ(reward_at(env, {0.0, 0.0, 0.0}, {0.0, 0.0, -16.0}), 1.0);
  EXPECT_EQ(reward_at(env, {0.0, 0.0, 0.0}, {0.0, 0.0, -15.0}), 1.0);
  EXPECT_EQ(reward_at(env, {0.0, 0.0, 0.0}, {0.0, 0.0, -14.9}), 0.0);
  EXPECT_EQ(reward_at(env, {0.0, 0.0, 0.0}, {0.0, 0.0, 20.0}), 0.0);
}

TEST(DmcFingerSpin, ObservationIsPositionTouchVelocity) {
  FingerSpin env;
  reward_at(env, {0.1, 0.2, 0.3}, {1.0, 2.0, -3.0});
  const Eigen::VectorXd& o = env.observation();
  EXPECT_EQ(o[0], 0.1);  // jointpos reports qpos itself
  EXPECT_EQ(o[1], 0.2);
  // The tip site (0, 0, 0.13) turned by 0.3 about (0, -1, 0): (-0.13 sin 0.3, 0, 0.13 cos 0.3).
  EXPECT_NEAR(o[2], -0.13 * std::sin(0.3), 1e-12);
  EXPECT_NEAR(o[3], 0.13 * std::cos(0.3), 1e-12);
  EXPECT_EQ(o[6], 1.0);
  EXPECT_EQ(o[7], 2.0);
  EXPECT_EQ(o[8], -3.0);
}

TEST(DmcFingerSpin, StartsWithoutContactAtRest) {
  FingerSpin env;
  Rng rng(5);
  for (int i = 0; i < 200; ++i) {
    const Eigen::VectorXd& o = env.reset(rng);
    ASSERT_EQ(env.data()->ncon, 0);
    ASSERT_LE(std::abs(env.data()->qpos[0]), deg(110));
    ASSERT_LE(std::abs(env.data()->qpos[2]), M_PI);
    ASSERT_EQ(o[4], 0.0);  // no contact, no touch
    ASSERT_EQ(o[8], 0.0);
  }
}

TEST(DmcFingerSpin, DeterministicAndRandomPolicyReturns) {
  expect_deterministic_and_500_steps<FingerSpin>();
  // Measured over seeds 1-6, 10 episodes, action repeat 1: 0.3-0.7 (the document: about 0.5).
  FingerSpin env(DmcOptions{1, {}});
  const double r = random_policy_return(env, 10, 1);
  EXPECT_GT(r, 0.05);
  EXPECT_LT(r, 10.0);
}

}  // namespace
