// sha256: FIPS 180-2 test vectors (one block, two blocks, a million bytes) and agreement between
// the one-shot and the streamed file paths across block and buffer boundaries (exercises both the
// portable compression and the SHA-NI one where the CPU has it).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "common/sha256.h"

using namespace xparam;

TEST(Sha256, StandardVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855")
      << "empty message";
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")
      << "one block";
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1")
      << "two blocks (padding spills over)";
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0")
      << "a million 'a'";
}

TEST(Sha256, FileAgreesWithStringAcrossBoundaries) {
  const std::string path = ::testing::TempDir() + "/xparam_sha256_test.bin";
  for (size_t n : {0u, 55u, 56u, 63u, 64u, 65u, 65535u, 65536u, 65537u, 200003u}) {
    std::string data(n, '\0');
    for (size_t i = 0; i < n; ++i) data[i] = static_cast<char>((i * 131 + 7) % 251);
    {
      std::ofstream out(path, std::ios::binary);
      out.write(data.data(), static_cast<std::streamsize>(data.size()));
    }
    EXPECT_EQ(sha256_file(path), sha256_hex(data))
        << "file and string hashes differ at " << n << " bytes";
  }
  std::remove(path.c_str());
}
