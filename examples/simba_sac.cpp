// simba_sac: trains SAC with SimBa (or MLP) networks on one of the toy tasks.
//
//   simba_sac --env pendulum --out runs/pendulum_seed0
//   simba_sac --resume runs/pendulum_seed0 --steps 40000      (continue the same run)
//
// Writes OUT/progress.csv (one row per evaluation), OUT/summary.json and OUT/checkpoint.simba (the
// whole training state, saved atomically); with --log-plasticity also OUT/plasticity.csv. Usage
// errors exit with status 2, training errors with 1.
#include <unistd.h>

#include <Eigen/Core>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "presets.hpp"
#include "simba/analysis/lqr_policy_report.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/critic_plasticity.hpp"
#include "simba/rl/env_registry.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/trainer.hpp"

namespace {

constexpr const char* kCheckpointFile = "checkpoint.simba";
constexpr const char* kProgressHeader =
    "env_step,wall_s,eval_return_mean,eval_return_std,critic_loss,actor_loss,alpha,entropy,q_mean,"
    "updates_per_s";
constexpr const char* kPlasticityHeader = "env_step,dormant_ratio,srank,feature_norm";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Every flag; unset optionals keep the preset's value.
struct Options {
  std::string env = "pendulum";
  bool paper_sizes = false;
  std::optional<std::int64_t> steps, seed, warmup, warmup_repeat, eval_every, eval_episodes,
      checkpoint_every, batch, critics, actor_hidden, critic_hidden, actor_blocks, critic_blocks,
      buffer_size;
  std::optional<std::string> actor_arch, critic_arch;
  std::optional<double> replay_ratio, lr, actor_lr, critic_lr, gamma;
  int threads = 1;
  std::string out, resume;
  bool quiet = false;
  bool log_plasticity = false;
};

const char* kUsage = R"(usage: simba_sac [options]

Trains Soft Actor-Critic with SimBa networks on a toy task. Every --env has a preset (network sizes,
steps, warm-up, replay ratio, discount from the horizon heuristic, critics); flags override it.

  --env NAME             pendulum | mountaincar | lqr64 | lqr256 | pendulum16 | reacher16
                         (default pendulum)
  --steps N              total environment steps (a total: with --resume, where to stop)
  --seed N               seed of every random engine (default 0)
  --paper-sizes          the paper's networks (actor SimBa h=128 1 block, critic SimBa h=512
                         2 blocks) and learning rate 1e-4
  --actor-arch A         simba | mlp          --critic-arch A      simba | mlp
  --actor-hidden N       actor width          --critic-hidden N    critic width
  --actor-blocks N       actor residual blocks (MLP: hidden layers)
  --critic-blocks N      critic residual blocks (MLP: hidden layers)
  --critics 1|2          number of critics (2 = clipped double Q)
  --lr X                 learning rate of actor, critic and temperature
  --actor-lr X, --critic-lr X   override one of them
  --gamma X              discount (default: the horizon heuristic)
  --replay-ratio X       updates per environment step (fractions accumulate)
  --batch N              batch size
  --warmup N             uniform random steps before the first update
  --warmup-repeat N      hold each uniform warm-up action for N steps (default 1; the
                         mountaincar preset uses 20)
  --buffer-size N        replay capacity
  --eval-every N         evaluate every N steps (0: only at the end)
  --eval-episodes N      deterministic episodes per evaluation
  --checkpoint-every N   also checkpoint every N steps (always at the end and on Ctrl-C)
  --threads N            Eigen threads (default 1)
  --out DIR              output directory (default runs/<env>_seed<seed>; with --resume, the
                         resumed directory)
  --resume DIR           continue the run saved in DIR/checkpoint.simba; give the same
                         configuration flags as the first run (a different one is refused)
  --log-plasticity       at every evaluation, also write the critic's plasticity metrics
                         (dormant ratio at tau 0.1, srank at delta 0.01, mean feature norm of
                         its final features on a batch drawn from the replay buffer) to
                         OUT/plasticity.csv; training is unchanged by it
  --quiet                no progress output
  --help                 this text
)";

