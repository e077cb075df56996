// Each DMC task: the compiled model against the document's tables (ENVIRONMENTS_MUJOCO.md), the
// reward at hand-computed states, the observation layout, the initial-state draws, determinism per
// seed and the return of a uniform random policy.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>

#include "dmc_support.hpp"
#include "simba/dmc/cartpole_swingup.hpp"
#include "simba/dmc/cheetah_run.hpp"
#include "simba/dmc/pendulum_swingup.hpp"
#include "simba/dmc/walker_walk.hpp"

namespace {

using namespace simba;
using namespace simba::dmc;
using simba::dmc::testing::deg;
using simba::dmc::testing::random_policy_return;
using simba::dmc::testing::reward_at;

int body(const mjModel* m, const char* name) { return mj_name2id(m, mjOBJ_BODY, name); }
int joint(const mjModel* m, const char* name) { return mj_name2id(m, mjOBJ_JOINT, name); }
int actuator(const mjModel* m, const char* name) { return mj_name2id(m, mjOBJ_ACTUATOR, name); }

void expect_motor(const mjModel* m, const char* name, const char* joint_name, double gear) {
  const int a = actuator(m, name);
  ASSERT_GE(a, 0) << name;
  EXPECT_EQ(m->actuator_trntype[a], mjTRN_JOINT) << name;
  EXPECT_EQ(m->actuator_trnid[2 * a], joint(m, joint_name)) << name;
  EXPECT_EQ(m->actuator_gear[6 * a], gear) << name;
  EXPECT_EQ(m->actuator_gaintype[a], mjGAIN_FIXED) << name;
  EXPECT_EQ(m->actuator_biastype[a], mjBIAS_NONE) << name;
  EXPECT_EQ(m->actuator_ctrllimited[a], 1) << name;
  EXPECT_EQ(m->actuator_ctrlrange[2 * a], -1.0) << name;
  EXPECT_EQ(m->actuator_ctrlrange[2 * a + 1], 1.0) << name;
}

// A one-dof joint: type, limits (degrees for hinges, metres for slides; unlimited when lo == hi ==
// 0), damping, armature, stiffness.
void expect_joint(const mjModel* m, const char* name, int type, double lo, double hi,
                  double damping, double armature = 0.0, double stiffness = 0.0) {
  const int j = joint(m, name);
  ASSERT_GE(j, 0) << name;
  EXPECT_EQ(m->jnt_type[j], type) << name;
  const bool limited = !(lo == 0.0 && hi == 0.0);
  EXPECT_EQ(m->jnt_limited[j] != 0, limited) << name;
  if (limited) {
    const double scale = type == mjJNT_HINGE ? deg(1.0) : 1.0;
    EXPECT_NEAR(m->jnt_range[2 * j], lo * scale, 1e-12) << name;
    EXPECT_NEAR(m->jnt_range[2 * j + 1], hi * scale, 1e-12) << name;
  }
  const int dof = m->jnt_dofadr[j];
  EXPECT_NEAR(m->dof_damping[dof], damping, 1e-15) << name;
  EXPECT_NEAR(m->dof_armature[dof], armature, 1e-15) << name;
  EXPECT_NEAR(m->jnt_stiffness[j], stiffness, 1e-15) << name;
}

void expect_inertia(const mjModel* m, const char* name, double mass, Eigen::Vector3d inertia,
                    double tol = 1e-6) {
  const int b = body(m, name);
  ASSERT_GE(b, 0) << name;
  EXPECT_NEAR(m->body_mass[b], mass, tol) << name;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(m->body_inertia[3 * b + k], inertia[k], tol) << name;
}

double total_mass(const mjModel* m) {
  double total = 0.0;
  for (int b = 0; b < m->nbody; ++b) total += m->body_mass[b];
  return total;
}

bool contacts_disabled(const mjModel* m) { return (m->opt.disableflags & mjDSBL_CONTACT) != 0; }

// Two environments reset from the same seed and driven by the same actions agree bit for bit; a
// different seed starts elsewhere.
template <typename Env>
void expect_deterministic_per_seed() {
  Env a, b, c;
  Rng ra(5), rb(5), rc(6);
  EXPECT_EQ(a.reset(ra), b.reset(rb));
  EXPECT_NE(a.observation(), c.reset(rc));
  Rng actions(9);
  Eigen::VectorXd u(a.action_dim());
  for (int t = 0; t < 60; ++t) {
    for (Index i = 0; i < u.size(); ++i) u[i] = uniform(actions, -1.0, 1.0);
    const envs::StepResult x = a.step(u);
    const envs::StepResult y = b.step(u);
    ASSERT_EQ(a.observation(), b.observation()) << t;
    ASSERT_EQ(x.reward, y.reward) << t;
  }
}

// An episode is 1000 dm_control steps: 500 agent steps with action repeat 2, each advancing the
// simulated time by 2 control steps of `control_dt`.
template <typename Env>
void expect_episode_clock(double control_dt) {
  Env env;
  Rng rng(1);
  env.reset(rng);
  EXPECT_EQ(env.max_episode_steps(), 500);
  EXPECT_FALSE(env.can_terminate());
  const double t0 = env.data()->time;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(env.action_dim());
  for (int t = 1; t <= 500; ++t) {
    const envs::StepResult r = env.step(zero);
    ASSERT_FALSE(r.terminated);
    ASSERT_EQ(r.truncated, t == 500) << t;
    ASSERT_EQ(env.env_steps(), 2 * t);
    ASSERT_GE(r.reward, 0.0);
    ASSERT_LE(r.reward, 2.0);
  }
  EXPECT_NEAR(env.data()->time - t0, 1000 * control_dt, 1e-9);
  EXPECT_THROW(env.step(zero), std::logic_error);
}

// The mean return of uniform random actions drawn every dm_control step (action repeat 1, as the
// document measured its table: cartpole 27-30, pendulum 0-1, cheetah 3.5-3.8, walker 32-33 over 100
// episodes). The bands hold the means of these fewer episodes over seeds 1-6 (measured: cartpole
// 14-30 over 20, pendulum 0.04-1.9 over 50, cheetah 2.5-4.0 and walker 31.4-33.7 over 10) and leave
// out what a broken reward gives (0 everywhere, a wrong sign or threshold: hundreds).
template <typename Env>
void expect_random_return_in(int episodes, double lo, double hi) {
  Env env(DmcOptions{1, {}});
  const double r = random_policy_return(env, episodes, 1);
  EXPECT_GT(r, lo);
  EXPECT_LT(r, hi);
}

TEST(DmcRandomPolicy, ReturnsWithinTheDocumentsBands) {
  expect_random_return_in<CartpoleSwingup>(20, 8.0, 50.0);
  expect_random_return_in<PendulumSwingup>(50, 0.01, 5.0);
  expect_random_return_in<CheetahRun>(10, 1.5, 6.0);
  expect_random_return_in<WalkerWalk>(10, 28.0, 38.0);
}

// ---- pendulum-swingup
// ----------------------------------------------------------------------------

TEST(DmcPendulumSwingup, ModelIsTheDocumentsModel) {
  const PendulumSwingup env;
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 1);
  EXPECT_EQ(m->nv, 1);
  EXPECT_EQ(m->nu, 1);
  EXPECT_EQ(m->opt.timestep, 0.02);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_TRUE(contacts_disabled(m));
  EXPECT_EQ(m->opt.gravity[2], -9.81);
  expect_inertia(m, "pole", 1.0, {0.001, 0.001, 0.001}, 1e-12);
  const int pole = body(m, "pole");
  EXPECT_EQ(Eigen::Vector3d(m->body_ipos + 3 * pole), Eigen::Vector3d(0, 0, 0.5));
  EXPECT_EQ(Eigen::Vector3d(m->body_pos + 3 * pole), Eigen::Vector3d(0, 0, 0.6));
  expect_joint(m, "hinge", mjJNT_HINGE, 0, 0, 0.1);
  EXPECT_EQ(Eigen::Vector3d(m->jnt_axis), Eigen::Vector3d(0, 1, 0));
  expect_motor(m, "torque", "hinge", 1.0);
  EXPECT_EQ(env.observation_dim(), 3);
  EXPECT_EQ(env.action_dim(), 1);
}

