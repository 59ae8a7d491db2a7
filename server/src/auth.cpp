#include "auth.hpp"

#include <openssl/crypto.h>
#include <openssl/evp.h>

#include <cctype>
#include <fstream>
#include <stdexcept>

namespace hetuav::server {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

ApiKeys::Hash ApiKeys::sha256(std::string_view text) {
  Hash h{};
  unsigned int n = 0;
  if (EVP_Digest(text.data(), text.size(), h.data(), &n, EVP_sha256(), nullptr) != 1 ||
      n != h.size())
    throw std::runtime_error("SHA-256 failed (OpenSSL)");
  return h;
}

ApiKeys ApiKeys::load(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot read the API keys file '" + path + "'");
  ApiKeys keys;
  std::string line;
  for (int no = 1; std::getline(f, line); ++no) {
    const std::string_view v = trim(line);
    if (v.empty() || v.front() == '#') continue;
    constexpr std::string_view kPrefix = "sha256:";
    if (v.substr(0, kPrefix.size()) != kPrefix) {
      keys.hashes_.push_back(sha256(v));
      continue;
    }
    const std::string_view hex = v.substr(kPrefix.size());
    Hash h{};
    bool ok = hex.size() == 2 * h.size();
    for (std::size_t i = 0; ok && i < h.size(); ++i) {
      const int hi = hex_digit(hex[2 * i]), lo = hex_digit(hex[2 * i + 1]);
      ok = hi >= 0 && lo >= 0;
      h[i] = static_cast<unsigned char>(hi * 16 + lo);
    }
    if (!ok)
      throw std::runtime_error("API keys file '" + path + "', line " + std::to_string(no) +
                               ": sha256: must be followed by 64 hex digits");
    keys.hashes_.push_back(h);
  }
  if (f.bad()) throw std::runtime_error("cannot read the API keys file '" + path + "'");
  return keys;
}

bool ApiKeys::accepts(std::string_view key) const {
  const Hash h = sha256(key);
  int match = 0;
  for (const auto& k : hashes_) match |= CRYPTO_memcmp(k.data(), h.data(), h.size()) == 0;
  return match != 0;
}

std::string bearer_token(std::string_view authorization) {
  const std::string_view v = trim(authorization);
  constexpr std::string_view kScheme = "bearer";
  if (v.size() <= kScheme.size() || !std::isspace(static_cast<unsigned char>(v[kScheme.size()])))
    return {};
  for (std::size_t i = 0; i < kScheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(v[i])) != kScheme[i]) return {};
  return std::string(trim(v.substr(kScheme.size())));
}

}  // namespace hetuav::server
