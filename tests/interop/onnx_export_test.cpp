// ONNX export checked by the ecosystem's own tools (label "interop"; docs/weights.md#onnx):
//   - Debian's python3-onnx accepts every exported model:
//   onnx.checker.check_model(full_check=True),
//     which also runs ONNX's strict shape inference over the graph;
//   - ONNX Runtime (npm's onnxruntime-node, run by Debian's nodejs through onnx_run.js) runs it on
//     1,000 random raw observations, and its outputs agree with simba's: the action with the
//     agent's act_batch(obs, deterministic = true), and the mean and log-std with the actor's head,
//     to 1e-5 relative in float32 (max |onnx - simba| / max |simba| over every element).
// Networks: SAC's SimBa and MLP actors (float and, exported in float32, double), TD3's SimBa and
// MLP deterministic heads, one with action bounds. Every parameter is moved off its initial value
// and the RSNorm statistics are those of observations far from mean 0, var 1, so every constant
// counts. Skipped, naming the tool and its install command, when python3-onnx, node or
// onnxruntime-node is missing (CI's interop phase installs them and fails on a skip).
#include "simba/rl/onnx_export.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/core/random.hpp"
#include "simba/io/named_tensors.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/rl/sac.hpp"
#include "simba/rl/td3.hpp"

namespace simba {
namespace {

constexpr Index kObs = 11, kAct = 4, kRows = 1000;
constexpr double kBound = 1e-5;

std::string from_env(const char* name, const char* fallback) {
  const char* env = std::getenv(name);
  return env != nullptr && *env != '\0' ? env : fallback;
}
std::string python() { return from_env("SIMBA_INTEROP_PYTHON", SIMBA_INTEROP_PYTHON); }
std::string node() { return from_env("SIMBA_INTEROP_NODE", SIMBA_INTEROP_NODE); }
std::string node_modules() {
  return from_env("SIMBA_INTEROP_NODE_MODULES", SIMBA_INTEROP_NODE_MODULES);
}

// Runs `command` (through the shell), its standard output and error in `out`; the exit status.
int run(const std::string& command, std::string& out) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
bool succeeds(const std::string& command) {
  std::string out;
  return run(command, out) == 0;
}

std::string node_command() { return "NODE_PATH='" + node_modules() + "' '" + node() + "'"; }

std::string fresh_dir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "simba_onnx_" + name;
  if (std::system(("rm -rf '" + dir + "' && mkdir -p '" + dir + "'").c_str()) != 0)
    throw std::runtime_error("cannot make " + dir);
  return dir;
}

// rows x cols float32 little-endian, row-major: simba's F x B column-major matrix as it is.
void write_floats(const std::string& path, const Matrix<float>& m) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(m.data()), static_cast<std::streamsize>(m.size() * 4));
  if (!f) throw std::runtime_error("cannot write " + path);
}
Matrix<float> read_floats(const std::string& path, Index features, Index batch) {
  std::ifstream f(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() != static_cast<std::size_t>(features * batch * 4))
    throw std::runtime_error(path + " holds " + std::to_string(bytes.size()) + " bytes");
  Matrix<float> m(features, batch);
  std::memcpy(m.data(), bytes.data(), bytes.size());
  return m;
}

double relative_error(const Matrix<double>& onnx, const Matrix<double>& simba) {
  return (onnx - simba).cwiseAbs().maxCoeff() / simba.cwiseAbs().maxCoeff();
}

class OnnxExport : public ::testing::Test {
 public:
  void SetUp() override {
    if (!succeeds(python() + " -c 'import onnx'"))
      GTEST_SKIP() << "python3-onnx is missing for " << python()
                   << " (apt-get install -y --no-install-recommends python3-onnx)";
    if (!succeeds("'" + node() + "' --version"))
      GTEST_SKIP() << "node is missing at " << node() << " (apt-get install -y nodejs)";
    if (!succeeds(node_command() + " -e \"require('onnxruntime-node')\""))
      GTEST_SKIP() << "onnxruntime-node is missing from " << node_modules()
                   << " (npm install --ignore-scripts --no-audit --no-fund --prefix '"
                   << node_modules() << "/..' onnxruntime-node@1.30.0)";
  }

