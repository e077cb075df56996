// Tests of the simba_sac example as a program (tests/simba_sac_cli.cmake gives its path): usage
// errors (malformed or out-of-range flags, a run in the way) exit with status 2, the output files
// have the documented form and are written without following links, and --resume in a fresh
// process continues a run bit for bit.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/gemm_bf16.hpp"
#include "simba/io/onnx.hpp"
#include "simba/io/safetensors.hpp"

namespace simba_sac_cli_test {
namespace {

namespace fs = std::filesystem;

#if !defined(SIMBA_SAC_EXECUTABLE) || !defined(SIMBA_SAC_WORK_DIR) || !defined(SIMBA_PLOT_SCRIPT)
#error "tests/simba_sac_cli.cmake defines the paths this test needs"
#endif
constexpr const char* kExecutable = SIMBA_SAC_EXECUTABLE;
constexpr const char* kWorkDir = SIMBA_SAC_WORK_DIR;
constexpr const char* kPlotScript = SIMBA_PLOT_SCRIPT;

// A tiny, fast run: small networks, short warm-up, an evaluation every 100 steps.
const std::string kTiny =
    "--env pendulum --actor-hidden 8 --critic-hidden 8 --batch 16 --warmup 100 --eval-every 100 "
    "--eval-episodes 1 --seed 3 --quiet";

struct Result {
  int status = -1;  // exit status, or -1 when the program did not exit normally
  std::string out, err;
};

std::string slurp(const fs::path& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

class SimbaSacCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(kWorkDir) / info->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }

  // Runs `program args`; a program still running after 300 s is killed (status 124), so that a
  // flag that makes it loop forever fails the test instead of hanging it.
  Result run(const std::string& args, const char* program = kExecutable) const {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string command = std::string("timeout -k 5 300 '") + program + "' " + args + " >'" +
                                out.string() + "' 2>'" + err.string() + "'";
    const int raw = std::system(command.c_str());
    Result r;
    r.status = raw != -1 && WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  std::string dir(const std::string& name) const { return "'" + (dir_ / name).string() + "'"; }

  fs::path dir_;
};

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(line);
  return out;
}

std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  for (std::string f; std::getline(in, f, ',');) out.push_back(f);
  return out;
}

// The value text of "key": in a flat JSON object written one key per line.
std::string json_value(const std::string& json, const std::string& key) {
  const std::string needle = "\"" + key + "\": ";
  const auto at = json.find(needle);
  if (at == std::string::npos) return "<missing>";
  const auto begin = at + needle.size();
  const auto end = json.find_first_of(",\n", begin);
  return json.substr(begin, end - begin);
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST_F(SimbaSacCli, HelpPrintsTheUsageAndExitsZero) {
  const Result r = run("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("--resume DIR"), std::string::npos);
  EXPECT_NE(r.out.find("--paper-sizes"), std::string::npos);
  for (const char* part :
       {"--overwrite", "--config FILE", "--export-onnx FILE", "--export-safetensors FILE",
        "--actor-hidden N", "[1, 8192]", "[1, 2^28]", "[1, 1024]", "[0, 1024]", "[1, 10000]"})
    EXPECT_TRUE(contains(r.out, part)) << part << " in\n" << r.out;
  EXPECT_EQ(run("-h").out, r.out);
}

// --bf16 runs either way: in bf16 where simba_sac was built with oneDNN on a CPU that has it,
// else in float, saying so on stderr at start-up.
TEST_F(SimbaSacCli, Bf16RunsAndSaysWhenItIsUnavailable) {
  const Result r = run(kTiny + " --steps 200 --bf16 --out " + dir("bf16"));
  EXPECT_EQ(r.status, 0) << r.err;
  std::string why;
  const bool available = simba::gemm::set_bf16(true, &why);
  simba::gemm::set_bf16(false);
  const std::string products = json_value(slurp(dir_ / "bf16" / "summary.json"), "float_products");
  if (available) {
    EXPECT_FALSE(contains(r.err, "--bf16 unavailable")) << r.err;
    EXPECT_EQ(products, "\"bfloat16 (oneDNN)\"");
  } else {
    EXPECT_TRUE(contains(r.err, "simba_sac: --bf16 unavailable, running in float: " + why))
        << r.err;
    EXPECT_EQ(products.rfind("\"float32 (", 0), 0u) << products;
  }
  const Result plain = run(kTiny + " --steps 200 --out " + dir("float"));
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(
      json_value(slurp(dir_ / "float" / "summary.json"), "float_products").rfind("\"float32 (", 0),
      0u);
}

// --algo simbav2 --paper-sizes gives the reference's networks (actor h128 1 block, critic h512
// 2 blocks), which the width and depth flags still override.
// --env dmc:<task> (docs/dmc.md): in a build with MuJoCo the preset is the SimBa authors' DMC
// setting (ENVIRONMENTS_MUJOCO.md section 8); without MuJoCo the name is refused, saying so.
TEST_F(SimbaSacCli, DmcTasksHaveTheAuthorsPresetOrAreRefusedWithoutMuJoCo) {
#ifdef SIMBA_SAC_WITH_DMC
  // Warm-up steps only (no update): the preset's networks are built, evaluated and saved.
  const Result r =
      run("--env dmc:cheetah-run --steps 20 --eval-episodes 1 --quiet --out " + dir("cheetah"));
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string summary = slurp(dir_ / "cheetah" / "summary.json");
  EXPECT_EQ(json_value(summary, "env"), "\"dmc:cheetah-run\"");
  EXPECT_EQ(json_value(summary, "actor.hidden"), "128");
  EXPECT_EQ(json_value(summary, "actor.depth"), "1");
  EXPECT_EQ(json_value(summary, "critic.hidden"), "512");
  EXPECT_EQ(json_value(summary, "critic.depth"), "2");
  EXPECT_EQ(json_value(summary, "gamma"), "0.99");
  EXPECT_EQ(json_value(summary, "replay_ratio"), "2.0");  // a real, written as one
  EXPECT_EQ(json_value(summary, "warmup_steps"), "5000");
  EXPECT_EQ(json_value(summary, "batch_size"), "256");
  EXPECT_EQ(json_value(summary, "actor_lr"), "0.0001");
  EXPECT_EQ(json_value(summary, "eval_every"), "25000");  // agent steps: 50k dm_control steps
  // A short run with updates trains and evaluates.
  const Result tiny =
      run("--env dmc:cartpole-swingup --actor-hidden 8 --critic-hidden 8 --batch 16 --warmup 50 "
          "--steps 120 --eval-every 60 --eval-episodes 1 --quiet --out " +
          dir("cartpole"));
  ASSERT_EQ(tiny.status, 0) << tiny.err;
  EXPECT_EQ(lines(slurp(dir_ / "cartpole" / "progress.csv")).size(), 4u);  // header, 0, 60, 120
#else
  const Result r = run("--env dmc:cheetah-run --out " + dir("cheetah"));
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(contains(r.err, "this build has no MuJoCo")) << r.err;
  EXPECT_TRUE(contains(r.err, "libmujoco-dev")) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "cheetah"));
#endif
}

TEST_F(SimbaSacCli, SimbaV2PaperSizesAreTheReferencesAndFlagsOverrideThem) {
  const std::string v2 =
      "--env pendulum --algo simbav2 --paper-sizes --steps 2 --warmup 1 "
      "--batch 4 --eval-every 0 --eval-episodes 1 --quiet";
  const Result r = run(v2 + " --out " + dir("paper"));
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string summary = slurp(dir_ / "paper" / "summary.json");
  EXPECT_EQ(json_value(summary, "actor.hidden"), "128");
  EXPECT_EQ(json_value(summary, "actor.blocks"), "1");
  EXPECT_EQ(json_value(summary, "critic.hidden"), "512");
  EXPECT_EQ(json_value(summary, "critic.blocks"), "2");
  const Result narrow = run(v2 + " --critic-hidden 64 --actor-blocks 2 --out " + dir("narrow"));
  ASSERT_EQ(narrow.status, 0) << narrow.err;
  const std::string narrowed = slurp(dir_ / "narrow" / "summary.json");
  EXPECT_EQ(json_value(narrowed, "critic.hidden"), "64");
  EXPECT_EQ(json_value(narrowed, "critic.blocks"), "2");
  EXPECT_EQ(json_value(narrowed, "actor.blocks"), "2");
  EXPECT_LT(std::stol(json_value(narrowed, "critic_parameters")),
            std::stol(json_value(summary, "critic_parameters")));
}

