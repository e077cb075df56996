#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include "simba/analysis/simplicity.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/value_head.hpp"

namespace simba {
namespace analysis_simplicity_test {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

// A small grid keeps the tests fast; the DFT and binning do not depend on the size.
SimplicityConfig small_config(Index n = 64) {
  SimplicityConfig config;
  config.grid_size = n;
  config.batch_size = 1000;  // does not divide n^2: exercises the last partial batch
  return config;
}

// Grid index along an axis from a coordinate, so test functions can be written as exact plane
// waves over the grid's samples: cos(2 pi (a c + b r) / n) has its energy at frequency (b, a).
struct PlaneWave {
  SimplicityConfig config;
  double a, b, amplitude = 1.0;
  Matrix<double> operator()(const Matrix<double>& x) const {
    const double n = static_cast<double>(config.grid_size);
    const double step = (config.high - config.low) / (n - 1);
    Matrix<double> y(1, x.cols());
    for (Index p = 0; p < x.cols(); ++p) {
      const double c = (x(0, p) - config.low) / step, r = (x(1, p) - config.low) / step;
      y(0, p) = amplitude * std::cos(kTwoPi * (a * c + b * r) / n);
    }
    return y;
  }
};

// Index of the largest bin and the share of the non-DC magnitude it holds.
std::pair<Index, double> peak(const Vector<double>& radial) {
  Index best = 1;
  for (Index k = 1; k < radial.size(); ++k)
    if (radial(k) > radial(best)) best = k;
  return {best, radial(best) / radial.tail(radial.size() - 1).sum()};
}

TEST(SimplicityGrid, PointsCoverTheRangeInImageOrder) {
  SimplicityConfig config = small_config(5);
  const Matrix<double> points = grid_points(config);
  ASSERT_EQ(points.rows(), 2);
  ASSERT_EQ(points.cols(), 25);
  EXPECT_DOUBLE_EQ(points(0, 0), -100.0);
  EXPECT_DOUBLE_EQ(points(1, 0), -100.0);
  EXPECT_DOUBLE_EQ(points(0, 24), 100.0);
  EXPECT_DOUBLE_EQ(points(1, 24), 100.0);
  // Column r + c * n is (x_c, y_r).
  EXPECT_DOUBLE_EQ(points(0, 1 + 3 * 5), 50.0);
  EXPECT_DOUBLE_EQ(points(1, 1 + 3 * 5), -50.0);
}

TEST(SimplicityGrid, ImageHoldsFOfXcYrWhateverTheBatchSize) {
  auto f = [](const Matrix<double>& x) -> Matrix<double> { return x.row(0) + 1000.0 * x.row(1); };
  SimplicityConfig config = small_config(7);
  config.batch_size = 5;
  const Matrix<double> image = function_image(f, config);
  const double step = 200.0 / 6.0;
  for (Index r = 0; r < 7; ++r)
    for (Index c = 0; c < 7; ++c)
      EXPECT_NEAR(image(r, c), (-100 + c * step) + 1000.0 * (-100 + r * step), 1e-9);
  config.batch_size = 49;
  EXPECT_EQ(function_image(f, config), image);
}

TEST(SimplicityGrid, AcceptsPredictObjectsPointersAndFloatInputs) {
  struct Net {
    Matrix<float> predict(const Matrix<float>& x) const { return 2.0f * x.row(0); }
  };
  SimplicityConfig config = small_config(4);
  const Matrix<double> from_object = function_image<float>(Net{}, config);
  auto owned = std::make_unique<Net>();
  const Matrix<double> from_pointer = function_image<float>(owned, config);
  EXPECT_EQ(from_object, from_pointer);
  EXPECT_NEAR(from_object(0, 3), 200.0, 1e-4);
}

TEST(SimplicityGrid, RejectsBadOutputsAndConfigs) {
  SimplicityConfig config = small_config(4);
  auto two_rows = [](const Matrix<double>& x) -> Matrix<double> { return x; };
  EXPECT_THROW(function_image(two_rows, config), std::invalid_argument);
  auto nan = [](const Matrix<double>& x) -> Matrix<double> {
    return Matrix<double>::Constant(1, x.cols(), std::numeric_limits<double>::quiet_NaN());
  };
  EXPECT_THROW(function_image(nan, config), std::invalid_argument);
  auto fine = [](const Matrix<double>& x) -> Matrix<double> { return x.row(0); };
  SimplicityConfig bad = config;
  bad.grid_size = 1;
  EXPECT_THROW(function_image(fine, bad), std::invalid_argument);
  bad = config;
  bad.low = 1, bad.high = 1;
  EXPECT_THROW(function_image(fine, bad), std::invalid_argument);
  bad = config;
  bad.batch_size = 0;
  EXPECT_THROW(function_image(fine, bad), std::invalid_argument);
}

TEST(SimplicityDft, MatchesTheDefinitionOnASmallNonSquareImage) {
  Rng rng(3);
  Matrix<double> image(6, 5);
  fill_standard_normal(image, rng);
  const Eigen::MatrixXcd fast = dft2(image);
  for (Index u = 0; u < 6; ++u)
    for (Index v = 0; v < 5; ++v) {
      std::complex<double> sum = 0;
      for (Index r = 0; r < 6; ++r)
        for (Index c = 0; c < 5; ++c)
          sum += image(r, c) * std::polar(1.0, -kTwoPi * (u * r / 6.0 + v * c / 5.0));
      EXPECT_NEAR(std::abs(fast(u, v) - sum), 0.0, 1e-10) << u << "," << v;
    }
}

TEST(SimplicityDft, ParsevalIdentityHolds) {
  Rng rng(5);
  for (auto [rows, cols] : {std::pair<Index, Index>{300, 300}, {12, 20}, {31, 17}}) {
    Matrix<double> image(rows, cols);
    fill_uniform(image, rng, -3.0, 5.0);
    const double energy = image.squaredNorm();
    const double spectral = dft2(image).squaredNorm() / static_cast<double>(rows * cols);
    EXPECT_NEAR(spectral / energy, 1.0, 1e-12) << rows << "x" << cols;
  }
}

TEST(SimplicityRadial, BinsAndMaximumFrequencyFollowNeuralRedshift) {
  // 300 x 300: i, j in [0, 150], k_max = round(sqrt(150^2 + 150^2)) = 212.
  EXPECT_EQ(max_radial_frequency(300, 300), 212);
  EXPECT_EQ(max_radial_frequency(301, 301), 212);
  EXPECT_EQ(max_radial_frequency(6, 8), 5);
  // All-ones magnitudes: bin k counts the quadrant's (i, j) with round(|(i, j)|) == k.
  const Vector<double> radial = radial_spectrum(Matrix<double>::Ones(6, 8));
  ASSERT_EQ(radial.size(), 6);
  // i in 0..3, j in 0..4: 20 points. k=0: (0,0); k=1: (1,0),(0,1),(1,1); k=2: (2,0),(0,2),(2,1),
  // (1,2); k=3: (3,0),(0,3),(2,2),(3,1),(1,3); k=4: (3,2),(2,3),(3,3),(0,4),(1,4),(2,4); k=5:
  // (3,4).
  const std::vector<double> expected = {1, 3, 4, 5, 6, 1};
  for (Index k = 0; k < 6; ++k) EXPECT_EQ(radial(k), expected[k]) << k;
  // The half plane counts each conjugate pair once: (6 * 8 + 2 + 2) / 2 = 26 frequencies.
  EXPECT_EQ(radial_spectrum(Matrix<double>::Ones(6, 8), SpectrumRegion::kHalfPlane).sum(), 26);
}

TEST(SimplicityComplexity, ConstantHasNoNonDcEnergyComplexityZeroAndInfiniteScore) {
  SimplicityConfig config = small_config(60);
  auto constant = [](const Matrix<double>& x) -> Matrix<double> {
    return Matrix<double>::Constant(1, x.cols(), 3.5);
  };
  const FunctionSpectrum s = analyse_function(constant, config);
  EXPECT_NEAR(s.radial(0), 3.5 * 60 * 60, 1e-9);
  EXPECT_LT(s.radial.tail(s.radial.size() - 1).sum(), 1e-9 * s.radial(0));
  EXPECT_EQ(s.complexity, 0.0);
  auto zero = [](const Matrix<double>& x) -> Matrix<double> {
    return Matrix<double>::Zero(1, x.cols());
  };
  EXPECT_EQ(analyse_function(zero, config).complexity, 0.0);
  const SimplicityEstimate e = summarise_simplicity({0.2, 0.0});
  EXPECT_TRUE(std::isinf(e.score));
  EXPECT_TRUE(std::isnan(e.ci95));
}

TEST(SimplicityComplexity, CosinesPutTheirEnergyInTheExpectedBin) {
  const SimplicityConfig config = small_config(64);
  const double k_max = static_cast<double>(max_radial_frequency(64, 64));  // 45
  struct Case {
    double a, b;
    Index bin;
  };
  // Along x (columns), along y (rows), diagonally (3, 4) -> 5, and a high frequency.
  for (const Case& c : {Case{7, 0, 7}, Case{0, 11, 11}, Case{3, 4, 5}, Case{20, 21, 29}}) {
    const FunctionSpectrum s = analyse_function(PlaneWave{config, c.a, c.b}, config);
    const auto [bin, share] = peak(s.radial);
    EXPECT_EQ(bin, c.bin) << c.a << "," << c.b;
    EXPECT_NEAR(share, 1.0, 1e-9);
    // One frequency of |X| = n^2 / 2 in the quadrant (its conjugate lies outside).
    EXPECT_NEAR(s.radial(c.bin), 64.0 * 64.0 / 2.0, 1e-8);
    EXPECT_NEAR(s.complexity, static_cast<double>(c.bin) / k_max, 1e-9);
  }
}

TEST(SimplicityComplexity, AntiDiagonalWavesAreInvisibleToTheQuadrantButNotTheHalfPlane) {
  SimplicityConfig config = small_config(64);
  const PlaneWave wave{config, 3, -4};  // cos(2 pi (3 c - 4 r) / n): frequencies (-4, 3), (4, -3)
  EXPECT_EQ(analyse_function(wave, config).complexity, 0.0);
  config.region = SpectrumRegion::kHalfPlane;
  const FunctionSpectrum s = analyse_function(wave, config);
  EXPECT_EQ(peak(s.radial).first, 5);
  EXPECT_NEAR(s.radial(5), 64.0 * 64.0 / 2.0, 1e-8);
  // An axis-aligned wave gives the same result in both regions.
  const PlaneWave axis{config, 7, 0};
  const double half_plane = analyse_function(axis, config).complexity;
  config.region = SpectrumRegion::kNonNegativeQuadrant;
  EXPECT_NEAR(analyse_function(axis, config).complexity, half_plane, 1e-12);
}

TEST(SimplicityComplexity, TwoCosinesFillTwoBinsInTheirAmplitudeRatio) {
  const SimplicityConfig config = small_config(64);
  const PlaneWave low{config, 3, 0, 2.0}, high{config, 0, 10, 0.5};
  auto sum = [&](const Matrix<double>& x) -> Matrix<double> { return low(x) + high(x); };
  const FunctionSpectrum s = analyse_function(sum, config);
  EXPECT_NEAR(s.radial(3) / s.radial(10), 4.0, 1e-9);
  EXPECT_NEAR(s.radial(3) + s.radial(10), s.radial.tail(s.radial.size() - 1).sum(), 1e-8);
  // c = (3 * 2 + 10 * 0.5) / (2 + 0.5) / k_max.
  EXPECT_NEAR(s.complexity, (3 * 2.0 + 10 * 0.5) / 2.5 / 45.0, 1e-9);
  // A constant offset changes only the DC bin, so not the complexity.
  auto shifted = [&](const Matrix<double>& x) -> Matrix<double> {
    return (sum(x).array() + 7.0).matrix();
  };
  EXPECT_NEAR(analyse_function(shifted, config).complexity, s.complexity, 1e-12);
}

TEST(SimplicityComplexity, RejectsBadSpectra) {
  EXPECT_THROW(spectral_complexity(Vector<double>::Ones(1)), std::invalid_argument);
  Vector<double> negative = Vector<double>::Ones(4);
  negative(2) = -1;
  EXPECT_THROW(spectral_complexity(negative), std::invalid_argument);
}

TEST(SimplicityScore, MeanOfInverseComplexityWithStudentInterval) {
  const SimplicityEstimate e = summarise_simplicity({0.5, 0.25});
  EXPECT_DOUBLE_EQ(e.score, 3.0);  // mean(2, 4)
  EXPECT_NEAR(e.std_dev, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(e.ci95, 12.7062 * std::sqrt(2.0) / std::sqrt(2.0), 1e-9);  // t(0.975, 1 dof)
  EXPECT_NEAR(detail::student_t_975(30), 2.04227, 1e-5);
  EXPECT_NEAR(detail::student_t_975(31), 2.03951, 1e-4);
  EXPECT_NEAR(detail::student_t_975(99), 1.98422, 1e-4);
  EXPECT_NEAR(detail::student_t_975(100000), 1.95996, 1e-4);
  EXPECT_THROW(summarise_simplicity({}), std::invalid_argument);
  EXPECT_TRUE(std::isnan(summarise_simplicity({0.5}).ci95));
}

// A random network 2 -> h -> 1 with weights drawn from an Rng: a ReLU layer, or a sine layer
// sin(omega * (W x / 100 + b)) whose frequency omega is set directly.
struct RandomNet {
  Matrix<double> w1, w2;
  Vector<double> b1;
  double omega = 0;  // 0: ReLU
  RandomNet(Rng& rng, Index h, double sine_omega = 0) : w1(h, 2), w2(1, h), b1(h) {
    fill_standard_normal(w1, rng);
    fill_standard_normal(w2, rng);
    fill_standard_normal(b1, rng);
    omega = sine_omega;
  }
  Matrix<double> operator()(const Matrix<double>& x) const {
    Matrix<double> h = w1 * x / 100.0;
    h.colwise() += b1;
    if (omega == 0) return w2 * h.cwiseMax(0.0);
    return w2 * (omega * h.array()).sin().matrix();
  }
};

TEST(SimplicityEstimate, AveragesOverInitialisationsReproducibly) {
  const SimplicityConfig config = small_config(32);
  auto factory = [](Rng& rng) { return RandomNet(rng, 16); };
  std::vector<Index> seen;
  const SimplicityEstimate a =
      estimate_simplicity(factory, 5, 42, config, [&](Index i, const FunctionSpectrum& s) {
        seen.push_back(i);
        EXPECT_EQ(s.image.rows(), 32);
      });
  EXPECT_EQ(seen, (std::vector<Index>{0, 1, 2, 3, 4}));
  ASSERT_EQ(a.complexities.size(), 5u);
  const SimplicityEstimate b = estimate_simplicity(factory, 5, 42, config);
  EXPECT_EQ(a.complexities, b.complexities);
  // The initialisations differ, and the score is the mean of the inverses.
  EXPECT_NE(a.complexities[0], a.complexities[1]);
  double mean = 0;
  for (double c : a.complexities) mean += 1.0 / c / 5.0;
  EXPECT_NEAR(a.score, mean, 1e-12);

  // A seed factory receives seed + i.
  std::vector<std::uint64_t> seeds;
  auto by_seed = [&](std::uint64_t seed) {
    seeds.push_back(seed);
    Rng rng(seed);
    return RandomNet(rng, 16);
  };
  estimate_simplicity(by_seed, 3, 10, config);
  EXPECT_EQ(seeds, (std::vector<std::uint64_t>{10, 11, 12}));
}

TEST(SimplicityEstimate, HigherFrequencyNetworksScoreLower) {
  // Above a few cycles over the box the measure follows the frequency of a random sine network.
  // (Below that it saturates: the DFT sees the jump between opposite edges of a non-periodic
  // image, so even a plane has c > 0.)
  const SimplicityConfig config = small_config(64);
  double previous = std::numeric_limits<double>::infinity();
  for (double omega : {8.0, 16.0, 32.0}) {
    auto factory = [omega](Rng& rng) { return RandomNet(rng, 32, omega); };
    const double score = estimate_simplicity(factory, 8, 1, config).score;
    EXPECT_LT(score, previous) << omega;
    previous = score;
  }
}

// SimBa encoder + value head in float, re-initialised in place by the factory.
struct SimbaValue {
  ParameterStore<float> store;
  SimbaEncoder<float> encoder{store, "encoder", 2, 16, 1};
  ValueHead<float> head{store, "head", 16};
  SimbaValue() { store.allocate(); }
  Matrix<float> predict(const Matrix<float>& x) const { return head.predict(encoder.predict(x)); }
};

TEST(SimplicityEstimate, WorksOnLibraryNetworksReinitialisedInPlace) {
  const SimplicityConfig config = small_config(32);
  SimbaValue net;
  auto factory = [&net](Rng& rng) {
    net.encoder.reset_parameters(rng);
    net.head.reset_parameters(rng);
    return &net;  // a pointer to an object with predict()
  };
  const SimplicityEstimate a = estimate_simplicity<float>(factory, 3, 7, config);
  const SimplicityEstimate b = estimate_simplicity<float>(factory, 3, 7, config);
  EXPECT_EQ(a.complexities, b.complexities);
  for (double c : a.complexities) {
    EXPECT_GT(c, 0.0);
    EXPECT_LT(c, 1.0);
  }
  EXPECT_TRUE(std::isfinite(a.score));
  EXPECT_GT(a.ci95, 0.0);
}

}  // namespace
}  // namespace analysis_simplicity_test
}  // namespace simba
