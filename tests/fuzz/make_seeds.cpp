// Writes the fuzzer's seed corpus: real checkpoints of the fuzz targets (network.ckpt,
// agent.ckpt, trainer.ckpt) into the directory given as the only argument.
#include <cstdio>
#include <string>

#include "fuzz_targets.hpp"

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
  return 0;
}
