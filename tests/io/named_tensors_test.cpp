// Named tensors of a store and RSNorm: names, shapes, C-order layout, bit-exact round trips,
// strict and lenient loads with their reports, name maps, dtype conversions, and refusals that
// leave the target unchanged.
#include "simba/io/named_tensors.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "simba/core/random.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/tanh_gaussian_head.hpp"
#include "support/weights_refusal.hpp"

namespace simba {
namespace {

using testing::refusal;

// A SimBa actor's layout (encoder with one block, tanh-Gaussian head) and an RSNorm.
template <typename Scalar>
struct Net {
  explicit Net(std::uint64_t seed)
      : encoder(store, "actor.encoder", 3, 8, 1),
        head(store, "actor.head", encoder.output_dim(), 2),
        norm("rsnorm", 3) {
    store.allocate();
    Rng rng(seed);
    encoder.reset_parameters(rng);
    head.reset_parameters(rng);
    // LayerNorm scales and biases away from 1 and 0, so that every tensor is distinguishable.
    fill_standard_normal(store.values(), rng);
    Matrix<Scalar> batch(3, 5);
    fill_standard_normal(batch, rng);
    norm.update(batch);
  }
  ParameterStore<Scalar> store;
  SimbaEncoder<Scalar> encoder;
  TanhGaussianHead<Scalar> head;
  RunningNorm<Scalar> norm;
};

template <typename Scalar>
struct Snapshot {
  explicit Snapshot(const Net<Scalar>& n)
      : values(n.store.values()), mean(n.norm.mean()), var(n.norm.var()), count(n.norm.count()) {}
  bool operator==(const Snapshot& o) const {
    return values == o.values && mean == o.mean && var == o.var && count == o.count;
  }
  Vector<Scalar> values;
  Eigen::VectorXd mean, var;
  double count;
};

const NamedTensor& find(const std::vector<NamedTensor>& ts, const std::string& name) {
  for (const auto& t : ts)
    if (t.name == name) return t;
  throw std::out_of_range("no tensor " + name);
}

std::vector<NamedTensor> without(std::vector<NamedTensor> ts, const std::string& name) {
  std::vector<NamedTensor> out;
  for (auto& t : ts)
    if (t.name != name) out.push_back(std::move(t));
  return out;
}

TEST(NamedTensors, NamesAreTheGroupsWithLayerNormScaleAsWeight) {
  Net<float> net(1);
  const auto ts = named_tensors(net.store, net.norm);
  const auto& groups = net.store.groups();
  ASSERT_EQ(ts.size(), groups.size() + 3);
  for (std::size_t i = 0; i < groups.size(); ++i) {
    const std::string& g = groups[i].name;
    const bool scale = g.size() > 6 && g.compare(g.size() - 6, 6, ".scale") == 0;
    EXPECT_EQ(ts[i].name, scale ? g.substr(0, g.size() - 6) + ".weight" : g);
    EXPECT_EQ(ts[i].dtype, DType::kF32);
  }
  // The store (and so every checkpoint) keeps "scale".
  EXPECT_NO_THROW(net.store.find("actor.encoder.ln.scale"));
  EXPECT_EQ(find(ts, "actor.encoder.ln.weight").shape, (std::vector<std::int64_t>{8}));
  EXPECT_EQ(ts[groups.size()].name, "rsnorm.mean");
  EXPECT_EQ(ts[groups.size() + 1].name, "rsnorm.var");
  EXPECT_EQ(ts[groups.size() + 2].name, "rsnorm.count");
  EXPECT_EQ(ts[groups.size() + 2].shape, std::vector<std::int64_t>{});
  EXPECT_EQ(ts[groups.size()].dtype, DType::kF64);
}

TEST(NamedTensors, LinearWeightIsOutByInInCOrder) {
  Net<double> net(2);
  const auto ts = named_tensors(net.store);
  const NamedTensor& w = find(ts, "actor.encoder.block0.fc1.weight");  // 8 -> 32
  ASSERT_EQ(w.shape, (std::vector<std::int64_t>{32, 8}));
  const auto m = net.store.value(net.store.find("actor.encoder.block0.fc1.weight"));
  for (Index i = 0; i < 32; ++i)
    for (Index j = 0; j < 8; ++j)
      ASSERT_EQ(tensor_element(w, static_cast<std::size_t>(i * 8 + j)), m(i, j));
  const NamedTensor& b = find(ts, "actor.encoder.block0.fc1.bias");
  EXPECT_EQ(b.shape, (std::vector<std::int64_t>{32}));
  // A Linear with one input keeps its weight a matrix [out, 1].
  ParameterStore<float> s;
  Linear<float> narrow(s, "narrow", 1, 4);
  s.allocate();
  EXPECT_EQ(named_tensors(s)[0].shape, (std::vector<std::int64_t>{4, 1}));
  EXPECT_EQ(named_tensors(s)[1].shape, (std::vector<std::int64_t>{4}));
}

TEST(NamedTensors, RoundTripIsBitExact) {
  Net<float> a(3), b(4);
  ASSERT_FALSE(Snapshot<float>(a) == Snapshot<float>(b));
  const LoadReport r = load_named_tensors(b.store, b.norm, named_tensors(a.store, a.norm));
  EXPECT_TRUE(Snapshot<float>(a) == Snapshot<float>(b));
  EXPECT_EQ(r.loaded.size(), a.store.groups().size() + 3);
  EXPECT_TRUE(r.missing.empty());
  EXPECT_TRUE(r.unexpected.empty());
  Net<double> c(5), d(6);
  load_named_tensors(d.store, d.norm, named_tensors(c.store, c.norm));
  EXPECT_TRUE(Snapshot<double>(c) == Snapshot<double>(d));
}

TEST(NamedTensors, StrictLoadRefusesMissingAndUnexpectedAndChangesNothing) {
  Net<float> a(7), b(8);
  const Snapshot<float> before(b);
  auto ts = without(named_tensors(a.store, a.norm), "actor.head.mean.bias");
  ts.push_back(make_tensor<float>("extra", {1}, std::vector<float>{1}.data(), 1));
  const WeightsError e = refusal([&] { load_named_tensors(b.store, b.norm, ts); });
  EXPECT_EQ(e.kind(), WeightsErrorKind::kName);
  EXPECT_NE(std::string(e.what()).find("1 missing: 'actor.head.mean.bias'"), std::string::npos)
      << e.what();
  EXPECT_NE(std::string(e.what()).find("1 unexpected: 'extra'"), std::string::npos) << e.what();
  EXPECT_TRUE(Snapshot<float>(b) == before);
}

TEST(NamedTensors, LenientLoadReportsAndKeepsWhatIsMissing) {
  Net<float> a(9), b(10);
  const Vector<float> before = b.store.values();
  auto ts = without(named_tensors(a.store), "actor.head.mean.bias");
  ts.push_back(make_tensor<float>("extra", {1}, std::vector<float>{1}.data(), 1));
  LoadOptions options;
  options.strict = false;
  const LoadReport r = load_named_tensors(b.store, ts, options);
  EXPECT_EQ(r.missing, std::vector<std::string>{"actor.head.mean.bias"});
  EXPECT_EQ(r.unexpected, std::vector<std::string>{"extra"});
  EXPECT_EQ(r.loaded.size(), a.store.groups().size() - 1);
  const auto id = b.store.find("actor.head.mean.bias");
  const auto& g = b.store.group(id);
  EXPECT_EQ(b.store.values().segment(g.offset, g.size()), before.segment(g.offset, g.size()));
  const auto w = a.store.find("actor.head.mean.weight");
  EXPECT_EQ(Matrix<float>(b.store.value(w)), Matrix<float>(a.store.value(w)));
}

TEST(NamedTensors, ShapeMismatchNamesTheTensorAndBothShapesInBothModes) {
  Net<float> a(11), b(12);
  const Snapshot<float> before(b);
  auto ts = named_tensors(a.store, a.norm);
  for (auto& t : ts)
    if (t.name == "actor.encoder.embed.weight") t.shape = {3, 8};  // transposed: [in, out]
  for (bool strict : {true, false}) {
    LoadOptions options;
    options.strict = strict;
    const WeightsError e = refusal([&] { load_named_tensors(b.store, b.norm, ts, options); });
    EXPECT_EQ(e.kind(), WeightsErrorKind::kShape);
    EXPECT_NE(std::string(e.what()).find(
                  "tensor 'actor.encoder.embed.weight' has shape [3, 8], the target's is [8, 3]"),
              std::string::npos)
        << e.what();
    EXPECT_TRUE(Snapshot<float>(b) == before);
  }
}

TEST(NamedTensors, Float64IntoFloatNeedsAllowNarrowing) {
  Net<double> a(13);
  Net<float> b(14);
  const Snapshot<float> before(b);
  const auto ts = named_tensors(a.store, a.norm);
  const WeightsError e = refusal([&] { load_named_tensors(b.store, b.norm, ts); });
  EXPECT_EQ(e.kind(), WeightsErrorKind::kDtype);
  EXPECT_NE(std::string(e.what()).find("allow_narrowing"), std::string::npos);
  EXPECT_TRUE(Snapshot<float>(b) == before);
  LoadOptions options;
  options.allow_narrowing = true;
  load_named_tensors(b.store, b.norm, ts, options);
  EXPECT_EQ(b.store.values(), a.store.values().cast<float>());
  EXPECT_EQ(b.norm.mean(), a.norm.mean());  // the statistics are double on both sides
  // Float into double is exact and needs nothing.
  Net<double> c(15);
  load_named_tensors(c.store, named_tensors(b.store));
  EXPECT_EQ(c.store.values(), b.store.values().cast<double>());
}

TEST(NamedTensors, NarrowingBeyondFloatRangeIsRefused) {
  ParameterStore<double> sd;
  Linear<double> ld(sd, "fc", 2, 2);
  sd.allocate();
  sd.values().setConstant(0.5);
  sd.values()[3] = 1e300;
  ParameterStore<float> sf;
  Linear<float> lf(sf, "fc", 2, 2);
  sf.allocate();
  sf.values().setConstant(2.0f);
  const Vector<float> before = sf.values();
  LoadOptions options;
  options.allow_narrowing = true;
  const WeightsError e = refusal([&] { load_named_tensors(sf, named_tensors(sd), options); });
  EXPECT_EQ(e.kind(), WeightsErrorKind::kValue);
  EXPECT_NE(std::string(e.what()).find("1e+300 is beyond float's range"), std::string::npos)
      << e.what();
  EXPECT_EQ(sf.values(), before);
}

TEST(NamedTensors, HalfTypesLoadExactly) {
  Net<float> a(16), b(17);
  for (DType half : {DType::kBF16, DType::kF16}) {
    const auto ts = named_tensors(a.store, half);
    load_named_tensors(b.store, ts);
    for (std::size_t k = 0; k < ts.size(); ++k) {
      const auto& g = b.store.groups()[k];
      const auto m = b.store.value(k);
      for (Index i = 0; i < g.rows; ++i)
        for (Index j = 0; j < g.cols; ++j)
          ASSERT_EQ(m(i, j), static_cast<float>(
                                 tensor_element(ts[k], static_cast<std::size_t>(i * g.cols + j))));
    }
    // Rounded to the half type: close to the original, not equal to it.
    EXPECT_NE(b.store.values(), a.store.values());
    EXPECT_LT((b.store.values() - a.store.values()).cwiseAbs().maxCoeff(),
              0.01f * a.store.values().cwiseAbs().maxCoeff());
  }
}

TEST(NamedTensors, InvalidStatisticsRefuseTheWholeLoad) {
  Net<float> a(18), b(19);
  const Snapshot<float> before(b);
  auto ts = named_tensors(a.store, a.norm);
  for (auto& t : ts)
    if (t.name == "rsnorm.var") set_tensor_element(t, 1, -1.0);
  const WeightsError e = refusal([&] { load_named_tensors(b.store, b.norm, ts); });
  EXPECT_EQ(e.kind(), WeightsErrorKind::kValue);
  EXPECT_NE(std::string(e.what()).find("'rsnorm.var' must be finite and non-negative"),
            std::string::npos);
  EXPECT_TRUE(Snapshot<float>(b) == before);  // the store's valid tensors were not applied either
  for (auto& t : ts)
    if (t.name == "rsnorm.var") set_tensor_element(t, 1, 1.0);
  for (auto& t : ts)
    if (t.name == "rsnorm.count") set_tensor_element(t, 0, 0.0);
  EXPECT_EQ(refusal([&] { load_named_tensors(b.store, b.norm, ts); }).kind(),
            WeightsErrorKind::kValue);
  EXPECT_TRUE(Snapshot<float>(b) == before);
}

TEST(NamedTensors, NameMapLoadsForeignNamesAndInvertsForExport) {
  Net<float> a(20), b(21);
  // PyTorch names of benchmarks/pytorch/simba_torch.py's Actor.
  const NameMap torch_to_simba = {{"encoder.blocks.0.", "actor.encoder.block0."},
                                  {"encoder.", "actor.encoder."},
                                  {"mean.", "actor.head.mean."},
                                  {"log_std.", "actor.head.log_std."}};
  const auto exported = renamed(named_tensors(a.store), inverted(torch_to_simba));
  EXPECT_EQ(exported[0].name, "encoder.embed.weight");
  EXPECT_EQ(find(exported, "encoder.blocks.0.ln.weight").shape, (std::vector<std::int64_t>{8}));
  EXPECT_NO_THROW(find(exported, "log_std.bias"));
  LoadOptions options;
  options.name_map = torch_to_simba;
  load_named_tensors(b.store, exported, options);
  EXPECT_EQ(b.store.values(), a.store.values());
  // A map that sends two tensors to one name is refused, as is a map with two rules for a prefix.
  const NameMap collide = {{"mean.", "x."}, {"log_std.", "x."}};
  EXPECT_EQ(refusal([&] { renamed(exported, collide); }).kind(), WeightsErrorKind::kName);
  const auto ts = named_tensors(a.store);
  EXPECT_EQ(refusal([&] {
              load_named_tensors(b.store, {ts[0], ts[0]}, options);
            }).kind(),
            WeightsErrorKind::kName);
  EXPECT_THROW(check_name_map({{"a", "b"}, {"a", "c"}}), std::invalid_argument);
  EXPECT_THROW(renamed(ts, {{"a", "b"}, {"a", "c"}}), std::invalid_argument);
}

TEST(NamedTensors, MalformedTensorsAreRefused) {
  Net<float> a(22), b(23);
  const Snapshot<float> before(b);
  auto ts = named_tensors(a.store, a.norm);
  ts[0].data.pop_back();
  auto e = refusal([&] { load_named_tensors(b.store, b.norm, ts); });
  EXPECT_EQ(e.kind(), WeightsErrorKind::kFormat);
  ts = named_tensors(a.store, a.norm);
  ts.push_back(ts[1]);
  e = refusal([&] { load_named_tensors(b.store, b.norm, ts); });
  EXPECT_EQ(e.kind(), WeightsErrorKind::kName);
  EXPECT_NE(std::string(e.what()).find("'actor.encoder.embed.bias' is given twice"),
            std::string::npos);
  ts = named_tensors(a.store, a.norm);
  ts[1].dtype = DType::kI32;  // 8 elements of 4 bytes: well formed, but not a float
  e = refusal([&] { load_named_tensors(b.store, b.norm, ts); });
  EXPECT_EQ(e.kind(), WeightsErrorKind::kDtype);
  EXPECT_TRUE(Snapshot<float>(b) == before);
}

TEST(NamedTensors, CollidingTargetNamesAreRefused) {
  ParameterStore<float> s;
  s.declare("x.scale", 2, 1);
  s.declare("x.weight", 2, 1);
  s.allocate();
  EXPECT_EQ(refusal([&] { named_tensors(s); }).kind(), WeightsErrorKind::kName);
}

// Exhaustive: every float16 and bfloat16 bit pattern decodes to a value that encodes back to the
// same bits (NaNs to a NaN), and rounding is to nearest with ties to even.
TEST(NamedTensors, HalfConversionsRoundTripAndRoundToNearestEven) {
  for (auto [e, m] : {std::pair{5, 10}, std::pair{8, 7}}) {
    for (std::uint32_t bits = 0; bits < 65536; ++bits) {
      const double v = detail::decode_float16(static_cast<std::uint16_t>(bits), e, m);
      const std::uint16_t back = detail::encode_float16(v, e, m);
      if (std::isnan(v))
        ASSERT_TRUE(std::isnan(detail::decode_float16(back, e, m)));
      else
        ASSERT_EQ(back, bits) << "pattern " << bits << " value " << v;
    }
  }
  using detail::encode_float16;
  EXPECT_EQ(encode_float16(1.0, 5, 10), 0x3C00);
  EXPECT_EQ(encode_float16(65504.0, 5, 10), 0x7BFF);
  EXPECT_EQ(encode_float16(65519.0, 5, 10), 0x7BFF);
  EXPECT_EQ(encode_float16(65520.0, 5, 10), 0x7C00);  // the tie rounds to even: infinity
  EXPECT_EQ(encode_float16(std::ldexp(1.0, -24), 5, 10), 0x0001);
  EXPECT_EQ(encode_float16(std::ldexp(1.0, -25), 5, 10), 0x0000);      // tie to even
  EXPECT_EQ(encode_float16(3 * std::ldexp(1.0, -25), 5, 10), 0x0002);  // tie to even
  EXPECT_EQ(encode_float16(-2.0, 5, 10), 0xC000);
  EXPECT_EQ(encode_float16(1.0, 8, 7), 0x3F80);
  EXPECT_EQ(encode_float16(1.0 + std::ldexp(1.0, -8), 8, 7), 0x3F80);      // tie to even
  EXPECT_EQ(encode_float16(1.0 + 3 * std::ldexp(1.0, -8), 8, 7), 0x3F82);  // tie to even
  EXPECT_EQ(encode_float16(std::numeric_limits<double>::max(), 8, 7), 0x7F80);
  // bfloat16 of a float agrees with truncating its bits after round-to-nearest-even on them.
  Rng rng(24);
  Vector<float> xs(1000);
  fill_standard_normal(xs, rng);
  for (Index i = 0; i < xs.size(); ++i) {
    const float x = xs[i] * 1e3f;
    std::uint32_t u;
    std::memcpy(&u, &x, 4);
    const auto expected = static_cast<std::uint16_t>((u + 0x7FFF + ((u >> 16) & 1)) >> 16);
    ASSERT_EQ(encode_float16(x, 8, 7), expected);
  }
}

}  // namespace
}  // namespace simba