std::int64_t parse_int(const std::string& flag, const std::string& text, std::int64_t min) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE)
    throw UsageError(flag + " expects an integer, got '" + text + "'");
  if (v < min) throw UsageError(flag + " must be >= " + std::to_string(min) + ", got " + text);
  return v;
}

double parse_double(const std::string& flag, const std::string& text, double min) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
    throw UsageError(flag + " expects a number, got '" + text + "'");
  if (v < min) throw UsageError(flag + " must be >= " + std::to_string(min) + ", got " + text);
  return v;
}

std::string parse_arch(const std::string& flag, const std::string& text) {
  if (text != "simba" && text != "mlp")
    throw UsageError(flag + " expects simba or mlp, got '" + text + "'");
  return text;
}

Options parse_options(int argc, char** argv, bool& help) {
  Options o;
  help = false;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i];
    std::optional<std::string> inline_value;
    if (const auto eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      inline_value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    }
    const auto no_value = [&] {
      if (inline_value) throw UsageError(flag + " takes no value");
    };
    const auto value = [&]() -> std::string {
      if (inline_value) return *inline_value;
      if (i + 1 >= argc) throw UsageError(flag + " needs a value");
      return argv[++i];
    };
    if (flag == "--help" || flag == "-h") {
      no_value();
      help = true;
    } else if (flag == "--paper-sizes") {
      no_value();
      o.paper_sizes = true;
    } else if (flag == "--quiet") {
      no_value();
      o.quiet = true;
    } else if (flag == "--log-plasticity") {
      no_value();
      o.log_plasticity = true;
    } else if (flag == "--env") {
      o.env = value();
      if (!simba::is_env_name(o.env)) {
        std::string valid;
        for (const auto& n : simba::env_names()) valid += (valid.empty() ? "" : ", ") + n;
        throw UsageError("unknown environment '" + o.env + "' (valid: " + valid + ")");
      }
    } else if (flag == "--steps") {
      o.steps = parse_int(flag, value(), 1);
    } else if (flag == "--seed") {
      o.seed = parse_int(flag, value(), 0);
    } else if (flag == "--warmup") {
      o.warmup = parse_int(flag, value(), 0);
    } else if (flag == "--warmup-repeat") {
      o.warmup_repeat = parse_int(flag, value(), 1);
    } else if (flag == "--eval-every") {
      o.eval_every = parse_int(flag, value(), 0);
    } else if (flag == "--eval-episodes") {
      o.eval_episodes = parse_int(flag, value(), 1);
    } else if (flag == "--checkpoint-every") {
      o.checkpoint_every = parse_int(flag, value(), 0);
    } else if (flag == "--batch") {
      o.batch = parse_int(flag, value(), 1);
    } else if (flag == "--buffer-size") {
      o.buffer_size = parse_int(flag, value(), 1);
    } else if (flag == "--critics") {
      o.critics = parse_int(flag, value(), 1);
      if (*o.critics > 2) throw UsageError("--critics expects 1 or 2");
    } else if (flag == "--actor-hidden") {
      o.actor_hidden = parse_int(flag, value(), 1);
    } else if (flag == "--critic-hidden") {
      o.critic_hidden = parse_int(flag, value(), 1);
    } else if (flag == "--actor-blocks") {
      o.actor_blocks = parse_int(flag, value(), 0);
    } else if (flag == "--critic-blocks") {
      o.critic_blocks = parse_int(flag, value(), 0);
    } else if (flag == "--actor-arch") {
      o.actor_arch = parse_arch(flag, value());
    } else if (flag == "--critic-arch") {
      o.critic_arch = parse_arch(flag, value());
    } else if (flag == "--replay-ratio") {
      o.replay_ratio = parse_double(flag, value(), 0);
    } else if (flag == "--lr") {
      o.lr = parse_double(flag, value(), 0);
    } else if (flag == "--actor-lr") {
      o.actor_lr = parse_double(flag, value(), 0);
    } else if (flag == "--critic-lr") {
      o.critic_lr = parse_double(flag, value(), 0);
    } else if (flag == "--gamma") {
      o.gamma = parse_double(flag, value(), 0);
      if (*o.gamma > 1) throw UsageError("--gamma must be in [0, 1]");
    } else if (flag == "--threads") {
      o.threads = static_cast<int>(parse_int(flag, value(), 1));
    } else if (flag == "--out") {
      o.out = value();
      if (o.out.empty()) throw UsageError("--out needs a directory");
    } else if (flag == "--resume") {
      o.resume = value();
      if (o.resume.empty()) throw UsageError("--resume needs a directory");
    } else {
      throw UsageError("unknown option '" + std::string(argv[i]) + "'");
    }
  }
  return o;
}

