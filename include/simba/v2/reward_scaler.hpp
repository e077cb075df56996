// SimbaV2's reward normalisation by the running statistics of the discounted return
// (docs/conventions.md#reward-scaling).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>

#include "simba/core/checkpoint.hpp"
#include "simba/core/checkpoint_archive.hpp"
#include "simba/core/error.hpp"

namespace simba {

// The statistics of a RewardScaler (what a checkpoint holds).
struct RewardScalerStatistics {
  double G = 0;         // the running discounted return
  double G_max = 0;     // max |G| so far
  double mean = 0;      // running mean of G
  double var = 1;       // running (biased) variance of G
  double count = 1e-4;  // samples folded in, from the prior's 1e-4
};

// Per environment step, observe(r, done) updates, in this order,
//   G     <- gamma * (1 - done) * G + r     (done: terminated OR truncated of the same transition)
//   mean, var, count: one sample G folded in with the running-statistics rule of RSNorm
//          (delta = G - mean, tot = count + 1, mean += delta / tot,
//           var = (var * count + delta^2 * count / tot) / tot, count = tot),
//   G_max <- max(G_max, |G|);
// starting at G = 0, mean 0, var 1, count 1e-4, G_max = 0. A replayed reward is scaled by
//   scale(r) = r / max(sqrt(var + eps), G_max / g_max),   eps = 1e-8, g_max = 5 (the support's
// v_max). The reference folds reward t in when it acts at step t + 1, so the updates of step t use
// the statistics through reward t - 1: a training loop calls observe() for the previous step's
// reward just before acting (warm-up included), then runs the updates.
// Statistics are doubles whatever the agent's scalar. A value type: copies are independent.
class RewardScaler {
 public:
  static constexpr double kEps = 1e-8;
  static constexpr double kInitialCount = 1e-4;

  // Throws std::invalid_argument unless gamma is in [0, 1] and g_max is finite and positive.
  explicit RewardScaler(double gamma, double g_max = 5.0) : gamma_(gamma), g_max_(g_max) {
    require(std::isfinite(gamma) && gamma >= 0 && gamma <= 1, "RewardScaler",
            "gamma must be in [0, 1], got " + std::to_string(gamma));
    require(std::isfinite(g_max) && g_max > 0, "RewardScaler",
            "g_max must be finite and positive, got " + std::to_string(g_max));
  }

  double gamma() const { return gamma_; }
  double g_max() const { return g_max_; }
  const RewardScalerStatistics& statistics() const { return s_; }

  // One environment step's reward and its done flag (terminated or truncated). Throws
  // std::invalid_argument for a NaN or infinite reward, or a done outside [0, 1], and for a return
  // whose statistics would overflow; nothing changes then.
  void observe(double reward, double done) { s_ = next(reward, done); }

  // Throws exactly what observe(reward, done) would throw, and changes nothing: for a caller that
  // must know, before committing a step, that observe() will not throw after it.
  void check(double reward, double done) const { static_cast<void>(next(reward, done)); }

  // The denominator max(sqrt(var + eps), G_max / g_max) (positive).
  double denominator() const { return std::max(std::sqrt(s_.var + kEps), s_.G_max / g_max_); }
  double scale(double reward) const { return reward / denominator(); }

  // Replaces the statistics (checkpoint loading). Throws std::invalid_argument unless they are
  // finite with var >= 0, G_max >= 0 and count > 0; nothing changes then.
  void set_statistics(const RewardScalerStatistics& s) {
    require(valid(s), "RewardScaler::set_statistics",
            "statistics must be finite with var >= 0, G_max >= 0, count > 0");
    s_ = s;
  }
  static bool valid(const RewardScalerStatistics& s) {
    return std::isfinite(s.G) && std::isfinite(s.G_max) && std::isfinite(s.mean) &&
           std::isfinite(s.var) && std::isfinite(s.count) && s.var >= 0 && s.G_max >= 0 &&
           s.count > 0;
  }
  void reset() { s_ = RewardScalerStatistics{}; }

  // The statistics as one checkpoint section (gamma and g_max are configuration, checked on
  // read: a file of another discount is refused). For CheckpointOutArchive / CheckpointInArchive.
  template <class Archive>
  void describe(Archive& a, const std::string& section, RewardScalerStatistics& s) const {
    a.section(section);
    double gamma = gamma_, g_max = g_max_;
    a.real("gamma", gamma);
    a.real("g_max", g_max);
    a.check(gamma == gamma_ && g_max == g_max_,
            "section '" + a.name(section) + "': reward scaler of gamma " + std::to_string(gamma) +
                " / g_max " + std::to_string(g_max) + " in the file, this one has " +
                std::to_string(gamma_) + " / " + std::to_string(g_max_));
    a.finite("G", s.G);
    a.finite("G_max", s.G_max);
    a.finite("mean", s.mean);
    a.finite("var", s.var);
    a.finite("count", s.count);
    a.check(valid(s), "section '" + a.name(section) +
                          "': reward statistics out of range (var < 0, G_max < 0 or count <= 0)");
  }

  // The statistics alone as a checkpoint image on a stream (section "reward_scaler").
  void save(std::ostream& out) const {
    CheckpointWriter w;
    CheckpointOutArchive a(w);
    RewardScalerStatistics s = s_;
    describe(a, "reward_scaler", s);
    w.write(out);
  }
  // Reads what save() wrote; throws CheckpointError and changes nothing when the image is
  // damaged, of another gamma / g_max or out of range.
  void load(std::istream& in) {
    const CheckpointReader r = CheckpointReader::from_stream(in);
    CheckpointInArchive a(r);
    RewardScalerStatistics s;
    describe(a, "reward_scaler", s);
    a.finish();
    s_ = s;
  }

 private:
  // The statistics observe(reward, done) makes, or the exception it throws.
  RewardScalerStatistics next(double reward, double done) const {
    if (!std::isfinite(reward))
      require(false, "RewardScaler::observe",
              "reward is not finite (" + std::to_string(reward) + "); statistics unchanged");
    if (!(done >= 0 && done <= 1))
      require(false, "RewardScaler::observe",
              "done must be in [0, 1], got " + std::to_string(done) + "; statistics unchanged");
    RewardScalerStatistics n = s_;
    n.G = gamma_ * (1.0 - done) * n.G + reward;
    const double delta = n.G - n.mean;
    const double tot = n.count + 1.0;
    n.mean += delta / tot;
    n.var = (n.var * n.count + delta * delta * n.count / tot) / tot;
    n.count = tot;
    n.G_max = std::max(n.G_max, std::abs(n.G));
    if (!(std::isfinite(n.G) && std::isfinite(n.mean) && std::isfinite(n.var)))
      require(false, "RewardScaler::observe",
              "the return's statistics would overflow (reward " + number_string(reward) +
                  ", discounted return " + number_string(s_.G) + " -> " + number_string(n.G) +
                  ", variance " + number_string(s_.var) + " -> " + number_string(n.var) +
                  "); statistics unchanged");
    return n;
  }

  double gamma_, g_max_;
  RewardScalerStatistics s_;
};

}  // namespace simba
