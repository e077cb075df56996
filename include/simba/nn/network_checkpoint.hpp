// Saving and loading a whole network: its ParameterStore, and optionally its RunningNorm
// statistics and AdamW state, as one checkpoint (sections "parameters", "running_norm", "adamw")
// in a file, a stream or a memory buffer. Everything is validated before anything is assigned, so a
// refused load leaves every object unchanged.
#pragma once

#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "simba/core/checkpoint.hpp"
#include "simba/core/network_checkpoint.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/layers/running_norm_checkpoint.hpp"
#include "simba/optim/adamw.hpp"
#include "simba/optim/adamw_checkpoint.hpp"

namespace simba {

// ---- Whole network ---------------------------------------------------------------------------

// Section names used by save_network / load_network.
inline constexpr const char* kParametersSection = "parameters";
inline constexpr const char* kRunningNormSection = "running_norm";
inline constexpr const char* kAdamWSection = "adamw";

// Appends the network's sections to a writer (to combine them with sections of one's own).
template <typename Scalar>
void write_network(CheckpointWriter& w, const ParameterStore<Scalar>& params,
                   const RunningNorm<Scalar>* norm = nullptr,
                   const AdamW<Scalar>* optimizer = nullptr) {
  write_parameters(w, kParametersSection, params);
  if (norm != nullptr) write_running_norm(w, kRunningNormSection, *norm);
  if (optimizer != nullptr) write_adamw(w, kAdamWSection, *optimizer);
}

// Saves the parameters, and the statistics and optimiser state when given, atomically to `path`.
template <typename Scalar>
void save_network(const std::string& path, const ParameterStore<Scalar>& params,
                  const RunningNorm<Scalar>* norm = nullptr,
                  const AdamW<Scalar>* optimizer = nullptr) {
  CheckpointWriter w;
  write_network(w, params, norm, optimizer);
  w.save(path);
}

// The same image written at `out`'s current position (CheckpointError kIo if the stream fails).
template <typename Scalar>
void save_network(std::ostream& out, const ParameterStore<Scalar>& params,
                  const RunningNorm<Scalar>* norm = nullptr,
                  const AdamW<Scalar>* optimizer = nullptr) {
  CheckpointWriter w;
  write_network(w, params, norm, optimizer);
  w.write(out);
}

// The same image in memory.
template <typename Scalar>
std::vector<unsigned char> network_bytes(const ParameterStore<Scalar>& params,
                                         const RunningNorm<Scalar>* norm = nullptr,
                                         const AdamW<Scalar>* optimizer = nullptr) {
  CheckpointWriter w;
  write_network(w, params, norm, optimizer);
  return w.bytes();
}

// Loads what write_network wrote from a verified checkpoint. Sections for the objects given must
// be present (kLayout otherwise); other sections are ignored. Everything is read and validated
// before anything is assigned: when CheckpointError is thrown, params, norm and optimizer are
// unchanged. The optimiser must be the one over `params` (std::invalid_argument otherwise).
template <typename Scalar>
void read_network(const CheckpointReader& reader, ParameterStore<Scalar>& params,
                  RunningNorm<Scalar>* norm = nullptr, AdamW<Scalar>* optimizer = nullptr) {
  if (optimizer != nullptr && &optimizer->store() != &params.table())
    throw std::invalid_argument("load_network: the optimiser is not the one over these parameters");
  Vector<Scalar> values = read_parameters(reader, kParametersSection, params);
  RunningNormStatistics stats;
  if (norm != nullptr) stats = read_running_norm(reader, kRunningNormSection, *norm);
  AdamWState<Scalar> state;
  if (optimizer != nullptr) state = read_adamw(reader, kAdamWSection, *optimizer);

  // Everything is validated, so nothing below throws; values has the store's size, so the
  // assignment copies without reallocating and the layers' views stay valid.
  params.values() = values;
  if (norm != nullptr) norm->set_statistics(stats.mean, stats.var, stats.count);
  if (optimizer != nullptr) optimizer->set_state(state.exp_avg, state.exp_avg_sq, state.step);
}

// Loads a file written by save_network (read_network's guarantees).
template <typename Scalar>
void load_network(const std::string& path, ParameterStore<Scalar>& params,
                  RunningNorm<Scalar>* norm = nullptr, AdamW<Scalar>* optimizer = nullptr) {
  if (optimizer != nullptr && &optimizer->store() != &params.table())
    throw std::invalid_argument("load_network: the optimiser is not the one over these parameters");
  read_network(CheckpointReader(path), params, norm, optimizer);
}

// Loads one image from `in`'s current position and leaves `in` just after it.
template <typename Scalar>
void load_network(std::istream& in, ParameterStore<Scalar>& params,
                  RunningNorm<Scalar>* norm = nullptr, AdamW<Scalar>* optimizer = nullptr) {
  if (optimizer != nullptr && &optimizer->store() != &params.table())
    throw std::invalid_argument("load_network: the optimiser is not the one over these parameters");
  read_network(CheckpointReader::from_stream(in), params, norm, optimizer);
}

// Loads an image held in memory (exactly one checkpoint).
template <typename Scalar>
void load_network(const std::vector<unsigned char>& bytes, ParameterStore<Scalar>& params,
                  RunningNorm<Scalar>* norm = nullptr, AdamW<Scalar>* optimizer = nullptr) {
  if (optimizer != nullptr && &optimizer->store() != &params.table())
    throw std::invalid_argument("load_network: the optimiser is not the one over these parameters");
  read_network(CheckpointReader::from_memory(bytes), params, norm, optimizer);
}

}  // namespace simba
