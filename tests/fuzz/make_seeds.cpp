// Writes the fuzzer's seed corpus into the directory given as the only argument: real checkpoints
// of the fuzz targets (network.ckpt, agent.ckpt, trainer.ckpt), and two with large section tables
// (issue 23): many_sections.ckpt, the network's and the agent's sections followed by hundreds of
// empty ones (the network and agent loads accept it, the trainer's misses its sections), and
// duplicate_section.ckpt, the same with one name repeated at the end (refused). They are no larger
// than trainer.ckpt, so libFuzzer's length limit (the largest seed) and its speed stay as they
// were: with 64 KB seeds (the trainer's sections too) it ran a third fewer inputs a second.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "fuzz_targets.hpp"

namespace {

// The sections of the network and agent targets, then empty sections "extra.<i>" for as long as
// the image stays within `budget` bytes.
std::vector<unsigned char> many_sections(simba::fuzz::Network& network,
                                         simba::fuzz::Training& training, std::size_t budget) {
  simba::CheckpointWriter w;
  simba::write_network(w, network.store, &network.norm, network.opt.get());
  simba::write_sac(w, training.agent);
  std::size_t size = w.bytes().size();
  for (std::size_t i = 0;; ++i) {
    const std::string name = "extra." + std::to_string(i);
    const std::size_t entry = 4 + name.size() + 8;  // name length, name, payload length
    if (size + entry > budget) break;
    w.begin_section(name);
    size += entry;
  }
  return w.bytes();
}

// `image` with one more empty section called `name` (which the writer would refuse when it is
// already there), resealed: size field and both checksums recomputed.
std::vector<unsigned char> with_section(std::vector<unsigned char> image, const std::string& name) {
  const auto put = [&](std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) image.push_back(static_cast<unsigned char>(v >> (8 * i)));
  };
  const auto store = [&](std::size_t at, std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) image[at + i] = static_cast<unsigned char>(v >> (8 * i));
  };
  image.resize(image.size() - 4);  // the trailer
  put(name.size(), 4);
  image.insert(image.end(), name.begin(), name.end());
  put(0, 8);
  put(0, 4);
  store(12, image.size(), 8);
  store(20, simba::crc32(image.data(), 20), 4);
  store(image.size() - 4, simba::crc32(image.data(), image.size() - 4), 4);
  return image;
}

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
  simba::fuzz::Network network;
  simba::save_network(dir + "/network.ckpt", network.store, &network.norm, network.opt.get());
  simba::fuzz::Training training;
  simba::save_agent(dir + "/agent.ckpt", training.agent);
  training.trainer.save_checkpoint(dir + "/trainer.ckpt");
  std::size_t trainer_size = 0;
  {
    simba::CheckpointWriter w;
    training.trainer.write(w);
    trainer_size = w.bytes().size();
  }
  const std::string duplicate = "extra.0";
  const std::vector<unsigned char> many =
      many_sections(network, training, trainer_size - (4 + duplicate.size() + 8));
  if (!write_file(dir + "/many_sections.ckpt", many) ||
      !write_file(dir + "/duplicate_section.ckpt", with_section(many, duplicate))) {
    std::fprintf(stderr, "%s: cannot write the seeds to %s\n", argv[0], dir.c_str());
    return 1;
  }
  // The seeds must reach what they are for: past the table, into the loaders (after the files are
  // written: these loads change the targets).
  try {
    simba::load_network(many, network.store, &network.norm, network.opt.get());
    simba::apply_sac(training.agent,
                     simba::read_sac(simba::CheckpointReader::from_memory(many), training.agent));
  } catch (const simba::CheckpointError& e) {
    std::fprintf(stderr, "%s: many_sections.ckpt is refused: %s\n", argv[0], e.what());
    return 1;
  }
  try {
    simba::CheckpointReader::from_memory(with_section(many, duplicate));
    std::fprintf(stderr, "%s: duplicate_section.ckpt is accepted\n", argv[0]);
    return 1;
  } catch (const simba::CheckpointError&) {
  }
  return 0;
}
