// simba_sac: trains SAC (or, with --algo, TD3 or DDPG) with SimBa (or MLP) networks, or SAC with
// SimbaV2 networks (--algo simbav2), on one of the toy tasks.
//
//   simba_sac --env pendulum --out runs/pendulum_seed0
//   simba_sac --env pendulum --algo td3                        (TD3 on the same preset)
//   simba_sac --env pendulum --algo simbav2                    (SimbaV2 on the same preset)
//   simba_sac --env pendulum --algo ppo                        (PPO on its own preset)
//   simba_sac --env dmc:cheetah-run                            (a DMC task: needs MuJoCo)
//   simba_sac --resume runs/pendulum_seed0 --steps 40000      (continue the same run)
//   simba_sac --config run.toml                                (flags from a file)
//
// Writes OUT/progress.csv (one row per evaluation), OUT/summary.json and OUT/checkpoint.simba (the
// whole training state); with --log-plasticity also OUT/plasticity.csv. Every file is replaced
// atomically (simba::write_file_atomically), so a crash leaves either its previous or its new
// content. A directory that already holds a run is only written by --resume or --overwrite.
// Usage errors (malformed or out-of-range flags, a run in the way, --steps below the resumed
// checkpoint) exit with status 2, training errors with 1. Flags are parsed by CLI11, summary.json
// is written by nlohmann/json; the library itself needs neither.
#include <sched.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <new>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "presets.hpp"
#include "run_directory.hpp"
#include "simba/core/atomic_file.hpp"
#include "simba/core/gemm_bf16.hpp"
#include "simba/core/loadable_image.hpp"
#include "simba/io/named_tensors.hpp"
#include "simba/io/safetensors.hpp"
#include "simba/rl/agent_checkpoint.hpp"
#include "simba/rl/critic_plasticity.hpp"
#include "simba/rl/env_registry.hpp"
#include "simba/rl/envs/lqr_policy_report.hpp"
#include "simba/rl/onnx_export.hpp"
#include "simba/rl/ppo.hpp"
#include "simba/rl/ppo_checkpoint.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/simbav2_checkpoint.hpp"
#include "simba/rl/simbav2_sac.hpp"
#include "simba/rl/simbav2_sac_config.hpp"
#include "simba/rl/td3.hpp"
#include "simba/rl/td3_checkpoint.hpp"
#include "simba/rl/td3_config.hpp"
#include "simba/rl/trainer.hpp"
#include "simba/rl/vector_env.hpp"

namespace {

namespace fs = std::filesystem;

constexpr const char* kCheckpointFile = "checkpoint.simba";
constexpr const char* kProgressFile = "progress.csv";
constexpr const char* kSummaryFile = "summary.json";
constexpr const char* kPlasticityFile = "plasticity.csv";
constexpr const char* kProgressHeader =
    "env_step,wall_s,eval_return_mean,eval_return_std,critic_loss,actor_loss,alpha,entropy,q_mean,"
    "updates_per_s";
constexpr const char* kPlasticityHeader = "env_step,dormant_ratio,srank,feature_norm";

// Upper bounds of the flags, checked before any arithmetic uses them (and listed by --help).
// A flag that sets one configuration field takes its range from the field's description
// (field_bound below: --gamma, --replay-ratio, --critics, and the lower ends of the others), so
// the flag and validate() cannot disagree; the caps here are the CLI's own, tighter than the
// fields' (static_asserts below), for memory and run time.
// Step counts: 10^12 steps is beyond any run (years at 10^4 steps/s). The replay ratio's bound,
// SacConfig::kMaxReplayRatio = 1024, keeps the trainer's accumulator below 1025, where taking 1
// off per update is exact (at 1e17 it never changed: an endless loop), and the update count below
// 10^12 * 1024 < 2^53.
constexpr std::int64_t kMaxSteps = 1'000'000'000'000;
// Network widths up to 16 times the paper's largest (512) and depths far past its 4 blocks. A
// SimBa block of width h has 8h^2 + 7h parameters and a network at most 2^31 - 1 (ParameterStore):
// at 16384 one block is past that (8 * 2^28 = 2^31), so such a width was accepted here and refused
// by every run; at 8192 one block has 2^29. More blocks of a large width can still pass the limit,
// which the network's construction reports (status 1) naming the layer.
constexpr std::int64_t kMaxHidden = 8192;
constexpr std::int64_t kMaxBlocks = 64;
constexpr std::int64_t kMaxBatch = std::int64_t{1} << 16;
constexpr std::int64_t kMaxBuffer = std::int64_t{1} << 28;  // transitions
constexpr std::int64_t kMaxEvalEpisodes = 10'000;
constexpr std::int64_t kMaxThreads = 1024;
constexpr double kMaxLearningRate = 1;
static_assert(kMaxBatch <= simba::SacConfig::kMaxBatchSize &&
                  kMaxBuffer <= simba::SacConfig::kMaxBufferCapacity,
              "a flag may not admit a batch or buffer validate() refuses");

// The bound of the field `key` of Config in its description (simba::describe_config). lo is the
// lower end of kClosed, kAtLeast and kFiniteNonneg (0) bounds, lo and hi the values of kEither.
template <class Config = simba::SacConfig>
simba::FieldBound field_bound(const char* key) {
  return simba::field_info<Config>(key).value().bound;
}
// The lower end of an integer field's bound.
template <class Config = simba::SacConfig>
std::int64_t field_min(const char* key) {
  return static_cast<std::int64_t>(field_bound<Config>(key).lo);
}

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Every flag; unset optionals keep the preset's value.
struct Options {
  std::string env = "pendulum";
  std::string algo = "sac";
  bool paper_sizes = false;
  std::optional<std::int64_t> steps, seed, warmup, warmup_repeat, eval_every, eval_episodes,
      checkpoint_every, batch, critics, actor_hidden, critic_hidden, actor_blocks, critic_blocks,
      buffer_size, lr_decay_updates;
  std::optional<std::string> actor_arch, critic_arch;
  std::optional<double> replay_ratio, lr, actor_lr, critic_lr, gamma;
  std::int64_t threads = 1;
  std::string out, resume;
  std::string export_onnx, export_safetensors;  // files written after the final checkpoint
  bool overwrite = false;
  bool quiet = false;
  bool log_plasticity = false;
  bool bf16 = false;
};

// --- Flags --------------------------------------------------------------------------------------

// 10^k and 2^k (and 2^63-1) by name, so that the ranges in --help and in messages are readable.
std::string bound_text(std::int64_t v) {
  if (v == std::numeric_limits<std::int64_t>::max()) return "2^63-1";
  if (v >= 1'000'000) {
    int k = 0;
    std::int64_t p = 1;
    while (p <= v / 10) p *= 10, ++k;
    if (p == v) return "10^" + std::to_string(k);
    if ((v & (v - 1)) == 0) {
      k = 0;
      while ((std::int64_t{1} << k) != v) ++k;
      return "2^" + std::to_string(k);
    }
  }
  return std::to_string(v);
}

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// The check of an integer flag in its own type: strtoll's base-10 syntax with nothing after it,
// within int64 and within [min, max]. A transform (CLI11's check() would hand it a copy), it
// rewrites the text in canonical decimal form, because CLI11's own conversion, which runs after the
// checks, uses strtoll with base 0: it would read "010" as octal 8 and saturate an out-of-range
// 2^64 to INT64_MAX instead of refusing it.
CLI::Validator integer_in(std::int64_t min, std::int64_t max) {
  const std::string range = "[" + bound_text(min) + ", " + bound_text(max) + "]";
  return CLI::Validator(
      [min, max, range](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        // strtoll skips leading white space; the whole text must be the number.
        const bool blank = text.empty() || std::isspace(static_cast<unsigned char>(text[0]));
        const long long v = blank ? 0 : std::strtoll(text.c_str(), &end, 10);
        if (blank || end != text.c_str() + text.size())
          return "expects an integer in " + range + ", got '" + text + "'";
        if (errno == ERANGE || v < min || v > max) return "must be in " + range + ", got " + text;
        text = std::to_string(v);
        return {};
      },
      "", "integer in " + range);
}

// The same for a real-valued flag: strtod's syntax, finite, within [min, max]. The text is
// rewritten as a hexadecimal float, which CLI11's conversion (strtold, then a cast) reads back
// exactly; a decimal text could round twice.
CLI::Validator number_in(double min, double max) {
  const std::string range = "[" + number_text(min) + ", " + number_text(max) + "]";
  return CLI::Validator(
      [min, max, range](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const bool blank = text.empty() || std::isspace(static_cast<unsigned char>(text[0]));
        const double v = blank ? 0 : std::strtod(text.c_str(), &end);
        if (blank || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
          return "expects a finite number in " + range + ", got '" + text + "'";
        if (v < min || v > max) return "must be in " + range + ", got " + text;
        char exact[40];
        std::snprintf(exact, sizeof exact, "%a", v);
        text = exact;
        return {};
      },
      "", "number in " + range);
}

std::string env_list(const char* separator) {
  std::string names;
  for (const auto& n : simba_examples::task_names()) names += (names.empty() ? "" : separator) + n;
  if (!simba_examples::have_dmc()) names += std::string(separator) + "dmc:<task> (needs MuJoCo)";
  return names;
}

CLI::Validator env_name() {
  return CLI::Validator(
      [](std::string& name) -> std::string { return simba_examples::task_name_problem(name); }, "",
      "environment name");
}

// The value of an on/off flag: a bare flag is "true"; a --config file or --flag=VALUE may say
// true or false, nothing else (CLI11 alone would also read 1, -5, "yes", "off", ...).
CLI::Validator true_or_false() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (text == "true" || text == "false") return {};
        return "takes no value or true | false, got '" + text + "'";
      },
      "", "true or false");
}