TEST(DmcPendulumSwingup, RewardIsOneWithinEightDegreesOfUpright) {
  PendulumSwingup env;
  EXPECT_EQ(reward_at(env, {0.0}, {3.0}), 1.0);
  EXPECT_EQ(reward_at(env, {deg(7.9)}, {0.0}), 1.0);
  EXPECT_EQ(reward_at(env, {-deg(7.9)}, {0.0}), 1.0);
  EXPECT_EQ(reward_at(env, {deg(8.1)}, {0.0}), 0.0);
  EXPECT_EQ(reward_at(env, {3.0}, {0.0}), 0.0);
  EXPECT_EQ(reward_at(env, {2 * M_PI + deg(1)}, {0.0}), 1.0);  // the angle is not wrapped
}

TEST(DmcPendulumSwingup, ObservationIsCosSinVelocity) {
  PendulumSwingup env;
  reward_at(env, {0.3}, {-1.5});
  EXPECT_NEAR(env.observation()[0], 0.955336, 1e-6);  // the document's check values
  EXPECT_NEAR(env.observation()[1], 0.295520, 1e-6);
  EXPECT_EQ(env.observation()[2], -1.5);
}

TEST(DmcPendulumSwingup, StartsAtAUniformAngleAtRest) {
  PendulumSwingup env;
  Rng rng(3);
  double mean_cos = 0.0, mean_sin = 0.0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd& o = env.reset(rng);
    ASSERT_NEAR(o[0] * o[0] + o[1] * o[1], 1.0, 1e-12);
    ASSERT_EQ(o[2], 0.0);
    ASSERT_GE(env.data()->qpos[0], -M_PI);
    ASSERT_LT(env.data()->qpos[0], M_PI);
    mean_cos += o[0] / n;
    mean_sin += o[1] / n;
  }
  // Uniform angle: E cos = E sin = 0 (standard error 0.016).
  EXPECT_NEAR(mean_cos, 0.0, 0.06);
  EXPECT_NEAR(mean_sin, 0.0, 0.06);
}

