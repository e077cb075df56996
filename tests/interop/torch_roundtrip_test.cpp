// Round trips with PyTorch (label "interop"): benchmarks/pytorch/simba_torch.py's SimBa actor and
// critic save their state_dicts as safetensors (torch_interop.py, by hand from numpy), simba loads
// them strictly through the documented name map (docs/weights.md#pytorch) and its outputs agree
// with PyTorch's; and the reverse, simba's networks saved under PyTorch's names and loaded by
// load_state_dict(strict=True), PyTorch's outputs agreeing with simba's. Bounds, relative to each
// output's scale (max |a - b| / max |reference|): 1e-12 in float64, 1e-6 in float32, except the
// float32 sampled action (1e-5), which float32 itself cannot compute closer (see below).
// Skipped, naming the package, when python3-torch is missing.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/core/random.hpp"
#include "simba/io/named_tensors.hpp"
#include "simba/io/safetensors.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/models/value_head.hpp"

namespace simba {
namespace {

constexpr Index kObs = 5, kAct = 3, kHidden = 32;

// PyTorch's names -> simba's for simba_torch.py's modules with `blocks` residual blocks.
NameMap torch_name_map(const std::string& role, int blocks) {
  NameMap map = {{"encoder.", role + ".encoder."}};
  for (int b = 0; b < blocks; ++b)
    map.push_back({"encoder.blocks." + std::to_string(b) + ".",
                   role + ".encoder.block" + std::to_string(b) + "."});
  if (role == "actor") {
    map.push_back({"mean.", "actor.head.mean."});
    map.push_back({"log_std.", "actor.head.log_std."});
  } else {
    map.push_back({"head.", "critic.head."});
  }
  return map;
}

template <typename Scalar>
struct Networks {
  Networks()
      : actor_encoder(actor, "actor.encoder", kObs, kHidden, 1),
        head(actor, "actor.head", kHidden, kAct),
        critic_encoder(critic, "critic.encoder", kObs + kAct, kHidden, 2),
        value(critic, "critic.head", kHidden) {
    actor.allocate();
    critic.allocate();
  }
  ParameterStore<Scalar> actor;
  SimbaEncoder<Scalar> actor_encoder;
  TanhGaussianHead<Scalar> head;
  ParameterStore<Scalar> critic;
  SimbaEncoder<Scalar> critic_encoder;
  ValueHead<Scalar> value;
};

// A batch-first tensor [B, F] (PyTorch's layout) as simba's F x B matrix, and back.
template <typename Scalar>
Matrix<Scalar> features_by_batch(const NamedTensor& t) {
  Matrix<Scalar> m(t.shape[1], t.shape[0]);
  for (Index b = 0; b < m.cols(); ++b)
    for (Index f = 0; f < m.rows(); ++f)
      m(f, b) = static_cast<Scalar>(tensor_element(t, static_cast<std::size_t>(b * m.rows() + f)));
  return m;
}
template <typename Scalar>
NamedTensor batch_first(const std::string& name, const Matrix<Scalar>& m) {
  // An F x B column-major matrix's storage is already C order [B][F].
  return make_tensor(name, {m.cols(), m.rows()}, m.data(), static_cast<std::size_t>(m.size()));
}

const NamedTensor& find(const std::vector<NamedTensor>& ts, const std::string& name) {
  for (const auto& t : ts)
    if (t.name == name) return t;
  throw std::out_of_range("no tensor '" + name + "'");
}

template <typename Scalar>
double relative_error(const Matrix<Scalar>& ours, const NamedTensor& reference) {
  const Matrix<Scalar> ref = features_by_batch<Scalar>(reference);
  return static_cast<double>((ours - ref).cwiseAbs().maxCoeff()) /
         static_cast<double>(ref.cwiseAbs().maxCoeff());
}

// The interpreter: $SIMBA_INTEROP_PYTHON, else the one CMake was given (Debian's /usr/bin/python3).
std::string python() {
  const char* env = std::getenv("SIMBA_INTEROP_PYTHON");
  return env != nullptr && *env != '\0' ? env : SIMBA_INTEROP_PYTHON;
}

bool have_torch() {
  const std::string command = python() + " -c 'import torch' >/dev/null 2>&1";
  return std::system(command.c_str()) == 0;
}

// Runs torch_interop.py; returns its exit status, its standard output in `out`.
int run_python(const std::string& args, std::string& out) {
  const std::string command = python() + " " + SIMBA_INTEROP_SCRIPT + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string fresh_dir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "simba_interop_" + name;
  const std::string command = "rm -rf '" + dir + "' && mkdir -p '" + dir + "'";
  if (std::system(command.c_str()) != 0) throw std::runtime_error("cannot make " + dir);
  return dir;
}

// simba's outputs on PyTorch's inputs: mean, log_std, tanh(mean), the sampled action and its
// log_prob (noise given), q; each F x B.
template <typename Scalar>
std::vector<std::pair<std::string, Matrix<Scalar>>> simba_outputs(Networks<Scalar>& n,
                                                                  const Matrix<Scalar>& obs,
                                                                  const Matrix<Scalar>& act,
                                                                  const Matrix<Scalar>& noise) {
  const Matrix<Scalar> z = n.actor_encoder.predict(obs);
  n.head.forward(z, noise);
  Matrix<Scalar> input(kObs + kAct, obs.cols());
  input << obs, act;
  const Matrix<Scalar> q = n.value.predict(n.critic_encoder.predict(input));
  return {{"mean", n.head.mean()},
          {"log_std", n.head.log_std()},
          {"deterministic_action", n.head.deterministic(z)},
          {"sampled_action", n.head.action()},
          {"log_prob", n.head.log_prob()},
          {"q", q}};
}

template <typename Scalar>
void torch_to_simba(const char* dtype, double bound) {
  const std::string dir = fresh_dir(std::string("to_simba_") + dtype);
  std::string out;
  ASSERT_EQ(run_python(std::string("export '") + dir + "' " + dtype, out), 0) << out;
  Networks<Scalar> n;
  LoadOptions actor_options, critic_options;
  actor_options.name_map = torch_name_map("actor", 1);
  critic_options.name_map = torch_name_map("critic", 2);
  const LoadReport ra = load_named_tensors(
      n.actor, load_safetensors(dir + "/torch_actor.safetensors").tensors, actor_options);
  load_named_tensors(n.critic, load_safetensors(dir + "/torch_critic.safetensors").tensors,
                     critic_options);
  EXPECT_EQ(ra.loaded.size(), n.actor.groups().size());
  const auto io = load_safetensors(dir + "/torch_io.safetensors").tensors;
  const auto outputs = simba_outputs(n, features_by_batch<Scalar>(find(io, "obs")),
                                     features_by_batch<Scalar>(find(io, "act")),
                                     features_by_batch<Scalar>(find(io, "noise")));
  for (const auto& [name, value] : outputs) {
    const double err = relative_error(value, find(io, name));
    std::printf("torch->simba %s %s %.3e\n", dtype, name.c_str(), err);
    ::testing::Test::RecordProperty(std::string("torch_to_simba_") + name, std::to_string(err));
    // The float32 sampled action amplifies log_std's rounding by std * noise: PyTorch's own float32
    // result is 1.8e-6 from its float64 one here (torch_interop.py, bound()).
    EXPECT_LE(err, name == "sampled_action" && bound > 1e-9 ? 1e-5 : bound) << name;
  }
}

template <typename Scalar>
void simba_to_torch(const char* dtype) {
  // PyTorch's inputs (the export), simba's own networks drawn from a seed, saved under PyTorch's
  // names; PyTorch loads them and compares its outputs with simba's.
  const std::string dir = fresh_dir(std::string("to_torch_") + dtype);
  std::string out;
  ASSERT_EQ(run_python(std::string("export '") + dir + "' " + dtype, out), 0) << out;
  Networks<Scalar> n;
  Rng rng(7);
  n.actor_encoder.reset_parameters(rng);
  n.head.reset_parameters(rng);
  n.critic_encoder.reset_parameters(rng);
  n.value.reset_parameters(rng);
  for (ParameterStore<Scalar>* s : {&n.actor, &n.critic})  // LayerNorm and biases away from 1, 0
    for (std::size_t g = 0; g < s->groups().size(); ++g)
      if (tensor_shape_of(s->group(g)).size() == 1) {
        Matrix<Scalar> noise(s->group(g).rows, 1);
        fill_standard_normal(noise, rng);
        s->value(g) += Scalar(0.2) * noise;
      }
  save_safetensors(dir + "/simba_actor.safetensors",
                   renamed(named_tensors(n.actor), inverted(torch_name_map("actor", 1))));
  save_safetensors(dir + "/simba_critic.safetensors",
                   renamed(named_tensors(n.critic), inverted(torch_name_map("critic", 2))));
  const auto io = load_safetensors(dir + "/torch_io.safetensors").tensors;
  const Matrix<Scalar> obs = features_by_batch<Scalar>(find(io, "obs"));
  const Matrix<Scalar> act = features_by_batch<Scalar>(find(io, "act"));
  const Matrix<Scalar> noise = features_by_batch<Scalar>(find(io, "noise"));
  std::vector<NamedTensor> ours = {batch_first("obs", obs), batch_first("act", act),
                                   batch_first("noise", noise)};
  for (const auto& [name, value] : simba_outputs(n, obs, act, noise))
    ours.push_back(batch_first(name, value));
  save_safetensors(dir + "/simba_io.safetensors", ours);
  out.clear();
  const int status = run_python(std::string("check '") + dir + "' " + dtype, out);
  std::printf("%s", out.c_str());
  ::testing::Test::RecordProperty("simba_to_torch", out);
  EXPECT_EQ(status, 0) << out;
}

class TorchRoundTrip : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!have_torch())
      GTEST_SKIP() << "python3-torch is missing for " << python()
                   << " (apt-get install -y --no-install-recommends python3-torch)";
  }
};

TEST_F(TorchRoundTrip, TorchToSimbaFloat64) { torch_to_simba<double>("float64", 1e-12); }
TEST_F(TorchRoundTrip, TorchToSimbaFloat32) { torch_to_simba<float>("float32", 1e-6); }
TEST_F(TorchRoundTrip, SimbaToTorchFloat64) { simba_to_torch<double>("float64"); }
TEST_F(TorchRoundTrip, SimbaToTorchFloat32) { simba_to_torch<float>("float32"); }

}  // namespace
}  // namespace simba
