// write_file_atomically (include/simba/core/atomic_file.hpp): replaces a file's content whole,
// creates its temporary exclusively and never writes through an existing link.
#include "simba/core/atomic_file.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace simba {
namespace atomic_file_test {
namespace {

namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(::testing::TempDir()) / (std::string("simba_atomic_") + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  }

  fs::path dir_;
};

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST_F(AtomicFileTest, CreatesAndReplacesWholeContentAndLeavesNoTemporary) {
  const std::string file = path("progress.csv");
  write_file_atomically(file, std::string("first\n"));
  EXPECT_EQ(read_text(file), "first\n");
  const std::string binary("a\0b\xff", 4);
  write_file_atomically(file, binary);
  EXPECT_EQ(read_text(file), binary);
  write_file_atomically(file, std::string());
  EXPECT_EQ(read_text(file), "");
  EXPECT_EQ(entries(), std::vector<std::string>{"progress.csv"});
}

TEST_F(AtomicFileTest, NeverWritesThroughALinkAtTheOldTemporaryNames) {
  // Before: `ln -s victim DIR/checkpoint.simba.tmp` made a save overwrite `victim`.
  const std::string victim = path("victim");
  write_file_atomically(victim, std::string("precious"));
  const std::string file = path("checkpoint.simba");
  std::error_code ec;
  fs::create_symlink(victim, file + ".tmp", ec);
  if (ec) GTEST_SKIP() << "cannot create a symbolic link here: " << ec.message();
  fs::create_symlink(victim, path("summary.json.tmp"));
  write_file_atomically(file, std::string("new checkpoint"));
  write_file_atomically(path("summary.json"), std::string("{}"));
  EXPECT_EQ(read_text(victim), "precious");
  EXPECT_EQ(read_text(file), "new checkpoint");
  EXPECT_FALSE(fs::is_symlink(file));
  EXPECT_TRUE(fs::is_symlink(file + ".tmp"));
}

TEST_F(AtomicFileTest, ALinkAtThePathItselfIsReplacedNotFollowed) {
  const std::string victim = path("victim");
  write_file_atomically(victim, std::string("precious"));
  const std::string file = path("out.json");
  std::error_code ec;
  fs::create_symlink(victim, file, ec);
  if (ec) GTEST_SKIP() << "cannot create a symbolic link here: " << ec.message();
  write_file_atomically(file, std::string("{}"));
  EXPECT_EQ(read_text(victim), "precious");
  EXPECT_FALSE(fs::is_symlink(file));
  EXPECT_EQ(read_text(file), "{}");
}

TEST_F(AtomicFileTest, TemporaryNamesAreFreshForEveryWrite) {
  std::vector<std::string> names;
  for (int i = 0; i < 100; ++i) names.push_back(detail::temporary_name_for(path("x")));
  std::sort(names.begin(), names.end());
  EXPECT_EQ(std::unique(names.begin(), names.end()), names.end());
  for (const auto& n : names) EXPECT_EQ(n.rfind(path("x") + ".tmp.", 0), 0u) << n;
}

TEST_F(AtomicFileTest, FailuresNameThePathAndLeaveNothingBehind) {
  const std::string missing_dir = path("no_such_dir/file");
  try {
    write_file_atomically(missing_dir, std::string("x"));
    ADD_FAILURE() << "wrote into a missing directory";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(missing_dir), std::string::npos) << e.what();
  }
  // A non-empty directory where the file should go: the rename fails, the temporary is removed.
  fs::create_directories(path("taken/inside"));
  EXPECT_THROW(write_file_atomically(path("taken"), std::string("x")), std::runtime_error);
  EXPECT_EQ(entries(), std::vector<std::string>{"taken"});
  EXPECT_TRUE(fs::is_directory(path("taken/inside")));
}

}  // namespace
}  // namespace atomic_file_test
}  // namespace simba
