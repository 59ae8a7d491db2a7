// Bearer API keys of the data routes (ServerConfig::api_keys_file). Keys are held only as their
// SHA-256, and a presented key is compared with every held hash in constant time. Private to
// server/.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace hetuav::server {

class ApiKeys {
 public:
  /// Reads a keys file: one key per line; `sha256:<64 hex digits>` is a key's hash, any other
  /// line the key itself; blank lines and lines starting with # are skipped. Throws
  /// std::runtime_error naming the file and line (never quoting a key).
  static ApiKeys load(const std::string& path);

  std::size_t size() const { return hashes_.size(); }
  /// Whether `key` is one of the keys. Its time depends on neither the key's content nor on
  /// which key matches.
  bool accepts(std::string_view key) const;

  using Hash = std::array<unsigned char, 32>;
  static Hash sha256(std::string_view text);

 private:
  std::vector<Hash> hashes_;
};

/// The token of an `Authorization: Bearer <token>` header value ("" when it is not one).
std::string bearer_token(std::string_view authorization);

}  // namespace hetuav::server
