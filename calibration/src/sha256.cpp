#include "demcal/calibration/sha256.hpp"

#include <openssl/err.h>
#include <openssl/evp.h>

#include <fstream>
#include <stdexcept>
#include <vector>

namespace demcal::calibration {

namespace {

// Throws naming the EVP call that failed and OpenSSL's first queued reason, if any.
[[noreturn]] void fail(const char* call) {
  std::string what = std::string("SHA-256: ") + call + " failed";
  if (const unsigned long code = ERR_get_error(); code != 0) {
    std::array<char, 256> reason{};
    ERR_error_string_n(code, reason.data(), reason.size());
    what.append(": ").append(reason.data());
  }
  ERR_clear_error();
  throw std::runtime_error(what);
}

}  // namespace

void Sha256::FreeContext::operator()(evp_md_ctx_st* ctx) const noexcept {
  EVP_MD_CTX_free(ctx);
}

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
  if (!ctx_) {
    fail("EVP_MD_CTX_new");
  }
  if (EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) != 1) {
    fail("EVP_DigestInit_ex");
  }
}

void Sha256::update(std::span<const std::uint8_t> data) {
  if (final_) {
    throw std::runtime_error("SHA-256: Update() after Final()");
  }
  if (EVP_DigestUpdate(ctx_.get(), data.data(), data.size()) != 1) {
    fail("EVP_DigestUpdate");
  }
}

void Sha256::update(std::string_view text) {
  update(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()),
                                       text.size()));
}

std::array<std::uint8_t, 32> Sha256::final() {
  if (final_) {
    throw std::runtime_error("SHA-256: Final() called twice");
  }
  std::array<std::uint8_t, 32> out{};
  unsigned int n = 0;
  if (EVP_DigestFinal_ex(ctx_.get(), out.data(), &n) != 1) {
    fail("EVP_DigestFinal_ex");
  }
  if (n != out.size()) {
    throw std::runtime_error("SHA-256: EVP_DigestFinal_ex gave " + std::to_string(n) + " bytes");
  }
  final_ = true;
  return out;
}

namespace {
std::string hex(const std::array<std::uint8_t, 32>& d) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  for (const std::uint8_t b : d) {
    s += kHex[b >> 4];
    s += kHex[b & 0xf];
  }
  return s;
}
}  // namespace

std::string sha256_hex(std::string_view data) {
  Sha256 h;
  h.update(data);
  return hex(h.final());
}

std::string sha256_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::runtime_error(path.string() + ": cannot open for reading");
  }
  Sha256 h;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto n = in.gcount();
    if (n > 0) {
      h.update(std::string_view(buf.data(), static_cast<std::size_t>(n)));
    }
  }
  if (in.bad()) {
    throw std::runtime_error(path.string() + ": read error");
  }
  return hex(h.final());
}

}  // namespace demcal::calibration
