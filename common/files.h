#pragma once
// File helpers that keep the project's rule: an output appears complete under its final name or
// not at all. Everything is written to a temporary name beside the target and renamed at the end.
#include <filesystem>
#include <string>
#include <string_view>

namespace protofind {

// Whole file as bytes; InputError naming the file when it is missing or unreadable.
std::string ReadFileBytes(const std::filesystem::path& path);

// A temporary path beside `target` (same folder, so that rename is atomic). While the object
// lives the caller writes to temp_path(); Commit() renames it over the target; without a Commit
// the temporary is removed, and the target, if it existed, is left as it was.
class AtomicOutput {
 public:
  explicit AtomicOutput(std::filesystem::path target);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::filesystem::path& temp_path() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  void Commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  bool committed_ = false;
};

// Writes `bytes` to `path` through AtomicOutput; OutputError naming the path on failure.
void WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes);

// Creates a folder (and parents); OutputError naming it when that fails or a file is in the way.
void EnsureDirectory(const std::filesystem::path& dir);

// Folder of the running executable (from /proc/self/exe), empty when unknown.
std::filesystem::path ExecutableDir();

// Finds a data file that ships with protofind (for example "labels.json"): $PROTOFIND_DATA_DIR,
// then <exe>/../share/protofind, <exe>/share/protofind, then the build tree. InputError if absent.
std::filesystem::path ShippedDataFile(const std::string& name);

}  // namespace protofind