  // Raw observations far from RSNorm's prior: feature i ~ N(i - 5, (0.3 + 0.4 i)^2), as float.
  static Matrix<float> observations(Index rows, Rng& rng) {
    Matrix<float> obs(kObs, rows);
    fill_standard_normal(obs, rng);
    for (Index i = 0; i < kObs; ++i)
      obs.row(i) =
          (obs.row(i).array() * (0.3f + 0.4f * static_cast<float>(i)) + static_cast<float>(i - 5))
              .matrix();
    return obs;
  }

  // Folds observations into the agent's RSNorm and moves every actor parameter off its start.
  template <class Agent, typename Scalar>
  static void train_a_little(Agent& agent, Rng& rng) {
    const Matrix<float> seen = observations(300, rng);
    for (Index j = 0; j < seen.cols(); ++j) agent.observe(seen.col(j).cast<double>());
    ParameterStore<Scalar>& store = agent.actor().params();
    Vector<Scalar> noise(store.values().size());
    fill_standard_normal(noise, rng);
    store.values() += Scalar(0.15) * noise;
  }

  // Checker, then ONNX Runtime; returns ONNX Runtime's outputs by name (each act_dim x rows).
  std::vector<std::pair<std::string, Matrix<double>>> run_model(const std::string& dir,
                                                                const Matrix<float>& obs) {
    const std::string model = dir + "/policy.onnx";
    std::string out;
    const int checked = run(python() +
                                " -c 'import onnx, sys; m = onnx.load(sys.argv[1]); "
                                "onnx.checker.check_model(m, full_check=True); "
                                "print(\"checker ok: opset\", m.opset_import[0].version, "
                                "\"ir\", m.ir_version, len(m.graph.node), \"nodes\")' '" +
                                model + "'",
                            out);
    std::printf("%s", out.c_str());
    EXPECT_EQ(checked, 0) << out;
    EXPECT_NE(out.find("checker ok: opset 17 ir 8"), std::string::npos) << out;
    write_floats(dir + "/obs.bin", obs);
    out.clear();
    const int ran = run(node_command() + " '" + SIMBA_INTEROP_ONNX_RUN + "' '" + model + "' '" +
                            dir + "/obs.bin' " + std::to_string(obs.cols()) + " '" + dir + "'",
                        out);
    EXPECT_EQ(ran, 0) << out;
    std::vector<std::pair<std::string, Matrix<double>>> outputs;
    if (ran != 0) return outputs;
    std::printf("onnxruntime outputs:\n%s", out.c_str());
    for (const char* name : {"action", "mean", "log_std"})
      if (out.find(std::string(name) + " " + std::to_string(obs.cols()) + " ") != std::string::npos)
        outputs.emplace_back(
            name, read_floats(dir + "/" + name + ".bin", kAct, obs.cols()).cast<double>());
    return outputs;
  }

  void expect_agrees(const std::string& network, const std::string& output,
                     const Matrix<double>& onnx, const Matrix<double>& simba) {
    ASSERT_EQ(onnx.rows(), simba.rows());
    ASSERT_EQ(onnx.cols(), simba.cols());
    const double err = relative_error(onnx, simba);
    std::printf("%s %s: max relative error %.3e over %ld observations\n", network.c_str(),
                output.c_str(), err, static_cast<long>(onnx.cols()));
    RecordProperty(network + "_" + output, std::to_string(err));
    EXPECT_LE(err, kBound) << network << " " << output;
  }
};

// The actor's pre-tanh mean and log-std, from a standalone encoder and head loaded strictly from
// the actor's named tensors (the networks do not expose them), on RSNorm-normalised observations.
template <typename Scalar>
std::pair<Matrix<double>, Matrix<double>> mean_and_log_std(const Sac<Scalar>& agent,
                                                           const Matrix<Scalar>& obs) {
  ParameterStore<Scalar> store;
  const NetworkConfig& c = agent.actor().config();
  std::unique_ptr<Encoder<Scalar>> encoder = make_encoder(store, "actor.encoder", kObs, c);
  TanhGaussianHead<Scalar> head(store, "actor.head", c.hidden, kAct);
  store.allocate();
  load_named_tensors(store, named_tensors(agent.actor().params()));
  Matrix<Scalar> noise = Matrix<Scalar>::Zero(kAct, obs.cols());
  head.forward(encoder->predict(agent.rsnorm().predict(obs)), noise);
  return {head.mean().template cast<double>(), head.log_std().template cast<double>()};
}