TEST(DmcPendulumSwingup, DeterministicPerSeedAndEpisodeOf500AgentSteps) {
  expect_deterministic_per_seed<PendulumSwingup>();
  expect_episode_clock<PendulumSwingup>(0.02);
}

// ---- cartpole-swingup
// ----------------------------------------------------------------------------

TEST(DmcCartpoleSwingup, ModelIsTheDocumentsModel) {
  const CartpoleSwingup env;
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 2);
  EXPECT_EQ(m->nv, 2);
  EXPECT_EQ(m->nu, 1);
  EXPECT_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_TRUE(contacts_disabled(m));
  expect_inertia(m, "cart", 1.0, {0.0108333, 0.0166667, 0.0208333});
  expect_inertia(m, "pole_1", 0.1, {0.00942459, 0.00942459, 0.000100104});
  EXPECT_NEAR(m->body_ipos[3 * body(m, "pole_1") + 2], 0.5, 1e-12);
  EXPECT_EQ(m->body_pos[3 * body(m, "cart") + 2], 1.0);
  expect_joint(m, "slider", mjJNT_SLIDE, -1.8, 1.8, 5e-4);
  expect_joint(m, "hinge_1", mjJNT_HINGE, 0, 0, 2e-6);
  const int slider = joint(m, "slider");
  EXPECT_EQ(m->jnt_solref[mjNREF * slider], 0.08);
  EXPECT_EQ(m->jnt_solref[mjNREF * slider + 1], 1.0);
  expect_motor(m, "slide", "slider", 10.0);
  EXPECT_EQ(env.observation_dim(), 5);
}

