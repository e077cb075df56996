// The paper's component study of simplicity bias (section 4.1, appendices B and C.1): the Fourier
// simplicity score s(f) = mean over random initialisations of 1 / c(f) for an MLP, an MLP with
// residual connections, an MLP with LayerNorm, SimBa and SimBa without each of its components, and
// the SimbaV2 encoder, all at the same hidden width and mapping [-100, 100]^2 to a scalar. Prints
// the score with a 95% confidence interval per variant and writes one initialisation's output
// image per variant as a grayscale PNG.
//
//   simplicity_score [--inits N] [--grid N] [--hidden H] [--blocks L] [--seed S]
//                    [--region quadrant|halfplane] [--init default|uniform] [--amplitude A]
//                    [--out DIR]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "simba/analysis/simplicity.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/models/mlp_encoder.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/value_head.hpp"
#include "simba/v2/simbav2_encoder.hpp"

namespace {

using simba::Index;
using simba::Matrix;

// ---------------------------------------------------------------------------------------------
// Networks. Each variant is a body (2 -> hidden) followed by a ValueHead (hidden -> 1), with the
// library's initialisers (or, with --init uniform, Neural Redshift's); RSNorm is left out (frozen
// at the identity, as the paper does for this measure). Every variant keeps its own ParameterStore
// and is re-initialised in place.

class ScalarNetwork {
 public:
  virtual ~ScalarNetwork() = default;
  virtual void reset_parameters(simba::Rng& rng) = 0;
  virtual Matrix<float> predict(const Matrix<float>& x) const = 0;
  virtual Index parameter_count() const = 0;
  // Neural Redshift's initialisation: every Linear weight and bias uniform on [-amplitude,
  // amplitude]; LayerNorms at scale 1, bias 0.
  virtual void reset_uniform(simba::Rng& rng, double amplitude) = 0;
  // Whether reset_uniform means anything for this network (not for SimbaV2: see make_variants).
  virtual bool supports_uniform() const { return true; }
};

template <typename Body, bool kUniformInit = true>
class Network final : public ScalarNetwork {
 public:
  template <typename... Args>
  explicit Network(Index hidden, Args&&... body_args)
      : body_(store_, "body", std::forward<Args>(body_args)...), head_(store_, "head", hidden) {
    store_.allocate();
  }
  void reset_parameters(simba::Rng& rng) override {
    body_.reset_parameters(rng);
    head_.reset_parameters(rng);
  }
  Matrix<float> predict(const Matrix<float>& x) const override {
    return head_.predict(body_.predict(x));
  }
  Index parameter_count() const override { return store_.size(); }
  bool supports_uniform() const override { return kUniformInit; }
  void reset_uniform(simba::Rng& rng, double amplitude) override {
    reset_parameters(rng);      // LayerNorms: scale 1, bias 0
    if (!kUniformInit) return;  // main prints n/a instead of calling this
    for (std::size_t id = 0; id < store_.groups().size(); ++id) {
      if (is_layer_norm(store_.groups()[id].name)) continue;
      auto values = store_.value(id);
      simba::fill_uniform(values, rng, -amplitude, amplitude);
    }
  }

 private:
  // Group names are <...>.<layer>.<parameter>; LayerNorm layers are called ln, ln0, ln1, ...
  static bool is_layer_norm(const std::string& group) {
    const std::size_t last = group.rfind('.');
    const std::size_t before = group.rfind('.', last - 1);
    const std::size_t begin = before == std::string::npos ? 0 : before + 1;
    return group.compare(begin, 2, "ln") == 0;
  }

  simba::ParameterStore<float> store_;
  Body body_;
  simba::ValueHead<float> head_;
};

// The MLP baseline's layers (Linear -> ReLU, orthogonal gain sqrt(2), as MlpEncoder) with one
// addition: a skip path around every hidden layer after the first (z <- z + relu(W z + b)), or a
// LayerNorm between each Linear and its ReLU (Linear -> LayerNorm -> ReLU).
class MlpVariantBody {
 public:
  MlpVariantBody(simba::ParameterStore<float>& store, const std::string& name, Index input_dim,
                 Index hidden, Index layers, bool residual, bool layer_norm)
      : residual_(residual) {
    for (Index l = 0; l < layers; ++l) {
      const std::string id = name + ".fc" + std::to_string(l);
      linears_.emplace_back(store, id, l == 0 ? input_dim : hidden, hidden,
                            simba::Init::orthogonal(std::sqrt(2.0)));
      if (layer_norm) norms_.emplace_back(store, name + ".ln" + std::to_string(l), hidden);
    }
  }
  void reset_parameters(simba::Rng& rng) {
    for (auto& linear : linears_) linear.reset_parameters(rng);
    for (auto& norm : norms_) norm.reset_parameters(rng);
  }
  Matrix<float> predict(const Matrix<float>& x) const {
    Matrix<float> z = x;
    for (std::size_t l = 0; l < linears_.size(); ++l) {
      Matrix<float> h = linears_[l].predict(z);
      if (!norms_.empty()) h = norms_[l].predict(h);
      h = h.cwiseMax(0.0f);
      if (residual_ && l > 0)
        z += h;
      else
        z = std::move(h);
    }
    return z;
  }

