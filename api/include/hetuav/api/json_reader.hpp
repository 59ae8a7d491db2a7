// Strict, pointer-tracking readers over nlohmann::json: every failure is an ApiError carrying
// the JSON pointer of the bad field. Used by every request mapping in `api`.
#pragma once

#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "hetuav/api/errors.hpp"

namespace hetuav::api {

using nlohmann::json;

/// Appends a reference token to a JSON pointer (escaping '~' and '/').
std::string child_pointer(const std::string& pointer, std::string_view key);
std::string child_pointer(const std::string& pointer, std::size_t index);

/// Parses text into JSON; throws ApiError(kInvalidJson) with the byte offset on failure.
json parse_json(std::string_view text);
/// JSON as compact text, invalid UTF-8 in strings replaced by U+FFFD (a request's bytes that
/// end up in an answer must not make the answer fail): the one way the service and the CLI
/// write JSON.
std::string json_text(const json& j);

struct Range {
  double lo = -std::numeric_limits<double>::max();
  double hi = std::numeric_limits<double>::max();
  bool lo_open = false;  ///< lo itself excluded
  bool hi_open = false;
};

/// How an ObjectReader takes a member that is JSON null: as a wrong type (requests: no schema
/// of openapi.yaml allows null) or as absent (scenario files and responses, where null means
/// "not set").
enum class Nulls { kReject, kAbsent };

/// A JSON object being read: required/optional members, and a check against unknown keys.
class ObjectReader {
 public:
  /// Throws kInvalidType unless `j` is an object.
  ObjectReader(const json& j, std::string pointer, Nulls nulls = Nulls::kReject);
  const std::string& pointer() const { return pointer_; }
  std::string at(std::string_view key) const { return child_pointer(pointer_, key); }
  bool has(std::string_view key) const;
  const json& required(std::string_view key) const;  ///< throws kMissingField
  const json* optional(
      std::string_view key) const;  ///< nullptr when absent (or null, Nulls::kAbsent)
  /// Throws kUnknownField for any key not listed.
  void allow_only(std::initializer_list<std::string_view> keys) const;

  double number(std::string_view key, Range r = {}) const;
  std::optional<double> opt_number(std::string_view key, Range r = {}) const;
  double number_or(std::string_view key, double fallback, Range r = {}) const;
  long long integer(std::string_view key, long long lo, long long hi) const;
  std::optional<long long> opt_integer(std::string_view key, long long lo, long long hi) const;
  std::string string(std::string_view key) const;
  std::optional<std::string> opt_string(std::string_view key) const;
  std::optional<bool> opt_boolean(std::string_view key) const;

 private:
  const json& j_;
  std::string pointer_;
  Nulls nulls_;
};

/// Scalar readers for array elements and other values already located.
double read_number(const json& j, const std::string& pointer, Range r = {});
long long read_integer(const json& j, const std::string& pointer, long long lo, long long hi);
/// Throws kInvalidType unless `j` is an array; kInvalidDimension unless its size is in
/// [min_size, max_size] (kTooMany when over max_size and `count_bound` is set).
const json& read_array(const json& j, const std::string& pointer, std::size_t min_size = 0,
                       std::size_t max_size = std::numeric_limits<std::size_t>::max(),
                       bool count_bound = false);

}  // namespace hetuav::api
