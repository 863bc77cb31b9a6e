#include "common/files.h"

#include <gtest/gtest.h>

#include <fstream>

#include "common/error.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

TEST(AtomicOutput, NothingAppearsWithoutCommit) {
  testing::TempDir dir;
  const fs::path target = dir / "out.txt";
  {
    AtomicOutput out(target);
    std::ofstream(out.temp_path()) << "partial";
    EXPECT_FALSE(fs::exists(target));
  }
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(fs::is_empty(dir.path())) << "the temporary must be cleaned up";
}

TEST(AtomicOutput, FailedRewriteKeepsTheOldFile) {
  testing::TempDir dir;
  const fs::path target = dir / "out.txt";
  WriteFileAtomic(target, "old");
  {
    AtomicOutput out(target);
    std::ofstream(out.temp_path()) << "new but unfinished";
  }
  EXPECT_EQ(ReadFileBytes(target), "old");
  WriteFileAtomic(target, "new");
  EXPECT_EQ(ReadFileBytes(target), "new");
}

TEST(Files, ReadMissingFileIsInputError) {
  try {
    ReadFileBytes("/no/such/file");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kBadInput);
    EXPECT_NE(std::string(e.what()).find("/no/such/file"), std::string::npos);
  }
}

TEST(Files, WriteIntoAFileInTheWayIsOutputError) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "blocker", "x");
  try {
    WriteFileAtomic(dir / "blocker" / "inside.txt", "y");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kOutput);
  }
}

TEST(Files, ShippedLabelsAreFound) {
  const fs::path p = ShippedDataFile("labels.json");
  EXPECT_TRUE(fs::is_regular_file(p));
  EXPECT_THROW(ShippedDataFile("no-such-data-file.json"), Error);
}

}  // namespace
}  // namespace protofind
