#pragma once
// SHA-256 (FIPS 180-4), used to name cached downloads and to record which inputs made an output.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace protofind {

class Sha256 {
 public:
  // With the processor's SHA instructions where it has them (and `sha_instructions`), else in
  // plain C++: the same digest either way.
  explicit Sha256(bool sha_instructions = true);
  void Update(const void* data, std::size_t size);
  void Update(std::string_view s) { Update(s.data(), s.size()); }
  // Lower-case hex digest; the object must not be updated afterwards.
  std::string HexDigest();
  // Whether this processor has the SHA instructions (x86 SHA extensions).
  static bool ProcessorHasShaInstructions();

 private:
  void Blocks(const std::uint8_t* p, std::size_t count);  // `count` blocks of 64 bytes
  bool sha_instructions_;
  std::uint32_t h_[8];
  std::uint8_t buf_[64];
  std::size_t buf_len_ = 0;
  std::uint64_t total_ = 0;
};

std::string Sha256Hex(std::string_view data);
// Throws InputError naming the file when it cannot be read.
std::string Sha256File(const std::filesystem::path& path);

}  // namespace protofind