TEST(DmcCartpoleSwingup, RewardAtHandComputedStates) {
  CartpoleSwingup env;
  // Upright, centred, at rest, no control: every factor is 1.
  EXPECT_NEAR(reward_at(env, {0.0, 0.0}, {0.0, 0.0}, {0.0}), 1.0, 1e-15);
  // x = 2 (one margin: centered (1 + 0.1) / 2), pole horizontal (upright 1/2), angular velocity 5
  // (one margin: (1 + 0.1) / 2), u = 0.5 ((4 + 0.75) / 5): 0.5 * 0.95 * 0.55 * 0.55.
  EXPECT_NEAR(reward_at(env, {2.0, M_PI / 2}, {0.7, 5.0}, {0.5}), 0.5 * 0.95 * 0.55 * 0.55, 1e-12);
  // Hanging down: upright 0, so the reward is 0 whatever else.
  EXPECT_NEAR(reward_at(env, {0.0, M_PI}, {0.0, 0.0}, {0.0}), 0.0, 1e-15);
  // |u| >= 1: small_control bottoms out at 4/5; the cart velocity does not count.
  EXPECT_NEAR(reward_at(env, {0.0, 0.0}, {3.0, 0.0}, {-1.0}), 0.8, 1e-12);
}

TEST(DmcCartpoleSwingup, ObservationIsPositionThenVelocity) {
  CartpoleSwingup env;
  reward_at(env, {0.5, 0.3}, {-0.25, 2.0});
  const Eigen::VectorXd& o = env.observation();
  EXPECT_EQ(o[0], 0.5);
  EXPECT_NEAR(o[1], std::cos(0.3), 1e-12);
  EXPECT_NEAR(o[2], std::sin(0.3), 1e-12);
  EXPECT_EQ(o[3], -0.25);
  EXPECT_EQ(o[4], 2.0);
}

TEST(DmcCartpoleSwingup, StartsHangingDownNearTheCentre) {
  CartpoleSwingup env;
  Rng rng(4);
  double sum_sq = 0.0;
  const int n = 500;
  for (int i = 0; i < n; ++i) {
    env.reset(rng);
    const mjData* d = env.data();
    ASSERT_LT(std::abs(d->qpos[0]), 0.06);         // 0.01 N(0, 1): 6 sigma
    ASSERT_LT(std::abs(d->qpos[1] - M_PI), 0.06);  // pi + 0.01 N(0, 1)
    ASSERT_LT(std::abs(d->qvel[1]), 0.06);
    sum_sq += d->qpos[0] * d->qpos[0] + (d->qpos[1] - M_PI) * (d->qpos[1] - M_PI) +
              d->qvel[0] * d->qvel[0] + d->qvel[1] * d->qvel[1];
  }
  // Four draws of variance 1e-4 each.
  EXPECT_NEAR(std::sqrt(sum_sq / (4 * n)), 0.01, 0.001);
}

TEST(DmcCartpoleSwingup, DeterministicPerSeedAndEpisodeOf500AgentSteps) {
  expect_deterministic_per_seed<CartpoleSwingup>();
  expect_episode_clock<CartpoleSwingup>(0.01);
}

// ---- cheetah-run
// ---------------------------------------------------------------------------------

