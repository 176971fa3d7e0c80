#pragma once
// SHA-256 (FIPS 180-4) for the provenance of a parameter file: the digest of the records file a
// calibration read. Small and self-contained; tested against the FIPS 180 examples.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

namespace demcal::calibration {

// Incremental SHA-256: Update() any number of times, then Final() once.
class Sha256 {
 public:
  Sha256();
  void Update(std::span<const std::uint8_t> data);
  void Update(std::string_view text);
  // The 32-byte digest; the object must not be updated afterwards.
  std::array<std::uint8_t, 32> Final();

 private:
  void Block(const std::uint8_t* p);

  std::array<std::uint32_t, 8> h_{};
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t length_ = 0;  // bytes hashed so far
};

// Lower-case hexadecimal digest of a byte string.
std::string Sha256Hex(std::string_view data);

// Lower-case hexadecimal digest of a file's contents; throws std::runtime_error naming the path
// when it cannot be read.
std::string Sha256File(const std::filesystem::path& path);

}  // namespace demcal::calibration