TEST_F(SimbaSacCli, BadFlagsExitWithStatusTwoAndAMessage) {
  const std::vector<std::string> bad = {"--bogus",           "--steps abc",
                                        "--steps -5",        "--steps 0",
                                        "--steps 10x",       "--steps",
                                        "--env cartpole",    "--env",
                                        "--critics 3",       "--actor-arch transformer",
                                        "--replay-ratio -1", "--lr nan",
                                        "--batch 1.5",       "--gamma 2",
                                        "--help=yes",        "pendulum"};
  for (const auto& args : bad) {
    const Result r = run(args + " --out " + dir("never"));
    EXPECT_EQ(r.status, 2) << args;
    EXPECT_NE(r.err.find("simba_sac: "), std::string::npos) << args << ": " << r.err;
  }
  EXPECT_NE(run("--env cartpole").err.find("unknown environment 'cartpole'"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "never")) << "a refused command line must not start a run";
}

// The repros of issue 9: before the flags were range-checked in their own type these never
// returned (the replay-ratio accumulator stops changing at 2^53), overflowed the parameter count
// into a bare std::bad_alloc, or were cut to int (4294967297 episodes ran 1, 4294967298 threads
// recorded 2). Each must be refused, naming the flag and its range, before anything is written.
TEST_F(SimbaSacCli, OutOfRangeFlagsAreRefusedNamingTheFlagAndTheRange) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--env pendulum --steps 20 --warmup 10 --replay-ratio 1e17",
       "--replay-ratio: must be in [0, 1024], got 1e17"},
      {"--actor-hidden 2147483648", "--actor-hidden: must be in [1, 8192], got 2147483648"},
      {"--actor-hidden 9223372036854775807", "--actor-hidden: must be in [1, 8192]"},
      {"--critic-hidden 9223372036854775808", "--critic-hidden: must be in [1, 8192]"},
      {"--batch 2147483648", "--batch: must be in [1, 65536]"},
      {"--buffer-size 2147483648", "--buffer-size: must be in [1, 2^28]"},
      {"--buffer-size 268435457", "--buffer-size: must be in [1, 2^28]"},
      {"--eval-episodes 4294967297", "--eval-episodes: must be in [1, 10000]"},
      {"--threads 4294967298", "--threads: must be in [1, 1024]"},
      {"--actor-blocks 65", "--actor-blocks: must be in [0, 64]"},
      {"--steps 1000000000001", "--steps: must be in [1, 10^12]"},
      {"--seed 18446744073709551616", "--seed: must be in [0, 2^63-1]"},
      {"--seed -1", "--seed: must be in [0, 2^63-1], got -1"},
      {"--batch=-16", "--batch: must be in [1, 65536], got -16"},
      {"--warmup -1", "--warmup: must be in [0, 10^12]"},
      {"--lr 2", "--lr: must be in [0, 1], got 2"},
      {"--critic-lr -1e-3", "--critic-lr: must be in [0, 1]"},
      {"--replay-ratio nan", "--replay-ratio: expects a finite number in [0, 1024], got 'nan'"},
      {"--gamma inf", "--gamma: expects a finite number in [0, 1], got 'inf'"},
      {"--actor-lr 1e-400", "--actor-lr: expects a finite number"},
      {"--eval-episodes 3x", "--eval-episodes: expects an integer in [1, 10000], got '3x'"},
      {"--threads 2.0", "--threads: expects an integer in [1, 1024], got '2.0'"},
      {"--batch ''", "--batch: expects an integer in [1, 65536], got ''"},
      {"--quiet=1", "--quiet: takes no value or true | false, got '1'"},
      {"--out", "--out"},
      {"--out --quiet", "--out: needs a directory, got '--quiet'"},
      {"--threads", "--threads"},
  };
  for (const auto& [args, message] : cases) {
    const Result r = run(args + (contains(args, "--out") ? "" : " --out " + dir("never")));
    EXPECT_EQ(r.status, 2) << args << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "simba_sac: " + message)) << args << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists(dir_ / "never")) << "a refused command line must not start a run";
  EXPECT_FALSE(fs::exists(dir_ / "--quiet"));
}

// Integers are base 10 (CLI11's own conversion would read 010 as octal 8); the bounds themselves
// are accepted.
TEST_F(SimbaSacCli, IntegerFlagsAreDecimalAndTheirBoundsAreAccepted) {
  const Result r = run(kTiny + " --seed 010 --steps 2 --eval-episodes 1 --threads 1 --critics 2 " +
                       "--replay-ratio 1024 --warmup 1 --out " + dir("run"));
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string summary = slurp(dir_ / "run" / "summary.json");
  EXPECT_EQ(json_value(summary, "seed"), "10");
  EXPECT_EQ(json_value(summary, "updates"), "1024") << "one step after the warm-up, ratio 1024";
}

