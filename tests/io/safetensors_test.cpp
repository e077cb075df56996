// safetensors: the bytes the writer produces, round trips on memory, streams and files for every
// float dtype, a header as other writers lay it out, and every hostile input refused with its kind
// and message, from memory, a stream and a file.
#include "simba/io/safetensors.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "simba/core/random.hpp"
#include "simba/io/named_tensors.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/models/simba_encoder.hpp"
#include "simba/models/value_head.hpp"
#include "support/safetensors_cases.hpp"
#include "support/weights_refusal.hpp"

namespace simba {
namespace {

using testing::refusal;

using testing::raw_safetensors;

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "simba_safetensors_" + name;
}

void expect_same(const std::vector<NamedTensor>& a, const std::vector<NamedTensor>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].name, b[i].name);
    EXPECT_EQ(a[i].shape, b[i].shape) << a[i].name;
    EXPECT_EQ(a[i].dtype, b[i].dtype) << a[i].name;
    EXPECT_EQ(a[i].data, b[i].data) << a[i].name;
  }
}

std::vector<NamedTensor> sample_tensors(DType dtype) {
  const std::vector<double> v = {1.5, -2.25, 3.0, 0.125, -0.5, 7.0};
  std::vector<NamedTensor> ts;
  ts.push_back(make_tensor("w", {2, 3}, v.data(), 6, dtype));
  ts.push_back(make_tensor("b", {3}, v.data(), 3, dtype));
  ts.push_back(make_tensor("s", {}, v.data(), 1, dtype));
  ts.push_back(make_tensor("empty", {0, 4}, v.data(), 0, dtype));
  ts.push_back(make_tensor("name \"with\" \\ and \n and \xc3\xa9", {1}, v.data(), 1, dtype));
  return ts;
}

TEST(Safetensors, WriterBytesFollowTheFormat) {
  const float v[2] = {1.0f, -2.0f};
  const std::vector<NamedTensor> ts = {make_tensor("a", {2}, v, 2)};
  const std::vector<unsigned char> bytes = safetensors_bytes(ts, {{"format", "pt"}});
  const std::string json =
      "{\"__metadata__\":{\"format\":\"pt\"},\"a\":{\"dtype\":\"F32\",\"shape\":[2],"
      "\"data_offsets\":[0,8]}}";
  const std::size_t padded = json.size() + (8 - json.size() % 8) % 8;
  ASSERT_EQ(bytes.size(), 8 + padded + 8);
  EXPECT_EQ(detail::load_le_bytes(bytes.data(), 8), padded);
  EXPECT_EQ(std::string(bytes.begin() + 8, bytes.begin() + 8 + json.size()), json);
  EXPECT_EQ(std::string(bytes.begin() + 8 + json.size(), bytes.begin() + 8 + padded),
            std::string(padded - json.size(), ' '));
  // The data: 1.0f and -2.0f, little-endian.
  const std::vector<unsigned char> data(bytes.end() - 8, bytes.end());
  EXPECT_EQ(data, (std::vector<unsigned char>{0, 0, 0x80, 0x3F, 0, 0, 0, 0xC0}));
}

TEST(Safetensors, RoundTripsOnMemoryStreamsAndFilesForEveryFloatDtype) {
  for (DType dtype : {DType::kF64, DType::kF32, DType::kF16, DType::kBF16}) {
    const auto ts = sample_tensors(dtype);
    const SafetensorsMetadata meta = {{"format", "pt"}, {"note", "\"quoted\" \xe2\x82\xac"}};
    const Safetensors m = read_safetensors(safetensors_bytes(ts, meta));
    expect_same(m.tensors, ts);
    EXPECT_EQ(m.metadata, meta);
    std::stringstream stream;
    write_safetensors(stream, ts, meta);
    expect_same(read_safetensors(stream).tensors, ts);
    const std::string path = temp_path("roundtrip.safetensors");
    save_safetensors(path, ts, meta);
    const Safetensors f = load_safetensors(path);
    expect_same(f.tensors, ts);
    EXPECT_EQ(f.metadata, meta);
    std::remove(path.c_str());
  }
}