TEST(DmcCheetahRun, ModelIsTheDocumentsModel) {
  const CheetahRun env;
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_FALSE(contacts_disabled(m));
  // settotalmass 14, the document's compiled masses.
  EXPECT_NEAR(total_mass(m), 14.0, 1e-9);
  const double masses[] = {6.25021, 1.54351, 1.58745, 1.0954, 1.43808, 1.20084, 0.884519};
  const char* bodies[] = {"torso", "bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"};
  for (int i = 0; i < 7; ++i)
    EXPECT_NEAR(m->body_mass[body(m, bodies[i])], masses[i], 1e-5) << bodies[i];
  expect_joint(m, "rootx", mjJNT_SLIDE, 0, 0, 0);
  expect_joint(m, "rootz", mjJNT_SLIDE, 0, 0, 0);
  expect_joint(m, "rooty", mjJNT_HINGE, 0, 0, 0);
  expect_joint(m, "bthigh", mjJNT_HINGE, -30, 60, 6, 0.1, 240);
  expect_joint(m, "bshin", mjJNT_HINGE, -50, 50, 4.5, 0.1, 180);
  expect_joint(m, "bfoot", mjJNT_HINGE, -230, 50, 3, 0.1, 120);
  expect_joint(m, "fthigh", mjJNT_HINGE, -57, 0.4, 4.5, 0.1, 180);
  expect_joint(m, "fshin", mjJNT_HINGE, -70, 50, 3, 0.1, 120);
  expect_joint(m, "ffoot", mjJNT_HINGE, -28, 28, 1.5, 0.1, 60);
  const char* order[] = {"rootx", "rootz",  "rooty", "bthigh", "bshin",
                         "bfoot", "fthigh", "fshin", "ffoot"};
  for (int i = 0; i < 9; ++i) EXPECT_EQ(m->jnt_qposadr[joint(m, order[i])], i) << order[i];
  const double gears[] = {120, 90, 60, 90, 60, 30};
  for (int i = 0; i < 6; ++i) expect_motor(m, order[3 + i], order[3 + i], gears[i]);
  // Body geoms: capsules of radius 0.046, friction (0.4, 0.1, 0.1); the ground the default.
  for (int g = 0; g < m->ngeom; ++g) {
    const bool ground = m->geom_bodyid[g] == 0;
    EXPECT_EQ(m->geom_type[g], ground ? mjGEOM_PLANE : mjGEOM_CAPSULE);
    if (!ground) {
      EXPECT_NEAR(m->geom_size[3 * g], 0.046, 1e-12);
    }
    EXPECT_EQ(m->geom_friction[3 * g], ground ? 1.0 : 0.4);
    EXPECT_EQ(m->geom_friction[3 * g + 1], ground ? 0.005 : 0.1);
    EXPECT_EQ(m->geom_contype[g], 1);
    EXPECT_EQ(m->geom_conaffinity[g], 1);
  }
  EXPECT_EQ(env.observation_dim(), 17);
}

TEST(DmcCheetahRun, RewardIsSpeedOverTenClipped) {
  EXPECT_EQ(CheetahRunTask::reward_of(5.0), 0.5);
  EXPECT_EQ(CheetahRunTask::reward_of(12.0), 1.0);
  EXPECT_EQ(CheetahRunTask::reward_of(-3.0), 0.0);
  CheetahRun env;
  // A pure translation at 5 m/s: the centre of mass moves at 5 m/s.
  EXPECT_NEAR(reward_at(env, {}, {5.0}), 0.5, 1e-12);
  EXPECT_NEAR(reward_at(env, {}, {20.0, 1.0}), 1.0, 1e-12);
  // Running backwards earns nothing.
  EXPECT_EQ(reward_at(env, {}, {-2.0}), 0.0);
}

