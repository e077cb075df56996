// libFuzzer target over the safetensors reader and the named-tensor loader. Every input is read
// from memory and from a stream. A read either succeeds or throws WeightsError; any other
// exception, a crash or a sanitizer report is a finding, and so are:
//   - an input the memory reader accepts and the stream reader refuses or reads differently;
//   - an accepted input that the writer refuses, or whose rewrite reads back as other tensors;
//   - a refused load (strict or lenient, with and without narrowing) that changed its target.
// Accepted loads are undone by loading the target's original tensors.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "safetensors_fuzz_target.hpp"

namespace {

using simba::NamedTensor;
using simba::Safetensors;
using simba::WeightsError;

[[noreturn]] void finding(const char* what) {
  std::fprintf(stderr, "safetensors_fuzz: %s\n", what);
  std::abort();
}

bool same(const Safetensors& a, const Safetensors& b) {
  if (a.metadata != b.metadata || a.tensors.size() != b.tensors.size()) return false;
  for (std::size_t i = 0; i < a.tensors.size(); ++i) {
    const NamedTensor& x = a.tensors[i];
    const NamedTensor& y = b.tensors[i];
    if (x.name != y.name || x.shape != y.shape || x.dtype != y.dtype || x.data != y.data)
      return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static simba::fuzz::WeightsNet net;
  static const std::vector<NamedTensor> original = net.tensors();

  bool from_memory = true;
  Safetensors file;
  try {
    file = simba::read_safetensors(data, size);
  } catch (const WeightsError&) {
    from_memory = false;
  }
  std::stringstream stream(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const Safetensors streamed = simba::read_safetensors(stream);
    if (from_memory && !same(file, streamed)) finding("memory and stream read differently");
    if (!from_memory) file = streamed;  // accepted from a stream: bytes followed the last tensor
  } catch (const WeightsError&) {
    if (from_memory) finding("the stream reader refused what the memory reader accepted");
    return 0;
  }

  try {
    if (!same(simba::read_safetensors(simba::safetensors_bytes(file.tensors, file.metadata)), file))
      finding("a rewritten file reads back as other tensors");
  } catch (const WeightsError&) {
    finding("the writer or the reader refused a rewrite of an accepted file");
  }

  // PyTorch-style names (the seed torch_names.safetensors) reach the network through a map.
  const simba::NameMap torch_names = {
      {"fc1.", "net.fc1."}, {"ln.", "net.ln."}, {"fc2.", "net.fc2."}};
  for (bool strict : {true, false})
    for (bool narrowing : {false, true})
      for (bool mapped : {false, true}) {
        simba::LoadOptions options;
        options.strict = strict;
        options.allow_narrowing = narrowing;
        if (mapped) options.name_map = torch_names;
        const std::vector<NamedTensor> before = net.tensors();
        try {
          simba::load_named_tensors(net.store, net.norm, file.tensors, options);
        } catch (const WeightsError&) {
          if (!net.same_as(before)) finding("a refused load changed its target");
          continue;
        }
        simba::load_named_tensors(net.store, net.norm, original);
        if (!net.same_as(original)) finding("restoring the original tensors failed");
      }
  return 0;
}
