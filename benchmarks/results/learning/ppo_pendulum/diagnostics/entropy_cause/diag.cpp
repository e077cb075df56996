// Scratch: run_ppo's loop with per-update diagnostics. Args: seed [key=value ...]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "presets.hpp"
#include "simba/rl/env_registry.hpp"
#include "simba/rl/envs/pendulum.hpp"
#include "simba/rl/ppo.hpp"
#include "simba/rl/ppo_checkpoint.hpp"
#include "simba/rl/trainer.hpp"

using namespace simba;

static double run_episode(Ppo<float>& agent, envs::Pendulum& env, envs::PendulumState s, bool det,
                          std::vector<double>* traj = nullptr) {
  Rng dummy(1);
  env.reset(dummy);
  Eigen::VectorXd obs = env.set_state(s);
  Eigen::VectorXd a(1);
  double tot = 0;
  for (;;) {
    agent.act(obs, det, a);
    if (traj) {
      traj->push_back(env.state().theta);
      traj->push_back(env.state().thetadot);
      traj->push_back(a[0]);
    }
    auto r = env.step(a);
    tot += r.reward;
    obs = r.observation;
    if (r.terminated || r.truncated) break;
  }
  return tot;
}

int main(int argc, char** argv) {
  Eigen::setNbThreads(1);
  const std::uint64_t seed = std::strtoull(argv[1], nullptr, 10);
  simba_examples::PpoPreset pp = simba_examples::ppo_preset("pendulum");
  simba_examples::EnvPreset p = simba_examples::env_preset("pendulum");
  PpoConfig c = pp.ppo;
  c.seed = seed;
  std::int64_t steps = pp.steps;
  bool grid = false, dump = false;
  int nodiag = 0;
  for (int i = 2; i < argc; ++i) {
    std::string kv = argv[i];
    auto eq = kv.find('=');
    std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    double d = std::atof(v.c_str());
    if (k == "bound")
      c.mean_bound_coef = d;
    else if (k == "logstd")
      c.init_log_std = d;
    else if (k == "gamma")
      c.gamma = d;
    else if (k == "lambda")
      c.gae_lambda = d;
    else if (k == "lr")
      c.actor_lr = c.critic_lr = d;
    else if (k == "alr")
      c.actor_lr = d;
    else if (k == "ent")
      c.entropy_coef = d;
    else if (k == "clip")
      c.clip_range = d;
    else if (k == "epochs")
      c.epochs = (Index)d;
    else if (k == "mb")
      c.minibatch_size = (Index)d;
    else if (k == "steps")
      steps = (std::int64_t)d;
    else if (k == "rollout")
      c.rollout_steps = (Index)d;
    else if (k == "grid")
      grid = true;
    else if (k == "dump")
      dump = true;
    else if (k == "nodiag")
      nodiag = (int)d;
    else if (k == "noanneal")
      c.lr_anneal_steps = 0;
    else if (k == "advnorm")
      c.normalize_advantage = d != 0;
    else if (k == "vclip")
      c.value_clip = d;
    else if (k == "gradnorm")
      c.max_grad_norm = d;
    else if (k == "sde")
      c.sde_sample_freq = (std::int64_t)d;
    else {
      std::fprintf(stderr, "unknown %s\n", k.c_str());
      return 2;
    }
  }
  p.steps = steps;
  p.eval_every = 10'000;
  if (c.lr_anneal_steps > 0) c.lr_anneal_steps = steps;
  Ppo<float> agent(make_env("pendulum"), c);
  std::vector<AnyEnv> envsv;
  for (Index i = 0; i < c.num_envs; ++i) envsv.push_back(make_env("pendulum"));
  VectorEnv<AnyEnv> venv(std::move(envsv), derive_seed(seed, 1));
  AnyEnv eval_env = make_env("pendulum");
  Rng eval_rng(derive_seed(seed, 2));
  auto official = [&]() {
    std::vector<double> rs;
    Eigen::VectorXd obs, a(1);
    for (int e = 0; e < p.eval_episodes; ++e) {
      obs = eval_env.reset(eval_rng);
      double t = 0;
      for (;;) {
        agent.act(obs, true, a);
        auto r = eval_env.step(a);
        t += r.reward;
        obs = r.observation;
        if (r.terminated || r.truncated) break;
      }
      rs.push_back(t);
    }
    return rs;
  };
  // fixed 30 start states
  std::vector<envs::PendulumState> starts;
  {
    Rng r(12345);
    for (int i = 0; i < 30; ++i) starts.push_back(envs::pendulum::sample_initial_state(r));
  }
  envs::Pendulum denv;
  std::vector<double> off = official();
  std::printf(
      "upd step evalF evalF_worst evalS train_ret log_std frac_out mean_abs kl cf vl ev adv_sd\n");
  // track training episode returns
  std::vector<double> ep_ret(c.num_envs, 0.0);
  while (agent.steps() < p.steps) {
    const std::int64_t before = agent.steps();
    agent.collect(venv);
    // rollout stats
    const auto& rew = agent.rollout_rewards();
    const auto& done = agent.rollout_done();
    double tr_sum = 0;
    int tr_n = 0;
    const Index n = c.num_envs, T = c.rollout_steps;
    for (Index t = 0; t < T; ++t)
      for (Index i = 0; i < n; ++i) {
        ep_ret[i] += rew(0, t * n + i) / c.reward_scale;
        if (done(0, t * n + i) != 0) {
          tr_sum += ep_ret[i];
          ++tr_n;
          ep_ret[i] = 0;
        }
      }
    if (nodiag & 1) {
      agent.update();
      venv.clear_finished();
      const bool cr = p.eval_every > 0 && agent.steps() / p.eval_every != before / p.eval_every;
      if (cr || agent.steps() >= p.steps) off = official();
      continue;
    }
    // frac of means beyond clip on rollout obs
    Matrix<float> obs_n = agent.rsnorm().infer(agent.rollout_observations());
    Matrix<float> mu = agent.actor().infer_mean(obs_n);
    double frac_out = (mu.array().abs() > 1.0f).cast<double>().mean();
    double mabs = mu.array().abs().cast<double>().mean();
    // explained variance
    Eigen::ArrayXf ret =
        Eigen::Map<const Eigen::ArrayXf>(agent.returns().data(), agent.returns().size());
    Eigen::ArrayXf val = Eigen::Map<const Eigen::ArrayXf>(agent.rollout_values().data(),
                                                          agent.rollout_values().size());
    auto var = [](const Eigen::ArrayXf& x) { return (x - x.mean()).square().mean(); };
    double ev = 1.0 - var(ret - val) / var(ret);
    Eigen::ArrayXf adv =
        Eigen::Map<const Eigen::ArrayXf>(agent.advantages().data(), agent.advantages().size());
    double adv_sd = std::sqrt(var(adv));
    PpoUpdateStats st = agent.update();
    venv.clear_finished();
    const bool crossed = p.eval_every > 0 && agent.steps() / p.eval_every != before / p.eval_every;
    if (crossed || agent.steps() >= p.steps) off = official();
    // diag evals (use a copy of rng for stochastic: save/restore agent rng)
    double eF = 0, eW = 0, eS = 0;
    for (auto& s : starts) {
      double r = run_episode(agent, denv, s, true);
      eF += r;
      eW = std::min(eW, r);
    }
    Rng saved = agent.rng();
    agent.rng() = Rng(777);
    for (auto& s : starts) eS += run_episode(agent, denv, s, false);
    agent.rng() = saved;
    std::printf("%lld %lld %.1f %.1f %.1f %.1f %.3f %.3f %.3f %.4f %.3f %.3f %.4f %.3f\n",
                (long long)agent.updates(), (long long)agent.steps(), eF / 30, eW, eS / 30,
                tr_n ? tr_sum / tr_n : 0.0, (double)agent.actor().log_std()(0, 0), frac_out, mabs,
                st.approx_kl, st.clip_fraction, st.value_loss, ev, adv_sd);
  }
  double m = 0;
  for (double r : off) m += r;
  m /= off.size();
  std::printf("official final %.1f :", m);
  for (double r : off) std::printf(" %.0f", r);
  char cs[16];
  std::snprintf(cs, sizeof cs, "%08x", parameter_checksum(agent));
  std::printf("  checksum %s\n", cs);
  {
    const double starts2[][2] = {
        {-2.967, 0.0}, {-2.73, 0.0}, {-2.88, -0.5}, {2.967, 0.0}, {-3.1, 0.0}};
    for (auto& st : starts2) {
      envs::PendulumState s0;
      s0.theta = st[0];
      s0.thetadot = st[1];
      std::vector<double> traj;
      run_episode(agent, denv, s0, true, &traj);
      // rewards: recompute from states
      double g9 = 0, g99 = 0, g1 = 0, d9 = 1, d99 = 1;
      for (size_t k = 0; k < traj.size(); k += 3) {
        double a = envs::pendulum::angle_normalize(traj[k]);
        double u = 2 * traj[k + 2];
        double r = -(a * a + 0.1 * traj[k + 1] * traj[k + 1] + 0.001 * u * u);
        g9 += d9 * r;
        g99 += d99 * r;
        g1 += r;
        d9 *= 0.9;
        d99 *= 0.99;
      }
      std::printf("start %.3f %.2f: disc0.9 %.2f disc0.99 %.1f undisc %.1f\n", st[0], st[1], g9,
                  g99, g1);
    }
  }
  if (grid) {
    int traps = 0;
    double gm = 0, gw = 0, gs = 0;
    int gst = 0;
    for (int ai = 0; ai < 72; ++ai)
      for (int vi = 0; vi < 5; ++vi) {
        envs::PendulumState s;
        s.theta = -M_PI + ai * (2 * M_PI / 72);
        s.thetadot = -1 + vi * 0.5;
        std::vector<double> traj;
        double r = run_episode(agent, denv, s, true, &traj);
        gm += r;
        gw = std::min(gw, r);
        if (r < -1000) {
          ++traps;
          if (dump && traps <= 3) {
            std::printf("trap start th=%.3f w=%.2f ret %.0f\n", s.theta, s.thetadot, r);
            for (size_t k = 0; k < traj.size(); k += 3 * 10)
              std::printf("  t%zu th %.3f w %.3f a %.3f\n", k / 3, traj[k], traj[k + 1],
                          traj[k + 2]);
          }
        }
        Rng saved = agent.rng();
        agent.rng() = Rng(1000 + ai * 5 + vi);
        double rs = run_episode(agent, denv, s, false);
        gs += rs;
        if (rs < -1000) ++gst;
        agent.rng() = saved;
      }
    std::printf("grid det mean %.1f worst %.1f traps %d/360 | stoch mean %.1f traps %d\n", gm / 360,
                gw, traps, gs / 360, gst);
  }
  return 0;
}