 private:
  bool residual_;
  std::vector<simba::Linear<float>> linears_;
  std::vector<simba::LayerNorm<float>> norms_;
};

struct Variant {
  std::string name;  // also the image file's stem
  std::string description;
  std::unique_ptr<ScalarNetwork> network;
};

std::vector<Variant> make_variants(Index hidden, Index blocks, Index mlp_layers) {
  using Mlp = Network<simba::MlpEncoder<float>>;
  using MlpVariant = Network<MlpVariantBody>;
  using Simba = Network<simba::SimbaEncoder<float>>;
  using SimbaV2 = Network<simba::SimbaV2Encoder<float>, /*kUniformInit=*/false>;
  auto simba_options = [](bool pre, bool post, bool residual) {
    simba::SimbaEncoderOptions o;
    o.pre_layer_norm = pre;
    o.post_layer_norm = post;
    o.residual = residual;
    return o;
  };
  std::vector<Variant> v;
  v.push_back({"mlp", "MLP", std::make_unique<Mlp>(hidden, 2, hidden, mlp_layers)});
  v.push_back({"mlp_residual", "MLP + residual",
               std::make_unique<MlpVariant>(hidden, 2, hidden, mlp_layers, true, false)});
  v.push_back({"mlp_layer_norm", "MLP + LayerNorm",
               std::make_unique<MlpVariant>(hidden, 2, hidden, mlp_layers, false, true)});
  v.push_back({"simba", "SimBa", std::make_unique<Simba>(hidden, 2, hidden, blocks)});
  v.push_back(
      {"simba_no_pre_ln", "SimBa - pre-LN",
       std::make_unique<Simba>(hidden, 2, hidden, blocks, simba_options(false, true, true))});
  v.push_back(
      {"simba_no_post_ln", "SimBa - post-LN",
       std::make_unique<Simba>(hidden, 2, hidden, blocks, simba_options(true, false, true))});
  v.push_back(
      {"simba_no_residual", "SimBa - residual",
       std::make_unique<Simba>(hidden, 2, hidden, blocks, simba_options(true, true, false))});
  // SimbaV2: the library's SimbaV2Encoder (HyperEmbedder, then `blocks` HyperLerpBlocks, expansion
  // 4, as SimbaV2Actor and SimbaV2Critic build it) at the same width and block count as SimBa, and
  // the same linear scalar head as every other variant: a ValueHead (orthogonal Linear hidden -> 1)
  // on the encoder's unit-norm output. SimbaV2's own heads (a HyperDense -> Scaler -> HyperDense
  // branch into a tanh-Gaussian or a categorical value) are left out, as RSNorm is: the study
  // compares bodies. The embedder's shift and L2 normalisation, x' = n([x ; 3]), are part of the
  // encoder and kept, so the network sees the input almost only through its direction when |x| is
  // near 100. Added last, so the other variants' random streams are unchanged. Its weights are
  // unit-norm HyperDense rows and Scalers with set initial values, not Linear weights and biases,
  // so --init uniform does not apply (reported as n/a).
  v.push_back({"simbav2", "SimbaV2", std::make_unique<SimbaV2>(hidden, 2, hidden, blocks)});
  return v;
}

// ---------------------------------------------------------------------------------------------
// A minimal grayscale PNG writer: one IDAT chunk holding a zlib stream of "stored" (uncompressed)
// deflate blocks, so no compression library is needed. A 300 x 300 image is about 90 kB.

std::uint32_t crc32(const std::vector<std::uint8_t>& bytes, std::size_t begin) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = begin; i < bytes.size(); ++i) {
    crc ^= bytes[i];
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xFFFFFFFFu;
}

void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>(v >> shift));
}

void put_chunk(std::vector<std::uint8_t>& out, const char* type,
               const std::vector<std::uint8_t>& data) {
  put_u32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  put_u32(out, crc32(out, start));
}