TEST_F(SimbaSacCli, ARunInTheOutputDirectoryIsNeitherContinuedNorReplacedByAccident) {
  ASSERT_EQ(run(kTiny + " --steps 150 --out " + dir("run")).status, 0);
  const fs::path run_dir = dir_ / "run";
  const std::string checkpoint = slurp(run_dir / "checkpoint.simba");
  const std::string progress = slurp(run_dir / "progress.csv");

  // The same command again (or another configuration) would overwrite the first run.
  for (const std::string& args : {kTiny + " --steps 150", kTiny + " --steps 300 --seed 4"}) {
    const Result r = run(args + " --out " + dir("run"));
    EXPECT_EQ(r.status, 2) << args;
    EXPECT_TRUE(contains(r.err, run_dir.string() + " already holds a run")) << r.err;
    EXPECT_TRUE(contains(r.err, "--resume " + run_dir.string())) << r.err;
    EXPECT_TRUE(contains(r.err, "--overwrite")) << r.err;
  }
  EXPECT_EQ(slurp(run_dir / "checkpoint.simba"), checkpoint);
  EXPECT_EQ(slurp(run_dir / "progress.csv"), progress);

  // progress.csv alone (a run interrupted before its first checkpoint) is a run too.
  fs::create_directories(dir_ / "partial");
  std::ofstream(dir_ / "partial" / "progress.csv") << "env_step\n0\n";
  EXPECT_EQ(run(kTiny + " --steps 150 --out " + dir("partial")).status, 2);
  EXPECT_EQ(slurp(dir_ / "partial" / "progress.csv"), "env_step\n0\n");

  // Resuming another run into this directory would overwrite it as well.
  ASSERT_EQ(run(kTiny + " --steps 100 --out " + dir("other")).status, 0);
  EXPECT_EQ(run(kTiny + " --steps 150 --resume " + dir("other") + " --out " + dir("run")).status,
            2);
  EXPECT_EQ(slurp(run_dir / "checkpoint.simba"), checkpoint);

  // --overwrite replaces the run: none of the old files survives, plasticity.csv included.
  std::ofstream(run_dir / "plasticity.csv") << "stale\n";
  Result r = run(kTiny + " --steps 100 --overwrite --out " + dir("run"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(json_value(slurp(run_dir / "summary.json"), "env_steps"), "100");
  EXPECT_EQ(lines(slurp(run_dir / "progress.csv")).size(), 3u);
  EXPECT_FALSE(fs::exists(run_dir / "plasticity.csv"));
  // ... and --overwrite cannot contradict --resume of the same directory.
  r = run(kTiny + " --steps 200 --overwrite --resume " + dir("run"));
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(contains(r.err, "--overwrite")) << r.err;
  EXPECT_EQ(json_value(slurp(run_dir / "summary.json"), "env_steps"), "100");
}

// --steps is a total: below the checkpoint's step there is nothing to do, and before this was
// checked such a resume exited 0 without a word.
TEST_F(SimbaSacCli, ResumeWithStepsBelowTheCheckpointIsRefused) {
  ASSERT_EQ(run(kTiny + " --steps 200 --out " + dir("run")).status, 0);
  const std::string progress = slurp(dir_ / "run" / "progress.csv");
  const std::string summary = slurp(dir_ / "run" / "summary.json");
  const Result r = run(kTiny + " --steps 100 --resume " + dir("run"));
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(contains(r.err, "--steps 100 is below the step of")) << r.err;
  EXPECT_TRUE(contains(r.err, "(200)")) << r.err;
  EXPECT_EQ(slurp(dir_ / "run" / "progress.csv"), progress);
  EXPECT_EQ(slurp(dir_ / "run" / "summary.json"), summary);
}

TEST_F(SimbaSacCli, ProgressLinesShowADashForALossNotYetMeasured) {
  std::string loud = kTiny;
  loud.erase(loud.find(" --quiet"));
  const Result r = run(loud + " --steps 200 --out " + dir("run"));
  ASSERT_EQ(r.status, 0) << r.err;
  const auto out = lines(r.out);
  ASSERT_GE(out.size(), 3u) << r.out;
  EXPECT_TRUE(contains(out[0], "step 0 ") && contains(out[0], "critic_loss -  ")) << out[0];
  EXPECT_FALSE(contains(r.out, "nan")) << r.out;
  EXPECT_TRUE(contains(out[2], "step 200 ")) << out[2];
  EXPECT_FALSE(contains(out[2], "critic_loss -")) << out[2];
  // The CSV keeps its "nan": it is read by programs.
  EXPECT_EQ(fields(lines(slurp(dir_ / "run" / "progress.csv"))[1])[4], "nan");
}

// A link planted where a temporary file used to be written (DIR/checkpoint.simba.tmp and the same
// for the other files) once made the run write through it into the victim.
TEST_F(SimbaSacCli, OutputsAreNeverWrittenThroughALinkAtATemporaryName) {
  const fs::path victim = dir_ / "victim.txt";
  std::ofstream(victim) << "precious";
  const fs::path run_dir = dir_ / "run";
  fs::create_directories(run_dir);
  const std::vector<std::string> temporaries = {"checkpoint.simba.tmp", "progress.csv.tmp",
                                                "summary.json.tmp", "plasticity.csv.tmp"};
  for (const auto& name : temporaries) fs::create_symlink(victim, run_dir / name);

  const std::string flags = kTiny + " --log-plasticity --checkpoint-every 100";
  Result r = run(flags + " --steps 200 --out " + dir("run"));
  ASSERT_EQ(r.status, 0) << r.err;
  r = run(flags + " --steps 300 --resume " + dir("run"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(slurp(victim), "precious");
  for (const auto& name : temporaries) EXPECT_TRUE(fs::is_symlink(run_dir / name)) << name;
  for (const char* name : {"checkpoint.simba", "progress.csv", "summary.json", "plasticity.csv"})
    EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(run_dir / name))) << name;
  EXPECT_EQ(json_value(slurp(run_dir / "summary.json"), "env_steps"), "300");
  // Nothing but the planted links is left of any temporary.
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(run_dir)) ++entries;
  EXPECT_EQ(entries, 4u + temporaries.size());
}

TEST_F(SimbaSacCli, ConfigFileSetsFlagsAndTheCommandLineWins) {
  ASSERT_EQ(run(kTiny + " --steps 200 --out " + dir("flags")).status, 0);
  {
    std::ofstream f(dir_ / "run.toml");
    f << "# the flags of kTiny\nenv = \"pendulum\"\nactor-hidden = 8\ncritic-hidden = 8\n"
         "batch = 16\nwarmup = 100\neval-every = 100\neval-episodes = 1\nseed = 3\n"
         "quiet = true\nlog-plasticity = false\nsteps = 400\n";
  }
  const std::string config = "--config '" + (dir_ / "run.toml").string() + "'";
  const Result r = run(config + " --steps 200 --out " + dir("config"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << "quiet = true applies: " << r.out;
  const std::string a = slurp(dir_ / "flags" / "summary.json");
  const std::string b = slurp(dir_ / "config" / "summary.json");
  EXPECT_EQ(json_value(b, "env_steps"), "200") << "the command line's --steps wins";
  EXPECT_EQ(json_value(b, "parameter_checksum"), json_value(a, "parameter_checksum"));
  EXPECT_FALSE(fs::exists(dir_ / "config" / "plasticity.csv"));

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"stepz = 5\n", "stepz"},
      {"actor-hidden = 2147483648\n", "--actor-hidden: must be in [1, 8192]"},
      {"replay-ratio = 1e17\n", "--replay-ratio: must be in [0, 1024]"},
      {"quiet = 1\n", "takes no value or true | false, got '1'"},
      {"env = \"cartpole\"\n", "unknown environment 'cartpole'"}};
  for (const auto& [text, message] : bad) {
    std::ofstream(dir_ / "bad.toml") << text;
    const Result e = run("--config '" + (dir_ / "bad.toml").string() + "' --out " + dir("never"));
    EXPECT_EQ(e.status, 2) << text;
    EXPECT_TRUE(contains(e.err, "simba_sac: ") && contains(e.err, message)) << text << e.err;
  }
  EXPECT_EQ(run("--config '" + (dir_ / "missing.toml").string() + "'").status, 2);
  EXPECT_FALSE(fs::exists(dir_ / "never"));
}

TEST_F(SimbaSacCli, WritesProgressSummaryAndCheckpoint) {
  const Result r = run(kTiny + " --steps 300 --out " + dir("run"));
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = lines(slurp(dir_ / "run" / "progress.csv"));
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0],
            "env_step,wall_s,eval_return_mean,eval_return_std,critic_loss,actor_loss,alpha,"
            "entropy,q_mean,updates_per_s");
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto f = fields(rows[i]);
    ASSERT_EQ(f.size(), 10u) << rows[i];
    EXPECT_EQ(f[0], std::to_string(100 * (i - 1)));
    EXPECT_LT(std::stod(f[2]), 0) << "Pendulum returns are negative";
  }
  EXPECT_EQ(fields(rows[1])[4], "nan") << "no updates before warm-up ends";
  EXPECT_NE(fields(rows[4])[4], "nan");

  const std::string summary = slurp(dir_ / "run" / "summary.json");
  EXPECT_EQ(json_value(summary, "env_steps"), "300");
  EXPECT_EQ(json_value(summary, "updates"), "200");
  for (const char* key : {"final_eval_return_mean", "final_eval_return_std", "wall_seconds",
                          "env_steps_per_s", "updates_per_s"})
    EXPECT_NE(json_value(summary, key), "<missing>") << key;
  const double final_mean = std::stod(json_value(summary, "final_eval_return_mean"));
  EXPECT_NEAR(final_mean, std::stod(fields(rows[4])[2]), 1e-6 * std::abs(final_mean))
      << "the summary reports the last evaluation";
  EXPECT_EQ(json_value(summary, "critic.hidden"), "8");
  EXPECT_EQ(json_value(summary, "actor.arch"), "\"simba\"");
  EXPECT_EQ(json_value(summary, "seed"), "3");
  // Hand counts. Critic: input Linear 4x8 + 8; block LN 2*8, fc1 8x32 + 32, fc2 32x8 + 8; post-LN
  // 2*8; value head 8 + 1. Actor: input Linear 3x8 + 8, the same block and post-LN, mean and
  // log-std heads 2 * (8 + 1).
  EXPECT_EQ(json_value(summary, "critic_parameters"), std::to_string(40 + 568 + 16 + 9));
  EXPECT_EQ(json_value(summary, "actor_parameters"), std::to_string(32 + 568 + 16 + 18));

  const simba::CheckpointReader checkpoint((dir_ / "run" / "checkpoint.simba").string());
  EXPECT_TRUE(checkpoint.has_section("sac.config"));
  EXPECT_TRUE(checkpoint.has_section("trainer.replay"));
  for (const auto& entry : fs::directory_iterator(dir_ / "run"))
    EXPECT_FALSE(contains(entry.path().filename().string(), ".tmp")) << entry.path();
}

