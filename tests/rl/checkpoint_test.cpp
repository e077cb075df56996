// The checkpoint container (format, checksums, atomic save, refusal of damaged files) and the
// network sections (ParameterStore, RunningNorm, AdamW): bit-exact round trips, and refused loads
// that leave every object untouched.
#include "simba/core/checkpoint.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <iterator>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "simba/core/crc32.hpp"
#if SIMBA_POSIX_IO  // set by checkpoint.hpp: POSIX file I/O, so mkfifo and getpid exist
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#endif
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/running_norm.hpp"
#include "simba/nn/network_checkpoint.hpp"
#include "simba/optim/adamw.hpp"

namespace simba {
namespace checkpoint_test {
namespace {

namespace fs = std::filesystem;
using Kind = CheckpointError::Kind;
using Bytes = std::vector<unsigned char>;

// A fresh directory per test, removed afterwards.
class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
#if SIMBA_POSIX_IO
    const std::string pid = std::to_string(::getpid());
#else
    const std::string pid = "0";
#endif
    dir_ = fs::path(::testing::TempDir()) /
           ("simba_ckpt_" + pid + "_" + info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

Bytes read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Replaces the file rather than truncating it: ext4 flushes files truncated and rewritten in place,
// which makes a loop of a thousand rewrites take seconds.
void write_bytes(const std::string& path, const Bytes& bytes) {
  fs::remove(path);
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

// Recomputes both checksums after a deliberate edit, so the edit itself is what is detected.
void reseal(Bytes& b) {
  const std::uint32_t header = crc32(b.data(), 20);
  for (int i = 0; i < 4; ++i) b[20 + i] = static_cast<unsigned char>(header >> (8 * i));
  const std::size_t body = b.size() - 4;
  const std::uint32_t all = crc32(b.data(), body);
  for (int i = 0; i < 4; ++i) b[body + i] = static_cast<unsigned char>(all >> (8 * i));
}

// Runs f, which must throw CheckpointError of `kind`; returns its message.
template <typename F>
std::string expect_error(Kind kind, F&& f) {
  try {
    f();
  } catch (const CheckpointError& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no CheckpointError thrown, expected " << to_string(kind);
  return "";
}

template <typename Derived>
bool same_bits(const Eigen::DenseBase<Derived>& a, const Eigen::DenseBase<Derived>& b) {
  using S = typename Derived::Scalar;
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  const auto& x = a.derived();
  const auto& y = b.derived();
  return std::memcmp(x.data(), y.data(), static_cast<std::size_t>(x.size()) * sizeof(S)) == 0;
}

// ---- CRC-32 ----------------------------------------------------------------------------------

TEST(Crc32Test, KnownValues) {
  EXPECT_EQ(crc32("", 0), 0u);
  EXPECT_EQ(crc32("a", 1), 0xE8B7BE43u);
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  const char fox[] = "The quick brown fox jumps over the lazy dog";
  EXPECT_EQ(crc32(fox, sizeof(fox) - 1), 0x414FA339u);
}

TEST(Crc32Test, PiecewiseEqualsWholeAndMatchesBitwiseDefinition) {
  Rng rng(1);
  Bytes data(1000);
  for (auto& b : data) b = static_cast<unsigned char>(rng());
  // The bit-at-a-time definition, to check the sliced tables at every length and alignment.
  const auto slow = [](const unsigned char* p, std::size_t n) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (std::size_t i = 0; i < n; ++i) {
      c ^= p[i];
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
    }
    return ~c;
  };
  for (std::size_t start : {0, 1, 3, 7}) {
    for (std::size_t n = 0; n < 40; ++n)
      ASSERT_EQ(crc32(data.data() + start, n), slow(data.data() + start, n)) << start << " " << n;
  }
  const std::uint32_t whole = crc32(data.data(), data.size());
  EXPECT_EQ(whole, slow(data.data(), data.size()));
  for (std::size_t cut : {0, 1, 5, 8, 13, 500, 999, 1000})
    EXPECT_EQ(crc32(data.data() + cut, data.size() - cut, crc32(data.data(), cut)), whole) << cut;
}

// ---- Container -------------------------------------------------------------------------------

TEST_F(CheckpointTest, ValuesRoundTripBitExact) {
  const float f32_values[] = {1.5f, -0.0f, std::numeric_limits<float>::denorm_min(),
                              std::numeric_limits<float>::infinity(), std::nanf("0x12345")};
  const double f64_values[] = {-2.25, 1e-310, -std::numeric_limits<double>::infinity(),
                               std::nan("0x123456789")};
  const std::string binary("a\0b\xff", 4);
  CheckpointWriter w;
  w.begin_section("scalars");
  w.write_u32(0xDEADBEEFu);
  w.write_u64(0x0123456789ABCDEFull);
  w.write_i64(-42);
  w.write_f32(f32_values[4]);
  w.write_f64(f64_values[3]);
  w.write_string("");
  w.write_string(binary);
  w.begin_section("arrays");
  w.write_array(f32_values, 5);
  w.write_array(f64_values, 4);
  w.write_array(static_cast<const double*>(nullptr), 0);
  Matrix<float> m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  w.write_array(m);
  w.begin_section("empty");
  const std::string file = path("values.ckpt");
  w.save(file);

  const CheckpointReader r(file);
  EXPECT_EQ(r.version(), kCheckpointFormatVersion);
  EXPECT_EQ(r.section_names(), (std::vector<std::string>{"scalars", "arrays", "empty"}));
  EXPECT_TRUE(r.has_section("empty"));
  EXPECT_FALSE(r.has_section("missing"));
  SectionReader s = r.section("scalars");
  EXPECT_EQ(s.read_u32(), 0xDEADBEEFu);
  EXPECT_EQ(s.read_u64(), 0x0123456789ABCDEFull);
  EXPECT_EQ(s.read_i64(), -42);
  const float f = s.read_f32();
  const double d = s.read_f64();
  EXPECT_EQ(std::memcmp(&f, &f32_values[4], 4), 0);
  EXPECT_EQ(std::memcmp(&d, &f64_values[3], 8), 0);
  EXPECT_EQ(s.read_string(), "");
  EXPECT_EQ(s.read_string(), binary);
  EXPECT_TRUE(s.at_end());
  EXPECT_NO_THROW(s.expect_end());

  SectionReader a = r.section("arrays");
  float f32_back[5];
  a.read_array(f32_back, 5);
  EXPECT_EQ(std::memcmp(f32_back, f32_values, sizeof(f32_back)), 0);
  const Vector<double> d_back = a.read_vector<double>();
  ASSERT_EQ(d_back.size(), 4);
  EXPECT_EQ(std::memcmp(d_back.data(), f64_values, sizeof(f64_values)), 0);
  EXPECT_EQ(a.read_vector<double>().size(), 0);
  Matrix<float> m_back(2, 3);
  a.read_array(m_back.data(), 6);
  EXPECT_EQ(m_back, m);
  a.expect_end();
  EXPECT_TRUE(r.section("empty").at_end());
}

TEST_F(CheckpointTest, FileLayoutIsLittleEndianAsDocumented) {
  CheckpointWriter w;
  w.begin_section("ab");
  w.write_u32(0x01020304u);
  const Bytes b = w.bytes();
  // header 24 + name length 4 + "ab" + payload length 8 + tag 1 + u32 4 + trailer 4
  ASSERT_EQ(b.size(), 47u);
  EXPECT_EQ(std::memcmp(b.data(), kCheckpointMagic, 8), 0);
  EXPECT_EQ(Bytes(b.begin() + 8, b.begin() + 12), (Bytes{1, 0, 0, 0}));
  EXPECT_EQ(Bytes(b.begin() + 12, b.begin() + 20), (Bytes{47, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(Bytes(b.begin() + 24, b.begin() + 30), (Bytes{2, 0, 0, 0, 'a', 'b'}));
  EXPECT_EQ(Bytes(b.begin() + 30, b.begin() + 38), (Bytes{5, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(Bytes(b.begin() + 38, b.begin() + 43), (Bytes{1, 4, 3, 2, 1}));
  const std::uint32_t crc = crc32(b.data(), 43);
  EXPECT_EQ(b[43] | b[44] << 8 | b[45] << 16 | static_cast<std::uint32_t>(b[46]) << 24, crc);
  // save() writes the same image.
  const std::string file = path("layout.ckpt");
  w.save(file);
  EXPECT_EQ(read_bytes(file), b);
}

TEST_F(CheckpointTest, WriterMisuseThrows) {
  CheckpointWriter w;
  EXPECT_THROW(w.write_u32(1), std::logic_error);
  EXPECT_THROW(w.begin_section(""), std::invalid_argument);
  w.begin_section("a");
  EXPECT_THROW(w.begin_section("a"), std::invalid_argument);
}

TEST_F(CheckpointTest, SectionReadsAreTypeAndBoundsChecked) {
  CheckpointWriter w;
  w.begin_section("s");
  w.write_u32(7);
  w.write_array(std::vector<float>{1, 2, 3}.data(), 3);
  const std::string file = path("typed.ckpt");
  w.save(file);
  const CheckpointReader r(file);
  {
    SectionReader s = r.section("s");
    const std::string msg = expect_error(Kind::kLayout, [&] { s.read_u64(); });
    EXPECT_NE(msg.find("section 's'"), std::string::npos) << msg;
    EXPECT_NE(msg.find(file), std::string::npos) << msg;
  }
  {
    SectionReader s = r.section("s");
    s.read_u32();
    expect_error(Kind::kLayout, [&] { s.expect_end(); });
    float out[4];
    expect_error(Kind::kLayout, [&] { s.read_array(out, 4); });  // wrong length
  }
  {
    SectionReader s = r.section("s");
    s.read_u32();
    expect_error(Kind::kLayout, [&] { s.read_vector<double>(); });  // wrong element type
  }
  {
    SectionReader s = r.section("s");
    s.read_u32();
    s.read_vector<float>();
    expect_error(Kind::kLayout, [&] { s.read_f64(); });  // past the end
  }
  expect_error(Kind::kLayout, [&] { r.section("t"); });
}

TEST_F(CheckpointTest, ArrayCountLargerThanTheSectionIsRefused) {
  // A well-sealed file whose array claims 2^61 elements: bounds checks must not overflow.
  CheckpointWriter w;
  w.begin_section("s");
  w.write_array(std::vector<double>{1, 2}.data(), 2);
  Bytes b = w.bytes();
  const std::size_t count_at = 24 + 4 + 1 + 8 + 1;
  for (int i = 0; i < 8; ++i) b[count_at + i] = i == 7 ? 0x20 : 0;
  reseal(b);
  const std::string file = path("huge.ckpt");
  write_bytes(file, b);
  const CheckpointReader r(file);
  SectionReader s = r.section("s");
  expect_error(Kind::kLayout, [&] { s.read_vector<double>(); });
}

TEST_F(CheckpointTest, MalformedSectionTableWithValidChecksumsIsCorrupt) {
  CheckpointWriter w;
  w.begin_section("s");
  w.write_u32(1);
  Bytes b = w.bytes();
  b[24 + 4 + 1] = 0xFF;  // the section's payload length now overruns the file
  reseal(b);
  const std::string file = path("table.ckpt");
  write_bytes(file, b);
  expect_error(Kind::kCorrupt, [&] { CheckpointReader r(file); });
}

// ---- Section tables of many sections (issue 23) ------------------------------------------
// Loading used to compare each section's name with every earlier one (and has_section() scanned
// the table), so the 300,000 sections below took minutes; these tests take milliseconds.

// A sealed image made by hand, not by CheckpointWriter (which refuses what some of these hold): one
// empty section per name, in order.
Bytes image_of_empty_sections(const std::vector<std::string>& names) {
  Bytes b(24, 0);
  const auto put = [&](std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) b.push_back(static_cast<unsigned char>(v >> (8 * i)));
  };
  for (const std::string& name : names) {
    put(name.size(), 4);
    b.insert(b.end(), name.begin(), name.end());
    put(0, 8);  // payload length
  }
  put(0, 4);  // trailer, filled in by reseal()
  std::memcpy(b.data(), kCheckpointMagic, 8);
  for (int i = 0; i < 4; ++i)
    b[8 + i] = static_cast<unsigned char>(kCheckpointFormatVersion >> (8 * i));
  for (int i = 0; i < 8; ++i) b[12 + i] = static_cast<unsigned char>(b.size() >> (8 * i));
  reseal(b);
  return b;
}

// "s0", "s1", ... "s<n-1>".
std::vector<std::string> numbered_names(std::size_t n) {
  std::vector<std::string> names;
  names.reserve(n);
  for (std::size_t i = 0; i < n; ++i) names.push_back("s" + std::to_string(i));
  return names;
}

TEST(CheckpointSectionTableTest, AsManySectionsAsTheLimitLoadAndAreFoundByName) {
  const std::vector<std::string> names = numbered_names(kMaxCheckpointSections);
  const CheckpointReader r = CheckpointReader::from_memory(image_of_empty_sections(names));
  EXPECT_EQ(r.section_names(), names);  // file order, not name order
  std::size_t found = 0;
  for (const std::string& name : names) found += r.has_section(name) ? 1 : 0;
  EXPECT_EQ(found, names.size());
  EXPECT_FALSE(r.has_section("s" + std::to_string(names.size())));
  EXPECT_FALSE(r.has_section("s"));
  EXPECT_FALSE(r.has_section("t"));
  EXPECT_EQ(r.section("s12345").name(), "s12345");
  EXPECT_TRUE(r.section("s65535").at_end());
  expect_error(Kind::kLayout, [&] { r.section("s65536"); });
}

TEST(CheckpointSectionTableTest, MoreSectionsThanTheLimitAreRefusedWithTheCountAndTheLimit) {
  for (const std::size_t n : {kMaxCheckpointSections + 1, std::size_t{300000}}) {
    const std::string msg = expect_error(Kind::kCorrupt, [&] {
      CheckpointReader::from_memory(image_of_empty_sections(numbered_names(n)), "many.ckpt");
    });
    EXPECT_NE(msg.find("checkpoint 'many.ckpt': corrupt: the file has " + std::to_string(n) +
                       " sections, more than the limit of 65536"),
              std::string::npos)
        << msg;
  }
}

TEST(CheckpointSectionTableTest, ADuplicateAmongManySectionsIsRefusedNamingIt) {
  std::vector<std::string> names = numbered_names(kMaxCheckpointSections - 1);
  names.push_back("s0");
  std::string msg = expect_error(
      Kind::kCorrupt, [&] { CheckpointReader::from_memory(image_of_empty_sections(names)); });
  EXPECT_NE(msg.find("corrupt: section 's0' appears twice"), std::string::npos) << msg;

  // The section named is the first, in file order, whose name an earlier section has; it is not
  // the first in name order ('a'), nor the first name that repeats ('y').
  msg = expect_error(Kind::kCorrupt, [&] {
    CheckpointReader::from_memory(image_of_empty_sections({"y", "a", "z", "z", "a", "y", "y"}));
  });
  EXPECT_NE(msg.find("section 'z' appears twice"), std::string::npos) << msg;
}

TEST(CheckpointSectionTableTest, TheWriterStopsAtTheLimit) {
  CheckpointWriter w;
  const std::vector<std::string> names = numbered_names(kMaxCheckpointSections);
  for (const std::string& name : names) w.begin_section(name);
  try {
    w.begin_section("one_more");
    ADD_FAILURE() << "section 65537 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'one_more' would be section 65537, more than the limit "
                                         "of 65536"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(w.begin_section("s0"), std::invalid_argument);  // duplicates are still refused
  EXPECT_EQ(CheckpointReader::from_memory(w.bytes()).section_names(), names);
}

TEST_F(CheckpointTest, MissingFileAndDirectoryGiveIoErrors) {
  const std::string missing = path("does_not_exist.ckpt");
  const std::string msg = expect_error(Kind::kIo, [&] { CheckpointReader r(missing); });
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;
  EXPECT_NE(msg.find("I/O error"), std::string::npos) << msg;
  expect_error(Kind::kIo, [&] { CheckpointReader r(dir_.string()); });
  CheckpointWriter w;
  w.begin_section("s");
  expect_error(Kind::kIo, [&] { w.save(path("no_such_dir/x.ckpt")); });
}

// The temporaries next to `file` (write_file_atomically names them file.tmp.<suffix>).
std::vector<std::string> temporaries_of(const fs::path& dir, const std::string& file) {
  std::vector<std::string> found;
  const std::string prefix = fs::path(file).filename().string() + ".tmp";
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind(prefix, 0) == 0) found.push_back(e.path().string());
  return found;
}

TEST_F(CheckpointTest, SaveIsAtomicAndLeavesNoTemporaryFile) {
  const std::string file = path("atomic.ckpt");
  CheckpointWriter first;
  first.begin_section("v");
  first.write_u32(1);
  first.save(file);
  EXPECT_TRUE(temporaries_of(dir_, file).empty());

  // A stale file (or directory) of the old fixed temporary name neither blocks a save nor is used.
  fs::create_directory(file + ".tmp");
  CheckpointWriter second;
  second.begin_section("v");
  second.write_u32(2);
  second.save(file);
  EXPECT_EQ(CheckpointReader(file).section("v").read_u32(), 2u);
  fs::remove(file + ".tmp");
  EXPECT_TRUE(temporaries_of(dir_, file).empty());

  // A failing rename (a directory where the file should go) throws kIo naming the path and
  // leaves no temporary behind.
  const std::string blocked = path("blocked.ckpt");
  fs::create_directory(blocked);
  fs::create_directory(blocked + "/inside");  // not empty: rename over it fails everywhere
  const std::string msg = expect_error(Kind::kIo, [&] { second.save(blocked); });
  EXPECT_NE(msg.find(blocked), std::string::npos) << msg;
  EXPECT_TRUE(fs::is_directory(blocked + "/inside"));
  EXPECT_TRUE(temporaries_of(dir_, blocked).empty());
  fs::remove_all(blocked);

  std::vector<std::string> entries;
  for (const auto& e : fs::directory_iterator(dir_)) entries.push_back(e.path().string());
  EXPECT_EQ(entries, std::vector<std::string>{file});
}

TEST_F(CheckpointTest, SaveNeverWritesThroughALinkAtTheTemporaryName) {
  // Before: save() opened `path`.tmp with O_TRUNC and followed a planted link to any file.
  const std::string victim = path("victim.txt");
  { std::ofstream(victim) << "precious"; }
  const std::string file = path("run.ckpt");
  std::error_code ec;
  fs::create_symlink(victim, file + ".tmp", ec);
  if (ec) GTEST_SKIP() << "cannot create a symbolic link here: " << ec.message();
  CheckpointWriter w;
  w.begin_section("v");
  w.write_u32(7);
  w.save(file);
  std::ifstream in(victim);
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(content, "precious");
  EXPECT_TRUE(fs::is_symlink(file + ".tmp"));
  EXPECT_FALSE(fs::is_symlink(file));
  EXPECT_EQ(CheckpointReader(file).section("v").read_u32(), 7u);
}

TEST_F(CheckpointTest, NonRegularFilesAreRefusedWithoutBlocking) {
  expect_error(Kind::kIo, [&] { CheckpointReader r(dir_.string()); });
  if (fs::exists("/dev/zero")) expect_error(Kind::kIo, [&] { CheckpointReader r("/dev/zero"); });
#if SIMBA_POSIX_IO
  // Before: open() of a FIFO without a writer blocked forever.
  const std::string fifo = path("fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto result = std::async(std::launch::async, [&] {
    try {
      CheckpointReader r(fifo);
    } catch (const CheckpointError& e) {
      return std::string(to_string(e.kind())) + ": " + e.what();
    }
    return std::string("accepted");
  });
  if (result.wait_for(std::chrono::seconds(10)) == std::future_status::timeout) {
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);  // unblocks the reader
    if (fd >= 0) ::close(fd);
    result.wait();
    FAIL() << "opening a FIFO blocked";
  }
  const std::string msg = result.get();
  EXPECT_EQ(msg.rfind("I/O error", 0), 0u) << msg;
  EXPECT_NE(msg.find("not a regular file"), std::string::npos) << msg;
#else
  GTEST_SKIP() << "the FIFO case needs mkfifo (SIMBA_NO_POSIX build)";
#endif
}

TEST_F(CheckpointTest, TheHeaderIsCheckedBeforeTheBodyIsReadOrAllocated) {
  // A 100 GiB sparse file of zeros: before, the reader allocated its size first (std::bad_alloc).
  const std::string sparse = path("sparse.ckpt");
  { std::ofstream(sparse).put('\0'); }
  std::error_code ec;
  fs::resize_file(sparse, std::uintmax_t{100} << 30, ec);
  if (!ec) {
    const std::string msg = expect_error(Kind::kCorrupt, [&] { CheckpointReader r(sparse); });
    EXPECT_NE(msg.find("bad magic"), std::string::npos) << msg;
  }
  fs::remove(sparse);

  // A valid header that declares more than the limit, or more than a stream holds.
  CheckpointWriter w;
  w.begin_section("s");
  w.write_u64(5);
  Bytes b = w.bytes();
  const auto declare = [&](std::uint64_t size) {
    Bytes h = b;
    for (int i = 0; i < 8; ++i) h[12 + i] = static_cast<unsigned char>(size >> (8 * i));
    const std::uint32_t crc = crc32(h.data(), 20);
    for (int i = 0; i < 4; ++i) h[20 + i] = static_cast<unsigned char>(crc >> (8 * i));
    return h;
  };
  const Bytes huge = declare(kMaxCheckpointBytes + 1);
  std::string msg = expect_error(Kind::kCorrupt, [&] { CheckpointReader::from_memory(huge); });
  EXPECT_NE(msg.find("limit"), std::string::npos) << msg;
  write_bytes(path("huge.ckpt"), huge);
  expect_error(Kind::kCorrupt, [&] { CheckpointReader r(path("huge.ckpt")); });
  const Bytes lying = declare(std::uint64_t{1} << 39);  // 512 GiB, within the limit
  std::istringstream in(std::string(lying.begin(), lying.end()));
  msg = expect_error(Kind::kTruncated, [&] { CheckpointReader::from_stream(in); });
  EXPECT_NE(msg.find(std::to_string(lying.size()) + " bytes"), std::string::npos) << msg;
  expect_error(Kind::kTruncated, [&] { CheckpointReader::from_memory(lying); });
}

TEST_F(CheckpointTest, RandomEngineStatesMustRoundTripAndNotBeDegenerate) {
  Rng engine(42);
  engine.discard(7);
  std::string zeros;
  for (std::size_t i = 0; i < Rng::state_size; ++i) zeros += "0 ";
  zeros += std::to_string(Rng::state_size);
  const std::string texts[] = {rng_state(engine), zeros, rng_state(engine) + " junk",
                               rng_state(engine) + " ", "12 34"};
  CheckpointWriter w;
  w.begin_section("engines");
  for (const auto& t : texts) w.write_string(t);
  const CheckpointReader reader = CheckpointReader::from_memory(w.bytes());
  SectionReader r = reader.section("engines");
  EXPECT_EQ(r.read_rng("engine"), engine);
  for (const char* what : {"all-zero state", "trailing junk", "trailing space", "short text"}) {
    const std::string msg = expect_error(Kind::kLayout, [&] { r.read_rng("engine"); });
    EXPECT_NE(msg.find("malformed engine state"), std::string::npos) << what << ": " << msg;
  }
  r.expect_end();
}

TEST_F(CheckpointTest, CountsAboveTheDocumentedBoundAreRefused) {
  CheckpointWriter w;
  w.begin_section("c");
  for (std::int64_t v : {std::int64_t{0}, kMaxCheckpointCount, kMaxCheckpointCount + 1,
                         std::numeric_limits<std::int64_t>::max(), std::int64_t{-1}})
    w.write_i64(v);
  const CheckpointReader reader = CheckpointReader::from_memory(w.bytes());
  SectionReader r = reader.section("c");
  EXPECT_EQ(r.read_count("n"), 0);
  EXPECT_EQ(r.read_count("n"), kMaxCheckpointCount);
  for (int i = 0; i < 3; ++i) {
    const std::string msg = expect_error(Kind::kLayout, [&] { r.read_count("the step count"); });
    EXPECT_NE(msg.find("the step count is"), std::string::npos) << msg;
  }
}

// ---- Network checkpoints ---------------------------------------------------------------------

// A small network built from Linear layers, its observation normaliser and optimiser.
// hidden and the name of the first layer vary to make layouts differ.
template <typename S>
struct Agent {
  Agent(std::uint64_t seed, Index hidden = 5, const std::string& first = "fc1")
      : fc1(store, first, 3, hidden),
        fc2(store, "fc2", hidden, 2),
        norm("rsnorm", 3),
        opt(make_opt()) {
    Rng rng(seed);
    fc1.reset_parameters(rng);
    fc2.reset_parameters(rng);
  }

  AdamW<S>& make_opt() {
    store.allocate();
    opt_storage = std::make_unique<AdamW<S>>(store, AdamWConfig{1e-2, 0.9, 0.999, 1e-8, 1e-2});
    return *opt_storage;
  }

  // Random parameters, statistics and a few optimiser steps, all from `seed`.
  void scramble(std::uint64_t seed) {
    Rng rng(seed);
    fc1.reset_parameters(rng);
    fc2.reset_parameters(rng);
    Matrix<S> batch(3, 4);
    for (int i = 0; i < 3; ++i) {
      fill_standard_normal(batch, rng);
      norm.update(batch);
    }
    for (int i = 0; i < 3; ++i) {
      fill_standard_normal(store.grads(), rng);
      opt.step();
    }
  }

  ParameterStore<S> store;
  Linear<S> fc1, fc2;
  RunningNorm<S> norm;
  std::unique_ptr<AdamW<S>> opt_storage;
  AdamW<S>& opt;
};

// Everything a load may change, for bit-for-bit comparison.
template <typename S>
struct Snapshot {
  explicit Snapshot(const Agent<S>& a)
      : values(a.store.values()),
        mean(a.norm.mean()),
        var(a.norm.var()),
        count(a.norm.count()),
        m(a.opt.exp_avg()),
        v(a.opt.exp_avg_sq()),
        step(a.opt.step_count()) {}
  Vector<S> values;
  Eigen::VectorXd mean, var;
  double count;
  Vector<S> m, v;
  std::int64_t step;
};

template <typename S>
void expect_same_state(const Snapshot<S>& want, const Agent<S>& got, const std::string& context) {
  const Snapshot<S> now(got);
  EXPECT_TRUE(same_bits(want.values, now.values)) << context;
  EXPECT_TRUE(same_bits(want.mean, now.mean)) << context;
  EXPECT_TRUE(same_bits(want.var, now.var)) << context;
  EXPECT_EQ(std::memcmp(&want.count, &now.count, sizeof(double)), 0) << context;
  EXPECT_TRUE(same_bits(want.m, now.m)) << context;
  EXPECT_TRUE(same_bits(want.v, now.v)) << context;
  EXPECT_EQ(want.step, now.step) << context;
}

template <typename S>
void round_trip(const std::string& file) {
  Agent<S> a(1), b(2);
  a.scramble(10);
  b.scramble(20);
  ASSERT_FALSE(same_bits(a.store.values(), b.store.values()));
  save_network(file, a.store, &a.norm, &a.opt);
  EXPECT_FALSE(fs::exists(file + ".tmp"));
  load_network(file, b.store, &b.norm, &b.opt);
  expect_same_state(Snapshot<S>(a), b, "after load");
  // The network views the loaded values, and training continues identically.
  Matrix<S> x(3, 2);
  x.setConstant(S(0.5));
  EXPECT_EQ(a.fc2.predict(a.fc1.predict(x)), b.fc2.predict(b.fc1.predict(x)));
  Rng rng(3);
  fill_standard_normal(a.store.grads(), rng);
  b.store.grads() = a.store.grads();
  a.opt.step();
  b.opt.step();
  EXPECT_TRUE(same_bits(a.store.values(), b.store.values()));
}

TEST_F(CheckpointTest, NetworkRoundTripIsBitExactInFloat) { round_trip<float>(path("f.ckpt")); }
TEST_F(CheckpointTest, NetworkRoundTripIsBitExactInDouble) { round_trip<double>(path("d.ckpt")); }

TEST_F(CheckpointTest, NetworkRoundTripsThroughStreamsAndMemoryBitExact) {
  Agent<float> a(1), b(2), c(3);
  a.scramble(10);
  b.scramble(20);
  c.scramble(30);
  // The stream image is byte for byte the file image.
  save_network(path("a.ckpt"), a.store, &a.norm, &a.opt);
  std::ostringstream out;
  save_network(out, a.store, &a.norm, &a.opt);
  const Bytes file = read_bytes(path("a.ckpt"));
  const std::string image = out.str();
  EXPECT_EQ(Bytes(image.begin(), image.end()), file);
  const Bytes memory = network_bytes(a.store, &a.norm, &a.opt);
  EXPECT_EQ(memory, file);

  std::istringstream in(out.str());
  load_network(in, b.store, &b.norm, &b.opt);
  expect_same_state(Snapshot<float>(a), b, "from a stream");
  load_network(memory, c.store, &c.norm, &c.opt);
  expect_same_state(Snapshot<float>(a), c, "from memory");
  EXPECT_EQ(CheckpointReader::from_memory(out.str()).section_names(),
            CheckpointReader(path("a.ckpt")).section_names());

  // A refused stream or buffer changes nothing either.
  Agent<float> d(4);
  const Snapshot<float> before(d);
  Bytes damaged = memory;
  damaged[damaged.size() / 2] ^= 1;
  expect_error(Kind::kCorrupt, [&] { load_network(damaged, d.store, &d.norm, &d.opt); });
  std::istringstream cut(image.substr(0, image.size() - 5));
  expect_error(Kind::kTruncated, [&] { load_network(cut, d.store, &d.norm, &d.opt); });
  expect_same_state(before, d, "after refused loads");
}

TEST_F(CheckpointTest, NetworksEmbeddedInAUsersOwnStreamAmongOtherData) {
  Agent<double> a(1), b(2);
  a.scramble(10);
  b.scramble(20);
  // A user's format: a text header, two networks, more data; the reader stops after each image.
  std::stringstream io;
  io << "my-format v3\n";
  save_network(io, a.store, &a.norm, &a.opt);
  io << "middle";
  save_network(io, b.store);
  io << "tail data";

  Agent<double> x(3), y(4);
  std::string line;
  std::getline(io, line);
  EXPECT_EQ(line, "my-format v3");
  load_network(io, x.store, &x.norm, &x.opt);
  char middle[6];
  io.read(middle, 6);
  EXPECT_EQ(std::string(middle, 6), "middle");
  load_network(io, y.store);
  std::string rest((std::istreambuf_iterator<char>(io)), std::istreambuf_iterator<char>());
  EXPECT_EQ(rest, "tail data");
  expect_same_state(Snapshot<double>(a), x, "first embedded network");
  EXPECT_TRUE(same_bits(y.store.values(), b.store.values()));

  // A stream whose writes fail reports kIo.
  std::ostringstream failing;
  failing.setstate(std::ios::badbit);
  expect_error(Kind::kIo, [&] { save_network(failing, a.store); });
}

TEST_F(CheckpointTest, ParametersAloneRoundTripAndExtraSectionsAreIgnored) {
  Agent<double> a(1), b(2);
  a.scramble(1);
  b.scramble(2);
  const std::string file = path("p.ckpt");
  save_network(file, a.store);
  const Snapshot<double> before(b);
  load_network(file, b.store);
  EXPECT_TRUE(same_bits(a.store.values(), b.store.values()));
  EXPECT_TRUE(same_bits(before.m, Snapshot<double>(b).m));  // optimiser not touched
  // Asking for a section the file lacks is refused, and nothing changes.
  const Snapshot<double> loaded(b);
  Agent<double> c(3);
  c.scramble(3);
  const Snapshot<double> c_before(c);
  const std::string msg =
      expect_error(Kind::kLayout, [&] { load_network(file, c.store, &c.norm); });
  EXPECT_NE(msg.find("running_norm"), std::string::npos) << msg;
  expect_same_state(c_before, c, "missing section");
  // A file with everything loads into a caller that wants only the parameters.
  save_network(file, a.store, &a.norm, &a.opt);
  load_network(file, c.store);
  EXPECT_TRUE(same_bits(a.store.values(), c.store.values()));
}

// Saves agent `a` to `file` and returns the file's bytes, with a victim `b` for refused loads.
class DamagedFileTest : public CheckpointTest {
 protected:
  void SetUp() override {
    CheckpointTest::SetUp();
    a_.scramble(5);
    b_.scramble(6);
    file_ = path("net.ckpt");
    save_network(file_, a_.store, &a_.norm, &a_.opt);
    good_ = read_bytes(file_);
    damaged_ = path("damaged.ckpt");
  }

  // Writes `bytes` as the damaged file and requires load_network to refuse it with `kind`,
  // leaving b_ bit-identical.
  std::string expect_refused(const Bytes& bytes, Kind kind, const std::string& context) {
    write_bytes(damaged_, bytes);
    const Snapshot<float> before(b_);
    std::string msg;
    try {
      load_network(damaged_, b_.store, &b_.norm, &b_.opt);
      ADD_FAILURE() << context << ": loaded";
    } catch (const CheckpointError& e) {
      EXPECT_EQ(e.kind(), kind) << context << ": " << e.what();
      EXPECT_EQ(e.path(), damaged_);
      msg = e.what();
    }
    expect_same_state(before, b_, context);
    return msg;
  }

  Agent<float> a_{1}, b_{2};
  std::string file_, damaged_;
  Bytes good_;
};

TEST_F(DamagedFileTest, TruncatedFilesAreRefused) {
  ASSERT_GT(good_.size(), 200u);
  for (std::size_t cut :
       {std::size_t{0}, std::size_t{1}, std::size_t{7}, std::size_t{8}, std::size_t{23},
        std::size_t{24}, std::size_t{40}, good_.size() / 2, good_.size() - 5, good_.size() - 1}) {
    const std::string msg = expect_refused(Bytes(good_.begin(), good_.begin() + cut),
                                           Kind::kTruncated, "cut at " + std::to_string(cut));
    EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  }
}

TEST_F(DamagedFileTest, EverySingleBitFlipIsRefusedAsCorrupt) {
  // One flipped bit in every byte: magic, version, size, header checksum, section table,
  // values and trailer alike.
  for (std::size_t i = 0; i < good_.size(); ++i) {
    Bytes bad = good_;
    bad[i] ^= static_cast<unsigned char>(1u << (i % 8));
    expect_refused(bad, Kind::kCorrupt,
                   "bit " + std::to_string(i % 8) + " of byte " + std::to_string(i));
    if (HasFailure()) return;
  }
}

TEST_F(DamagedFileTest, WrongMagicAndTrailingBytesAreCorrupt) {
  Bytes bad = good_;
  std::memcpy(bad.data(), "SIMBACKP", 8);
  reseal(bad);
  const std::string msg = expect_refused(bad, Kind::kCorrupt, "wrong magic");
  EXPECT_NE(msg.find("magic"), std::string::npos) << msg;
  expect_refused(Bytes{'h', 'e', 'l', 'l', 'o', '\n'}, Kind::kCorrupt, "text file");
  Bytes longer = good_;
  longer.push_back(0);
  expect_refused(longer, Kind::kCorrupt, "trailing byte");
}

TEST_F(DamagedFileTest, OtherFormatVersionIsRefused) {
  for (std::uint32_t version : {0u, 2u, 0xFFFFFFFFu}) {
    Bytes bad = good_;
    for (int i = 0; i < 4; ++i) bad[8 + i] = static_cast<unsigned char>(version >> (8 * i));
    reseal(bad);
    const std::string msg =
        expect_refused(bad, Kind::kVersion, "version " + std::to_string(version));
    EXPECT_NE(msg.find(std::to_string(version)), std::string::npos) << msg;
  }
}

TEST_F(CheckpointTest, WrongLayoutIsRefusedNamingTheFirstMismatchingGroup) {
  Agent<double> a(1);
  a.scramble(1);
  const std::string file = path("net.ckpt");
  save_network(file, a.store, &a.norm, &a.opt);

  const auto refused = [&](Agent<double>& victim, const std::string& context) {
    victim.scramble(9);
    const Snapshot<double> before(victim);
    const std::string msg = expect_error(
        Kind::kLayout, [&] { load_network(file, victim.store, &victim.norm, &victim.opt); });
    expect_same_state(before, victim, context);
    return msg;
  };
  Agent<double> renamed(2, 5, "embed");
  std::string msg = refused(renamed, "renamed group");
  EXPECT_NE(msg.find("'fc1.weight' 5x3 in the file"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'embed.weight' 5x3 in the network"), std::string::npos) << msg;
  Agent<double> wider(2, 6);
  msg = refused(wider, "different shape");
  EXPECT_NE(msg.find("group 0"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'fc1.weight' 6x3"), std::string::npos) << msg;

  // A network with an extra group: the first group the file lacks is named.
  ParameterStore<double> store;
  Linear<double> fc1(store, "fc1", 3, 5), fc2(store, "fc2", 5, 2), fc3(store, "fc3", 2, 2);
  store.allocate();
  msg = expect_error(Kind::kLayout, [&] { load_network(file, store); });
  EXPECT_NE(msg.find("'fc3.weight' 2x2, is missing"), std::string::npos) << msg;
  EXPECT_TRUE((store.values().array() == 0.0).all());

  // Float network from a double file.
  Agent<float> single(3);
  single.scramble(3);
  const Snapshot<float> before(single);
  msg = expect_error(Kind::kLayout,
                     [&] { load_network(file, single.store, &single.norm, &single.opt); });
  EXPECT_NE(msg.find("scalar type float64"), std::string::npos) << msg;
  expect_same_state(before, single, "scalar type");
}

TEST_F(CheckpointTest, RunningNormOfAnotherDimensionIsRefused) {
  Agent<double> a(1);
  a.scramble(1);
  RunningNorm<double> norm4("rsnorm", 4);
  const std::string file = path("norm.ckpt");
  CheckpointWriter w;
  write_parameters(w, kParametersSection, a.store);
  write_running_norm(w, kRunningNormSection, norm4);
  w.save(file);
  Agent<double> b(2);
  b.scramble(2);
  const Snapshot<double> before(b);
  const std::string msg =
      expect_error(Kind::kLayout, [&] { load_network(file, b.store, &b.norm); });
  EXPECT_NE(msg.find("dimension 4"), std::string::npos) << msg;
  expect_same_state(before, b, "norm dimension");
}

// Valid parameters and statistics followed by an invalid section: nothing at all may change.
TEST_F(CheckpointTest, InvalidValuesInAnIntactFileChangeNothing) {
  Agent<double> a(1);
  a.scramble(1);
  const Index n = a.store.size();
  const auto write_opt = [&](CheckpointWriter& w, std::int64_t step, double m0, double v0) {
    w.begin_section(kAdamWSection);
    w.write_string("float64");
    w.write_u64(a.store.groups().size());
    for (const auto& g : a.store.groups()) {
      w.write_string(g.name);
      w.write_u64(static_cast<std::uint64_t>(g.rows));
      w.write_u64(static_cast<std::uint64_t>(g.cols));
    }
    w.write_i64(step);
    Vector<double> m = a.opt.exp_avg(), v = a.opt.exp_avg_sq();
    m[n - 1] = m0;
    v[0] = v0;
    w.write_array(m);
    w.write_array(v);
  };
  const auto write_norm = [&](CheckpointWriter& w, double count, double mean0, double var0) {
    w.begin_section(kRunningNormSection);
    w.write_u64(3);
    w.write_f64(count);
    Eigen::VectorXd mean = a.norm.mean(), var = a.norm.var();
    mean[1] = mean0;
    var[2] = var0;
    w.write_array(mean);
    w.write_array(var);
  };
  struct Case {
    const char* what;
    std::int64_t step;
    double m0, v0, count, mean0, var0, p0 = 0.25;
  };
  const double nan = std::nan("");
  const std::int64_t max = std::numeric_limits<std::int64_t>::max();
  const Case cases[] = {
      {"negative step", -1, 0.1, 0.1, 5, 0, 1},
      {"NaN exp_avg", 3, nan, 0.1, 5, 0, 1},
      {"negative exp_avg_sq", 3, 0.1, -1e-9, 5, 0, 1},
      {"zero count", 3, 0.1, 0.1, 0, 0, 1},
      {"infinite count", 3, 0.1, 0.1, INFINITY, 0, 1},
      {"NaN mean", 3, 0.1, 0.1, 5, nan, 1},
      {"negative var", 3, 0.1, 0.1, 5, 0, -0.5},
      {"step INT64_MAX", max, 0.1, 0.1, 5, 0, 1},
      {"step 2^53 + 1", kMaxCheckpointCount + 1, 0.1, 0.1, 5, 0, 1},
      {"NaN parameter", 3, 0.1, 0.1, 5, 0, 1, nan},
      {"infinite parameter", 3, 0.1, 0.1, 5, 0, 1, -INFINITY},
  };
  // The same file with valid values loads, so each refusal below is due to its one bad value.
  const Case valid{"valid", 3, 0.1, 0.1, 5, 0, 1};
  for (const Case& c : cases) {
    for (bool make_valid : {true, false}) {
      const Case& k = make_valid ? valid : c;
      CheckpointWriter w;
      Vector<double> values = a.store.values();
      values[values.size() / 2] = k.p0;
      write_parameter_values(w, kParametersSection, a.store, values);
      write_norm(w, k.count, k.mean0, k.var0);
      write_opt(w, k.step, k.m0, k.v0);
      const std::string file = path("bad.ckpt");
      w.save(file);
      Agent<double> b(2);
      b.scramble(2);
      const Snapshot<double> before(b);
      if (make_valid) {
        EXPECT_NO_THROW(load_network(file, b.store, &b.norm, &b.opt)) << c.what;
        EXPECT_EQ(b.opt.step_count(), 3);
      } else {
        expect_error(Kind::kLayout, [&] { load_network(file, b.store, &b.norm, &b.opt); });
        expect_same_state(before, b, c.what);
      }
    }
  }
}

TEST_F(CheckpointTest, OptimiserOverAnotherStoreIsAProgrammingError) {
  Agent<double> a(1), b(2);
  const std::string file = path("x.ckpt");
  save_network(file, a.store, &a.norm, &a.opt);
  EXPECT_THROW(load_network(file, a.store, &a.norm, &b.opt), std::invalid_argument);
}

TEST_F(CheckpointTest, AgentStyleSectionsCoexist) {
  // Two networks, a temperature and an RNG state in one file, as the SAC agent will write them.
  Agent<float> actor(1), critic(2, 7);
  actor.scramble(1);
  critic.scramble(2);
  Rng rng(77);
  rng.discard(5);
  CheckpointWriter w;
  write_parameters(w, "actor", actor.store);
  write_adamw(w, "actor.adamw", actor.opt);
  write_parameters(w, "critic", critic.store);
  write_running_norm(w, "rsnorm", critic.norm);
  w.begin_section("misc");
  w.write_f64(0.01);
  w.write_string(rng_state(rng));
  w.write_u64(123456);
  const std::string file = path("agent.ckpt");
  w.save(file);

  const CheckpointReader r(file);
  Agent<float> actor2(3), critic2(4, 7);
  actor2.store.values() = read_parameters(r, "actor", actor2.store);
  const auto s = read_adamw(r, "actor.adamw", actor2.opt);
  actor2.opt.set_state(s.exp_avg, s.exp_avg_sq, s.step);
  critic2.store.values() = read_parameters(r, "critic", critic2.store);
  const auto stats = read_running_norm(r, "rsnorm", critic2.norm);
  critic2.norm.set_statistics(stats.mean, stats.var, stats.count);
  EXPECT_TRUE(same_bits(actor.store.values(), actor2.store.values()));
  EXPECT_TRUE(same_bits(actor.opt.exp_avg(), actor2.opt.exp_avg()));
  EXPECT_TRUE(same_bits(actor.opt.exp_avg_sq(), actor2.opt.exp_avg_sq()));
  EXPECT_EQ(actor2.opt.step_count(), 3);
  EXPECT_TRUE(same_bits(critic.store.values(), critic2.store.values()));
  EXPECT_TRUE(same_bits(critic.norm.mean(), critic2.norm.mean()));
  EXPECT_TRUE(same_bits(critic.norm.var(), critic2.norm.var()));
  EXPECT_EQ(critic.norm.count(), critic2.norm.count());
  // The actor's layout is not the critic's.
  expect_error(Kind::kLayout, [&] { read_parameters(r, "actor", critic2.store); });
  SectionReader misc = r.section("misc");
  EXPECT_EQ(misc.read_f64(), 0.01);
  Rng rng2;
  set_rng_state(rng2, misc.read_string());
  EXPECT_EQ(rng2(), rng());
  EXPECT_EQ(misc.read_u64(), 123456u);
  misc.expect_end();
}

}  // namespace
}  // namespace checkpoint_test
}  // namespace simba
