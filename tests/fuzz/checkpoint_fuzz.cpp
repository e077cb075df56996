// libFuzzer target over the checkpoint readers: every input is loaded as a network checkpoint, as
// an agent checkpoint and as a trainer checkpoint. A load either succeeds or throws
// CheckpointError; any other exception, a crash or a sanitizer report is a finding, and so is a
// refused load that changed its target (the target's image before and after must be equal).
// After an accepted load the target is restored from its original image. Each input is tried as
// it is and resealed (size field and checksums recomputed), so that mutations also reach the
// section table and the field-by-field checks behind the checksums.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <vector>

#include "fuzz_targets.hpp"

namespace {

using simba::CheckpointError;
using simba::CheckpointReader;
using simba::CheckpointWriter;

[[noreturn]] void finding(const char* what) {
  std::fprintf(stderr, "checkpoint_fuzz: %s\n", what);
  std::abort();
}

template <typename Load, typename Image, typename Restore>
void check(Load load, Image image, Restore restore) {
  const std::vector<unsigned char> before = image();
  try {
    load();
  } catch (const CheckpointError&) {
    if (image() != before) finding("a refused load changed its target");
    return;
  }
  restore();
  if (image() != before) finding("restoring the original image failed");
}

// The input with a header size field and both checksums made valid, so that mutations reach the
// section table and the field checks instead of stopping at a checksum mismatch.
std::vector<unsigned char> resealed(std::vector<unsigned char> b) {
  if (b.size() < 28) return b;
  const auto store = [&](std::size_t at, std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) b[at + i] = static_cast<unsigned char>(v >> (8 * i));
  };
  store(12, b.size(), 8);
  store(20, simba::crc32(b.data(), 20), 4);
  store(b.size() - 4, simba::crc32(b.data(), b.size() - 4), 4);
  return b;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static simba::fuzz::Network network;
  static const std::vector<unsigned char> network_original = network.image();
  static simba::fuzz::Training training;
  static const std::vector<unsigned char> agent_original = training.agent_image();
  static const std::vector<unsigned char> trainer_original = [] {
    CheckpointWriter w;
    training.trainer.write(w);
    return w.bytes();
  }();

  const std::vector<unsigned char> raw(data, data + size);
  for (const std::vector<unsigned char>& input : {raw, resealed(raw)}) {
    check([&] { simba::load_network(input, network.store, &network.norm, network.opt.get()); },
          [&] { return network.image(); },
          [&] {
            simba::load_network(network_original, network.store, &network.norm, network.opt.get());
          });
    check(
        [&] {
          const CheckpointReader r = CheckpointReader::from_memory(input);
          simba::apply_sac(training.agent, simba::read_sac(r, training.agent));
        },
        [&] { return training.agent_image(); },
        [&] {
          const CheckpointReader r = CheckpointReader::from_memory(agent_original);
          simba::apply_sac(training.agent, simba::read_sac(r, training.agent));
        });
    check([&] { training.trainer.load(CheckpointReader::from_memory(input)); },
          [&] { return training.trainer_image(); },
          [&] { training.trainer.load(CheckpointReader::from_memory(trainer_original)); });
  }
  return 0;
}