// --algo td3 and ddpg train on the same preset through the same loop; the summary records the
// algorithm and its configuration, the checkpoint holds a Td3 agent, and a resume with another
// --algo is refused.
TEST_F(SimbaSacCli, Td3AndDdpgRunOnThePresetAndRecordTheAlgorithm) {
  const Result r = run(kTiny + " --algo td3 --steps 300 --actor-arch mlp --out " + dir("td3"));
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = lines(slurp(dir_ / "td3" / "progress.csv"));
  ASSERT_EQ(rows.size(), 5u);
  const auto last = fields(rows[4]);
  ASSERT_EQ(last.size(), 10u) << rows[4];
  EXPECT_LT(std::stod(last[2]), 0) << "Pendulum returns are negative";
  EXPECT_NE(last[4], "nan") << "a critic loss after warm-up";
  EXPECT_NE(last[5], "nan") << "an actor loss after warm-up";
  EXPECT_EQ(last[6], "nan") << "TD3 has no temperature";
  EXPECT_EQ(last[7], "nan") << "nor an entropy";
  const std::string summary = slurp(dir_ / "td3" / "summary.json");
  EXPECT_EQ(json_value(summary, "algo"), "\"td3\"");
  EXPECT_EQ(json_value(summary, "updates"), "200");
  EXPECT_EQ(json_value(summary, "num_critics"), "2");
  EXPECT_EQ(json_value(summary, "policy_delay"), "2");
  EXPECT_EQ(json_value(summary, "actor.arch"), "\"mlp\"");
  EXPECT_EQ(json_value(summary, "critic.hidden"), "8");
  EXPECT_EQ(json_value(summary, "warmup_steps"), "100");
  const simba::CheckpointReader checkpoint((dir_ / "td3" / "checkpoint.simba").string());
  EXPECT_TRUE(checkpoint.has_section("td3.config"));
  EXPECT_FALSE(checkpoint.has_section("sac.config"));

  // A SAC resume of the TD3 run is a usage error (status 2) naming both and the --algo to give,
  // and writes nothing.
  const Result mixed = run(kTiny + " --steps 400 --resume " + dir("td3") + " --out " + dir("sac"));
  EXPECT_EQ(mixed.status, 2) << mixed.err;
  EXPECT_TRUE(contains(mixed.err, "is a run of --algo td3, not --algo sac")) << mixed.err;
  EXPECT_TRUE(contains(mixed.err, "resume it with --algo td3")) << mixed.err;
  EXPECT_TRUE(contains(mixed.err, "this trainer's agent is sac")) << mixed.err;
  EXPECT_TRUE(contains(mixed.err, "'td3.*'")) << mixed.err;
  EXPECT_FALSE(fs::exists(dir_ / "sac"));

  const Result ddpg = run(kTiny + " --algo ddpg --steps 150 --out " + dir("ddpg"));
  ASSERT_EQ(ddpg.status, 0) << ddpg.err;
  const std::string ddpg_summary = slurp(dir_ / "ddpg" / "summary.json");
  EXPECT_EQ(json_value(ddpg_summary, "algo"), "\"ddpg\"");
  EXPECT_EQ(json_value(ddpg_summary, "num_critics"), "1");
  EXPECT_EQ(json_value(ddpg_summary, "policy_delay"), "1");

  // TD3 and DDPG share their sections; each is told from the other by its configuration, and a
  // resume with the other --algo names the right one (it once gave a config-field error).
  const Result as_ddpg = run(kTiny + " --algo ddpg --steps 400 --resume " + dir("td3"));
  EXPECT_EQ(as_ddpg.status, 2) << as_ddpg.err;
  EXPECT_TRUE(contains(as_ddpg.err, "is a run of --algo td3, not --algo ddpg")) << as_ddpg.err;
  const Result as_td3 = run(kTiny + " --algo td3 --steps 400 --resume " + dir("ddpg"));
  EXPECT_EQ(as_td3.status, 2) << as_td3.err;
  EXPECT_TRUE(contains(as_td3.err, "is a run of --algo ddpg, not --algo td3")) << as_td3.err;

  // A DDPG run resumed in a fresh process ends where an uninterrupted one does.
  ASSERT_EQ(run(kTiny + " --algo ddpg --steps 300 --out " + dir("straight")).status, 0);
  ASSERT_EQ(run(kTiny + " --algo ddpg --steps 300 --resume " + dir("ddpg")).status, 0);
  EXPECT_EQ(json_value(slurp(dir_ / "ddpg" / "summary.json"), "parameter_checksum"),
            json_value(slurp(dir_ / "straight" / "summary.json"), "parameter_checksum"));
}

// Flags of SAC alone are refused for td3 and ddpg before anything is written.
TEST_F(SimbaSacCli, FlagsThatDoNotApplyToTheAlgorithmAreRefused) {
  for (const std::string& args :
       {std::string("--algo td3 --critics 1"), std::string("--algo ddpg --critics 2")}) {
    const Result r = run(kTiny + " " + args + " --out " + dir("never"));
    EXPECT_EQ(r.status, 2) << args;
    EXPECT_TRUE(contains(r.err, "simba_sac: --critics is SAC's")) << args << ": " << r.err;
  }
  const Result bad = run(kTiny + " --algo sarsa --out " + dir("never"));
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(contains(bad.err, "--algo")) << bad.err;
  EXPECT_FALSE(fs::exists(dir_ / "never"));
}

// --algo ppo: one rollout of 4 x 1024 steps on its preset with tiny networks, with the mlp
// architectures; the summary records the algorithm and configuration, the checkpoint holds a Ppo
// agent; the replay flags are refused with status 2 before anything is written.
TEST_F(SimbaSacCli, PpoRunsOnItsPresetAndRefusesReplayFlags) {
  const std::string ppo =
      "--env pendulum --algo ppo --actor-hidden 8 --critic-hidden 8 --eval-episodes 1 --quiet "
      "--steps 1 --actor-arch mlp --critic-arch mlp --out " +
      dir("ppo");
  const Result r = run(ppo);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = lines(slurp(dir_ / "ppo" / "progress.csv"));
  ASSERT_EQ(rows.size(), 3u);  // header, step 0, step 4096
  const auto last = fields(rows[2]);
  ASSERT_EQ(last.size(), 10u) << rows[2];
  EXPECT_EQ(last[0], "4096");
  EXPECT_LT(std::stod(last[2]), 0) << "Pendulum returns are negative";
  const std::string summary = slurp(dir_ / "ppo" / "summary.json");
  EXPECT_EQ(json_value(summary, "algo"), "\"ppo\"");
  EXPECT_EQ(json_value(summary, "updates"), "1");
  EXPECT_EQ(json_value(summary, "minibatch_updates"), "640");
  EXPECT_EQ(json_value(summary, "actor.arch"), "\"mlp\"");
  EXPECT_EQ(json_value(summary, "critic.arch"), "\"mlp\"");
  EXPECT_EQ(json_value(summary, "gamma"), "0.9");
  const simba::CheckpointReader checkpoint((dir_ / "ppo" / "checkpoint.simba").string());
  EXPECT_TRUE(checkpoint.has_section("ppo.config"));

  for (const std::string& flag :
       {std::string("--critics 1"), std::string("--replay-ratio 2"), std::string("--warmup 10"),
        std::string("--batch 16"), std::string("--resume ") + dir("ppo")}) {
    const Result refused =
        run("--env pendulum --algo ppo --quiet " + flag + " --out " + dir("never"));
    EXPECT_EQ(refused.status, 2) << flag;
    EXPECT_TRUE(contains(refused.err, "does not apply to --algo ppo"))
        << flag << ": " << refused.err;
    if (flag.rfind("--resume", 0) == 0) {  // says why: the checkpoint is the agent alone
      EXPECT_TRUE(contains(refused.err, "no environment state")) << refused.err;
    }
  }
  EXPECT_FALSE(fs::exists(dir_ / "never"));
}

