// Tests of the simba_sac example as a program (tests/simba_sac_cli.cmake gives its path): usage
// errors exit with status 2, the output files have the documented form, and --resume in a fresh
// process continues a run bit for bit.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "simba/core/checkpoint.hpp"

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

  Result run(const std::string& args, const char* program = kExecutable) const {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string command = std::string("'") + program + "' " + args + " >'" + out.string() +
                                "' 2>'" + err.string() + "'";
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

TEST_F(SimbaSacCli, HelpPrintsTheUsageAndExitsZero) {
  const Result r = run("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("--resume DIR"), std::string::npos);
  EXPECT_NE(r.out.find("--paper-sizes"), std::string::npos);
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
  EXPECT_FALSE(fs::exists(dir_ / "run" / "checkpoint.simba.tmp"));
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

}  // namespace