template <typename Scalar>
void sac_case(OnnxExport& test, const std::string& network, const NetworkConfig& actor) {
  SacConfig config;
  config.num_critics = 2;
  config.gamma = 0.99;
  config.actor = actor;
  config.critic = {"simba", 16, 1};
  Sac<Scalar> agent(kObs, kAct, config);
  Rng rng(11);
  OnnxExport::train_a_little<Sac<Scalar>, Scalar>(agent, rng);
  const std::string dir = fresh_dir(network);
  OnnxOptions options;
  options.mean_and_log_std = true;
  save_onnx(dir + "/policy.onnx", agent, options);
  const Matrix<float> obs = OnnxExport::observations(kRows, rng);
  const auto outputs = test.run_model(dir, obs);
  ASSERT_EQ(outputs.size(), 3u) << "the model's outputs: action, mean, log_std";
  const Matrix<double> action = agent.act_batch(obs.cast<double>(), true);
  const auto [mean, log_std] = mean_and_log_std(agent, Matrix<Scalar>(obs.cast<Scalar>()));
  test.expect_agrees(network, "action", outputs[0].second, action);
  test.expect_agrees(network, "mean", outputs[1].second, mean);
  test.expect_agrees(network, "log_std", outputs[2].second, log_std);
}

void td3_case(OnnxExport& test, const std::string& network, const NetworkConfig& actor,
              const std::vector<double>& low, const std::vector<double>& high) {
  Td3Config config;
  config.gamma = 0.99;
  config.actor = actor;
  config.critic = {"simba", 16, 1};
  Td3<float> agent(kObs, kAct, config);
  Rng rng(12);
  OnnxExport::train_a_little<Td3<float>, float>(agent, rng);
  const std::string dir = fresh_dir(network);
  OnnxOptions options;
  options.action_low = low;
  options.action_high = high;
  save_onnx(dir + "/policy.onnx", agent, options);
  const Matrix<float> obs = OnnxExport::observations(kRows, rng);
  const auto outputs = test.run_model(dir, obs);
  ASSERT_EQ(outputs.size(), 1u) << "the model's output: action";
  Matrix<double> action = agent.act_batch(obs.cast<double>(), true);
  for (std::size_t i = 0; i < low.size(); ++i)  // the task's map of [-1, 1] onto its bounds
    action.row(static_cast<Index>(i)) =
        (action.row(static_cast<Index>(i)).array() * (0.5 * (high[i] - low[i])) +
         0.5 * (high[i] + low[i]))
            .matrix();
  test.expect_agrees(network, "action", outputs[0].second, action);
}

TEST_F(OnnxExport, SacSimbaActorAgreesWithOnnxRuntime) {
  sac_case<float>(*this, "sac_simba_f32", {"simba", 64, 2});
}
TEST_F(OnnxExport, SacMlpActorAgreesWithOnnxRuntime) {
  sac_case<float>(*this, "sac_mlp_f32", {"mlp", 64, 3});
}
TEST_F(OnnxExport, DoubleSacActorExportedInFloat32AgreesWithOnnxRuntime) {
  sac_case<double>(*this, "sac_simba_f64", {"simba", 64, 1});
}
TEST_F(OnnxExport, Td3SimbaActorWithBoundsAgreesWithOnnxRuntime) {
  td3_case(*this, "td3_simba_bounds", {"simba", 64, 2}, {-2, -1, 0, -0.5}, {2, 1, 3, 0.25});
}
TEST_F(OnnxExport, Td3MlpActorAgreesWithOnnxRuntime) {
  td3_case(*this, "td3_mlp", {"mlp", 64, 2}, {}, {});
}

}  // namespace
}  // namespace simba