// The run's full configuration: the preset with the flags applied.
struct RunConfig {
  simba_examples::EnvPreset preset;
  simba::TrainerConfig trainer;
  int threads = 1;
};

RunConfig make_config(const Options& o) {
  RunConfig rc;
  rc.preset = simba_examples::env_preset(o.env, o.paper_sizes);
  simba_examples::EnvPreset& p = rc.preset;
  simba::SacConfig& c = p.sac;
  if (o.steps) p.steps = *o.steps;
  if (o.seed) c.seed = static_cast<std::uint64_t>(*o.seed);
  if (o.warmup) c.warmup_steps = *o.warmup;
  if (o.warmup_repeat) c.warmup_action_repeat = *o.warmup_repeat;
  if (o.eval_every) p.eval_every = *o.eval_every;
  if (o.eval_episodes) p.eval_episodes = static_cast<int>(*o.eval_episodes);
  if (o.batch) c.batch_size = *o.batch;
  if (o.buffer_size) c.buffer_capacity = *o.buffer_size;
  if (o.critics) c.num_critics = static_cast<int>(*o.critics);
  if (o.actor_arch) c.actor.arch = *o.actor_arch;
  if (o.critic_arch) c.critic.arch = *o.critic_arch;
  if (o.actor_hidden) c.actor.hidden = *o.actor_hidden;
  if (o.critic_hidden) c.critic.hidden = *o.critic_hidden;
  if (o.actor_blocks) c.actor.depth = *o.actor_blocks;
  if (o.critic_blocks) c.critic.depth = *o.critic_blocks;
  if (o.replay_ratio) c.replay_ratio = *o.replay_ratio;
  if (o.lr) c.actor_lr = c.critic_lr = c.temperature_lr = *o.lr;
  if (o.actor_lr) c.actor_lr = *o.actor_lr;
  if (o.critic_lr) c.critic_lr = *o.critic_lr;
  if (o.gamma) c.gamma = *o.gamma;
  try {
    simba::validate(c);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  rc.trainer.eval_every = p.eval_every;
  rc.trainer.eval_episodes = p.eval_episodes;
  rc.trainer.eval_at_start = true;
  rc.trainer.checkpoint_every = o.checkpoint_every.value_or(0);
  rc.threads = o.threads;
  return rc;
}

std::string csv_number(double v) {
  if (std::isnan(v)) return "nan";
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string json_string(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", ch);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<long long>(seconds + 0.5);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lld:%02lld", s / 60, s % 60);
  return buf;
}

// Writes `text` to `path` atomically (temporary file, then rename).
void write_file_atomically(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << text;
    f.flush();
    if (!f) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, path);
}

// Keeps the rows of an existing per-evaluation CSV (progress.csv, plasticity.csv) up to
// `last_step` (a resumed run repeats the steps after its checkpoint, so later rows would appear
// twice), or starts a new file with `header`.
void prepare_csv(const std::filesystem::path& path, const char* header,
                 const std::filesystem::path& previous, std::int64_t last_step) {
  std::string kept = std::string(header) + "\n";
  std::ifstream in(previous);
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (first) {  // the previous file's header
      first = false;
      continue;
    }
    if (line.empty()) continue;
    if (std::strtoll(line.c_str(), nullptr, 10) <= last_step) kept += line + "\n";
  }
  write_file_atomically(path, kept);
}