// Writes pixels (row-major, top row first, width x height bytes) as an 8-bit grayscale PNG.
bool write_png(const std::string& path, const std::vector<std::uint8_t>& pixels,
               std::uint32_t width, std::uint32_t height) {
  std::vector<std::uint8_t> raw;  // each scanline: filter type 0, then the row
  raw.reserve((width + 1) * height);
  for (std::uint32_t r = 0; r < height; ++r) {
    raw.push_back(0);
    raw.insert(raw.end(), pixels.begin() + r * width, pixels.begin() + (r + 1) * width);
  }
  std::vector<std::uint8_t> z = {0x78, 0x01};  // zlib header: deflate, 32 K window, no dictionary
  for (std::size_t pos = 0, len = 0; pos < raw.size(); pos += len) {
    len = std::min<std::size_t>(65535, raw.size() - pos);
    z.push_back(pos + len == raw.size() ? 1 : 0);  // BFINAL, BTYPE = 00 (stored)
    z.push_back(static_cast<std::uint8_t>(len & 0xFF));
    z.push_back(static_cast<std::uint8_t>(len >> 8));
    z.push_back(static_cast<std::uint8_t>(~len & 0xFF));
    z.push_back(static_cast<std::uint8_t>((~len >> 8) & 0xFF));
    z.insert(z.end(), raw.begin() + pos, raw.begin() + pos + len);
  }
  std::uint32_t a = 1, b = 0;  // Adler-32 of the uncompressed data
  for (std::uint8_t byte : raw) {
    a = (a + byte) % 65521u;
    b = (b + a) % 65521u;
  }
  put_u32(z, (b << 16) | a);

  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<std::uint8_t> header;
  put_u32(header, width);
  put_u32(header, height);
  header.insert(header.end(),
                {8, 0, 0, 0, 0});  // 8-bit, grayscale, deflate, filter 0, no interlace
  put_chunk(png, "IHDR", header);
  put_chunk(png, "IDAT", z);
  put_chunk(png, "IEND", {});
  std::ofstream file(path, std::ios::binary);
  file.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  return static_cast<bool>(file);
}

// The image scaled to [0, 255] by its own range, y increasing upwards (row grid_size - 1 on top).
std::vector<std::uint8_t> to_gray(const Matrix<double>& image) {
  const double lo = image.minCoeff(), hi = image.maxCoeff();
  const double scale = hi > lo ? 255.0 / (hi - lo) : 0.0;
  std::vector<std::uint8_t> pixels;
  pixels.reserve(static_cast<std::size_t>(image.size()));
  for (Index r = image.rows() - 1; r >= 0; --r)
    for (Index c = 0; c < image.cols(); ++c)
      pixels.push_back(static_cast<std::uint8_t>(std::lround((image(r, c) - lo) * scale)));
  return pixels;
}

// ---------------------------------------------------------------------------------------------

long parse_positive(const char* flag, const char* text) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v <= 0) {
    std::fprintf(stderr, "simplicity_score: %s expects a positive integer, got '%s'\n", flag, text);
    std::exit(2);
  }
  return v;
}

void usage(std::FILE* to) {
  std::fprintf(to,
               "usage: simplicity_score [--inits N] [--grid N] [--hidden H] [--blocks L]\n"
               "                        [--seed S] [--region quadrant|halfplane]\n"
               "                        [--init default|uniform] [--amplitude A] [--out DIR]\n"
               "  --inits N    random initialisations per variant (default 100)\n"
               "  --grid N     grid points per axis over [-100, 100]^2 (default 300)\n"
               "  --hidden H   hidden width of every variant (default 64)\n"
               "  --blocks L   SimBa and SimbaV2 blocks; the MLPs get 2 hidden layers (default 2)\n"
               "  --seed S     seed of the initialisations (default 0)\n"
               "  --region R   spectrum binned: quadrant (Neural Redshift, default) or halfplane\n"
               "  --init I     default (the library's initialisers) or uniform (every Linear\n"
               "               weight and bias uniform on [-A, A], as Neural Redshift's code)\n"
               "  --amplitude A  the uniform initialisation's A (default 1)\n"
               "  --out DIR    directory for one output image per variant (default "
               "simplicity_images)\n");
}

}  // namespace