// --algo simbav2 trains SAC with SimbaV2 networks on the same preset: the summary records the
// algorithm and its configuration (the preset's widths, the schedule over steps x replay ratio
// updates), the checkpoint holds a SimbaV2Sac; a run resumed in a fresh process (with its schedule
// length fixed) ends where an uninterrupted one does; a change of --steps changes the schedule,
// so that resume is refused; flags that do not apply are refused with status 2.
TEST_F(SimbaSacCli, SimbaV2RunsOnThePresetResumesBitIdenticallyAndRefusesForeignFlags) {
  const std::string v2 = kTiny + " --algo simbav2";
  const Result r = run(v2 + " --steps 200 --out " + dir("v2"));
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = lines(slurp(dir_ / "v2" / "progress.csv"));
  ASSERT_EQ(rows.size(), 4u);
  const auto last = fields(rows[3]);
  ASSERT_EQ(last.size(), 10u) << rows[3];
  EXPECT_LT(std::stod(last[2]), 0) << "Pendulum returns are negative";
  EXPECT_NE(last[4], "nan") << "a critic loss after warm-up";
  EXPECT_NE(last[6], "nan") << "SimbaV2 has a temperature";
  const std::string summary = slurp(dir_ / "v2" / "summary.json");
  EXPECT_EQ(json_value(summary, "algo"), "\"simbav2\"");
  EXPECT_EQ(json_value(summary, "updates"), "100");
  EXPECT_EQ(json_value(summary, "num_critics"), "1");  // Pendulum cannot terminate
  EXPECT_EQ(json_value(summary, "critic.hidden"), "8");
  EXPECT_EQ(json_value(summary, "lr_decay_updates"), "200");  // 200 steps x replay ratio 1
  EXPECT_EQ(json_value(summary, "warmup_steps"), "100");
  const simba::CheckpointReader checkpoint((dir_ / "v2" / "checkpoint.simba").string());
  EXPECT_TRUE(checkpoint.has_section("simbav2_sac.config"));
  EXPECT_FALSE(checkpoint.has_section("sac.config"));

  // Longer: without --lr-decay-updates the schedule is the longer run's (a training setting: the
  // resume says so); with the first run's, bit-identical to an uninterrupted run.
  const Result longer = run(v2 + " --steps 300 --resume " + dir("v2") + " --out " + dir("v2b"));
  EXPECT_EQ(longer.status, 0) << longer.err;
  EXPECT_TRUE(contains(longer.err,
                       "note: resumed with training settings other than the "
                       "checkpoint's: lr_decay_updates 200 -> 300"))
      << longer.err;
  const Result resumed = run(v2 + " --steps 300 --lr-decay-updates 200 --resume " + dir("v2"));
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  ASSERT_EQ(run(v2 + " --steps 300 --lr-decay-updates 200 --out " + dir("straight")).status, 0);
  const std::string a = slurp(dir_ / "straight" / "summary.json");
  const std::string b = slurp(dir_ / "v2" / "summary.json");
  EXPECT_EQ(json_value(b, "env_steps"), "300");
  EXPECT_EQ(json_value(a, "parameter_checksum"), json_value(b, "parameter_checksum"));
  EXPECT_EQ(json_value(a, "final_eval_return_mean"), json_value(b, "final_eval_return_mean"));

  for (const std::string& args :
       {std::string("--actor-arch mlp"), std::string("--critic-arch simba"),
        std::string("--lr 1e-3"), std::string("--log-plasticity")}) {
    const Result bad = run(v2 + " " + args + " --out " + dir("never"));
    EXPECT_EQ(bad.status, 2) << args;
    EXPECT_TRUE(contains(bad.err, "does not apply to --algo simbav2")) << args << ": " << bad.err;
  }
  const Result sac = run(kTiny + " --lr-decay-updates 10 --out " + dir("never"));
  EXPECT_EQ(sac.status, 2);
  EXPECT_TRUE(contains(sac.err, "--lr-decay-updates is --algo simbav2's")) << sac.err;
  EXPECT_FALSE(fs::exists(dir_ / "never"));
}

TEST_F(SimbaSacCli, LqrRunsReportThePolicyAgainstTheOptimum) {
  ASSERT_EQ(run(kTiny + " --steps 150 --out " + dir("pendulum")).status, 0);
  const std::string pendulum = slurp(dir_ / "pendulum" / "summary.json");
  EXPECT_NE(json_value(pendulum, "env_steps"), "<missing>");
  EXPECT_EQ(json_value(pendulum, "lqr_policy"), "<missing>") << "only LQR-D runs have the report";
  const Result r =
      run("--env lqr64 --actor-hidden 8 --critic-hidden 8 --batch 16 --warmup 100 --steps 200 "
          "--eval-every 0 --eval-episodes 2 --seed 1 --quiet --out " +
          dir("lqr"));
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string summary = slurp(dir_ / "lqr" / "summary.json");
  EXPECT_EQ(json_value(summary, "episodes"), "2");
  const double mean_return = std::stod(json_value(summary, "mean_return"));
  EXPECT_LT(mean_return, 0.0);
  // The score is the return normalised by the exact optimum (-29.3191) and zero action (-266.67).
  EXPECT_NEAR(std::stod(json_value(summary, "policy_normalized_score")),
              (mean_return + 266.6667) / (266.6667 - 29.3191), 1e-3);
  EXPECT_GT(std::stod(json_value(summary, "mean_squared_action_gap")), 0.0)
      << "an agent trained for 100 updates is not the Riccati controller";
  const double sensitivity = std::stod(json_value(summary, "distractor_sensitivity"));
  EXPECT_GE(sensitivity, 0.0);
  EXPECT_LE(sensitivity, 1.0);
  EXPECT_GE(std::stod(json_value(summary, "mean_action_cost")), 0.0);
}

TEST_F(SimbaSacCli, ResumeInAFreshProcessIsBitIdentical) {
  ASSERT_EQ(run(kTiny + " --steps 400 --out " + dir("straight")).status, 0);
  ASSERT_EQ(run(kTiny + " --steps 200 --out " + dir("split")).status, 0);
  const Result resumed = run(kTiny + " --steps 400 --resume " + dir("split"));
  ASSERT_EQ(resumed.status, 0) << resumed.err;

  const std::string a = slurp(dir_ / "straight" / "summary.json");
  const std::string b = slurp(dir_ / "split" / "summary.json");
  EXPECT_EQ(json_value(b, "env_steps"), "400");
  EXPECT_EQ(json_value(a, "updates"), json_value(b, "updates"));
  EXPECT_EQ(json_value(a, "parameter_checksum"), json_value(b, "parameter_checksum"));
  EXPECT_EQ(json_value(a, "final_eval_return_mean"), json_value(b, "final_eval_return_mean"));

  // The same learning curve, row for row, apart from the timing columns (1 and 9).
  const auto rows_a = lines(slurp(dir_ / "straight" / "progress.csv"));
  const auto rows_b = lines(slurp(dir_ / "split" / "progress.csv"));
  ASSERT_EQ(rows_a.size(), 6u);
  ASSERT_EQ(rows_b.size(), rows_a.size()) << "the resumed file must not repeat rows";
  for (std::size_t i = 0; i < rows_a.size(); ++i) {
    auto fa = fields(rows_a[i]), fb = fields(rows_b[i]);
    ASSERT_EQ(fa.size(), fb.size());
    if (i > 0) fa[1] = fb[1] = fa[9] = fb[9] = "";
    EXPECT_EQ(fa, fb) << "row " << i;
  }

  // Resuming a finished run changes nothing and repeats no row.
  const Result again = run(kTiny + " --steps 400 --resume " + dir("split"));
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(lines(slurp(dir_ / "split" / "progress.csv")).size(), rows_a.size());
  EXPECT_EQ(json_value(slurp(dir_ / "split" / "summary.json"), "parameter_checksum"),
            json_value(a, "parameter_checksum"));
}