std::string summary_json(const RunConfig& rc, const simba::Sac<float>& agent,
                         const simba::TrainingReport& last, std::int64_t env_steps,
                         double wall_seconds, const std::optional<simba::LqrPolicyReport>& lqr) {
  const simba_examples::EnvPreset& p = rc.preset;
  const double updates = static_cast<double>(agent.updates());
  const double normalized =
      (last.eval_return_mean - p.zero_action_return) / (p.reference_return - p.zero_action_return);
  char checksum[16];
  std::snprintf(checksum, sizeof checksum, "%08x", simba::parameter_checksum(agent));
  std::ostringstream j;
  j << "{\n";
  j << "  \"env\": " << json_string(p.env) << ",\n";
  j << "  \"final_eval_return_mean\": " << json_number(last.eval_return_mean) << ",\n";
  j << "  \"final_eval_return_std\": " << json_number(last.eval_return_std) << ",\n";
  j << "  \"normalized_score\": " << json_number(normalized) << ",\n";
  j << "  \"zero_action_return\": " << json_number(p.zero_action_return) << ",\n";
  j << "  \"reference_return\": " << json_number(p.reference_return) << ",\n";
  j << "  \"env_steps\": " << env_steps << ",\n";
  j << "  \"updates\": " << agent.updates() << ",\n";
  j << "  \"wall_seconds\": " << json_number(wall_seconds) << ",\n";
  j << "  \"env_steps_per_s\": "
    << json_number(wall_seconds > 0 ? static_cast<double>(env_steps) / wall_seconds : 0) << ",\n";
  j << "  \"updates_per_s\": " << json_number(wall_seconds > 0 ? updates / wall_seconds : 0)
    << ",\n";
  j << "  \"parameter_checksum\": " << json_string(checksum) << ",\n";
  // Per network (each critic has this many; targets are copies).
  j << "  \"actor_parameters\": " << agent.actor().params().size() << ",\n";
  j << "  \"critic_parameters\": " << agent.critic(0).params().size() << ",\n";
  if (lqr) {
    j << "  \"lqr_policy\": {\n";
    j << "    \"episodes\": " << lqr->episodes << ",\n";
    j << "    \"mean_return\": " << json_number(lqr->mean_return) << ",\n";
    j << "    \"policy_normalized_score\": " << json_number(lqr->normalized_score) << ",\n";
    j << "    \"mean_action_cost\": " << json_number(lqr->mean_action_cost) << ",\n";
    j << "    \"mean_squared_action_gap\": " << json_number(lqr->mean_squared_action_gap) << ",\n";
    j << "    \"distractor_sensitivity\": " << json_number(lqr->distractor_sensitivity) << "\n";
    j << "  },\n";
  }
  j << "  \"config\": {\n";
  j << "    \"env\": " << json_string(p.env) << ",\n";
  j << "    \"steps\": " << p.steps << ",\n";
  j << "    \"eval_every\": " << rc.trainer.eval_every << ",\n";
  j << "    \"eval_episodes\": " << rc.trainer.eval_episodes << ",\n";
  j << "    \"checkpoint_every\": " << rc.trainer.checkpoint_every << ",\n";
  j << "    \"threads\": " << rc.threads << ",\n";
  j << "    \"sac\": {";
  bool first = true;
  for (const auto& [key, value] : simba::sac_config_fields(agent.config())) {
    j << (first ? "\n" : ",\n") << "      " << json_string(key) << ": ";
    const bool text = key.size() > 5 && key.compare(key.size() - 5, 5, ".arch") == 0;
    j << (text ? json_string(value) : value);
    first = false;
  }
  j << "\n    }\n  }\n}\n";
  return j.str();
}

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_interrupt(int) { g_interrupted = 1; }