// A directory flag's value: not empty, and not a flag (CLI11 takes the next argument as the value
// whatever it is, so "--out --quiet" would write into a directory named --quiet).
CLI::Validator directory() {
  return CLI::Validator(
      [](std::string& dir) -> std::string {
        if (dir.empty()) return "needs a directory";
        if (dir[0] == '-')
          return "needs a directory, got '" + dir + "' (write ./" + dir +
                 " for a directory of that name)";
        return {};
      },
      "", "directory");
}

// A file flag's value: not empty, and not a flag (as directory()).
CLI::Validator file_path() {
  return CLI::Validator(
      [](std::string& file) -> std::string {
        if (file.empty()) return "needs a file";
        if (file[0] == '-')
          return "needs a file, got '" + file + "' (write ./" + file + " for a file of that name)";
        return {};
      },
      "", "file");
}

// An integer flag stored in `target`, its range appended to the help text.
template <typename Target>
CLI::Option* add_integer(CLI::App& app, const std::string& name, Target& target, std::int64_t min,
                         std::int64_t max, const std::string& help) {
  return app.add_option(name, target, help + " [" + bound_text(min) + ", " + bound_text(max) + "]")
      ->type_name("N")
      ->transform(integer_in(min, max));
}

CLI::Option* add_number(CLI::App& app, const std::string& name, std::optional<double>& target,
                        double min, double max, const std::string& help) {
  return app
      .add_option(name, target, help + " [" + number_text(min) + ", " + number_text(max) + "]")
      ->type_name("X")
      ->transform(number_in(min, max));
}

const char* kDescription =
    R"(Trains Soft Actor-Critic with SimBa networks on a toy task or, in a build with MuJoCo, a
DeepMind Control task (--env dmc:cheetah-run; docs/dmc.md). Every --env has a preset (network
sizes, steps, warm-up, replay ratio, discount from the horizon heuristic, critics); flags override
it. A dmc: task repeats each action twice: a step is one agent decision, two dm_control steps.
Ranges are in brackets; a flag outside its range, a malformed value or an unknown flag exits
with status 2 before anything is written. --algo td3 or ddpg trains TD3 or DDPG instead, on the
same preset (networks, steps, warm-up, replay ratio, discount, learning rates) with the
algorithm's own settings (TD3: 2 critics, target smoothing 0.2 clipped at 0.5, policy delay 2;
DDPG: 1 critic, no smoothing, no delay; both: exploration noise 0.1); --critics is SAC's only.
--algo simbav2 trains SAC with SimbaV2 networks (hyperspherical, distributional critic, reward
scaling) on the preset's steps, warm-up, replay ratio, discount, batch, buffer and widths (with
--paper-sizes the reference's: actor h=128 1 block, critic h=512 2 blocks) and the reference's
own settings otherwise (Adam 1e-4 decaying linearly to 5e-5 over steps x replay ratio updates,
2 critics exactly where the task can terminate unless --critics); the --*-arch, --*lr and
--log-plasticity flags do not apply to it. A simbav2 run extended with --resume keeps its first
schedule only with the first run's --lr-decay-updates (the resume reports a different one).
--algo ppo trains PPO (clipped surrogate, GAE, 4 environments in lockstep) on its own preset
(presets.hpp, ppo_preset): --steps, --seed, --gamma, --*lr, --*-arch, --*-hidden, --*-blocks,
--eval-every, --eval-episodes, --threads, --out and --overwrite apply; the replay, warm-up,
critic-count, plasticity, checkpoint-interval and resume flags are refused. It writes the final
agent to OUT/checkpoint.simba (simba::load_agent reads it) and progress.csv rows of
env_step,wall_s,eval_return_mean,eval_return_std,policy_loss,value_loss,entropy,approx_kl,
clip_fraction,updates_per_s.)";

const char* kFooter =
    R"(Outputs: OUT/progress.csv (one row per evaluation), OUT/summary.json, OUT/checkpoint.simba,
with --log-plasticity OUT/plasticity.csv; --export-onnx and --export-safetensors FILEs after the final
checkpoint (not when interrupted). A directory that already holds a run (a checkpoint or
progress.csv) is refused unless the run continues it (--resume DIR) or replaces it (--overwrite).
A --config file holds one flag per line, as NAME = VALUE with the flag's name without dashes
(steps = 40000, actor-arch = "mlp", quiet = true); flags on the command line take precedence.
Exit status: 0 done, 1 training or file error, 2 usage error, 130 interrupted (checkpoint saved).)";