TEST(DmcCheetahRun, ObservationDropsRootx) {
  CheetahRun env;
  reward_at(env, {10.0, 0.1, 0.2, 0.3, 0.4, 0.5, -0.6, 0.7, 0.1}, {1, 2, 3, 4, 5, 6, 7, 8, 9});
  const Eigen::VectorXd& o = env.observation();
  const double expected[] = {0.1, 0.2, 0.3, 0.4, 0.5, -0.6, 0.7, 0.1, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  for (int i = 0; i < 17; ++i) EXPECT_EQ(o[i], expected[i]) << i;
}

TEST(DmcCheetahRun, StartsSettledWithTheClockAtZero) {
  CheetahRun env;
  Rng rng(8);
  for (int i = 0; i < 5; ++i) {
    env.reset(rng);
    const mjData* d = env.data();
    EXPECT_EQ(d->time, 0.0);
    // 200 steps of 0.01 s from rest: the cheetah fell from 0.7 m and lies on the ground, slow.
    EXPECT_LT(d->qpos[1], 0.0);
    EXPECT_LT(std::abs(d->qvel[1]), 1.0);
  }
}

TEST(DmcCheetahRun, DeterministicPerSeedAndEpisodeOf500AgentSteps) {
  expect_deterministic_per_seed<CheetahRun>();
  expect_episode_clock<CheetahRun>(0.01);
}

// ---- walker-walk
// ---------------------------------------------------------------------------------

TEST(DmcWalkerWalk, ModelIsTheDocumentsModel) {
  const WalkerWalk env;
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->opt.timestep, 0.0025);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_FALSE(contacts_disabled(m));
  EXPECT_NEAR(total_mass(m), 28.5403, 1e-4);
  expect_inertia(m, "torso", 10.673, {0.443156, 0.443156, 0.0254449}, 1e-3);
  for (const char* side : {"right", "left"}) {
    const std::string s(side);
    EXPECT_NEAR(m->body_mass[body(m, (s + "_thigh").c_str())], 4.05789, 1e-5);
    EXPECT_NEAR(m->body_mass[body(m, (s + "_leg").c_str())], 2.78136, 1e-5);
    EXPECT_NEAR(m->body_mass[body(m, (s + "_foot").c_str())], 2.0944, 1e-4);
    expect_joint(m, (s + "_hip").c_str(), mjJNT_HINGE, -20, 100, 0.1, 0.01);
    expect_joint(m, (s + "_knee").c_str(), mjJNT_HINGE, -150, 0, 0.1, 0.01);
    expect_joint(m, (s + "_ankle").c_str(), mjJNT_HINGE, -45, 45, 0.1, 0.01);
    const int hip = joint(m, (s + "_hip").c_str());
    EXPECT_EQ(Eigen::Vector3d(m->jnt_axis + 3 * hip), Eigen::Vector3d(0, -1, 0));
    const double solimp[] = {0.0, 0.99, 0.01, 0.5, 2.0};
    for (int k = 0; k < 5; ++k) EXPECT_EQ(m->jnt_solimp[mjNIMP * hip + k], solimp[k]);
  }
  expect_joint(m, "rootz", mjJNT_SLIDE, 0, 0, 0);
  expect_joint(m, "rootx", mjJNT_SLIDE, 0, 0, 0);
  expect_joint(m, "rooty", mjJNT_HINGE, 0, 0, 0);
  const char* order[] = {"rootz",       "rootx",    "rooty",     "right_hip", "right_knee",
                         "right_ankle", "left_hip", "left_knee", "left_ankle"};
  for (int i = 0; i < 9; ++i) EXPECT_EQ(m->jnt_qposadr[joint(m, order[i])], i) << order[i];
  const double gears[] = {100, 50, 20, 100, 50, 20};
  for (int i = 0; i < 6; ++i) expect_motor(m, order[3 + i], order[3 + i], gears[i]);
  // Only body-floor contacts (conaffinity 0 on the body), friction 0.7 everywhere.
  for (int g = 0; g < m->ngeom; ++g) {
    EXPECT_EQ(m->geom_contype[g], 1);
    EXPECT_EQ(m->geom_conaffinity[g], m->geom_bodyid[g] == 0 ? 1 : 0);
    EXPECT_EQ(m->geom_friction[3 * g], 0.7);
  }
  // At qpos0 the torso is at 1.3 m and the feet just touch the floor: no contact.
  WalkerWalk probe;
  reward_at(probe, {}, {});
  EXPECT_EQ(probe.data()->ncon, 0);
  EXPECT_EQ(probe.observation()[0], 1.3);
  EXPECT_EQ(env.observation_dim(), 24);
}

