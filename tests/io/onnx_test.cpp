// ONNX export without the ecosystem's tools (those checks are tests/interop/onnx_export_test.cpp):
// the protobuf wire encoding byte for byte, the model's fixed fields, and every refusal with its
// kind and message, a refused save leaving the file as it was.
#include "simba/io/onnx.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/core/random.hpp"
#include "simba/io/named_tensors.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/models/deterministic_tanh_head.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "support/weights_refusal.hpp"

namespace simba {
namespace {

using testing::refusal;

std::string hex(const std::string& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) {
    if (!out.empty()) out += ' ';
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

TEST(ProtoWriter, EncodesTheWireFormat) {
  ProtoWriter w;
  w.uint64(1, 150);  // protobuf's own example: 08 96 01
  EXPECT_EQ(hex(w.bytes()), "08 96 01");
  ProtoWriter n;
  n.int64(2, -1);  // a negative int64: ten bytes of two's complement
  EXPECT_EQ(hex(n.bytes()), "10 ff ff ff ff ff ff ff ff ff 01");
  ProtoWriter s;
  s.string(2, "testing");  // 12 07 74 65 73 74 69 6e 67
  EXPECT_EQ(hex(s.bytes()), "12 07 74 65 73 74 69 6e 67");
  ProtoWriter f;
  f.float32(2, 1.0f);  // wire type 5: 15, then 0x3f800000 little-endian
  EXPECT_EQ(hex(f.bytes()), "15 00 00 80 3f");
  ProtoWriter outer;
  outer.message(3, w);  // 1a 03 08 96 01
  EXPECT_EQ(hex(outer.bytes()), "1a 03 08 96 01");
  ProtoWriter big;
  big.uint64(1 << 20, 0);  // a field number needing a multi-byte key
  EXPECT_EQ(hex(big.bytes()), "80 80 80 04 00");
  EXPECT_THROW(w.uint64(0, 1), std::invalid_argument);
  EXPECT_THROW(w.uint64(std::uint32_t{1} << 29, 1), std::invalid_argument);
  EXPECT_EQ(hex(w.bytes()), "08 96 01");  // unchanged by the refusals
}

// A SimBa actor (2 blocks) and an RSNorm as named tensors.
std::vector<NamedTensor> simba_actor(Index blocks = 2) {
  ParameterStore<float> store;
  SimbaEncoder<float> encoder(store, "actor.encoder", 3, 8, blocks);
  TanhGaussianHead<float> head(store, "actor.head", 8, 2);
  store.allocate();
  Rng rng(3);
  encoder.reset_parameters(rng);
  head.reset_parameters(rng);
  RunningNorm<float> norm("rsnorm", 3);
  Matrix<float> batch(3, 4);
  fill_standard_normal(batch, rng);
  norm.update(batch);
  return named_tensors(store, norm);
}

NamedTensor& find(std::vector<NamedTensor>& ts, const std::string& name) {
  for (auto& t : ts)
    if (t.name == name) return t;
  throw std::out_of_range(name);
}

OnnxPolicyLayout simba_layout(std::int64_t depth = 2) {
  OnnxPolicyLayout l;
  l.depth = depth;
  return l;
}

TEST(OnnxExport, WritesAnOpset17ModelDeterministically) {
  const std::vector<NamedTensor> tensors = simba_actor();
  const std::string bytes = onnx_policy_bytes(tensors, simba_layout());
  // ModelProto.ir_version = 8 first; the opset import {domain "", version 17} somewhere after.
  EXPECT_EQ(hex(bytes.substr(0, 2)), "08 08");
  EXPECT_NE(bytes.find(std::string("\x42\x04\x0a\x00\x10\x11", 6)), std::string::npos);
  for (const char* name : {"observation", "action", "LayerNormalization", "Gemm", "rsnorm.inv_std",
                           "actor.encoder.block1.fc2.weight", "actor.head.mean.bias"})
    EXPECT_NE(bytes.find(name), std::string::npos) << name;
  EXPECT_EQ(bytes.find("rsnorm.count"), std::string::npos);  // not needed by the graph
  EXPECT_EQ(onnx_policy_bytes(tensors, simba_layout()), bytes);
  std::ostringstream out;
  write_onnx_policy(out, tensors, simba_layout());
  EXPECT_EQ(out.str(), bytes);
}

TEST(OnnxExport, EveryLayoutOfTheLibraryExports) {
  ParameterStore<double> store;
  MlpEncoder<double> encoder(store, "actor.encoder", 3, 8, 2);
  DeterministicTanhHead<double> head(store, "actor.head", 8, 2);
  store.allocate();
  OnnxPolicyLayout layout;
  layout.encoder = OnnxEncoder::kMlp;
  layout.depth = 2;
  layout.head = OnnxHead::kDeterministicTanh;
  layout.norm = "";
  OnnxOptions options;
  options.action_low = {-2, 0};
  options.action_high = {2, 1};
  const std::string bytes = onnx_policy_bytes(named_tensors(store), layout, options);
  EXPECT_NE(bytes.find("action.offset"), std::string::npos);
  EXPECT_EQ(bytes.find("LayerNormalization"), std::string::npos);
  EXPECT_EQ(bytes.find("rsnorm"), std::string::npos);
  OnnxPolicyLayout zero_blocks = simba_layout(0);
  EXPECT_NO_THROW(onnx_policy_bytes(simba_actor(0), zero_blocks));
}

TEST(OnnxExport, RefusesWeightsThatDoNotFitTheLayout) {
  const std::vector<NamedTensor> tensors = simba_actor();
  using Kind = WeightsErrorKind;
  struct Case {
    std::vector<NamedTensor> tensors;
    OnnxPolicyLayout layout;
    Kind kind;
    std::string message;
  };
  std::vector<Case> cases;
  cases.push_back({tensors, simba_layout(3), Kind::kName,
                   "needs tensor 'actor.encoder.block2.ln.weight' (LayerNorm scale [dim]), which "
                   "is not given"});
  cases.push_back({tensors, simba_layout(1), Kind::kName,
                   "'actor.encoder.block1.fc1.bias', 'actor.encoder.block1.fc1.weight', "
                   "'actor.encoder.block1.fc2.bias'"});
  OnnxPolicyLayout mlp = simba_layout();
  mlp.encoder = OnnxEncoder::kMlp;
  cases.push_back({tensors, mlp, Kind::kName, "needs tensor 'actor.encoder.fc0.weight'"});
  OnnxPolicyLayout deterministic = simba_layout();
  deterministic.head = OnnxHead::kDeterministicTanh;
  cases.push_back({tensors, deterministic, Kind::kName, "needs tensor 'actor.head.weight'"});
  OnnxPolicyLayout other_norm = simba_layout();
  other_norm.norm = "obs_norm";
  cases.push_back({tensors, other_norm, Kind::kName, "needs tensor 'obs_norm.mean'"});

  std::vector<NamedTensor> shape = tensors;
  find(shape, "actor.encoder.block0.fc2.weight") = make_tensor(
      "actor.encoder.block0.fc2.weight", {8, 31}, std::vector<float>(8 * 31, 0.f).data(), 8 * 31);
  cases.push_back({shape, simba_layout(), Kind::kShape,
                   "tensor 'actor.encoder.block0.fc2.weight' (Linear weight [out, in]) has shape "
                   "[8, 31], the policy needs [8, 32]"});
  std::vector<NamedTensor> norm_shape = tensors;
  find(norm_shape, "rsnorm.var") =
      make_tensor("rsnorm.var", {4}, std::vector<double>(4, 1.0).data(), 4);
  cases.push_back({norm_shape, simba_layout(), Kind::kShape,
                   "tensor 'rsnorm.var' (RSNorm variance [obs_dim]) has shape [4], the policy "
                   "needs [3]"});
  std::vector<NamedTensor> dtype = tensors;
  NamedTensor& bias = find(dtype, "actor.head.mean.bias");
  bias.dtype = DType::kI64;  // two int64 elements, 16 bytes
  bias.data.assign(16, 0);
  cases.push_back({dtype, simba_layout(), Kind::kDtype,
                   "tensor 'actor.head.mean.bias' is I64, not a float dtype"});
  std::vector<NamedTensor> nan = tensors;
  const float bad[2] = {0.f, std::numeric_limits<float>::quiet_NaN()};
  find(nan, "actor.head.log_std.bias") = make_tensor("actor.head.log_std.bias", {2}, bad, 2);
  cases.push_back({nan, simba_layout(), Kind::kValue,
                   "tensor 'actor.head.log_std.bias' element 1 is NaN, not finite in float32"});
  std::vector<NamedTensor> huge = tensors;
  const double too_big[3] = {0, 1e300, 0};
  find(huge, "rsnorm.mean") = make_tensor("rsnorm.mean", {3}, too_big, 3);
  cases.push_back({huge, simba_layout(), Kind::kValue,
                   "tensor 'rsnorm.mean' element 1 is 1e+300, not finite in float32"});
  std::vector<NamedTensor> negative = tensors;
  const double var[3] = {1, -0.5, 1};
  find(negative, "rsnorm.var") = make_tensor("rsnorm.var", {3}, var, 3);
  cases.push_back(
      {negative, simba_layout(), Kind::kValue, "tensor 'rsnorm.var' element 1 is negative"});
  std::vector<NamedTensor> twice = tensors;
  twice.push_back(tensors.front());
  cases.push_back(
      {twice, simba_layout(), Kind::kName, "tensor 'actor.encoder.embed.weight' is given twice"});

  const std::string path = ::testing::TempDir() + "simba_onnx_refusal.onnx";
  { std::ofstream(path) << "before"; }
  for (const Case& c : cases) {
    const WeightsError e = refusal([&] { save_onnx_policy(path, c.tensors, c.layout); });
    EXPECT_EQ(e.kind(), c.kind) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
    std::ifstream in(path);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "before");
  }
}

TEST(OnnxExport, RefusesOptionsThatMakeNoSense) {
  const std::vector<NamedTensor> tensors = simba_actor();
  const auto message = [&](const OnnxPolicyLayout& layout, const OnnxOptions& options) {
    try {
      onnx_policy_bytes(tensors, layout, options);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no std::invalid_argument");
  };
  OnnxOptions length;
  length.action_low = {-1};
  length.action_high = {1, 1};
  EXPECT_EQ(message(simba_layout(), length),
            "ONNX export: action_low has 1 entries, action_high 2");
  OnnxOptions act_dim;
  act_dim.action_low = {-1, -1, -1};
  act_dim.action_high = {1, 1, 1};
  EXPECT_EQ(message(simba_layout(), act_dim),
            "ONNX export: action bounds have 3 entries, the policy has 2 actions");
  OnnxOptions reversed;
  reversed.action_low = {-1, 1};
  reversed.action_high = {1, 1};
  EXPECT_NE(message(simba_layout(), reversed).find("of action 1 are not finite with low < high"),
            std::string::npos);
  OnnxPolicyLayout deterministic = simba_layout();
  deterministic.head = OnnxHead::kDeterministicTanh;
  OnnxOptions extra;
  extra.mean_and_log_std = true;
  EXPECT_NE(message(deterministic, extra).find("mean_and_log_std needs a tanh-Gaussian head"),
            std::string::npos);
  EXPECT_EQ(message(simba_layout(-1), {}), "ONNX export: a SimBa encoder's depth must be >= 0");
}

TEST(OnnxExport, AnUnwritableDestinationIsAnIoError) {
  const std::vector<NamedTensor> tensors = simba_actor();
  const WeightsError e =
      refusal([&] { save_onnx_policy("/nonexistent_dir/policy.onnx", tensors, simba_layout()); });
  EXPECT_EQ(e.kind(), WeightsErrorKind::kIo);
  EXPECT_EQ(e.source(), "/nonexistent_dir/policy.onnx");
  std::ostringstream failed;
  failed.setstate(std::ios::badbit);
  EXPECT_EQ(refusal([&] { write_onnx_policy(failed, tensors, simba_layout()); }).kind(),
            WeightsErrorKind::kIo);
}

}  // namespace
}  // namespace simba
