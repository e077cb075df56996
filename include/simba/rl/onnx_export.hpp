// ONNX export of an agent's policy: the deterministic action, for serving with ONNX Runtime
// (io/onnx.hpp has the graph, its operators and its errors; docs/weights.md#onnx).
//
//   simba::save_onnx("policy.onnx", agent);                   // Sac or Td3: actor and RSNorm
//   simba::save_onnx("policy.onnx", agent.actor(), agent.rsnorm(), options);
//
// The model takes raw observations [batch, obs_dim] (float32) and outputs "action" [batch,
// act_dim]: what agent.act(obs, true) returns, tanh of the actor's mean (SAC) or the deterministic
// head's tanh (TD3, DDPG), in [-1, 1] unless OnnxOptions gives bounds. The layout comes from the
// actor's NetworkConfig (arch and depth) and the RSNorm's name and eps; the weights from its named
// tensors, so only the library's tensor names are relied on (docs/weights.md#names-and-layouts).
#pragma once

#include <ostream>
#include <string>
#include <type_traits>
#include <utility>

#include "simba/io/named_tensors.hpp"
#include "simba/io/onnx.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "simba/rl/deterministic_actor.hpp"
#include "simba/rl/networks.hpp"

namespace simba {

// The io layout of a SimBa or MLP actor with this configuration, head and normalisation.
template <typename NormScalar>
OnnxPolicyLayout onnx_layout(const NetworkConfig& config, OnnxHead head,
                             const RunningNorm<NormScalar>& norm) {
  validate(config, "onnx_layout");
  OnnxPolicyLayout layout;
  layout.encoder = config.arch == "simba" ? OnnxEncoder::kSimba : OnnxEncoder::kMlp;
  layout.depth = static_cast<std::int64_t>(config.depth);
  layout.head = head;
  layout.prefix = "actor";
  layout.norm = norm.name();
  layout.norm_eps = norm.eps();
  layout.log_std_min = TanhGaussianHead<double>::kLogStdMin;
  layout.log_std_max = TanhGaussianHead<double>::kLogStdMax;
  return layout;
}

template <typename Scalar, typename NormScalar>
std::string onnx_bytes(const Actor<Scalar>& actor, const RunningNorm<NormScalar>& norm,
                       const OnnxOptions& options = {}) {
  return onnx_policy_bytes(named_tensors(actor.params(), norm),
                           onnx_layout(actor.config(), OnnxHead::kTanhGaussian, norm), options);
}
template <typename Scalar, typename NormScalar>
std::string onnx_bytes(const DeterministicActor<Scalar>& actor, const RunningNorm<NormScalar>& norm,
                       const OnnxOptions& options = {}) {
  return onnx_policy_bytes(named_tensors(actor.params(), norm),
                           onnx_layout(actor.config(), OnnxHead::kDeterministicTanh, norm),
                           options);
}

// An agent with actor() and rsnorm() (Sac, Td3).
template <class Agent>
auto onnx_bytes(const Agent& agent, const OnnxOptions& options = {})
    -> decltype(agent.actor(), agent.rsnorm(), std::string()) {
  return onnx_bytes(agent.actor(), agent.rsnorm(), options);
}

// To a stream (WeightsError kIo if it fails) or atomically to a file (core/atomic_file.hpp;
// WeightsError kIo naming the path).
template <class Policy, typename NormScalar>
void export_onnx(std::ostream& out, const Policy& actor, const RunningNorm<NormScalar>& norm,
                 const OnnxOptions& options = {}) {
  const std::string bytes = onnx_bytes(actor, norm, options);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.flush();
  if (!out) throw WeightsError(WeightsErrorKind::kIo, "<stream>", "cannot write the ONNX model");
}
template <class Agent>
auto export_onnx(std::ostream& out, const Agent& agent, const OnnxOptions& options = {})
    -> decltype(agent.actor(), agent.rsnorm(), void()) {
  export_onnx(out, agent.actor(), agent.rsnorm(), options);
}

template <class Policy, typename NormScalar>
void save_onnx(const std::string& path, const Policy& actor, const RunningNorm<NormScalar>& norm,
               const OnnxOptions& options = {}) {
  const std::string bytes = onnx_bytes(actor, norm, options);
  try {
    write_file_atomically(path, bytes);
  } catch (const std::runtime_error& e) {
    throw WeightsError(WeightsErrorKind::kIo, path, e.what());
  }
}
template <class Agent>
auto save_onnx(const std::string& path, const Agent& agent, const OnnxOptions& options = {})
    -> decltype(agent.actor(), agent.rsnorm(), void()) {
  save_onnx(path, agent.actor(), agent.rsnorm(), options);
}

}  // namespace simba