TEST_F(SimbaSacCli, LogPlasticityWritesOneRowPerEvaluationAndChangesNoTraining) {
  ASSERT_EQ(run(kTiny + " --steps 400 --out " + dir("plain")).status, 0);
  const Result r = run(kTiny + " --steps 400 --log-plasticity --out " + dir("logged"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "plain" / "plasticity.csv")) << "only when asked";
  EXPECT_EQ(json_value(slurp(dir_ / "plain" / "summary.json"), "parameter_checksum"),
            json_value(slurp(dir_ / "logged" / "summary.json"), "parameter_checksum"))
      << "logging must not change training";

  const auto rows = lines(slurp(dir_ / "logged" / "plasticity.csv"));
  ASSERT_EQ(rows.size(), 5u) << "the step-0 evaluation has an empty buffer and no row";
  EXPECT_EQ(rows[0], "env_step,dormant_ratio,srank,feature_norm");
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto f = fields(rows[i]);
    ASSERT_EQ(f.size(), 4u) << rows[i];
    EXPECT_EQ(f[0], std::to_string(100 * i));
    EXPECT_GE(std::stod(f[1]), 0);
    EXPECT_LE(std::stod(f[1]), 1);
    EXPECT_GE(std::stoi(f[2]), 1);
    EXPECT_LE(std::stoi(f[2]), 8) << "at most the critic's width";
    EXPECT_GT(std::stod(f[3]), 0);
  }

  // A resumed run continues the file without repeating rows, with the same values.
  ASSERT_EQ(run(kTiny + " --steps 200 --log-plasticity --out " + dir("split")).status, 0);
  ASSERT_EQ(run(kTiny + " --steps 400 --log-plasticity --resume " + dir("split")).status, 0);
  EXPECT_EQ(lines(slurp(dir_ / "split" / "plasticity.csv")), rows);
  EXPECT_EQ(run("--log-plasticity=1").status, 2);
}

TEST_F(SimbaSacCli, ResumeRefusesAnotherConfigurationAndADamagedCheckpoint) {
  ASSERT_EQ(run(kTiny + " --steps 150 --out " + dir("run")).status, 0);
  Result r = run(kTiny + " --critic-hidden 16 --steps 300 --resume " + dir("run"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("critic.hidden"), std::string::npos) << r.err;
  // A training setting may differ, and the resume names it.
  r = run(kTiny + " --batch 32 --steps 200 --resume " + dir("run") + " --out " + dir("other"));
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(contains(r.err,
                       "resumed with training settings other than the checkpoint's: "
                       "batch_size 16 -> 32"))
      << r.err;

  const fs::path file = dir_ / "run" / "checkpoint.simba";
  std::string bytes = slurp(file);
  ASSERT_GT(bytes.size(), 100u);
  bytes[bytes.size() / 2] ^= 0x01;
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
  r = run(kTiny + " --steps 300 --resume " + dir("run"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("corrupt"), std::string::npos) << r.err;

  r = run(kTiny + " --steps 300 --resume " + dir("missing"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("cannot open"), std::string::npos) << r.err;
}

TEST_F(SimbaSacCli, PlotScriptDrawsRunsAndAveragesSeedsOfOneLabel) {
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) GTEST_SKIP() << "no gnuplot";
  const std::string header =
      "env_step,wall_s,eval_return_mean,eval_return_std,critic_loss,actor_loss,alpha,entropy,"
      "q_mean,updates_per_s\n";
  const auto write_run = [&](const std::string& name, double offset) {
    fs::create_directories(dir_ / name);
    std::ofstream f(dir_ / name / "progress.csv");
    f << header;
    for (int step = 0; step <= 3000; step += 1000)
      f << step << ",1," << -1500 + step / 3 + offset << ",5,nan,nan,0.01,nan,nan,0\n";
  };
  write_run("simba_seed0", 0);
  write_run("simba_seed1", 50);
  write_run("mlp", -200);
  const std::string png = (dir_ / "curves.png").string();
  for (const char* band : {"minmax", "std"}) {
    const Result r = run(std::string("--band ") + band + " '" + png + "' " + dir("simba_seed0") +
                             " " + dir("simba_seed1") + " " + dir("mlp"),
                         kPlotScript);
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string image = slurp(png);
    ASSERT_GT(image.size(), 1000u);
    EXPECT_EQ(image.substr(1, 3), "PNG");
    fs::remove(png);
  }
  EXPECT_EQ(run("'" + png + "'", kPlotScript).status, 2) << "no run directory";
  EXPECT_EQ(run("--band wide '" + png + "' " + dir("mlp"), kPlotScript).status, 2);
  EXPECT_EQ(run("--ymin low '" + png + "' " + dir("mlp"), kPlotScript).status, 2);
  EXPECT_FALSE(fs::exists(png));
  ASSERT_EQ(run("--ymin -1.5e3 '" + png + "' " + dir("mlp"), kPlotScript).status, 0);
  EXPECT_EQ(slurp(png).substr(1, 3), "PNG");
  fs::remove(png);
  EXPECT_EQ(run("'" + png + "' " + dir("missing"), kPlotScript).status, 1);
  EXPECT_FALSE(fs::exists(png));
}

// Runs `program args` for each of `args` at once, in the background of one shell, and returns
// their results in order (issue 23: a parameter sweep started together).
std::vector<Result> run_together(const fs::path& dir, const std::vector<std::string>& args) {
  std::string command;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string n = std::to_string(i);
    command += "( timeout -k 5 300 '" + std::string(kExecutable) + "' " + args[i] + " >'" +
               (dir / ("out" + n)).string() + "' 2>'" + (dir / ("err" + n)).string() +
               "'; echo $? >'" + (dir / ("status" + n)).string() + "' ) & ";
  }
  command += "wait";
  EXPECT_EQ(std::system(command.c_str()), 0);
  std::vector<Result> results;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string n = std::to_string(i);
    Result r;
    r.status = std::stoi(slurp(dir / ("status" + n)));
    r.out = slurp(dir / ("out" + n));
    r.err = slurp(dir / ("err" + n));
    results.push_back(r);
  }
  return results;
}

// Three runs of a sweep into one directory once all exited 0, and the directory held one of them.
TEST_F(SimbaSacCli, ASweepIntoOneDirectoryLeavesOneRunAndTwoRefusals) {
  std::vector<std::string> args;
  for (const char* lr : {"0.001", "0.002", "0.003"})
    args.push_back(kTiny + " --steps 1500 --lr " + lr + " --out " + dir("sweep"));
  const std::vector<Result> results = run_together(dir_, args);
  int finished = 0, refused = 0;
  std::string lr_of_winner;
  for (std::size_t i = 0; i < results.size(); ++i) {
    if (results[i].status == 0) {
      ++finished;
    } else {
      EXPECT_EQ(results[i].status, 2) << results[i].err;
      EXPECT_TRUE(contains(results[i].err,
                           (dir_ / "sweep").string() + " is in use by another run (process "))
          << results[i].err;
      EXPECT_TRUE(contains(results[i].err, "give another --out")) << results[i].err;
      ++refused;
    }
  }
  EXPECT_EQ(finished, 1);
  EXPECT_EQ(refused, 2);
  const std::string summary = slurp(dir_ / "sweep" / "summary.json");
  EXPECT_EQ(json_value(summary, "env_steps"), "1500");
  EXPECT_EQ(lines(slurp(dir_ / "sweep" / "progress.csv")).size(), 17u);
  EXPECT_FALSE(fs::exists(dir_ / "sweep" / ".simba_run.lock")) << "the claim ends with its run";

  // Three directories: three complete runs.
  args.clear();
  for (const char* seed : {"4", "5", "6"})
    args.push_back(kTiny + " --steps 300 --seed " + seed + " --out " +
                   dir(std::string("s") + seed));
  for (const Result& r : run_together(dir_, args)) EXPECT_EQ(r.status, 0) << r.err;
  for (const char* seed : {"4", "5", "6"})
    EXPECT_EQ(json_value(slurp(dir_ / (std::string("s") + seed) / "summary.json"), "env_steps"),
              "300");
}