void add_flags(CLI::App& app, Options& o) {
  app.description(kDescription);
  app.footer(kFooter);
  app.get_formatter()->column_width(26);
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app.get_help_ptr()->disable_flag_override();  // --help=yes is a mistake, not a request
  app.set_config("--config", "", "read flags from FILE (see below)")->type_name("FILE");
  app.allow_config_extras(CLI::config_extras_mode::error);

  app.add_option("--env", o.env, "task: " + env_list(" | ") + " (default pendulum)")
      ->type_name("NAME")
      ->check(env_name());
  add_integer(app, "--steps", o.steps, 1, kMaxSteps,
              "total environment steps (a total: with --resume, where to stop)");
  const std::vector<std::string> algos = {"sac", "td3", "ddpg", "simbav2", "ppo"};
  app.add_option("--algo", o.algo, "algorithm: sac | td3 | ddpg | simbav2 | ppo (default sac)")
      ->type_name("NAME")
      ->check(CLI::IsMember(algos));
  add_integer(app, "--seed", o.seed, 0, std::numeric_limits<std::int64_t>::max(),
              "seed of every random engine (default 0)");
  app.add_flag("--paper-sizes", o.paper_sizes,
               "the paper's networks (actor SimBa h=128 1 block, critic SimBa h=512\n2 blocks) "
               "and learning rate 1e-4")
      ->check(true_or_false());
  const std::vector<std::string> archs = {"simba", "mlp"};
  app.add_option("--actor-arch", o.actor_arch, "actor architecture: simba | mlp")
      ->type_name("A")
      ->check(CLI::IsMember(archs));
  app.add_option("--critic-arch", o.critic_arch, "critic architecture: simba | mlp")
      ->type_name("A")
      ->check(CLI::IsMember(archs));
  add_integer(app, "--actor-hidden", o.actor_hidden, field_min<simba::NetworkConfig>("hidden"),
              kMaxHidden, "actor width");
  add_integer(app, "--critic-hidden", o.critic_hidden, field_min<simba::NetworkConfig>("hidden"),
              kMaxHidden, "critic width");
  add_integer(app, "--actor-blocks", o.actor_blocks, field_min<simba::NetworkConfig>("depth"),
              kMaxBlocks, "actor residual blocks (MLP: hidden layers)");
  add_integer(app, "--critic-blocks", o.critic_blocks, field_min<simba::NetworkConfig>("depth"),
              kMaxBlocks, "critic residual blocks (MLP: hidden layers)");
  add_integer(app, "--critics", o.critics, field_min("num_critics"),
              static_cast<std::int64_t>(field_bound("num_critics").hi),
              "number of SAC critics (2 = clipped double Q; not with --algo\ntd3 or ddpg)");
  add_number(app, "--lr", o.lr, field_bound("actor_lr").lo, kMaxLearningRate,
             "learning rate of actor, critic and temperature");
  add_number(app, "--actor-lr", o.actor_lr, field_bound("actor_lr").lo, kMaxLearningRate,
             "the actor's, overrides --lr");
  add_number(app, "--critic-lr", o.critic_lr, field_bound("critic_lr").lo, kMaxLearningRate,
             "the critic's, overrides --lr");
  add_number(app, "--gamma", o.gamma, field_bound("gamma").lo, field_bound("gamma").hi,
             "discount (default: the horizon heuristic)");
  add_number(app, "--replay-ratio", o.replay_ratio, field_bound("replay_ratio").lo,
             field_bound("replay_ratio").hi, "updates per environment step (fractions accumulate)");
  add_integer(app, "--batch", o.batch, field_min("batch_size"), kMaxBatch, "batch size");
  add_integer(app, "--warmup", o.warmup, field_min("warmup_steps"), kMaxSteps,
              "uniform random steps before the first update");
  add_integer(app, "--warmup-repeat", o.warmup_repeat, field_min("warmup_action_repeat"), kMaxSteps,
              "hold each uniform warm-up action for N steps (default 1;\nthe mountaincar preset "
              "uses 20)");
  add_integer(app, "--lr-decay-updates", o.lr_decay_updates,
              field_min<simba::SimbaV2SacConfig>("lr_decay_updates"), kMaxSteps,
              "simbav2: length of the learning-rate schedule in updates\n(default steps x replay "
              "ratio; fix it to extend a run with --resume)");
  add_integer(app, "--buffer-size", o.buffer_size, field_min("buffer_capacity"), kMaxBuffer,
              "replay capacity, transitions");
  add_integer(app, "--eval-every", o.eval_every, 0, kMaxSteps,
              "evaluate every N steps (0: only at the end)");
  add_integer(app, "--eval-episodes", o.eval_episodes, 1, kMaxEvalEpisodes,
              "deterministic episodes per evaluation");
  add_integer(app, "--checkpoint-every", o.checkpoint_every, 0, kMaxSteps,
              "also checkpoint every N steps (always at the end and on\nCtrl-C)");
  add_integer(app, "--threads", o.threads, 1, kMaxThreads, "Eigen threads (default 1)");
  app.add_option("--out", o.out,
                 "output directory (default runs/<env>_seed<seed>; with --resume,\nthe resumed "
                 "directory)")
      ->type_name("DIR")
      ->check(directory());
  app.add_option("--resume", o.resume,
                 "continue the run saved in DIR/checkpoint.simba; network flags\nmust be the "
                 "first run's (others are refused), other training settings\nmay differ "
                 "(each difference is reported)")
      ->type_name("DIR")
      ->check(directory());
  app.add_flag("--overwrite", o.overwrite,
               "replace the run already in the output directory (its checkpoint,\nprogress.csv, "
               "summary.json and plasticity.csv are deleted first)")
      ->check(true_or_false());
  app.add_flag("--log-plasticity", o.log_plasticity,
               "at every evaluation, also write the critic's plasticity metrics\n(dormant ratio at "
               "tau 0.1, srank at delta 0.01, mean feature norm of\nits final features on a batch "
               "drawn from the replay buffer) to\nOUT/plasticity.csv; training is unchanged by it")
      ->check(true_or_false());
  app.add_flag("--quiet", o.quiet, "no progress output")->check(true_or_false());
  app.add_option("--export-onnx", o.export_onnx,
                 "at the end, also write the policy's deterministic action as an ONNX\nmodel "
                 "(docs/weights.md#onnx; sac, td3, ddpg); --resume DIR --steps N at\nthe run's own "
                 "N exports a finished run without training it")
      ->type_name("FILE")
      ->check(file_path());
  app.add_option("--export-safetensors", o.export_safetensors,
                 "at the end, also write the actor's and critics' tensors and RSNorm's\n"
                 "statistics as safetensors (docs/weights.md; every --algo)")
      ->type_name("FILE")
      ->check(file_path());
  app.add_flag("--bf16", o.bf16,
               "float products with bfloat16 inputs (oneDNN builds, -DSIMBA_USE_ONEDNN=ON, on a\n"
               "CPU with AVX512_BF16 or AMX; elsewhere it says so at start-up and runs in float)")
      ->check(true_or_false());
}

// --- Configuration ------------------------------------------------------------------------------

// The run's full configuration: the preset with the flags applied (and for td3/ddpg, the agent's
// configuration made from it).
struct RunConfig {
  std::string algo = "sac";
  simba_examples::EnvPreset preset;
  simba::Td3Config td3;
  simba::SimbaV2SacConfig v2;
  simba::PpoConfig ppo;
  simba::TrainerConfig trainer;
  int threads = 1;
};

// TD3's (or DDPG's) configuration on a SAC preset: its networks, learning rates, optimiser, Polyak
// rate, discount, batch, buffer, warm-up, replay ratio and seed; the rest is the algorithm's.
simba::Td3Config td3_from_preset(const simba::SacConfig& s, const std::string& algo) {
  simba::Td3Config c = algo == "ddpg" ? simba::ddpg_config() : simba::Td3Config{};
  c.actor = s.actor;
  c.critic = s.critic;
  c.actor_lr = s.actor_lr;
  c.critic_lr = s.critic_lr;
  c.actor_weight_decay = s.actor_weight_decay;
  c.critic_weight_decay = s.critic_weight_decay;
  c.adam_beta1 = s.adam_beta1;
  c.adam_beta2 = s.adam_beta2;
  c.adam_eps = s.adam_eps;
  c.tau = s.tau;
  c.gamma = s.gamma;
  c.batch_size = s.batch_size;
  c.buffer_capacity = s.buffer_capacity;
  c.warmup_steps = s.warmup_steps;
  c.warmup_action_repeat = s.warmup_action_repeat;
  c.replay_ratio = s.replay_ratio;
  c.seed = s.seed;
  return c;
}

// SAC with SimbaV2 networks on a SAC preset: its steps (the learning-rate schedule's length is
// steps x replay ratio updates, warm-up included, as the reference counts), discount, batch,
// buffer, warm-up, replay ratio, seed and network widths and depths (the reference's with
// paper_sizes); num_critics only if --critics gave it (else the task decides, as the reference).
simba::SimbaV2SacConfig simbav2_from_preset(const simba_examples::EnvPreset& p, bool paper_sizes,
                                            std::optional<int> critics) {
  const simba::SacConfig& s = p.sac;
  simba::SimbaV2SacConfig c;
  if (!paper_sizes) {
    c.actor.hidden = s.actor.hidden;
    c.actor.depth = s.actor.depth;
    c.critic.hidden = s.critic.hidden;
    c.critic.depth = s.critic.depth;
  }
  c.num_critics = critics;
  c.gamma = s.gamma;
  c.batch_size = s.batch_size;
  c.buffer_capacity = s.buffer_capacity;
  c.warmup_steps = s.warmup_steps;
  c.warmup_action_repeat = s.warmup_action_repeat;
  c.replay_ratio = s.replay_ratio;
  c.seed = s.seed;
  const double updates = std::ceil(static_cast<double>(p.steps) * s.replay_ratio);
  c.lr_decay_updates = std::max<std::int64_t>(1, static_cast<std::int64_t>(updates));
  return c;
}

