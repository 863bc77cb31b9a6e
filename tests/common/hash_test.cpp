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
