// ONNX export of a policy's deterministic action (docs/weights.md#onnx): an ONNX model (opset 17,
// IR version 8, float32) computing, for a batch of raw observations [batch, obs_dim],
//   x = (observation - mean) * inv_std          RSNorm with its statistics folded in as constants
//   z = encoder(x)                              SimBa or the MLP baseline, as simba computes it
//   action = tanh(head(z))                      [batch, act_dim], in (-1, 1)
//   action = action * scale + offset            only when action bounds are given
// and optionally "mean" and "log_std" [batch, act_dim] (a tanh-Gaussian head's pre-tanh mean and
// its log-std, log_std_min + 0.5 (log_std_max - log_std_min) (1 + tanh(raw)), in simba's order of
// operations). The agents act in [-1, 1]^A and each task maps that to its own bounds, so the
// actor knows no bounds: give them (OnnxOptions) to serve a policy that outputs the task's units.
//
// The network comes as named tensors (io/named_tensors.hpp: named_tensors(actor.params(), rsnorm)),
// described by an OnnxPolicyLayout, so this header depends on the library's tensor names and not
// on the networks' classes (rl/onnx_export.hpp fills the layout from an agent's actor):
//   <prefix>.encoder.embed.{weight,bias}, <prefix>.encoder.block<i>.{ln,fc1,fc2}.*, .ln.*   SimBa
//   <prefix>.encoder.fc<i>.{weight,bias}                                                MLP
//   <prefix>.head.mean.*, <prefix>.head.log_std.*      tanh-Gaussian head (SAC)
//   <prefix>.head.{weight,bias}                        deterministic tanh head (TD3, DDPG)
//   <norm>.mean, <norm>.var (and <norm>.count, unused)  RSNorm statistics
// Every tensor the layout needs must be given with its shape (widths are read off the tensors and
// checked against each other), every tensor under "<prefix>." must be used (a depth or an
// architecture that does not match the weights is refused, not exported short), and tensors under
// other names (a critic's, log_alpha) are ignored. Tensors of any float dtype are converted to
// float32 (round to nearest); a value that is not finite in float32 is refused.
//
// Operators: Gemm (transB = 1, the weight kept [out, in] as simba and PyTorch store it), Relu,
// Add, Sub, Mul, Tanh, LayerNormalization (axis -1, epsilon = simba's LayerNorm eps, biased
// variance with eps inside the square root: exactly simba's LayerNorm). RSNorm's constants are
// simba's own: mean and 1 / sqrt(var + eps) rounded once to float32, applied as (x - mean) *
// inv_std, the order RunningNorm computes in.
//
// Errors: WeightsError (io/tensor.hpp) kName for a missing, duplicated or unused tensor, kShape for
// a shape that does not fit, kDtype for a non-float tensor, kValue for a value not finite in
// float32, kIo when the stream or the file cannot be written; std::invalid_argument for options
// that make no sense (bounds of the wrong length, not finite, or low >= high; a negative depth).
// Nothing is written unless the whole model was built. The writer is io/protobuf.hpp (no
// libprotobuf).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <ostream>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "simba/core/atomic_file.hpp"
#include "simba/io/protobuf.hpp"
#include "simba/io/tensor.hpp"