// The claim of a run that was killed is stale: the kernel released its lock, so the next run
// takes it over, and removes the temporaries the killed run's atomic writes left.
TEST_F(SimbaSacCli, AClaimLeftByAKilledRunIsTakenOverAndItsTemporariesRemoved) {
  const fs::path run_dir = dir_ / "run";
  fs::create_directories(run_dir);
  std::ofstream(run_dir / ".simba_run.lock") << "process 999999, started 2026-01-01 00:00:00 UTC\n";
  for (const char* tmp :
       {"checkpoint.simba.tmp.00000000deadbeef", "progress.csv.tmp.0000000000000001"})
    std::ofstream(run_dir / tmp) << "partial";
  std::ofstream(run_dir / "notes.tmp.1") << "not ours";
  const Result r = run(kTiny + " --steps 200 --out " + dir("run"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "ended without releasing it (process 999999")) << r.err;
  EXPECT_TRUE(contains(r.err, "removed 2 temporary file(s)")) << r.err;
  EXPECT_FALSE(fs::exists(run_dir / "checkpoint.simba.tmp.00000000deadbeef"));
  EXPECT_TRUE(fs::exists(run_dir / "notes.tmp.1")) << "only simba_sac's own temporaries";

  // A real SIGKILL: the next run is not refused as busy (the run in the way is reported as such).
  const std::string command = "timeout -s KILL 2 '" + std::string(kExecutable) + "' " + kTiny +
                              " --steps 1000000 --out " + dir("killed") + " >/dev/null 2>&1";
  (void)std::system(command.c_str());
  const Result after = run(kTiny + " --steps 200 --overwrite --out " + dir("killed"));
  EXPECT_EQ(after.status, 0) << after.err;
  EXPECT_FALSE(contains(after.err, "in use")) << after.err;
}

// Paths that cannot be a run directory are named with the system's reason, not "already holds a
// run".
TEST_F(SimbaSacCli, AnUnusableOutputDirectoryIsRefusedWithTheSystemsReason) {
  fs::create_symlink("loop_b", dir_ / "loop_a");
  fs::create_symlink("loop_a", dir_ / "loop_b");
  Result r = run(kTiny + " --steps 100 --out " + dir("loop_a"));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "symbolic links")) << r.err;
  EXPECT_FALSE(contains(r.err, "already holds a run")) << r.err;

  r = run(kTiny + " --steps 100 --out " + dir(std::string(300, 'x')));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "too long")) << r.err;
  EXPECT_FALSE(contains(r.err, "already holds a run")) << r.err;

  std::ofstream(dir_ / "file") << "x";
  r = run(kTiny + " --steps 100 --out " + dir("file"));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "not a directory")) << r.err;
}

TEST_F(SimbaSacCli, ConfigFromAPipeOrADirectoryIsRefusedInsteadOfHanging) {
  const fs::path fifo = dir_ / "flags.fifo";
  ASSERT_EQ(std::system(("mkfifo '" + fifo.string() + "'").c_str()), 0);
  Result r = run(kTiny + " --config '" + fifo.string() + "' --out " + dir("never"));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "is not a regular file (a pipe)")) << r.err;
  r = run(kTiny + " --config=" + dir_.string() + " --out " + dir("never"));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "(a directory)")) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "never"));
}

TEST_F(SimbaSacCli, NumbersWithWhiteSpaceAreRefusedOnEitherSide) {
  for (const char* flag : {"--steps ' 12'", "--steps '12 '", "--lr ' 0.1'", "--lr '0.1 '"}) {
    const Result r = run(kTiny + " " + flag + " --out " + dir("never"));
    EXPECT_EQ(r.status, 2) << flag;
    EXPECT_TRUE(contains(r.err, "expects ")) << flag << ": " << r.err;
  }
}

TEST_F(SimbaSacCli, ThreadsBeyondTheCoresAreCappedWithAWarning) {
  const Result r = run(kTiny + " --steps 100 --threads 1024 --out " + dir("run"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "--threads 1024 is more than the")) << r.err;
  const std::string threads = json_value(slurp(dir_ / "run" / "summary.json"), "threads");
  EXPECT_LT(std::stoi(threads), 1024);
  EXPECT_GE(std::stoi(threads), 1);
}

// A run whose state overflows (learning rate 1: the second moments reach inf) stops with status 1
// and a message naming the state, and never leaves a checkpoint its own --resume refuses.
TEST_F(SimbaSacCli, ARunWhoseStateOverflowsStopsAndKeepsItsLastGoodCheckpoint) {
  const std::string flags = "--env pendulum --lr 1 --steps 3000 --quiet --checkpoint-every 1000";
  const Result r = run(flags + " --out " + dir("run"));
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_TRUE(contains(r.err, "training stopped: cannot save the sac trainer's state at env step"))
      << r.err;
  EXPECT_TRUE(contains(r.err, "must be finite")) << r.err;
  EXPECT_TRUE(contains(r.err, "holds the last good state (env step")) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "run" / "summary.json"));
  // Whatever checkpoint it kept loads: the resume fails the same way, not at loading.
  const Result resumed = run("--lr 1 --steps 4000 --quiet --resume " + dir("run"));
  EXPECT_EQ(resumed.status, 1) << resumed.err;
  EXPECT_TRUE(contains(resumed.err, "training stopped: cannot save")) << resumed.err;
  // The loader's errors name the file ("checkpoint '<path>': ..."): it loaded.
  EXPECT_FALSE(contains(resumed.err, "checkpoint '" + (dir_ / "run" / "checkpoint.simba").string()))
      << resumed.err;
}

// A run that ends between evaluations and is resumed to a later end logs the same file as one run
// to that end: the last row of the short run (its final evaluation) is not a row of the longer
// one, and the next row's losses average the same window.
TEST_F(SimbaSacCli, AResumeFromAnEndBetweenEvaluationsLogsTheSameFile) {
  ASSERT_EQ(run(kTiny + " --steps 400 --out " + dir("straight")).status, 0);
  ASSERT_EQ(run(kTiny + " --steps 250 --out " + dir("split")).status, 0);
  const auto short_rows = lines(slurp(dir_ / "split" / "progress.csv"));
  ASSERT_EQ(fields(short_rows.back())[0], "250") << "the short run's final evaluation";
  ASSERT_EQ(run(kTiny + " --steps 400 --resume " + dir("split")).status, 0);
  const auto rows_a = lines(slurp(dir_ / "straight" / "progress.csv"));
  const auto rows_b = lines(slurp(dir_ / "split" / "progress.csv"));
  ASSERT_EQ(rows_b.size(), rows_a.size());
  for (std::size_t i = 0; i < rows_a.size(); ++i) {
    auto fa = fields(rows_a[i]), fb = fields(rows_b[i]);
    ASSERT_EQ(fa.size(), fb.size());
    if (i > 0) fa[1] = fb[1] = fa[9] = fb[9] = "";
    EXPECT_EQ(fa, fb) << "row " << i;
  }
  EXPECT_EQ(json_value(slurp(dir_ / "straight" / "summary.json"), "parameter_checksum"),
            json_value(slurp(dir_ / "split" / "summary.json"), "parameter_checksum"));
}

// SIGINT in a long evaluation is acted on at once: the run saves and exits 130, and the resumed
// run makes the interrupted evaluation first.
TEST_F(SimbaSacCli, AnInterruptInALongEvaluationIsActedOnAtOnce) {
  // Each of the 10,000 episodes of the step-0 evaluation acts 200 times with a 256-wide actor.
  const std::string flags = kTiny + " --steps 100 --eval-episodes 10000 --actor-hidden 256";
  const auto start = std::chrono::steady_clock::now();
  const std::string command = "timeout --preserve-status -s INT 3 '" + std::string(kExecutable) +
                              "' " + flags + " --out " + dir("run") + " >/dev/null 2>'" +
                              (dir_ / "err.txt").string() + "'";
  const int raw = std::system(command.c_str());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(WIFEXITED(raw));
  EXPECT_EQ(WEXITSTATUS(raw), 130) << slurp(dir_ / "err.txt");
  EXPECT_LT(seconds, 12) << "the evaluation takes minutes; the interrupt must not wait for it";
  EXPECT_TRUE(contains(slurp(dir_ / "err.txt"), "interrupted at step 0; checkpoint saved"));
  const simba::CheckpointReader checkpoint((dir_ / "run" / "checkpoint.simba").string());
  EXPECT_TRUE(checkpoint.has_section("trainer.state"));
}