TEST(DmcWalkerWalk, RewardAtHandComputedStates) {
  WalkerWalk env;
  // Standing upright (height 1.3 >= 1.2, zz 1: stand 1) at 0.5 m/s: move 0.5, (5 * 0.5 + 1) / 6.
  EXPECT_NEAR(reward_at(env, {}, {0.0, 0.5}), 3.5 / 6.0, 1e-12);
  EXPECT_NEAR(reward_at(env, {}, {0.0, 1.5}), 1.0, 1e-12);
  EXPECT_NEAR(reward_at(env, {}, {0.0, -1.0}), 1.0 / 6.0, 1e-12);
  // Torso at 0.6 m (one margin below 1.2: standing 0.1), lying horizontal (upright 1/2), 2 m/s
  // (move 1): stand = (0.3 + 0.5) / 4 = 0.2.
  EXPECT_NEAR(reward_at(env, {-0.7, 0.0, M_PI / 2}, {0.0, 2.0}), 0.2, 1e-12);
  EXPECT_NEAR(WalkerWalkTask::reward_of(0.6, 0.0, 2.0), 0.2, 1e-12);
}

TEST(DmcWalkerWalk, ObservationIsHeightOrientationsVelocity) {
  WalkerWalk env;
  // right_hip 0.3 about (0, -1, 0): the right thigh's xz is -sin 0.3, the other bodies identity.
  reward_at(env, {0.0, 0.0, 0.0, 0.3}, {1, 2, 3, 4, 5, 6, 7, 8, 9});
  const Eigen::VectorXd& o = env.observation();
  EXPECT_EQ(o[0], 1.3);
  for (int b = 0; b < 7; ++b) {
    const bool thighs = b == 1 || b == 2 || b == 3;  // right thigh and the bodies below it
    EXPECT_NEAR(o[1 + 2 * b], thighs ? std::cos(0.3) : 1.0, 1e-12) << b;
    EXPECT_NEAR(o[2 + 2 * b], thighs ? -std::sin(0.3) : 0.0, 1e-12) << b;
  }
  for (int i = 0; i < 9; ++i) EXPECT_EQ(o[15 + i], i + 1.0);
}

TEST(DmcWalkerWalk, StartsFromRandomJointsAtRest) {
  WalkerWalk env;
  Rng rng(2);
  const mjModel* m = env.model();
  double max_abs_pitch = 0.0;
  for (int i = 0; i < 200; ++i) {
    env.reset(rng);
    const mjData* d = env.data();
    ASSERT_EQ(d->qpos[0], 0.0);
    ASSERT_EQ(d->qpos[1], 0.0);
    max_abs_pitch = std::max(max_abs_pitch, std::abs(d->qpos[2]));
    ASSERT_LE(std::abs(d->qpos[2]), M_PI);
    for (int j = 3; j < 9; ++j) {
      ASSERT_GE(d->qpos[j], m->jnt_range[2 * j]);
      ASSERT_LE(d->qpos[j], m->jnt_range[2 * j + 1]);
    }
    for (int j = 0; j < 9; ++j) ASSERT_EQ(d->qvel[j], 0.0);
  }
  EXPECT_GT(max_abs_pitch, 3.0);  // U(-pi, pi): upside down happens
}

TEST(DmcWalkerWalk, TenSubstepsPerControlStep) {
  WalkerWalk env(DmcOptions{1, {}});
  Rng rng(1);
  env.reset(rng);
  env.step(Eigen::VectorXd::Zero(6));
  EXPECT_NEAR(env.data()->time, 0.025, 1e-15);
  EXPECT_EQ(env.max_episode_steps(), 1000);
}

TEST(DmcWalkerWalk, DeterministicPerSeedAndEpisodeOf500AgentSteps) {
  expect_deterministic_per_seed<WalkerWalk>();
  expect_episode_clock<WalkerWalk>(0.025);
}

}  // namespace
