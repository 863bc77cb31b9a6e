#include "common/hash.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "test_util.h"

namespace protofind {
namespace {

TEST(Sha256, KnownVectors) {
  // FIPS 180-4 examples.
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, IncrementalEqualsWhole) {
  std::string data(100000, 'x');
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = char(i * 31 % 251);
  Sha256 h;
  for (std::size_t i = 0; i < data.size(); i += 997) h.Update(data.substr(i, 997));
  EXPECT_EQ(h.HexDigest(), Sha256Hex(data));
}

TEST(Sha256, ShaInstructionsGiveThePlainDigestAtEveryLengthAndSplit) {
  // Every length from 0 to 300 bytes (the padding's cases: short of, at and past a block's 56
  // bytes) and a megabyte, fed whole and in uneven pieces, through the processor's SHA
  // instructions (where it has them) and the plain code; and the FIPS vectors through both.
  std::string data(1 << 20, '\0');
  std::uint64_t x = 88172645463325252ull;
  for (auto& c : data) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    c = char(x);
  }
  auto digest = [](bool sha, std::string_view d, std::size_t piece) {
    Sha256 h(sha);
    for (std::size_t i = 0; i < d.size(); i += piece) h.Update(d.substr(i, piece));
    return h.HexDigest();
  };
  for (std::size_t n = 0; n <= 300; ++n) {
    const std::string_view d(data.data(), n);
    const std::string plain = digest(false, d, std::max<std::size_t>(1, n));
    EXPECT_EQ(digest(true, d, std::max<std::size_t>(1, n)), plain) << n << " bytes";
    EXPECT_EQ(digest(true, d, 7), plain) << n << " bytes in pieces of 7";
  }
  for (std::size_t piece : {std::size_t(1) << 20, std::size_t(4099), std::size_t(64), std::size_t(1000)}) {
    EXPECT_EQ(digest(true, data, piece), digest(false, data, std::size_t(1) << 20)) << "pieces of " << piece;
  }
  for (bool sha : {false, true}) {
    Sha256 h(sha);
    h.Update("abc");
    EXPECT_EQ(h.HexDigest(), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  }
  if (!Sha256::ProcessorHasShaInstructions()) std::printf("note: this processor has no SHA instructions; both digests came from the plain code\n");
}

TEST(Sha256, MissingFileNamesIt) {
  try {
    Sha256File("/nonexistent/file.bin");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kBadInput);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/file.bin"), std::string::npos);
  }
}

}  // namespace
}  // namespace protofind
