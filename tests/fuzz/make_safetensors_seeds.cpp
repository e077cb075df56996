// Writes the safetensors fuzzer's seed corpus into the directory given as the only argument: the
// fuzz network's tensors in each float dtype (with metadata; F64 loads only with narrowing), the
// same under PyTorch-style names with an int64 counter among them, an empty file, and every
// hostile case of tests/support/safetensors_cases.hpp (each refused with its own message).
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "../support/safetensors_cases.hpp"
#include "safetensors_fuzz_target.hpp"

namespace {

bool write_file(const std::string& path, const std::vector<unsigned char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  simba::fuzz::WeightsNet net;
  bool ok = true;
  const auto tensors = net.tensors();
  for (simba::DType t :
       {simba::DType::kF32, simba::DType::kF64, simba::DType::kF16, simba::DType::kBF16}) {
    std::vector<simba::NamedTensor> ts;
    for (const auto& x : tensors) ts.push_back(simba::converted(x, t));
    ok &= write_file(dir + "/net_" + simba::dtype_name(t) + ".safetensors",
                     simba::safetensors_bytes(ts, {{"format", "pt"}}));
  }
  auto torch = simba::renamed(tensors, {{"net.", ""}});
  const std::int64_t steps = 7;
  simba::NamedTensor counter{"num_batches_tracked", {}, simba::DType::kI64, {}};
  for (int i = 0; i < 8; ++i) counter.data.push_back(static_cast<unsigned char>(steps >> (8 * i)));
  torch.push_back(counter);
  ok &= write_file(dir + "/torch_names.safetensors", simba::safetensors_bytes(torch));
  ok &= write_file(dir + "/empty.safetensors", simba::safetensors_bytes({}));
  for (const auto& c : simba::testing::hostile_safetensors())
    ok &= write_file(dir + "/hostile_" + c.name + ".safetensors", c.bytes);
  if (!ok) {
    std::fprintf(stderr, "%s: cannot write the seeds into %s\n", argv[0], dir.c_str());
    return 1;
  }
  return 0;
}