namespace simba {

enum class OnnxEncoder { kSimba, kMlp };
enum class OnnxHead { kTanhGaussian, kDeterministicTanh };

// What the named tensors are: which encoder and head, under which names, with which constants of
// the layers (the defaults are the library's: SimbaEncoder's LayerNorm eps, RunningNorm's eps,
// TanhGaussianHead's log-std range).
struct OnnxPolicyLayout {
  OnnxEncoder encoder = OnnxEncoder::kSimba;
  std::int64_t depth = 1;       // SimBa: residual blocks (>= 0); MLP: Linear+ReLU layers (>= 1)
  bool pre_layer_norm = true;   // SimbaEncoderOptions' ablation flags
  bool post_layer_norm = true;  //
  bool residual = true;         //
  OnnxHead head = OnnxHead::kTanhGaussian;
  std::string prefix = "actor";  // "<prefix>.encoder.*", "<prefix>.head.*"
  std::string norm = "rsnorm";   // "<norm>.mean", "<norm>.var"; empty: no normalisation
  double norm_eps = 1e-8;        // RunningNorm's eps
  double layer_norm_eps = 1e-6;  // LayerNorm's eps
  double log_std_min = -10.0;    // TanhGaussianHead::kLogStdMin
  double log_std_max = 2.0;      // TanhGaussianHead::kLogStdMax
};

// What the model outputs, beyond the action in [-1, 1].
struct OnnxOptions {
  // Both empty (the action in (-1, 1)) or both act_dim long, finite, low < high: the action is then
  // mapped affinely onto [low, high] (action * (high - low) / 2 + (high + low) / 2).
  std::vector<double> action_low, action_high;
  bool mean_and_log_std = false;  // also output "mean" and "log_std" (tanh-Gaussian head only)
  std::string graph_name = "simba_policy";
  std::vector<std::pair<std::string, std::string>> metadata;  // ModelProto.metadata_props
};

inline constexpr std::int64_t kOnnxOpset = 17;
inline constexpr std::int64_t kOnnxIrVersion = 8;

namespace detail {
namespace onnx {

// Field numbers and enum values of onnx.proto (onnx 1.12).
enum : std::uint32_t {
  kModelIrVersion = 1,
  kModelProducerName = 2,
  kModelDocString = 6,
  kModelGraph = 7,
  kModelOpsetImport = 8,
  kModelMetadataProps = 14,
  kOpsetDomain = 1,
  kOpsetVersion = 2,
  kEntryKey = 1,
  kEntryValue = 2,
  kGraphNode = 1,
  kGraphName = 2,
  kGraphInitializer = 5,
  kGraphDocString = 10,
  kGraphInput = 11,
  kGraphOutput = 12,
  kNodeInput = 1,
  kNodeOutput = 2,
  kNodeName = 3,
  kNodeOpType = 4,
  kNodeAttribute = 5,
  kAttrName = 1,
  kAttrF = 2,
  kAttrI = 3,
  kAttrType = 20,
  kAttrTypeFloat = 1,
  kAttrTypeInt = 2,
  kTensorDims = 1,
  kTensorDataType = 2,
  kTensorName = 8,
  kTensorRawData = 9,
  kDataTypeFloat = 1,
  kValueInfoName = 1,
  kValueInfoType = 2,
  kTypeTensorType = 1,
  kTypeTensorElemType = 1,
  kTypeTensorShape = 2,
  kShapeDim = 1,
  kDimValue = 1,
  kDimParam = 2,
};

struct Attribute {
  std::string name;
  bool is_float = false;
  float f = 0;
  std::int64_t i = 0;
};

// The graph being built: nodes, initializers and the tensors taken from the input.
class GraphBuilder {
 public:
  GraphBuilder(const std::vector<NamedTensor>& tensors, std::string source)
      : source_(std::move(source)) {
    for (const NamedTensor& t : tensors)
      if (!by_name_.emplace(t.name, &t).second)
        fail(WeightsErrorKind::kName, "tensor '" + t.name + "' is given twice");
  }

  [[noreturn]] void fail(WeightsErrorKind kind, const std::string& detail) const {
    throw WeightsError(kind, source_, detail);
  }

  bool has(const std::string& name) const { return by_name_.count(name) != 0; }

  // The shape of tensor `name`, checked against `shape` (-1: any extent); WeightsError kName if it
  // is not given, kShape if it does not fit. Does not mark the tensor used.
  std::vector<std::int64_t> shape_of(const std::string& name,
                                     const std::vector<std::int64_t>& shape,
                                     const std::string& what) const {
    const auto it = by_name_.find(name);
    if (it == by_name_.end())
      fail(WeightsErrorKind::kName,
           "the policy needs tensor '" + name + "' (" + what + "), which is not given");
    const NamedTensor& t = *it->second;
    bool fits = t.shape.size() == shape.size();
    for (std::size_t d = 0; fits && d < shape.size(); ++d)
      fits = shape[d] < 0 || shape[d] == t.shape[d];
    if (!fits) {
      std::string expected = "[";
      for (std::size_t d = 0; d < shape.size(); ++d)
        expected += (d ? ", " : "") + (shape[d] < 0 ? std::string("?") : std::to_string(shape[d]));
      fail(WeightsErrorKind::kShape, "tensor '" + name + "' (" + what + ") has shape " +
                                         shape_string(t.shape) + ", the policy needs " + expected +
                                         "]");
    }
    return t.shape;
  }

