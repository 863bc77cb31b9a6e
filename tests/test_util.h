#pragma once
// Helpers shared by the tests: private temporary folders, the optional real-data folder, and
// running the command-line tools.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

namespace protofind::testing {

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("protofind-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    if (std::getenv("PROTOFIND_KEEP_TEST_DIRS")) return;  // for looking at a failing test's files
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// ../shared/data beside the checkout, or empty when it is not there.
inline std::filesystem::path SharedData() {
  std::error_code ec;
  const std::filesystem::path p = PROTOFIND_SHARED_DATA;
  return std::filesystem::is_directory(p, ec) ? p : std::filesystem::path();
}

#define PF_REQUIRE_SHARED_DATA(sub)                                                                 \
  const std::filesystem::path shared_data = ::protofind::testing::SharedData();                     \
  if (shared_data.empty() || !std::filesystem::exists(shared_data / (sub)))                          \
  GTEST_SKIP() << "real data folder " << PROTOFIND_SHARED_DATA << "/" << (sub)                    \
               << " is absent; this test needs it (the generated-data tests cover the feature)"

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

// Runs a shell command line, capturing its output.
inline RunResult RunCommand(const std::string& command) {
  RunResult r;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), int(buf.size()), pipe)) r.output += buf.data();
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline std::string Protofind() { return PROTOFIND_BIN; }

}  // namespace protofind::testing