// --- --export-onnx and --export-safetensors (docs/weights.md) ----------------------------------

// The names and shapes of a safetensors file, read back by simba's reader.
std::map<std::string, std::vector<std::int64_t>> shapes_of(const fs::path& file) {
  std::map<std::string, std::vector<std::int64_t>> out;
  for (const simba::NamedTensor& t : simba::load_safetensors(file.string()).tensors)
    out[t.name] = t.shape;
  return out;
}

// The tensors of `file` under "actor." and "rsnorm.", in the file's order.
std::vector<simba::NamedTensor> policy_tensors(const fs::path& file) {
  std::vector<simba::NamedTensor> out;
  for (simba::NamedTensor& t : simba::load_safetensors(file.string()).tensors)
    if (t.name.rfind("actor.", 0) == 0 || t.name.rfind("rsnorm.", 0) == 0)
      out.push_back(std::move(t));
  return out;
}

using Shape = std::vector<std::int64_t>;

// A SAC run with two critics exports both files at its end; the safetensors file holds the
// actor's, both critics', the temperature's and RSNorm's tensors under the documented names, and
// the ONNX file is, byte for byte, the model io/onnx.hpp builds from those actor and RSNorm
// tensors. A --resume of the finished run with its --steps exports the same model without
// training further.
TEST_F(SimbaSacCli, ExportsOnnxAndSafetensorsAtTheEndAndFromAFinishedRun) {
  const Result r = run(kTiny + " --critics 2 --steps 200 --out " + dir("run") + " --export-onnx " +
                       dir("run/policy.onnx") + " --export-safetensors " + dir("weights.st"));
  ASSERT_EQ(r.status, 0) << r.err;
  const auto shapes = shapes_of(dir_ / "weights.st");
  const std::map<std::string, Shape> expected = {{"actor.encoder.embed.weight", {8, 3}},
                                                 {"actor.encoder.block0.fc1.weight", {32, 8}},
                                                 {"actor.encoder.ln.weight", {8}},
                                                 {"actor.head.mean.weight", {1, 8}},
                                                 {"actor.head.log_std.bias", {1}},
                                                 {"critic0.encoder.embed.weight", {8, 4}},
                                                 {"critic1.encoder.embed.weight", {8, 4}},
                                                 {"critic1.encoder.block0.fc2.weight", {8, 32}},
                                                 {"critic0.head.weight", {1, 8}},
                                                 {"critic1.head.bias", {1}},
                                                 {"log_alpha", {1}},
                                                 {"rsnorm.mean", {3}},
                                                 {"rsnorm.var", {3}},
                                                 {"rsnorm.count", {}}};
  for (const auto& [name, shape] : expected) {
    ASSERT_TRUE(shapes.count(name)) << name;
    EXPECT_EQ(shapes.at(name), shape) << name;
  }
  // 14 actor tensors, 12 per critic, log_alpha and 3 statistics; nothing else.
  EXPECT_EQ(shapes.size(), 14u + 2 * 12 + 1 + 3);
  for (const auto& [name, shape] : shapes) EXPECT_NE(name.rfind("critic.", 0), 0u) << name;

  const std::string onnx = slurp(dir_ / "run" / "policy.onnx");
  ASSERT_GE(onnx.size(), 2u);
  EXPECT_EQ(onnx.substr(0, 2), std::string("\x08\x08", 2)) << "ModelProto.ir_version = 8 first";
  simba::OnnxPolicyLayout layout;  // SimBa, 1 block, tanh-Gaussian head: the preset's actor
  EXPECT_TRUE(onnx == simba::onnx_policy_bytes(policy_tensors(dir_ / "weights.st"), layout))
      << "the ONNX model is not the one the exported tensors give";

  // The finished run, resumed at its own --steps: nothing trained, the same model exported.
  const std::string updates = json_value(slurp(dir_ / "run" / "summary.json"), "updates");
  const Result again = run(kTiny + " --critics 2 --steps 200 --resume " + dir("run") +
                           " --export-onnx " + dir("again.onnx"));
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(json_value(slurp(dir_ / "run" / "summary.json"), "env_steps"), "200");
  EXPECT_EQ(json_value(slurp(dir_ / "run" / "summary.json"), "updates"), updates);
  EXPECT_TRUE(slurp(dir_ / "again.onnx") == onnx) << "the resumed run's policy changed";
}

// TD3 and DDPG export their deterministic head; the model is the one its tensors give.
TEST_F(SimbaSacCli, Td3AndDdpgExportTheirDeterministicPolicy) {
  for (const std::string algo : {"td3", "ddpg"}) {
    const Result r =
        run(kTiny + " --algo " + algo + " --steps 200 --out " + dir(algo) + " --export-onnx " +
            dir(algo + ".onnx") + " --export-safetensors " + dir(algo + ".st"));
    ASSERT_EQ(r.status, 0) << algo << ": " << r.err;
    const auto shapes = shapes_of(dir_ / (algo + ".st"));
    EXPECT_EQ(shapes.at("actor.head.weight"), Shape({1, 8})) << algo;
    EXPECT_EQ(shapes.count("critic0.head.weight"), 1u) << algo;
    EXPECT_EQ(shapes.count("critic1.head.weight"), algo == "td3" ? 1u : 0u) << algo;
    EXPECT_EQ(shapes.count("log_alpha"), 0u) << algo;
    simba::OnnxPolicyLayout layout;
    layout.head = simba::OnnxHead::kDeterministicTanh;
    EXPECT_TRUE(slurp(dir_ / (algo + ".onnx")) ==
                simba::onnx_policy_bytes(policy_tensors(dir_ / (algo + ".st")), layout))
        << algo;
  }
}

// Exports the run could not make are usage errors (status 2) naming the flag and the path, before
// anything is written: ONNX of SimbaV2's or PPO's actor, a directory, a missing directory, the
// run's own files, one file for both, a flag as the file.
TEST_F(SimbaSacCli, ExportsTheRunCannotMakeAreRefusedBeforeAnythingIsWritten) {
  fs::create_directories(dir_ / "a_directory");
  const std::string never = " --steps 200 --out " + dir("never");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--algo simbav2 --export-onnx " + dir("p.onnx"),
       "--export-onnx does not apply to --algo simbav2"},
      {"--export-onnx " + dir("a_directory"), "a_directory is a directory"},
      {"--export-safetensors " + dir("a_directory"), "a_directory is a directory"},
      {"--export-onnx " + dir("missing/p.onnx"), "missing/p.onnx: its directory"},
      {"--export-safetensors " + dir("missing/w.st"), "missing/w.st: its directory"},
      {"--export-onnx " + dir("never/checkpoint.simba"), "is the run's own checkpoint.simba"},
      {"--export-safetensors " + dir("never/summary.json"), "is the run's own summary.json"},
      {"--export-onnx " + dir("x") + " --export-safetensors " + dir("x"), "both give"},
      {"--export-onnx --quiet", "needs a file, got '--quiet'"}};
  const Result ppo =
      run("--env pendulum --quiet --algo ppo" + never + " --export-onnx " + dir("p.onnx"));
  EXPECT_EQ(ppo.status, 2) << ppo.err;
  EXPECT_TRUE(contains(ppo.err, "--export-onnx does not apply to --algo ppo")) << ppo.err;
  for (const auto& [args, message] : cases) {
    const Result r = run(kTiny + never + " " + args);
    EXPECT_EQ(r.status, 2) << args << ": " << r.err;
    EXPECT_TRUE(contains(r.err, message)) << args << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "never")) << args;
    EXPECT_FALSE(fs::exists(dir_ / "p.onnx")) << args;
    EXPECT_FALSE(fs::exists(dir_ / "missing")) << args;
  }
}

}  // namespace
}  // namespace simba_sac_cli_test