TEST(Safetensors, AStreamReaderStopsAfterItsFile) {
  const auto a = sample_tensors(DType::kF32);
  const auto b = sample_tensors(DType::kBF16);
  std::stringstream stream;
  write_safetensors(stream, a);
  write_safetensors(stream, b);
  stream << "tail";
  expect_same(read_safetensors(stream).tensors, a);
  expect_same(read_safetensors(stream).tensors, b);
  std::string rest;
  stream >> rest;
  EXPECT_EQ(rest, "tail");
}

// A header as other writers may lay it out: whitespace, fields in another order, escapes,
// tensors listed in another order than their data, an integer tensor among the float ones.
TEST(Safetensors, ReadsHeadersLaidOutByOtherWriters) {
  const std::string header =
      "{ \"z\" : { \"data_offsets\" : [ 4 , 12 ], \"shape\" : [ 2 ], \"dtype\" : \"I32\" },\n"
      "  \"caf\\u00e9 \\ud83d\\ude00\\/\": {\"dtype\":\"F32\",\"shape\":[1],"
      "\"data_offsets\":[0,4]},\n"
      "  \"__metadata__\": {}\t}   ";
  std::vector<unsigned char> data = {0, 0, 0x80, 0x3F, 7, 0, 0, 0, 0xFF, 0xFF, 0xFF, 0xFF};
  const Safetensors s = read_safetensors(raw_safetensors(header, data));
  ASSERT_EQ(s.tensors.size(), 2u);
  EXPECT_EQ(s.tensors[0].name, "caf\xc3\xa9 \xf0\x9f\x98\x80/");  // in data order
  EXPECT_EQ(tensor_element(s.tensors[0], 0), 1.0);
  EXPECT_EQ(s.tensors[1].dtype, DType::kI32);
  EXPECT_EQ(tensor_element(s.tensors[1], 0), 7.0);
  EXPECT_EQ(tensor_element(s.tensors[1], 1), -1.0);
  EXPECT_TRUE(s.metadata.empty());
  EXPECT_TRUE(read_safetensors(raw_safetensors("{}")).tensors.empty());
}

TEST(Safetensors, EveryHostileInputIsRefusedWithItsMessage) {
  const auto cases = testing::hostile_safetensors();
  ASSERT_GE(cases.size(), 30u);
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const WeightsError e = refusal([&] { read_safetensors(c.bytes, "case.safetensors"); });
    EXPECT_EQ(e.kind(), c.kind) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
    EXPECT_EQ(e.source(), "case.safetensors");
    std::stringstream stream(std::string(c.bytes.begin(), c.bytes.end()));
    if (c.refused_from_stream) {
      const WeightsError s = refusal([&] { read_safetensors(stream); });
      // A stream's size is not known beforehand: running out is truncation, whatever the header.
      if (c.kind == WeightsErrorKind::kTruncated)
        EXPECT_EQ(s.kind(), WeightsErrorKind::kTruncated) << s.what();
      else
        EXPECT_NE(std::string(s.what()).find(c.message), std::string::npos) << s.what();
    } else {
      EXPECT_NO_THROW(read_safetensors(stream));
    }
    const std::string path = temp_path(std::string(c.name) + ".safetensors");
    {
      std::ofstream out(path, std::ios::binary);
      out.write(reinterpret_cast<const char*>(c.bytes.data()),
                static_cast<std::streamsize>(c.bytes.size()));
    }
    const WeightsError f = refusal([&] { load_safetensors(path); });
    EXPECT_EQ(f.kind(), c.kind) << f.what();
    EXPECT_NE(std::string(f.what()).find(c.message), std::string::npos) << f.what();
    std::remove(path.c_str());
  }
}