  // The elements of tensor `name` (of exactly `shape`) as doubles, each finite in float32; marks
  // the tensor used.
  std::vector<double> values(const std::string& name, const std::vector<std::int64_t>& shape,
                             const std::string& what) {
    shape_of(name, shape, what);
    const NamedTensor& t = *by_name_.at(name);
    if (!is_float_dtype(t.dtype))
      fail(WeightsErrorKind::kDtype,
           "tensor '" + name + "' is " + dtype_name(t.dtype) + ", not a float dtype");
    const std::size_t n = t.numel();
    std::vector<double> out(n);
    for (std::size_t i = 0; i < n; ++i) {
      out[i] = tensor_element(t, i);
      if (!std::isfinite(static_cast<float>(out[i])))
        fail(WeightsErrorKind::kValue, "tensor '" + name + "' element " + std::to_string(i) +
                                           " is " + number_text(out[i]) +
                                           ", not finite in float32");
    }
    used_.insert(name);
    return out;
  }

  static std::vector<float> to_float(const std::vector<double>& v) {
    return std::vector<float>(v.begin(), v.end());
  }

  // Adds tensor `name` (of exactly `shape`) as an initializer; returns its value name.
  std::string weight(const std::string& name, const std::vector<std::int64_t>& shape,
                     const std::string& what) {
    return constant(name, shape, to_float(values(name, shape, what)));
  }

  // An initializer from values computed here.
  std::string constant(const std::string& name, const std::vector<std::int64_t>& shape,
                       const std::vector<float>& data) {
    ProtoWriter t;
    for (std::int64_t d : shape) t.int64(kTensorDims, d);
    t.int64(kTensorDataType, kDataTypeFloat);
    t.string(kTensorName, name);
    std::string raw(data.size() * 4, '\0');
    for (std::size_t i = 0; i < data.size(); ++i) {
      std::uint32_t bits = 0;
      std::memcpy(&bits, &data[i], 4);
      for (int b = 0; b < 4; ++b) raw[4 * i + b] = static_cast<char>((bits >> (8 * b)) & 0xffu);
    }
    t.bytes(kTensorRawData, raw.data(), raw.size());
    graph_.message(kGraphInitializer, t);
    return name;
  }

  std::string node(const std::string& op, const std::vector<std::string>& inputs,
                   const std::string& output, const std::vector<Attribute>& attributes = {}) {
    ProtoWriter n;
    for (const std::string& in : inputs) n.string(kNodeInput, in);
    n.string(kNodeOutput, output);
    n.string(kNodeName, output);
    n.string(kNodeOpType, op);
    for (const Attribute& a : attributes) {
      ProtoWriter w;
      w.string(kAttrName, a.name);
      if (a.is_float)
        w.float32(kAttrF, a.f);
      else
        w.int64(kAttrI, a.i);
      w.int64(kAttrType, a.is_float ? kAttrTypeFloat : kAttrTypeInt);
      n.message(kNodeAttribute, w);
    }
    nodes_.message(kGraphNode, n);
    return output;
  }

  // y = x W^T + b for W [out, in] (simba's and PyTorch's layout); returns y's name.
  std::string linear(const std::string& x, const std::string& layer, std::int64_t in,
                     std::int64_t out, const std::string& y) {
    const std::string w = weight(layer + ".weight", {out, in}, "Linear weight [out, in]");
    const std::string b = weight(layer + ".bias", {out}, "Linear bias [out]");
    return node("Gemm", {x, w, b}, y, {{"transB", false, 0, 1}});
  }

  std::string layer_norm(const std::string& x, const std::string& layer, std::int64_t dim,
                         double eps) {
    const std::string s = weight(layer + ".weight", {dim}, "LayerNorm scale [dim]");
    const std::string b = weight(layer + ".bias", {dim}, "LayerNorm bias [dim]");
    return node("LayerNormalization", {x, s, b}, layer,
                {{"axis", false, 0, -1}, {"epsilon", true, static_cast<float>(eps), 0}});
  }

  // Every given tensor under `prefix` not used by the graph, listed (at most 8 names).
  void refuse_unused(const std::string& prefix, const std::string& layout) const {
    std::vector<std::string> unused;
    for (const auto& entry : by_name_)
      if (entry.first.compare(0, prefix.size(), prefix) == 0 && used_.count(entry.first) == 0)
        unused.push_back(entry.first);
    if (unused.empty()) return;
    std::string list;
    for (std::size_t i = 0; i < unused.size() && i < 8; ++i)
      list += (i ? ", '" : "'") + unused[i] + "'";
    if (unused.size() > 8) list += " and " + std::to_string(unused.size() - 8) + " more";
    fail(WeightsErrorKind::kName,
         "tensors " + list + " are not part of " + layout +
             " (a depth or architecture that does not match the weights?)");
  }

