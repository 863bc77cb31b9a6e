#include "common/files.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <vector>

#include "common/error.h"
#include "common/version.h"

namespace fs = std::filesystem;

namespace protofind {

std::string ReadFileBytes(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string() + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path.string() + ": is a folder, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": read error");
  return ss.str();
}

AtomicOutput::AtomicOutput(fs::path target) : target_(std::move(target)) {
  static std::atomic<unsigned> counter{0};
  temp_ = target_;
  temp_ += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(temp_, ec);
  }
}

void AtomicOutput::Commit() {
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) {
    throw OutputError(target_.string() + ": cannot move the finished output into place (" +
                      ec.message() + ")");
  }
  committed_ = true;
}

void WriteFileAtomic(const fs::path& path, std::string_view bytes) {
  if (path.has_parent_path()) EnsureDirectory(path.parent_path());
  AtomicOutput out(path);
  {
    std::ofstream f(out.temp_path(), std::ios::binary | std::ios::trunc);
    if (!f) throw OutputError(path.string() + ": cannot open for writing");
    f.write(bytes.data(), std::streamsize(bytes.size()));
    f.flush();
    if (!f) throw OutputError(path.string() + ": write failed (disk full?)");
  }
  out.Commit();
}

void EnsureDirectory(const fs::path& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return;
  if (fs::exists(dir, ec)) throw OutputError(dir.string() + ": exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw OutputError(dir.string() + ": cannot create folder (" + ec.message() + ")");
}

fs::path ExecutableDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

fs::path ShippedDataFile(const std::string& name) {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("PROTOFIND_DATA_DIR")) candidates.push_back(fs::path(env) / name);
  const fs::path exe_dir = ExecutableDir();
  if (!exe_dir.empty()) {
    candidates.push_back(exe_dir / ".." / "share" / "protofind" / name);
    candidates.push_back(exe_dir / "share" / "protofind" / name);
  }
  candidates.push_back(fs::path(kBinaryDir) / "share" / "protofind" / name);
  std::error_code ec;
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c, ec);
  }
  std::string tried;
  for (const auto& c : candidates) tried += "\n  " + c.string();
  throw InputError("shipped data file '" + name + "' not found; looked in:" + tried +
                   "\n(set PROTOFIND_DATA_DIR to the folder that holds it)");
}

}  // namespace protofind
