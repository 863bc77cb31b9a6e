#pragma once
// SHA-256 (FIPS 180-4), used to name cached downloads and to record which inputs made an output.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace protofind {

class Sha256 {
 public:
  Sha256();
  void Update(const void* data, std::size_t size);
  void Update(std::string_view s) { Update(s.data(), s.size()); }
  // Lower-case hex digest; the object must not be updated afterwards.
  std::string HexDigest();

 private:
  void Block(const std::uint8_t* p);
  std::uint32_t h_[8];
  std::uint8_t buf_[64];
  std::size_t buf_len_ = 0;
  std::uint64_t total_ = 0;
};

std::string Sha256Hex(std::string_view data);
// Throws InputError naming the file when it cannot be read.
std::string Sha256File(const std::filesystem::path& path);

}  // namespace protofind