  static ProtoWriter value_info(const std::string& name, std::int64_t features) {
    ProtoWriter batch, width, shape, tensor, type, info;
    batch.string(kDimParam, "batch");
    width.int64(kDimValue, features);
    shape.message(kShapeDim, batch);
    shape.message(kShapeDim, width);
    tensor.int64(kTypeTensorElemType, kDataTypeFloat);
    tensor.message(kTypeTensorShape, shape);
    type.message(kTypeTensorType, tensor);
    info.string(kValueInfoName, name);
    info.message(kValueInfoType, type);
    return info;
  }

  // The ModelProto: graph (nodes, name, initializers, doc, inputs, outputs) inside the model.
  std::string model(const std::string& graph_name, const std::string& doc,
                    const std::vector<std::pair<std::string, std::int64_t>>& inputs,
                    const std::vector<std::pair<std::string, std::int64_t>>& outputs,
                    const std::vector<std::pair<std::string, std::string>>& metadata) const {
    // Nodes and initializers were written as whole fields into their own writers: splice them.
    std::string body = nodes_.bytes();
    ProtoWriter tail;
    tail.string(kGraphName, graph_name);
    body += tail.bytes();
    body += graph_.bytes();
    ProtoWriter rest;
    rest.string(kGraphDocString, doc);
    for (const auto& in : inputs) rest.message(kGraphInput, value_info(in.first, in.second));
    for (const auto& out : outputs) rest.message(kGraphOutput, value_info(out.first, out.second));
    body += rest.bytes();
    if (body.size() > kMaxProtoBytes)
      fail(WeightsErrorKind::kValue, "the graph would take " + std::to_string(body.size()) +
                                         " bytes, over protobuf's 2 GiB limit");

    ProtoWriter m, opset;
    m.int64(kModelIrVersion, kOnnxIrVersion);
    m.string(kModelProducerName, "simba");
    m.string(kModelDocString, doc);
    m.bytes(kModelGraph, body.data(), body.size());
    opset.string(kOpsetDomain, "");
    opset.int64(kOpsetVersion, kOnnxOpset);
    m.message(kModelOpsetImport, opset);
    for (const auto& kv : metadata) {
      ProtoWriter e;
      e.string(kEntryKey, kv.first);
      e.string(kEntryValue, kv.second);
      m.message(kModelMetadataProps, e);
    }
    return m.bytes();
  }

 private:
  static std::string number_text(double v) {
    if (std::isnan(v)) return "NaN";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.9g", v);
    return buffer;
  }