TEST(Safetensors, TruncatedFilesAreRefusedAtEveryLength) {
  const std::vector<unsigned char> bytes = safetensors_bytes(sample_tensors(DType::kF32));
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::vector<unsigned char> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    const WeightsError e = refusal([&] { read_safetensors(cut); });
    // Cut inside the header, the JSON may end early instead of being short.
    EXPECT_TRUE(e.kind() == WeightsErrorKind::kTruncated || e.kind() == WeightsErrorKind::kFormat)
        << n << ": " << e.what();
    std::stringstream stream(std::string(cut.begin(), cut.end()));
    EXPECT_THROW(read_safetensors(stream), WeightsError) << n;
  }
}

TEST(Safetensors, WriterRefusesWhatTheReaderWouldAndWritesNothing) {
  const float v[1] = {1};
  const std::vector<std::vector<NamedTensor>> bad = {
      {make_tensor("a", {1}, v, 1), make_tensor("a", {1}, v, 1)},
      {make_tensor("__metadata__", {1}, v, 1)},
      {make_tensor("", {1}, v, 1)},
      {make_tensor("\xff", {1}, v, 1)},
      {NamedTensor{"short", {2}, DType::kF32, {0, 0, 0, 0}}},
  };
  for (const auto& ts : bad) {
    std::stringstream stream;
    EXPECT_EQ(refusal([&] { write_safetensors(stream, ts); }).kind(), WeightsErrorKind::kFormat);
    EXPECT_TRUE(stream.str().empty());
  }
  std::stringstream stream;
  EXPECT_EQ(refusal([&] {
              write_safetensors(stream, {}, {{"k", "1"}, {"k", "2"}});
            }).kind(),
            WeightsErrorKind::kFormat);
}

TEST(Safetensors, FilesThatAreNotRegularOrAbsentAreIoErrors) {
  EXPECT_EQ(refusal([] { load_safetensors(::testing::TempDir()); }).kind(), WeightsErrorKind::kIo);
  EXPECT_EQ(refusal([] { load_safetensors(temp_path("does_not_exist")); }).kind(),
            WeightsErrorKind::kIo);
  EXPECT_EQ(refusal([] { save_safetensors(temp_path("no_such_dir/x.safetensors"), {}); }).kind(),
            WeightsErrorKind::kIo);
}

TEST(Safetensors, SaveReplacesAFileAtomically) {
  const std::string path = temp_path("replace.safetensors");
  save_safetensors(path, sample_tensors(DType::kF32));
  save_safetensors(path, sample_tensors(DType::kBF16));
  expect_same(load_safetensors(path).tensors, sample_tensors(DType::kBF16));
  std::remove(path.c_str());
}

// A network through a file and back: the outputs are bit-identical.
TEST(Safetensors, ANetworkThroughAFileGivesTheSameOutputs) {
  const auto build = [](ParameterStore<float>& s, std::uint64_t seed) {
    auto enc = std::make_unique<SimbaEncoder<float>>(s, "critic.encoder", 5, 16, 2);
    auto head = std::make_unique<ValueHead<float>>(s, "critic.head", 16);
    s.allocate();
    Rng rng(seed);
    enc->reset_parameters(rng);
    head->reset_parameters(rng);
    return std::make_pair(std::move(enc), std::move(head));
  };
  ParameterStore<float> sa, sb;
  auto a = build(sa, 1);
  auto b = build(sb, 2);
  RunningNorm<float> na("rsnorm", 5), nb("rsnorm", 5);
  Rng rng(3);
  Matrix<float> x(5, 7);
  fill_standard_normal(x, rng);
  na.update(x);
  const std::string path = temp_path("network.safetensors");
  save_safetensors(path, named_tensors(sa, na), {{"format", "pt"}});
  load_named_tensors(sb, nb, load_safetensors(path).tensors);
  std::remove(path.c_str());
  const Matrix<float> ya = a.second->predict(a.first->predict(na.predict(x)));
  const Matrix<float> yb = b.second->predict(b.first->predict(nb.predict(x)));
  EXPECT_EQ(ya, yb);
}

}  // namespace
}  // namespace simba