int main(int argc, char** argv) {
  long inits = 100, grid = 300, hidden = 64, blocks = 2, seed = 0;
  std::string out_dir = "simplicity_images";
  bool uniform_init = false;
  double amplitude = 1.0;
  simba::SpectrumRegion region = simba::SpectrumRegion::kNonNegativeQuadrant;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      usage(stdout);
      return 0;
    }
    const bool has_value = i + 1 < argc;
    if (has_value &&
        (flag == "--inits" || flag == "--grid" || flag == "--hidden" || flag == "--blocks")) {
      long& target = flag == "--inits"    ? inits
                     : flag == "--grid"   ? grid
                     : flag == "--hidden" ? hidden
                                          : blocks;
      target = parse_positive(argv[i], argv[i + 1]);
      ++i;
    } else if (has_value && flag == "--seed") {
      char* end = nullptr;
      seed = std::strtol(argv[i + 1], &end, 10);
      if (end == argv[i + 1] || *end != '\0' || seed < 0) {
        std::fprintf(stderr, "simplicity_score: --seed expects a non-negative integer\n");
        return 2;
      }
      ++i;
    } else if (has_value && flag == "--region") {
      const std::string r = argv[++i];
      if (r == "quadrant") {
        region = simba::SpectrumRegion::kNonNegativeQuadrant;
      } else if (r == "halfplane") {
        region = simba::SpectrumRegion::kHalfPlane;
      } else {
        std::fprintf(stderr, "simplicity_score: --region expects quadrant or halfplane\n");
        return 2;
      }
    } else if (has_value && flag == "--init") {
      const std::string r = argv[++i];
      if (r != "default" && r != "uniform") {
        std::fprintf(stderr, "simplicity_score: --init expects default or uniform\n");
        return 2;
      }
      uniform_init = r == "uniform";
    } else if (has_value && flag == "--amplitude") {
      char* end = nullptr;
      amplitude = std::strtod(argv[i + 1], &end);
      if (end == argv[i + 1] || *end != '\0' || !(amplitude > 0) || !std::isfinite(amplitude)) {
        std::fprintf(stderr, "simplicity_score: --amplitude expects a positive number\n");
        return 2;
      }
      ++i;
    } else if (has_value && flag == "--out") {
      out_dir = argv[++i];
    } else {
      std::fprintf(stderr, "simplicity_score: unknown or incomplete flag '%s'\n", argv[i]);
      usage(stderr);
      return 2;
    }
  }
  if (grid < 2) {
    std::fprintf(stderr, "simplicity_score: --grid must be at least 2\n");
    return 2;
  }
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) {
    std::fprintf(stderr, "simplicity_score: cannot create '%s': %s\n", out_dir.c_str(),
                 error.message().c_str());
    return 1;
  }

  // The products are small (hidden x 1024 points per call), where Eigen's OpenMP threads cost more
  // than they gain; on a busy machine they made this program ten times slower.
  Eigen::setNbThreads(1);
  simba::SimplicityConfig config;
  config.grid_size = grid;
  config.region = region;
  char init_text[64] = "default";
  if (uniform_init) std::snprintf(init_text, sizeof init_text, "uniform(+-%g)", amplitude);
  std::printf(
      "simplicity score over [-100, 100]^2, %ld x %ld grid, %ld initialisations, hidden %ld,"
      " %ld SimBa blocks, %s spectrum, %s init, seed %ld\n\n",
      grid, grid, inits, hidden, blocks,
      region == simba::SpectrumRegion::kHalfPlane ? "half-plane" : "quadrant", init_text, seed);
  std::printf("%-18s %8s %10s %10s %10s %8s\n", "variant", "params", "score", "ci95", "mean c",
              "seconds");

  const auto start = std::chrono::steady_clock::now();
  for (Variant& variant : make_variants(hidden, blocks, /*mlp_layers=*/2)) {
    const auto t0 = std::chrono::steady_clock::now();
    ScalarNetwork& net = *variant.network;
    if (uniform_init && !net.supports_uniform()) {
      std::printf("%-18s %8ld %10s %10s %10s %8s\n", variant.description.c_str(),
                  static_cast<long>(net.parameter_count()), "n/a", "n/a", "n/a", "n/a");
      std::fflush(stdout);
      continue;
    }
    auto factory = [&](simba::Rng& rng) -> const ScalarNetwork* {
      if (uniform_init)
        net.reset_uniform(rng, amplitude);
      else
        net.reset_parameters(rng);
      return &net;
    };
    Matrix<double> first_image;
    const simba::SimplicityEstimate e =
        simba::estimate_simplicity<float>(factory, inits, static_cast<std::uint64_t>(seed), config,
                                          [&](Index i, const simba::FunctionSpectrum& s) {
                                            if (i == 0) first_image = s.image;
                                          });
    double mean_c = 0;
    for (double c : e.complexities) mean_c += c / static_cast<double>(e.complexities.size());
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%-18s %8ld %10.4f %10.4f %10.4f %8.1f\n", variant.description.c_str(),
                static_cast<long>(net.parameter_count()), e.score, e.ci95, mean_c, seconds);
    std::fflush(stdout);
    const std::string path = out_dir + "/" + variant.name + ".png";
    if (!write_png(path, to_gray(first_image), static_cast<std::uint32_t>(grid),
                   static_cast<std::uint32_t>(grid))) {
      std::fprintf(stderr, "simplicity_score: cannot write '%s'\n", path.c_str());
      return 1;
    }
  }
  std::printf("\ntotal %.1f s; images in %s/\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
              out_dir.c_str());
  return 0;
}