// Every value is within its flag's range (the checks above), so the narrowing casts are exact.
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
  rc.algo = o.algo;
  if (o.algo == "simbav2") {
    const auto refuse = [](const char* flag, const char* why) {
      throw UsageError(std::string(flag) + " does not apply to --algo simbav2 (" + why + ")");
    };
    if (o.actor_arch) refuse("--actor-arch", "its networks are SimbaV2's");
    if (o.critic_arch) refuse("--critic-arch", "its networks are SimbaV2's");
    if (o.lr || o.actor_lr || o.critic_lr)
      refuse(o.lr         ? "--lr"
             : o.actor_lr ? "--actor-lr"
                          : "--critic-lr",
             "it uses the reference's schedule, 1e-4 decaying linearly to 5e-5");
    if (o.log_plasticity) refuse("--log-plasticity", "the probe reads SimBa critics");
    // The preset's widths and depths with the flags applied (unless --paper-sizes gave the
    // reference's, which the flags still override).
    rc.v2 = simbav2_from_preset(
        p, o.paper_sizes,
        o.critics ? std::optional<int>(static_cast<int>(*o.critics)) : std::nullopt);
    if (o.actor_hidden) rc.v2.actor.hidden = *o.actor_hidden;
    if (o.critic_hidden) rc.v2.critic.hidden = *o.critic_hidden;
    if (o.actor_blocks) rc.v2.actor.depth = *o.actor_blocks;
    if (o.critic_blocks) rc.v2.critic.depth = *o.critic_blocks;
    if (o.lr_decay_updates) rc.v2.lr_decay_updates = *o.lr_decay_updates;
    try {
      simba::validate(rc.v2);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  } else if (o.lr_decay_updates) {
    throw UsageError("--lr-decay-updates is --algo simbav2's (" + o.algo +
                     " keeps its learning rates constant)");
  }
  if (o.algo == "ppo") {
    const auto refuse = [](const char* flag, const char* why) {
      throw UsageError(std::string(flag) + " does not apply to --algo ppo (" + why + ")");
    };
    if (o.critics) refuse("--critics", "it has one value network");
    if (o.replay_ratio) refuse("--replay-ratio", "it is on-policy: 10 epochs per rollout");
    if (o.warmup) refuse("--warmup", "it has no warm-up");
    if (o.warmup_repeat) refuse("--warmup-repeat", "it has no warm-up");
    if (o.buffer_size) refuse("--buffer-size", "it has no replay buffer");
    if (o.batch) refuse("--batch", "its minibatch is the preset's 64");
    if (o.paper_sizes) refuse("--paper-sizes", "the paper has no PPO networks");
    if (o.log_plasticity) refuse("--log-plasticity", "the probe reads a replay buffer");
    if (o.checkpoint_every) refuse("--checkpoint-every", "only the final agent is saved");
    // The agent checkpoint holds no environment state (the lockstep environments' states and
    // random engines, the episodes in progress), so a resumed run could not continue the same one.
    if (!o.resume.empty())
      refuse("--resume",
             "the final checkpoint holds the agent only, no environment state: not the lockstep "
             "environments or their episodes in progress, so the run cannot be continued");
    simba_examples::PpoPreset pp = simba_examples::ppo_preset(o.env);
    rc.ppo = pp.ppo;
    p.steps = o.steps ? *o.steps : pp.steps;
    if (o.seed) rc.ppo.seed = static_cast<std::uint64_t>(*o.seed);
    if (o.actor_arch) rc.ppo.actor.arch = *o.actor_arch;
    if (o.critic_arch) rc.ppo.critic.arch = *o.critic_arch;
    if (o.actor_hidden) rc.ppo.actor.hidden = *o.actor_hidden;
    if (o.critic_hidden) rc.ppo.critic.hidden = *o.critic_hidden;
    if (o.actor_blocks) rc.ppo.actor.depth = *o.actor_blocks;
    if (o.critic_blocks) rc.ppo.critic.depth = *o.critic_blocks;
    if (o.lr) rc.ppo.actor_lr = rc.ppo.critic_lr = *o.lr;
    if (o.actor_lr) rc.ppo.actor_lr = *o.actor_lr;
    if (o.critic_lr) rc.ppo.critic_lr = *o.critic_lr;
    if (o.gamma) rc.ppo.gamma = *o.gamma;
    if (!o.eval_every) p.eval_every = 10'000;
    // The preset anneals the learning rates to 0 over the run's steps.
    if (rc.ppo.lr_anneal_steps > 0) rc.ppo.lr_anneal_steps = p.steps;
    try {
      simba::validate(rc.ppo);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  } else if (o.algo != "sac" && o.algo != "simbav2") {
    if (o.critics)
      throw UsageError("--critics is SAC's: --algo " + o.algo + " uses " +
                       (o.algo == "td3" ? "2 critics (clipped double Q)" : "1 critic"));
    rc.td3 = td3_from_preset(c, o.algo);
    try {
      simba::validate(rc.td3);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  }
  rc.trainer.eval_every = p.eval_every;
  rc.trainer.eval_episodes = p.eval_episodes;
  rc.trainer.eval_at_start = true;
  rc.trainer.checkpoint_every = o.checkpoint_every.value_or(0);
  rc.threads = static_cast<int>(o.threads);
  return rc;
}

// --- Outputs ------------------------------------------------------------------------------------

std::string csv_number(double v) {
  if (std::isnan(v)) return "nan";
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

// For the progress line: "-" where there is no value yet (a loss before the first update).
std::string short_number(double v) {
  if (std::isnan(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

nlohmann::ordered_json json_number(double v) {
  if (!std::isfinite(v)) return nullptr;
  return v;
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

// A per-evaluation CSV file (progress.csv, plasticity.csv), kept in memory and replaced atomically
// after every row: the file on disk always ends with a complete row, and no write goes through
// whatever sits at a temporary's name. It costs a rewrite of the whole file per evaluation (a few
// kilobytes for the presets' 10 to 25 evaluations).
class CsvLog {
 public:
  // Keeps the rows of `previous` (the resumed run's file; none if it is empty) whose step `keep`
  // accepts (keep_resumed_row), since a resumed run repeats the steps after its checkpoint and
  // later rows would appear twice.
  CsvLog(fs::path path, const char* header, const fs::path& previous,
         const std::function<bool(std::int64_t)>& keep)
      : path_(std::move(path)), text_(std::string(header) + "\n") {
    std::ifstream in(previous);
    std::string line;
    bool first = true;
    while (std::getline(in, line)) {
      if (first) {  // the previous file's header
        first = false;
        continue;
      }
      if (line.empty()) continue;
      if (keep(std::strtoll(line.c_str(), nullptr, 10))) text_ += line + "\n";
    }
    write();
  }

  void add(const std::string& row) {
    text_ += row;
    text_ += '\n';
    write();
  }

 private:
  void write() const { simba::write_file_atomically(path_.string(), text_); }

  fs::path path_;
  std::string text_;
};

// The checkpoint, through the same atomic writer as the other files (CheckpointWriter::save
// writes through whatever sits at PATH.tmp). Trainer::save_checkpoint(ostream) checks the image
// with the loader first: a state it would refuse throws simba::UnsavableStateError and nothing is
// written. The scopes keep at most two copies of the image.
template <typename Trainer>
void save_checkpoint(const Trainer& trainer, const fs::path& path) {
  std::string image;
  {
    std::ostringstream stream;
    trainer.save_checkpoint(stream);
    image = stream.str();
  }
  simba::write_file_atomically(path.string(), image);
}

// A configuration field's value as JSON, typed by the field (simba::describe_config): text,
// bool, integer or real; an unset optional is null (the agents' configurations are resolved, so
// none is).
template <class T>
nlohmann::ordered_json field_json(const T& value) {
  if constexpr (std::is_floating_point_v<T>)
    return json_number(value);
  else
    return value;
}
template <class T>
nlohmann::ordered_json field_json(const std::optional<T>& value) {
  return value ? field_json(*value) : nlohmann::ordered_json(nullptr);
}

// summary.json's block of the agent's configuration: every field of its description, under its
// checkpoint key, in declaration order.
template <class Config>
nlohmann::ordered_json config_json(const Config& c) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  simba::describe_config(
      c, [&](const simba::FieldInfo& f, const auto& value) { j[f.key()] = field_json(value); });
  return j;
}

std::vector<std::pair<std::string, std::string>> config_fields(const simba::SacConfig& c) {
  return simba::sac_config_fields(c);
}
std::vector<std::pair<std::string, std::string>> config_fields(const simba::Td3Config& c) {
  return simba::td3_config_fields(c);
}
std::vector<std::pair<std::string, std::string>> config_fields(const simba::SimbaV2SacConfig& c) {
  return simba::simbav2_sac_config_fields(c);
}

// What the run's float matrix products were, for summary.json: results differ with it, so a
// summary must say which produced it ("bfloat16" only when --bf16 was in effect).
const char* float_products() {
  if (simba::gemm::bf16_enabled()) return "bfloat16 (oneDNN)";
#if defined(SIMBA_USE_ONEDNN)
  return "float32 (oneDNN)";
#elif defined(EIGEN_USE_BLAS)
  return "float32 (BLAS)";
#else
  return "float32 (Eigen)";
#endif
}

template <typename Agent>
std::string summary_json(const RunConfig& rc, const Agent& agent, const simba::TrainingReport& last,
                         std::int64_t env_steps, double wall_seconds,
                         const std::optional<simba::LqrPolicyReport>& lqr) {
  const simba_examples::EnvPreset& p = rc.preset;
  const double updates = static_cast<double>(agent.updates());
  const double normalized =
      (last.eval_return_mean - p.zero_action_return) / (p.reference_return - p.zero_action_return);
  char checksum[16];
  std::snprintf(checksum, sizeof checksum, "%08x", simba::parameter_checksum(agent));
  nlohmann::ordered_json j;
  j["env"] = p.env;
  j["algo"] = rc.algo;
  j["final_eval_return_mean"] = json_number(last.eval_return_mean);
  j["final_eval_return_std"] = json_number(last.eval_return_std);
  j["normalized_score"] = json_number(normalized);
  j["zero_action_return"] = json_number(p.zero_action_return);
  j["reference_return"] = json_number(p.reference_return);
  j["env_steps"] = env_steps;
  j["updates"] = agent.updates();
  j["wall_seconds"] = json_number(wall_seconds);
  j["env_steps_per_s"] =
      json_number(wall_seconds > 0 ? static_cast<double>(env_steps) / wall_seconds : 0);
  j["updates_per_s"] = json_number(wall_seconds > 0 ? updates / wall_seconds : 0);
  j["parameter_checksum"] = checksum;
  j["float_products"] = float_products();
  // Per network (each critic has this many; targets are copies).
  j["actor_parameters"] = agent.actor().params().size();
  j["critic_parameters"] = agent.critic(0).params().size();
  if (lqr) {
    nlohmann::ordered_json& l = j["lqr_policy"];
    l["episodes"] = lqr->episodes;
    l["mean_return"] = json_number(lqr->mean_return);
    l["policy_normalized_score"] = json_number(lqr->normalized_score);
    l["mean_action_cost"] = json_number(lqr->mean_action_cost);
    l["mean_squared_action_gap"] = json_number(lqr->mean_squared_action_gap);
    l["distractor_sensitivity"] = json_number(lqr->distractor_sensitivity);
  }
  nlohmann::ordered_json& config = j["config"];
  config["env"] = p.env;
  config["steps"] = p.steps;
  config["eval_every"] = rc.trainer.eval_every;
  config["eval_episodes"] = rc.trainer.eval_episodes;
  config["checkpoint_every"] = rc.trainer.checkpoint_every;
  config["threads"] = rc.threads;
  // The agent's configuration under its algorithm's name ("sac", "simbav2"; "td3" for td3 and
  // ddpg).
  config[rc.algo == "sac" || rc.algo == "simbav2" ? rc.algo : "td3"] = config_json(agent.config());
  return j.dump(2) + "\n";
}

// --- The run ------------------------------------------------------------------------------------

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_interrupt(int) { g_interrupted = 1; }

bool exists_or_link(const fs::path& path) {
  std::error_code ec;
  return fs::symlink_status(path, ec).type() != fs::file_type::not_found;
}

bool same_directory(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  return a == b || fs::equivalent(a, b, ec);
}

template <typename Agent>
int run(const Options& o, const RunConfig& rc, Agent& agent);
int run_ppo(const Options& o, const RunConfig& rc);
int effective_threads(std::int64_t requested);

int run(const Options& o) {
  RunConfig rc = make_config(o);
  rc.threads = effective_threads(o.threads);
  if (o.bf16) {
    std::string why;
    if (simba::gemm::set_bf16(true, &why)) {
      if (!o.quiet) std::printf("simba_sac: --bf16: float products run with bfloat16 inputs\n");
    } else {
      std::fprintf(stderr, "simba_sac: --bf16 unavailable, running in float: %s\n", why.c_str());
    }
  }
  if (rc.algo == "ppo") return run_ppo(o, rc);
  const simba::AnyEnv probe = simba_examples::make_task_env(rc.preset.env);
  if (rc.algo == "sac") {
    simba::Sac<float> agent(probe.observation_dim(), probe.action_dim(), rc.preset.sac);
    return run(o, rc, agent);
  }
  if (rc.algo == "simbav2") {
    simba::SimbaV2Sac<float> agent(probe, rc.v2);  // the task resolves num_critics if unset
    return run(o, rc, agent);
  }
  simba::Td3<float> agent(probe.observation_dim(), probe.action_dim(), rc.td3);
  return run(o, rc, agent);
}

// The --algo whose trainer wrote the checkpoint `reader` holds ("" if none is known). TD3 and DDPG
// share their sections; DDPG is the configuration of simba::ddpg_config() (one critic, policy delay
// 1, no target smoothing), read from the checkpoint's configuration section.
std::string algo_of_checkpoint(const simba::CheckpointReader& reader) {
  if (reader.has_section("sac.config")) return "sac";
  if (reader.has_section("simbav2_sac.config")) return "simbav2";
  if (!reader.has_section("td3.config")) return "";
  try {
    // DDPG is TD3 with ddpg_config()'s critic count, policy delay and target noise.
    const simba::ConfigFields ddpg = simba::td3_config_fields(simba::ddpg_config());
    for (const auto& [key, value] : simba::read_config_fields(reader, "td3.config"))
      if (key == "num_critics" || key == "policy_delay" || key == "target_noise")
        for (const auto& [ddpg_key, ddpg_value] : ddpg)
          if (key == ddpg_key && value != ddpg_value) return "td3";
    return "ddpg";
  } catch (const simba::CheckpointError&) {
    return "td3 or ddpg";
  }
}

// Loads the resumed run's checkpoint. A run of another algorithm is a usage error (status 2)
// naming the --algo it needs; any other refusal (unreadable, damaged, another configuration)
// stays a CheckpointError (status 1).
template <typename Trainer>
void load_resumed(Trainer& trainer, const fs::path& file, const std::string& algo) {
  try {
    trainer.load_checkpoint(file.string());
    // Training settings may differ from the checkpoint's (the networks may not): say which.
    using Traits = simba::TrainerAgentTraits<typename Trainer::Agent>;
    const simba::CheckpointReader reader(file.string());
    std::string changed;
    using Config = std::decay_t<decltype(trainer.agent().config())>;
    for (const simba::ConfigDifference& d :
         simba::config_differences<Config>(reader, std::string(Traits::kPrefix) + "config",
                                           config_fields(trainer.agent().config())))
      changed += (changed.empty() ? "" : ", ") + d.key + " " + d.in_file + " -> " + d.in_agent;
    if (!changed.empty())
      std::fprintf(stderr,
                   "simba_sac: note: resumed with training settings other than the "
                   "checkpoint's: %s\n",
                   changed.c_str());
  } catch (const simba::CheckpointError& e) {
    if (e.kind() != simba::CheckpointError::Kind::kLayout) throw;
    const simba::CheckpointReader reader(file.string());
    const std::string theirs = algo_of_checkpoint(reader);
    if (theirs.empty() || theirs == algo ||
        (theirs == "td3 or ddpg" && algo != "sac" && algo != "simbav2"))
      throw;
    throw UsageError("--resume " + file.parent_path().string() + " is a run of --algo " + theirs +
                     ", not --algo " + algo + "; resume it with --algo " + theirs + " (" +
                     e.what() + ")");
  }
}

// The hardware threads this process may run on (its CPU affinity), at least 1.
int available_cores() {
#if defined(__linux__)
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
#endif
  return std::max(1u, std::thread::hardware_concurrency());
}

// --threads capped at the cores this process may use: Eigen's OpenMP threads spin while they wait,
// so more threads than cores fight over them (measured on 2 cores: 2 threads on loaded cores 10x
// slower, 4 threads 100x).
int effective_threads(std::int64_t requested) {
  const int cores = available_cores();
  if (requested <= cores) return static_cast<int>(requested);
  std::fprintf(stderr,
               "simba_sac: --threads %lld is more than the %d hardware threads this process may "
               "use; using %d (more threads than cores spin against each other)\n",
               static_cast<long long>(requested), cores, cores);
  return cores;
}

// Claims the run directory `out` for this process (run_directory.hpp): a run already claimed by a
// live process is a usage error naming it; a path that cannot be a directory is one too.
void claim_run_directory(std::optional<simba_examples::RunDirectoryClaim>& claim,
                         const fs::path& out) {
  try {
    claim.emplace(out);
  } catch (const simba_examples::RunDirectoryBusy& e) {
    throw UsageError(e.what());
  } catch (const std::runtime_error& e) {
    throw UsageError(std::string("--out ") + e.what());
  }
  // Notes, not progress: printed under --quiet too.
  if (claim->stale_owner())
    std::fprintf(stderr,
                 "simba_sac: note: %s was claimed by a run that ended without releasing it (%s); "
                 "taking it over\n",
                 out.c_str(), claim->stale_owner()->c_str());
  const int removed = simba_examples::remove_stale_temporaries(
      out, {kCheckpointFile, kProgressFile, kSummaryFile, kPlasticityFile});
  if (removed > 0)
    std::fprintf(stderr,
                 "simba_sac: note: removed %d temporary file(s) an interrupted write left in %s\n",
                 removed, out.c_str());
}

// Whether a resumed run keeps the row of step `step` of the resumed directory's files, whose
// checkpoint is at `until`: the rows before it, and the row at it if that was a regular evaluation
// (a multiple of eval_every). A last row off that grid was the final evaluation of a run that
// ended there (preview_report) and is not a row of the longer run.
bool keep_resumed_row(std::int64_t step, std::int64_t until, std::int64_t eval_every) {
  if (step < until) return true;
  return step == until && (step == 0 || (eval_every > 0 && step % eval_every == 0));
}

// The message of a run stopped because its state can no longer be saved or resumed.
std::string unsavable_message(const simba::UnsavableStateError& e, const fs::path& checkpoint,
                              std::int64_t saved_step) {
  return std::string("training stopped: ") + e.what() +
         ". Too large a learning rate (--lr, --actor-lr, --critic-lr) makes losses or optimiser "
         "moments overflow. " +
         (saved_step >= 0 ? checkpoint.string() + " holds the last good state (env step " +
                                std::to_string(saved_step) + ")"
                          : std::string("No checkpoint was written (--checkpoint-every N saves "
                                        "one every N steps)"));
}

// --- Exports (docs/weights.md) ------------------------------------------------------------------

// Refuses, before anything is written, an export the run could not make: ONNX of an actor the
// exporter does not support (SimbaV2's, PPO's Gaussian one), a path that is a directory, whose
// directory does not exist (unless it is the run directory `out`, made by the run), that is one
// of the run's own files, or that both flags give.
void check_exports(const Options& o, const std::string& algo, const fs::path& out) {
  if (!o.export_onnx.empty() && (algo == "simbav2" || algo == "ppo"))
    throw UsageError("--export-onnx does not apply to --algo " + algo + " (the ONNX exporter " +
                     (algo == "ppo" ? "has no Gaussian PPO actor" : "has no SimbaV2 actor yet") +
                     "; --export-safetensors writes its weights)");
  const auto normal = [](const fs::path& p) { return fs::absolute(p).lexically_normal(); };
  for (const auto& [flag, file] :
       {std::pair<const char*, const std::string&>{"--export-onnx", o.export_onnx},
        {"--export-safetensors", o.export_safetensors}}) {
    if (file.empty()) continue;
    const fs::path path(file);
    std::error_code ec;
    if (fs::is_directory(path, ec))
      throw UsageError(std::string(flag) + " " + file + " is a directory; give a file to write");
    const fs::path parent = path.parent_path().empty() ? fs::path(".") : path.parent_path();
    if (!fs::is_directory(parent, ec) && normal(parent) != normal(out))
      throw UsageError(std::string(flag) + " " + file + ": its directory " + parent.string() +
                       " does not exist");
    for (const char* own : {kCheckpointFile, kProgressFile, kSummaryFile, kPlasticityFile})
      if (normal(path) == normal(out / own))
        throw UsageError(std::string(flag) + " " + file + " is the run's own " + own +
                         "; give another file");
  }
  if (!o.export_onnx.empty() && !o.export_safetensors.empty() &&
      normal(o.export_onnx) == normal(o.export_safetensors))
    throw UsageError("--export-onnx and --export-safetensors both give " + o.export_onnx);
}

template <class Agent, class = void>
struct HasTemperature : std::false_type {};
template <class Agent>
struct HasTemperature<Agent, std::void_t<decltype(std::declval<const Agent&>().temperature())>>
    : std::true_type {};
template <class Agent, class = void>
struct HasCriticEnsemble : std::false_type {};
template <class Agent>
struct HasCriticEnsemble<Agent, std::void_t<decltype(std::declval<const Agent&>().num_critics())>>
    : std::true_type {};

// The agent's tensors in one list: the actor's (actor.*), each critic's (critic<i>.*, the
// checkpoint's numbering; PPO's one value network critic.*), the temperature (log_alpha, SAC and
// SimbaV2) and RSNorm's statistics (rsnorm.*). Target networks and optimiser state stay in the
// checkpoint.
template <class Agent>
std::vector<simba::NamedTensor> agent_tensors(const Agent& agent) {
  std::vector<simba::NamedTensor> all = simba::named_tensors(agent.actor().params());
  const auto append = [&all](std::vector<simba::NamedTensor> more) {
    for (simba::NamedTensor& t : more) all.push_back(std::move(t));
  };
  if constexpr (HasCriticEnsemble<Agent>::value) {
    for (int i = 0; i < agent.num_critics(); ++i)
      append(simba::renamed(simba::named_tensors(agent.critic(i).params()),
                            {{"critic.", "critic" + std::to_string(i) + "."}}));
  } else {
    append(simba::named_tensors(agent.critic().params()));
  }
  if constexpr (HasTemperature<Agent>::value) append(simba::named_tensors(agent.temperature()));
  simba::append_named_tensors(all, agent.rsnorm());
  return all;
}

// Writes the exports (each atomically; a file that cannot be written is a WeightsError naming it,
// status 1, with the run itself saved).
template <class Agent>
void write_exports(const Options& o, const Agent& agent) {
  if (!o.export_onnx.empty()) {
    if constexpr (std::is_same_v<Agent, simba::Sac<float>> ||
                  std::is_same_v<Agent, simba::Td3<float>>)
      simba::save_onnx(o.export_onnx, agent);
    else
      throw std::logic_error("--export-onnx: check_exports lets no other agent through");
    if (!o.quiet) std::printf("exported the policy to %s (ONNX)\n", o.export_onnx.c_str());
  }
  if (!o.export_safetensors.empty()) {
    simba::save_safetensors(o.export_safetensors, agent_tensors(agent));
    if (!o.quiet)
      std::printf("exported the weights to %s (safetensors)\n", o.export_safetensors.c_str());
  }
}

// The run with an agent of either algorithm.
template <typename Agent>
int run(const Options& o, const RunConfig& rc, Agent& agent) {
  const simba_examples::EnvPreset& p = rc.preset;
  Eigen::setNbThreads(rc.threads);

  const fs::path out = !o.out.empty() ? fs::path(o.out)
                       : !o.resume.empty()
                           ? fs::path(o.resume)
                           : fs::path("runs") / (p.env + "_seed" + std::to_string(p.sac.seed));
  const fs::path checkpoint = out / kCheckpointFile;
  const fs::path progress = out / kProgressFile;
  const fs::path plasticity = out / kPlasticityFile;
  const fs::path summary = out / kSummaryFile;

  check_exports(o, rc.algo, out);
  const bool continues = !o.resume.empty() && same_directory(out, fs::path(o.resume));
  if (continues && o.overwrite)
    throw UsageError("--overwrite would replace the run that --resume " + o.resume +
                     " continues; give another --out to resume into, or drop --overwrite");
  // One run per directory: the claim is taken before anything is checked or written, and held
  // until this process ends.
  std::optional<simba_examples::RunDirectoryClaim> claim;
  claim_run_directory(claim, out);

  // The trainer saves no checkpoint itself: the loop below does, through the atomic writer.
  simba::TrainerConfig tc = rc.trainer;
  tc.checkpoint_every = 0;
  simba::Trainer<simba::AnyEnv, Agent> trainer(agent, simba_examples::make_task_env(p.env),
                                               simba_examples::make_task_env(p.env), tc);

  // A file of the resumed directory (empty without --resume).
  const auto previous = [&](const char* file) {
    return o.resume.empty() ? fs::path() : fs::path(o.resume) / file;
  };
  // No run is lost by accident: only --resume continues and only --overwrite replaces the run in
  // the output directory. Load and check before writing anything, so that a refused run leaves no
  // trace (the claim removes the directory it created).
  try {
    if (!continues && !o.overwrite && (exists_or_link(checkpoint) || exists_or_link(progress)))
      throw UsageError(out.string() + " already holds a run (" +
                       (exists_or_link(checkpoint) ? kCheckpointFile : kProgressFile) +
                       "); continue it with --resume " + out.string() +
                       ", or replace it with --overwrite");
    if (!o.resume.empty()) {
      load_resumed(trainer, previous(kCheckpointFile), rc.algo);
      if (trainer.env_steps() > p.steps)
        throw UsageError(
            (o.steps ? "--steps " + std::to_string(p.steps)
                     : "the preset's " + std::to_string(p.steps) + " steps (no --steps given)") +
            " is below the step of " + previous(kCheckpointFile).string() + " (" +
            std::to_string(trainer.env_steps()) +
            "); --steps is the total to reach, give at least that");
    }
  } catch (...) {
    claim->abandon();
    throw;
  }
  if (o.overwrite && !continues)
    for (const fs::path& old : {checkpoint, progress, summary, plasticity}) fs::remove(old);
  // A resumed run keeps the rows of the resumed directory's files up to its checkpoint.
  const std::int64_t kept_until = o.resume.empty() ? -1 : trainer.env_steps();
  const auto keep = [&](std::int64_t step) {
    return keep_resumed_row(step, kept_until, rc.trainer.eval_every);
  };
  CsvLog progress_csv(progress, kProgressHeader, previous(kProgressFile), keep);
  std::optional<CsvLog> plasticity_csv;
  if (o.log_plasticity)
    plasticity_csv.emplace(plasticity, kPlasticityHeader, previous(kPlasticityFile), keep);
  if (!o.resume.empty() && !o.quiet)
    std::printf("resumed %s at step %lld\n", previous(kCheckpointFile).c_str(),
                static_cast<long long>(trainer.env_steps()));
  const bool tty = !o.quiet && ::isatty(STDOUT_FILENO);
  // The step of the newest checkpoint in `checkpoint` (-1: none yet).
  std::int64_t saved_step = continues ? trainer.env_steps() : -1;
  const auto save = [&] {
    save_checkpoint(trainer, checkpoint);
    saved_step = trainer.env_steps();
  };

  simba::CriticPlasticityOptions probe_options;
  probe_options.batch_size = p.sac.batch_size;
  double last_eval = trainer.has_report() ? trainer.last_report().eval_return_mean
                                          : std::numeric_limits<double>::quiet_NaN();
  const auto log_report = [&](const simba::TrainingReport& r) {
    std::ostringstream row;
    row << r.env_step << ',' << csv_number(r.wall_seconds) << ',' << csv_number(r.eval_return_mean)
        << ',' << csv_number(r.eval_return_std) << ',' << csv_number(r.critic_loss) << ','
        << csv_number(r.actor_loss) << ',' << csv_number(r.alpha) << ',' << csv_number(r.entropy)
        << ',' << csv_number(r.q_mean) << ',' << csv_number(r.updates_per_s);
    progress_csv.add(row.str());
    last_eval = r.eval_return_mean;
    if (!o.quiet && !tty)
      std::printf(
          "step %lld  eval %.1f +- %.1f  critic_loss %s  alpha %s  %.0f steps/s  "
          "%.0f updates/s  %.1f s\n",
          static_cast<long long>(r.env_step), r.eval_return_mean, r.eval_return_std,
          short_number(r.critic_loss).c_str(), short_number(r.alpha).c_str(), r.env_steps_per_s,
          r.updates_per_s, r.wall_seconds);
    // Before the first step the buffer is empty and there is nothing to probe with.
    if constexpr (!std::is_same_v<Agent, simba::SimbaV2Sac<float>>) {
      if (plasticity_csv && trainer.buffer().size() > 0) {
        // The probe's own engine, a function of (seed, step): reproducible, and no training engine
        // moves.
        const std::uint64_t probe_seed =
            p.sac.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(r.env_step);
        const simba::PlasticityMetrics m =
            simba::critic_plasticity(agent, trainer.buffer(), probe_seed, probe_options);
        plasticity_csv->add(std::to_string(r.env_step) + ',' + csv_number(m.dormant_ratio) + ',' +
                            std::to_string(m.srank) + ',' + csv_number(m.feature_norm));
        if (!o.quiet && !tty)
          std::printf("step %lld  critic features: dormant %.3f  srank %lld  norm %.4g\n",
                      static_cast<long long>(r.env_step), m.dormant_ratio,
                      static_cast<long long>(m.srank), m.feature_norm);
      }
    }
    std::fflush(stdout);
  };
  trainer.callbacks().on_report = log_report;
  // A SIGINT or SIGTERM also ends an evaluation under way (TrainingInterrupted below).
  trainer.callbacks().stop_requested = [] { return g_interrupted != 0; };

  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  // The progress line's rate is a moving average over the last few redraws, so that the ETA
  // follows the current speed (warm-up steps are far cheaper than training steps).
  std::int64_t drawn_step = trainer.env_steps();
  double drawn_at = trainer.wall_seconds(), rate = 0;
  try {
    while (trainer.env_steps() < p.steps && !g_interrupted) {
      try {
        trainer.step();
      } catch (const simba::TrainingInterrupted&) {
        // The step is committed and its evaluation is not: the resumed run makes it first.
        break;
      }
      // Where the trainer would save with checkpoint_every: after the step's evaluation.
      if (rc.trainer.checkpoint_every > 0 && trainer.env_steps() % rc.trainer.checkpoint_every == 0)
        save();
      if (!tty) continue;
      const double now = trainer.wall_seconds();
      if (now < drawn_at + 0.25 && trainer.env_steps() != p.steps) continue;
      const double recent =
          static_cast<double>(trainer.env_steps() - drawn_step) / (now - drawn_at);
      rate = rate == 0 ? recent : 0.8 * rate + 0.2 * recent;
      drawn_step = trainer.env_steps();
      drawn_at = now;
      char eval[32] = "-";
      if (!std::isnan(last_eval)) std::snprintf(eval, sizeof eval, "%.1f", last_eval);
      std::printf(
          "\r\033[K%s  step %lld/%lld  %.0f steps/s  last eval %s  ETA %s", p.env.c_str(),
          static_cast<long long>(trainer.env_steps()), static_cast<long long>(p.steps), rate, eval,
          format_duration(static_cast<double>(p.steps - trainer.env_steps()) / rate).c_str());
      std::fflush(stdout);
    }
    if (tty) std::printf("\n");
    if (g_interrupted) {
      save();
      std::fprintf(stderr,
                   "interrupted at step %lld; checkpoint saved, continue with --resume %s\n",
                   static_cast<long long>(trainer.env_steps()), out.c_str());
      return 130;
    }
  } catch (const simba::UnsavableStateError& e) {
    if (tty) std::printf("\n");
    throw std::runtime_error(unsavable_message(e, checkpoint, saved_step));
  }
  // The summary reports an evaluation of the final agent: the last regular one if it is at the
  // end, else one made now and logged as the last row, without starting a new logging window (see
  // keep_resumed_row).
  simba::TrainingReport last;
  try {
    if (trainer.report_pending()) trainer.report();  // an interrupted run resumed to its end
    if (trainer.has_report() && trainer.last_report().env_step == trainer.env_steps()) {
      last = trainer.last_report();
    } else {
      trainer.check_state();
      last = trainer.preview_report();
      log_report(last);
    }
    save();
  } catch (const simba::UnsavableStateError& e) {
    throw std::runtime_error(unsavable_message(e, checkpoint, saved_step));
  } catch (const simba::TrainingInterrupted&) {
    save();
    std::fprintf(stderr, "interrupted at step %lld; checkpoint saved, continue with --resume %s\n",
                 static_cast<long long>(trainer.env_steps()), out.c_str());
    return 130;
  }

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

  const double wall = trainer.wall_seconds();
  simba::write_file_atomically(summary.string(),
                               summary_json(rc, agent, last, trainer.env_steps(), wall, lqr));
  write_exports(o, agent);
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

// --- PPO's on-policy loop ------------------------------------------------------------------------

constexpr const char* kPpoProgressHeader =
    "env_step,wall_s,eval_return_mean,eval_return_std,policy_loss,value_loss,entropy,approx_kl,"
    "clip_fraction,updates_per_s";

// Mean and std of the returns of `episodes` deterministic episodes on `env` from `rng`.
std::pair<double, double> evaluate_ppo(simba::Ppo<float>& agent, simba::AnyEnv& env,
                                       simba::Rng& rng, int episodes) {
  std::vector<double> returns;
  Eigen::VectorXd obs, action(agent.action_dim());
  for (int e = 0; e < episodes; ++e) {
    env.reset(rng, obs);
    double total = 0;
    for (;;) {
      agent.act(obs, true, action);
      const simba::envs::StepResult r = env.step(action, obs);
      total += r.reward;
      if (r.terminated || r.truncated) break;
    }
    returns.push_back(total);
  }
  double mean = 0, var = 0;
  for (double r : returns) mean += r;
  mean /= static_cast<double>(returns.size());
  for (double r : returns) var += (r - mean) * (r - mean);
  return {mean, std::sqrt(var / static_cast<double>(returns.size()))};
}

// Rollout, update, and an evaluation whenever the step count crosses a multiple of eval_every
// (and at the start and the end). Seeds: the agent's engine is config.seed; the environments'
// resets derive_seed(seed, 1), the evaluation episodes derive_seed(seed, 2).
int run_ppo(const Options& o, const RunConfig& rc) {
  const simba_examples::EnvPreset& p = rc.preset;
  Eigen::setNbThreads(rc.threads);
  const std::uint64_t seed = rc.ppo.seed;
  const fs::path out = !o.out.empty()
                           ? fs::path(o.out)
                           : fs::path("runs") / (p.env + "_ppo_seed" + std::to_string(seed));
  const fs::path checkpoint = out / kCheckpointFile;
  const fs::path progress = out / kProgressFile;
  const fs::path summary = out / kSummaryFile;
  check_exports(o, rc.algo, out);
  std::optional<simba_examples::RunDirectoryClaim> claim;
  claim_run_directory(claim, out);
  if (!o.overwrite && (exists_or_link(checkpoint) || exists_or_link(progress))) {
    claim->abandon();
    throw UsageError(out.string() + " already holds a run (" +
                     (exists_or_link(checkpoint) ? kCheckpointFile : kProgressFile) +
                     "); replace it with --overwrite");
  }
  simba::Ppo<float> agent(simba_examples::make_task_env(p.env), rc.ppo);
  std::vector<simba::AnyEnv> envs;
  for (simba::Index i = 0; i < rc.ppo.num_envs; ++i)
    envs.push_back(simba_examples::make_task_env(p.env));
  simba::VectorEnv<simba::AnyEnv> venv(std::move(envs), simba::derive_seed(seed, 1));
  simba::AnyEnv eval_env = simba_examples::make_task_env(p.env);
  simba::Rng eval_rng(simba::derive_seed(seed, 2));

  if (o.overwrite)
    for (const fs::path& old : {checkpoint, progress, summary}) fs::remove(old);
  CsvLog progress_csv(progress, kPpoProgressHeader, fs::path(), [](std::int64_t) { return false; });
  const auto start = std::chrono::steady_clock::now();
  const auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  std::int64_t minibatches = 0;
  simba::PpoUpdateStats last_stats;
  double eval_mean = 0, eval_std = 0;
  const auto report = [&] {
    std::tie(eval_mean, eval_std) = evaluate_ppo(agent, eval_env, eval_rng, p.eval_episodes);
    const double wall = seconds();
    std::ostringstream row;
    row << agent.steps() << ',' << csv_number(wall) << ',' << csv_number(eval_mean) << ','
        << csv_number(eval_std) << ',' << csv_number(last_stats.policy_loss) << ','
        << csv_number(last_stats.value_loss) << ',' << csv_number(last_stats.entropy) << ','
        << csv_number(last_stats.approx_kl) << ',' << csv_number(last_stats.clip_fraction) << ','
        << csv_number(wall > 0 ? static_cast<double>(minibatches) / wall : 0);
    progress_csv.add(row.str());
    if (!o.quiet)
      std::printf("step %lld  eval %.1f +- %.1f  value_loss %s  entropy %s  kl %s  %.1f s\n",
                  static_cast<long long>(agent.steps()), eval_mean, eval_std,
                  short_number(last_stats.value_loss).c_str(),
                  short_number(last_stats.entropy).c_str(),
                  short_number(last_stats.approx_kl).c_str(), wall);
    std::fflush(stdout);
  };
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  report();
  while (agent.steps() < p.steps && !g_interrupted) {
    const std::int64_t before = agent.steps();
    agent.collect(venv);
    last_stats = agent.update();
    minibatches += last_stats.minibatches;
    venv.clear_finished();
    const bool crossed = p.eval_every > 0 && agent.steps() / p.eval_every != before / p.eval_every;
    if (crossed || agent.steps() >= p.steps) report();
  }
  try {
    simba::save_agent(checkpoint.string(), agent);
  } catch (const simba::UnsavableStateError& e) {
    throw std::runtime_error("training stopped at env step " + std::to_string(agent.steps()) +
                             ": " + e.what());
  }
  if (g_interrupted) {
    std::fprintf(stderr, "interrupted at step %lld; the agent is saved in %s\n",
                 static_cast<long long>(agent.steps()), checkpoint.c_str());
    return 130;
  }
  const double wall = seconds();
  char checksum[16];
  std::snprintf(checksum, sizeof checksum, "%08x", simba::parameter_checksum(agent));
  nlohmann::ordered_json j;
  j["env"] = p.env;
  j["algo"] = rc.algo;
  j["final_eval_return_mean"] = json_number(eval_mean);
  j["final_eval_return_std"] = json_number(eval_std);
  j["normalized_score"] =
      json_number((eval_mean - p.zero_action_return) / (p.reference_return - p.zero_action_return));
  j["zero_action_return"] = json_number(p.zero_action_return);
  j["reference_return"] = json_number(p.reference_return);
  j["env_steps"] = agent.steps();
  j["updates"] = agent.updates();
  j["minibatch_updates"] = minibatches;
  j["wall_seconds"] = json_number(wall);
  j["env_steps_per_s"] = json_number(wall > 0 ? static_cast<double>(agent.steps()) / wall : 0);
  j["parameter_checksum"] = checksum;
  j["float_products"] = float_products();
  j["actor_parameters"] = agent.actor().params().size();
  j["critic_parameters"] = agent.critic().params().size();
  nlohmann::ordered_json& config = j["config"];
  config["env"] = p.env;
  config["steps"] = p.steps;
  config["eval_every"] = p.eval_every;
  config["eval_episodes"] = p.eval_episodes;
  config["threads"] = rc.threads;
  config["ppo"] = config_json(agent.config());
  simba::write_file_atomically(summary.string(), j.dump(2) + "\n");
  write_exports(o, agent);
  if (!o.quiet)
    std::printf("%s: %lld steps, %lld updates in %.1f s; final eval %.1f +- %.1f; wrote %s\n",
                p.env.c_str(), static_cast<long long>(agent.steps()),
                static_cast<long long>(agent.updates()), wall, eval_mean, eval_std, out.c_str());
  return 0;
}

// --config FILE must be a regular file: CLI11 would block reading a FIFO or a terminal and read a
// directory as empty.
void check_config_file(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    std::string file;
    if (arg == "--config" && i + 1 < argc)
      file = argv[i + 1];
    else if (arg.compare(0, 9, "--config=") == 0)
      file = arg.substr(9);
    else
      continue;
    struct stat st {};
    if (::stat(file.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
      throw UsageError("--config " + file + " is not a regular file (" +
                       (S_ISDIR(st.st_mode)    ? "a directory"
                        : S_ISFIFO(st.st_mode) ? "a pipe"
                                               : "a device or socket") +
                       "); give a file of flags");
  }
}

int usage_error(const std::string& message) {
  std::fprintf(stderr, "simba_sac: %s\nrun 'simba_sac --help' for the options\n", message.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  CLI::App app("", "simba_sac");
  add_flags(app, options);
  try {
    check_config_file(argc, argv);
    app.parse(argc, argv);
    (void)make_config(options);  // reports flag combinations the agent would refuse
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    return usage_error(e.what());
  } catch (const UsageError& e) {
    return usage_error(e.what());
  } catch (const std::exception& e) {
    // Building the task can fail for reasons outside the flags (a DMC model file missing or
    // refused by MuJoCo): a run error, not a usage error.
    std::fprintf(stderr, "simba_sac: %s\n", e.what());
    return 1;
  }
  try {
    return run(options);
  } catch (const UsageError& e) {
    return usage_error(e.what());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "simba_sac: out of memory: the networks (--actor-hidden, --critic-hidden, "
                 "--actor-blocks, --critic-blocks), the batch (--batch) or the replay buffer "
                 "(--buffer-size) do not fit in this machine's memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "simba_sac: %s\n", e.what());
    return 1;
  }
}
