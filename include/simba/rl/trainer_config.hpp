// The training loop's settings (TrainerConfig), the callbacks it calls (TrainerCallbacks) and the
// seed streams of its engines (derive_seed): what a program sets up before building a Trainer,
// without the agents' headers.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "simba/core/error.hpp"
#include "simba/rl/training_log.hpp"

namespace simba {

// How the loop evaluates and checkpoints. The agent's config gives the rest (warm-up, replay
// ratio, batch size, buffer capacity, seed).
struct TrainerConfig {
  std::int64_t eval_every = 5000;  // evaluate after every multiple of this many env steps; 0: never
  std::int64_t eval_episodes = 10;    // in [1, kMaxEvalEpisodes]
  bool eval_at_start = true;          // also evaluate the untrained agent before the first step
  std::int64_t checkpoint_every = 0;  // save after every multiple of this many env steps; 0: never
  std::string checkpoint_path;        // where periodic checkpoints go
  // Whether a refused step also restores the training environment, from a copy taken before every
  // step (Trainer::kEnvRollback: copyable environment types only). The copy costs what copying the
  // environment costs, every step; turn it off for an environment that is expensive to copy,
  // and a refused step then leaves it advanced (the rest of the trainer is still unchanged).
  bool rollback_environment = true;

  static constexpr std::int64_t kMaxEvalEpisodes = 1'000'000;
};

// Throws std::invalid_argument ("Trainer: ...") for a negative interval, eval_episodes outside
// [1, kMaxEvalEpisodes] or checkpoint_every without a checkpoint_path.
inline void validate(const TrainerConfig& c) {
  require(c.eval_every >= 0 && c.checkpoint_every >= 0, "Trainer",
          "eval_every and checkpoint_every must be >= 0");
  require(c.eval_episodes > 0 && c.eval_episodes <= TrainerConfig::kMaxEvalEpisodes, "Trainer",
          "eval_episodes must be in [1, " + std::to_string(TrainerConfig::kMaxEvalEpisodes) +
              "], got " + std::to_string(c.eval_episodes));
  require(c.checkpoint_every == 0 || !c.checkpoint_path.empty(), "Trainer",
          "checkpoint_every needs a checkpoint_path");
}

// Callbacks the loop calls; empty ones are skipped.
struct TrainerCallbacks {
  std::function<void(const TrainingReport&)> on_report;
  std::function<void(const EpisodeReport&)> on_episode;
  std::function<void(const std::string& path)> on_checkpoint;
  // Polled at every step of an evaluation episode; when it returns true the evaluation stops with
  // TrainingInterrupted (e.g. a SIGINT flag, so that a long evaluation does not delay it).
  std::function<bool()> stop_requested;
};

// An evaluation that stop_requested ended throws TrainingInterrupted (rl/evaluate.hpp). The step
// that led to it is committed and its report is not: the trainer evaluates that step again before
// the next one (see step()), so a checkpoint saved now resumes into the same run.

// Seeds of the loop's engines, derived from the agent's seed with SplitMix64 so that the streams
// are unrelated: 1 = trainer (warm-up actions, replay sampling), 2 = training resets, 3 =
// evaluation resets.
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + stream * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace simba