int run(const Options& o) {
  const RunConfig rc = make_config(o);
  const simba_examples::EnvPreset& p = rc.preset;
  Eigen::setNbThreads(rc.threads);

  namespace fs = std::filesystem;
  const fs::path out = !o.out.empty() ? fs::path(o.out)
                       : !o.resume.empty()
                           ? fs::path(o.resume)
                           : fs::path("runs") / (p.env + "_seed" + std::to_string(p.sac.seed));
  const fs::path checkpoint = out / kCheckpointFile;
  const fs::path progress = out / "progress.csv";

  simba::AnyEnv probe = simba::make_env(p.env);
  simba::Sac<float> agent(probe.observation_dim(), probe.action_dim(), p.sac);
  simba::TrainerConfig tc = rc.trainer;
  tc.checkpoint_path = checkpoint.string();
  simba::Trainer<simba::AnyEnv> trainer(agent, simba::make_env(p.env), simba::make_env(p.env), tc);

  // A file of the resumed directory (empty without --resume).
  const auto previous = [&](const char* file) {
    return o.resume.empty() ? fs::path() : fs::path(o.resume) / file;
  };
  // Load before creating anything, so that a refused resume leaves no trace.
  if (!o.resume.empty()) trainer.load_checkpoint(previous(kCheckpointFile).string());
  fs::create_directories(out);
  const fs::path plasticity = out / "plasticity.csv";
  // A resumed run keeps the rows of the resumed directory's files up to its checkpoint.
  const std::int64_t kept_until = o.resume.empty() ? -1 : trainer.env_steps();
  prepare_csv(progress, kProgressHeader, previous("progress.csv"), kept_until);
  if (o.log_plasticity)
    prepare_csv(plasticity, kPlasticityHeader, previous("plasticity.csv"), kept_until);
  if (!o.resume.empty() && !o.quiet)
    std::printf("resumed %s at step %lld\n", previous(kCheckpointFile).c_str(),
                static_cast<long long>(trainer.env_steps()));
  const bool tty = !o.quiet && ::isatty(STDOUT_FILENO);

  std::ofstream csv(progress, std::ios::app);
  if (!csv) throw std::runtime_error("cannot open " + progress.string());
  std::ofstream plasticity_csv;
  if (o.log_plasticity) {
    plasticity_csv.open(plasticity, std::ios::app);
    if (!plasticity_csv) throw std::runtime_error("cannot open " + plasticity.string());
  }
  simba::CriticPlasticityOptions probe_options;
  probe_options.batch_size = p.sac.batch_size;
  double last_eval = trainer.has_report() ? trainer.last_report().eval_return_mean
                                          : std::numeric_limits<double>::quiet_NaN();
  trainer.callbacks().on_report = [&](const simba::TrainingReport& r) {
    csv << r.env_step << ',' << csv_number(r.wall_seconds) << ',' << csv_number(r.eval_return_mean)
        << ',' << csv_number(r.eval_return_std) << ',' << csv_number(r.critic_loss) << ','
        << csv_number(r.actor_loss) << ',' << csv_number(r.alpha) << ',' << csv_number(r.entropy)
        << ',' << csv_number(r.q_mean) << ',' << csv_number(r.updates_per_s) << '\n';
    csv.flush();
    last_eval = r.eval_return_mean;
    if (!csv) throw std::runtime_error("cannot write " + progress.string());
    if (!o.quiet && !tty)
      std::printf(
          "step %lld  eval %.1f +- %.1f  critic_loss %.4g  alpha %.4g  %.0f steps/s  "
          "%.0f updates/s  %.1f s\n",
          static_cast<long long>(r.env_step), r.eval_return_mean, r.eval_return_std, r.critic_loss,
          r.alpha, r.env_steps_per_s, r.updates_per_s, r.wall_seconds);
    // Before the first step the buffer is empty and there is nothing to probe with.
    if (o.log_plasticity && trainer.buffer().size() > 0) {
      // The probe's own engine, a function of (seed, step): reproducible, and no training engine
      // moves.
      const std::uint64_t probe_seed =
          p.sac.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(r.env_step);
      const simba::PlasticityMetrics m =
          simba::critic_plasticity(agent, trainer.buffer(), probe_seed, probe_options);
      plasticity_csv << r.env_step << ',' << csv_number(m.dormant_ratio) << ',' << m.srank << ','
                     << csv_number(m.feature_norm) << '\n';
      plasticity_csv.flush();
      if (!plasticity_csv) throw std::runtime_error("cannot write " + plasticity.string());
      if (!o.quiet && !tty)
        std::printf("step %lld  critic features: dormant %.3f  srank %lld  norm %.4g\n",
                    static_cast<long long>(r.env_step), m.dormant_ratio,
                    static_cast<long long>(m.srank), m.feature_norm);
    }
    std::fflush(stdout);
  };

  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  // The progress line's rate is a moving average over the last few redraws, so that the ETA
  // follows the current speed (warm-up steps are far cheaper than training steps).
  std::int64_t drawn_step = trainer.env_steps();
  double drawn_at = trainer.wall_seconds(), rate = 0;
  while (trainer.env_steps() < p.steps && !g_interrupted) {
    trainer.step();
    if (!tty) continue;
    const double now = trainer.wall_seconds();
    if (now < drawn_at + 0.25 && trainer.env_steps() != p.steps) continue;
    const double recent = static_cast<double>(trainer.env_steps() - drawn_step) / (now - drawn_at);
    rate = rate == 0 ? recent : 0.8 * rate + 0.2 * recent;
    drawn_step = trainer.env_steps();
    drawn_at = now;
    char eval[32] = "-";
    if (!std::isnan(last_eval)) std::snprintf(eval, sizeof eval, "%.1f", last_eval);
    std::printf("\r\033[K%s  step %lld/%lld  %.0f steps/s  last eval %s  ETA %s", p.env.c_str(),
                static_cast<long long>(trainer.env_steps()), static_cast<long long>(p.steps), rate,
                eval,
                format_duration(static_cast<double>(p.steps - trainer.env_steps()) / rate).c_str());
    std::fflush(stdout);
  }
  if (tty) std::printf("\n");
  if (g_interrupted) {
    trainer.save_checkpoint(checkpoint.string());
    std::fprintf(stderr, "interrupted at step %lld; checkpoint saved, continue with --resume %s\n",
                 static_cast<long long>(trainer.env_steps()), out.c_str());
    return 130;
  }
  // The summary reports an evaluation of the final agent.
  if (!(trainer.has_report() && trainer.last_report().env_step == trainer.env_steps()))
    trainer.report();
  trainer.save_checkpoint(checkpoint.string());

  // On LQR-D, also how the final deterministic policy compares with the exact optimum (its own
  // seed stream, after the checkpoint: training state is untouched).
  std::optional<simba::LqrPolicyReport> lqr;
  if (p.env == "lqr64" || p.env == "lqr256") {
    const auto env = p.env == "lqr64" ? simba::envs::LqrDistractor::preset_64()
                                      : simba::envs::LqrDistractor::preset_256();
    lqr = simba::lqr_policy_report(
        env, [&](const Eigen::VectorXd& obs) { return agent.act(obs, true); },
        rc.trainer.eval_episodes, simba::derive_seed(p.sac.seed, 4));
  }

  const simba::TrainingReport& last = trainer.last_report();
  const double wall = trainer.wall_seconds();
  write_file_atomically(out / "summary.json",
                        summary_json(rc, agent, last, trainer.env_steps(), wall, lqr));
  if (!o.quiet)
    std::printf(
        "%s: %lld steps, %lld updates in %.1f s (%.0f steps/s, %.0f updates/s); final "
        "eval %.1f +- %.1f; wrote %s\n",
        p.env.c_str(), static_cast<long long>(trainer.env_steps()),
        static_cast<long long>(agent.updates()), wall,
        static_cast<double>(trainer.env_steps()) / wall,
        static_cast<double>(agent.updates()) / wall, last.eval_return_mean, last.eval_return_std,
        out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  try {
    bool help = false;
    options = parse_options(argc, argv, help);
    if (help) {
      std::fputs(kUsage, stdout);
      return 0;
    }
    (void)make_config(options);  // reports flag combinations the agent would refuse
  } catch (const UsageError& e) {
    std::fprintf(stderr, "simba_sac: %s\nrun 'simba_sac --help' for the options\n", e.what());
    return 2;
  }
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "simba_sac: %s\n", e.what());
    return 1;
  }
}