  std::string source_;
  std::map<std::string, const NamedTensor*> by_name_;
  std::set<std::string> used_;
  ProtoWriter nodes_, graph_;  // GraphProto.node fields; GraphProto.initializer fields
};

inline void check_options(const OnnxPolicyLayout& layout, const OnnxOptions& options) {
  const auto bad = [](const std::string& what) {
    throw std::invalid_argument("ONNX export: " + what);
  };
  if (layout.encoder == OnnxEncoder::kSimba ? layout.depth < 0 : layout.depth < 1)
    bad(layout.encoder == OnnxEncoder::kSimba ? "a SimBa encoder's depth must be >= 0"
                                              : "an MLP encoder's depth must be >= 1");
  if (layout.prefix.empty()) bad("the layout's prefix is empty");
  if (!(layout.norm_eps >= 0 && std::isfinite(layout.norm_eps)))
    bad("norm_eps must be non-negative and finite");
  if (!(layout.layer_norm_eps > 0 && std::isfinite(layout.layer_norm_eps)))
    bad("layer_norm_eps must be positive and finite");
  if (!(std::isfinite(layout.log_std_min) && std::isfinite(layout.log_std_max) &&
        layout.log_std_min < layout.log_std_max))
    bad("log_std_min < log_std_max, both finite, is required");
  if (options.action_low.size() != options.action_high.size())
    bad("action_low has " + std::to_string(options.action_low.size()) + " entries, action_high " +
        std::to_string(options.action_high.size()));
  for (std::size_t i = 0; i < options.action_low.size(); ++i)
    if (!(std::isfinite(options.action_low[i]) && std::isfinite(options.action_high[i]) &&
          options.action_low[i] < options.action_high[i]))
      bad("action bounds [" + std::to_string(options.action_low[i]) + ", " +
          std::to_string(options.action_high[i]) + "] of action " + std::to_string(i) +
          " are not finite with low < high");
  if (options.mean_and_log_std && layout.head != OnnxHead::kTanhGaussian)
    bad("mean_and_log_std needs a tanh-Gaussian head; a deterministic head has no log-std");
  if (options.graph_name.empty()) bad("the graph name is empty");
}

}  // namespace onnx
}  // namespace detail

// The ONNX model's bytes (a serialised ModelProto). `source` names the tensors in errors.
inline std::string onnx_policy_bytes(const std::vector<NamedTensor>& tensors,
                                     const OnnxPolicyLayout& layout,
                                     const OnnxOptions& options = {},
                                     const std::string& source = "<tensors>") {
  using detail::onnx::Attribute;
  detail::onnx::check_options(layout, options);
  detail::onnx::GraphBuilder g(tensors, source);
  const std::string enc = layout.prefix + ".encoder";
  const std::string head = layout.prefix + ".head";

  // Widths: the observation's and the hidden one from the first Linear's weight [hidden, obs].
  const std::string first = layout.encoder == OnnxEncoder::kSimba ? enc + ".embed" : enc + ".fc0";
  const std::vector<std::int64_t> first_shape =
      g.shape_of(first + ".weight", {-1, -1}, "the encoder's first Linear weight [hidden, obs]");
  const std::int64_t hidden = first_shape[0], obs_dim = first_shape[1];

  std::string h = "observation";
  if (!layout.norm.empty()) {
    // RunningNorm::refresh(): mean and 1 / sqrt(var + eps) in double, each rounded to float once.
    const std::vector<double> mean =
        g.values(layout.norm + ".mean", {obs_dim}, "RSNorm mean [obs_dim]");
    const std::vector<double> var =
        g.values(layout.norm + ".var", {obs_dim}, "RSNorm variance [obs_dim]");
    std::vector<float> inv_std(var.size());
    for (std::size_t i = 0; i < var.size(); ++i) {
      if (!(var[i] >= 0))
        g.fail(WeightsErrorKind::kValue,
               "tensor '" + layout.norm + ".var' element " + std::to_string(i) + " is negative");
      inv_std[i] = static_cast<float>(1.0 / std::sqrt(var[i] + layout.norm_eps));
      if (!std::isfinite(inv_std[i]))
        g.fail(WeightsErrorKind::kValue, "RSNorm's 1 / sqrt(var + eps) of feature " +
                                             std::to_string(i) + " is not finite in float32");
    }
    const std::string m = g.constant(layout.norm + ".mean", {obs_dim}, g.to_float(mean));
    const std::string s = g.constant(layout.norm + ".inv_std", {obs_dim}, inv_std);
    h = g.node("Mul", {g.node("Sub", {h, m}, layout.norm + ".centered"), s}, layout.norm);
  }

  std::string layout_text;
  if (layout.encoder == OnnxEncoder::kSimba) {
    h = g.linear(h, enc + ".embed", obs_dim, hidden, enc + ".embed");
    for (std::int64_t b = 0; b < layout.depth; ++b) {
      const std::string block = enc + ".block" + std::to_string(b);
      std::string branch = h;
      if (layout.pre_layer_norm)
        branch = g.layer_norm(branch, block + ".ln", hidden, layout.layer_norm_eps);
      const std::int64_t expanded =
          g.shape_of(block + ".fc1.weight", {-1, hidden},
                     "a block's fc1 weight [expansion * hidden, hidden]")[0];
      branch = g.linear(branch, block + ".fc1", hidden, expanded, block + ".fc1");
      branch = g.node("Relu", {branch}, block + ".relu");
      branch = g.linear(branch, block + ".fc2", expanded, hidden, block + ".fc2");
      h = layout.residual ? g.node("Add", {h, branch}, block) : branch;
    }
    if (layout.post_layer_norm) h = g.layer_norm(h, enc + ".ln", hidden, layout.layer_norm_eps);
    layout_text = "a SimBa encoder of " + std::to_string(layout.depth) + " block(s)";
  } else {
    for (std::int64_t l = 0; l < layout.depth; ++l) {
      const std::string fc = enc + ".fc" + std::to_string(l);
      h = g.linear(h, fc, l == 0 ? obs_dim : hidden, hidden, fc);
      h = g.node("Relu", {h}, enc + ".relu" + std::to_string(l));
    }
    layout_text = "an MLP encoder of " + std::to_string(layout.depth) + " layer(s)";
  }

  // The head: the action width from its weight.
  const std::string mean_layer = layout.head == OnnxHead::kTanhGaussian ? head + ".mean" : head;
  const std::int64_t act_dim =
      g.shape_of(mean_layer + ".weight", {-1, hidden}, "the head's weight [act_dim, hidden]")[0];
  if (!options.action_low.empty() && options.action_low.size() != static_cast<std::size_t>(act_dim))
    throw std::invalid_argument("ONNX export: action bounds have " +
                                std::to_string(options.action_low.size()) +
                                " entries, the policy has " + std::to_string(act_dim) + " actions");
  const std::string mean =
      g.linear(h, mean_layer, hidden, act_dim,
               layout.head == OnnxHead::kTanhGaussian ? std::string("mean") : head + ".linear");
  std::vector<std::pair<std::string, std::int64_t>> outputs;
  const bool scaled = !options.action_low.empty();
  std::string action = g.node("Tanh", {mean}, scaled ? head + ".tanh" : "action");
  if (scaled) {
    std::vector<float> scale(static_cast<std::size_t>(act_dim)), offset(scale.size());
    for (std::size_t i = 0; i < scale.size(); ++i) {
      scale[i] = static_cast<float>(0.5 * (options.action_high[i] - options.action_low[i]));
      offset[i] = static_cast<float>(0.5 * (options.action_high[i] + options.action_low[i]));
    }
    const std::string s = g.constant("action.scale", {act_dim}, scale);
    const std::string o = g.constant("action.offset", {act_dim}, offset);
    action = g.node("Add", {g.node("Mul", {action, s}, "action.scaled"), o}, "action");
  }
  outputs.push_back({action, act_dim});
  if (layout.head == OnnxHead::kTanhGaussian) {
    // log_std's tensors belong to the head whether or not it is output.
    const std::string raw = g.linear(h, head + ".log_std", hidden, act_dim, head + ".log_std");
    if (options.mean_and_log_std) {
      const double half_range = 0.5 * (layout.log_std_max - layout.log_std_min);
      const std::string one = g.constant("log_std.one", {}, {1.0f});
      const std::string hr = g.constant("log_std.half_range", {}, {static_cast<float>(half_range)});
      const std::string lo =
          g.constant("log_std.min", {}, {static_cast<float>(layout.log_std_min)});
      const std::string t = g.node("Tanh", {raw}, head + ".log_std.tanh");
      const std::string p = g.node("Add", {one, t}, head + ".log_std.plus_one");
      const std::string s = g.node("Mul", {hr, p}, head + ".log_std.scaled");
      g.node("Add", {lo, s}, "log_std");
      outputs.push_back({"mean", act_dim});
      outputs.push_back({"log_std", act_dim});
    }
  }
  g.refuse_unused(layout.prefix + ".", layout_text + (layout.head == OnnxHead::kTanhGaussian
                                                          ? " with a tanh-Gaussian head"
                                                          : " with a deterministic tanh head"));

  const std::string doc = "simba policy: observation [batch, " + std::to_string(obs_dim) +
                          "] (raw" + (layout.norm.empty() ? "" : "; RSNorm folded in") + ") -> " +
                          layout_text + " -> action [batch, " + std::to_string(act_dim) +
                          "] = tanh(mean)" +
                          (scaled ? " mapped onto the given bounds" : " in [-1, 1]") +
                          (options.mean_and_log_std ? "; also mean and log_std" : "");
  return g.model(options.graph_name, doc, {{"observation", obs_dim}}, outputs, options.metadata);
}

// Writes the model to `out`. WeightsError kIo (source `name`) if the stream fails.
inline void write_onnx_policy(std::ostream& out, const std::vector<NamedTensor>& tensors,
                              const OnnxPolicyLayout& layout, const OnnxOptions& options = {},
                              const std::string& name = "<stream>") {
  const std::string bytes = onnx_policy_bytes(tensors, layout, options);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.flush();
  if (!out) throw WeightsError(WeightsErrorKind::kIo, name, "cannot write the ONNX model");
}

// Writes the model to `path` atomically (core/atomic_file.hpp): `path` holds the old content or
// the whole model, never part of it. WeightsError kIo naming the path and the system's reason.
inline void save_onnx_policy(const std::string& path, const std::vector<NamedTensor>& tensors,
                             const OnnxPolicyLayout& layout, const OnnxOptions& options = {}) {
  const std::string bytes = onnx_policy_bytes(tensors, layout, options);
  try {
    write_file_atomically(path, bytes);
  } catch (const std::runtime_error& e) {
    throw WeightsError(WeightsErrorKind::kIo, path, e.what());
  }
}

}  // namespace simba
