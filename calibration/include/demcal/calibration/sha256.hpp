#pragma once
// SHA-256 (FIPS 180-4) for the provenance of a parameter file: the digest of the records file a
// calibration read. Computed by OpenSSL's EVP interface; tested against the FIPS 180 examples.
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>

struct evp_md_ctx_st;  // OpenSSL's EVP_MD_CTX, kept out of this header

namespace demcal::calibration {

// Incremental SHA-256: update() any number of times, then final() once. Every OpenSSL failure
// (allocation, a digest call refused, final() called twice) throws std::runtime_error.
class Sha256 {
 public:
  Sha256();
  void update(std::span<const std::uint8_t> data);
  void update(std::string_view text);
  // The 32-byte digest; the object must not be updated afterwards.
  std::array<std::uint8_t, 32> final();

 private:
  struct FreeContext {
    void operator()(evp_md_ctx_st* ctx) const noexcept;
  };
  std::unique_ptr<evp_md_ctx_st, FreeContext> ctx_;
  bool final_ = false;
};

// Lower-case hexadecimal digest of a byte string.
std::string sha256_hex(std::string_view data);

// Lower-case hexadecimal digest of a file's contents; throws std::runtime_error naming the path
// when it cannot be read.
std::string sha256_file(const std::filesystem::path& path);

}  // namespace demcal::calibration
