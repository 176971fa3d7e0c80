// SHA-256 against the examples of FIPS 180-2 (appendix B, and the one million "a" of B.3): the
// independent check of the OpenSSL-backed digest.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "demcal/calibration/sha256.hpp"
#include "scratch_dir.hpp"

namespace dcal = demcal::calibration;

TEST(Sha256, Fips180Abc) {
  EXPECT_EQ(dcal::sha256_hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256, EmptyString) {
  EXPECT_EQ(dcal::sha256_hex(""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(Sha256, Fips180TwoBlockMessage) {
  EXPECT_EQ(dcal::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, OneMillionA) {
  EXPECT_EQ(dcal::sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, IncrementalUpdatesAndFileMatchOneShot) {
  const std::string msg = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
  dcal::Sha256 h;
  for (std::size_t i = 0; i < msg.size(); i += 7) {
    h.update(std::string_view(msg).substr(i, 7));
  }
  const auto d = h.final();
  EXPECT_EQ(d[0], 0x24);
  EXPECT_EQ(d[31], 0xc1);
  const demcal::test_support::ScratchDir scratch("demcal_sha256_test");
  const auto path = scratch / "abc.txt";
  {
    std::ofstream out(path, std::ios::binary);
    out << "abc";
  }
  EXPECT_EQ(dcal::sha256_file(path),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  std::filesystem::remove(path);
  EXPECT_THROW((void)dcal::sha256_file(path), std::runtime_error);
}

TEST(Sha256, UseAfterFinalIsRefused) {
  dcal::Sha256 h;
  h.update("abc");
  (void)h.final();
  EXPECT_THROW(h.update("d"), std::runtime_error);
  EXPECT_THROW((void)h.final(), std::runtime_error);
}
