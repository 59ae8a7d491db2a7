#include "hetuav/api/json_reader.hpp"

#include <cmath>
#include <sstream>

namespace hetuav::api {
namespace {

std::string type_name(const json& j) {
  switch (j.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::object:
      return "an object";
    case json::value_t::array:
      return "an array";
    case json::value_t::string:
      return "a string";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float:
      return "a number";
    default:
      return "an unsupported value";
  }
}

std::string describe(const std::string& pointer) { return pointer.empty() ? "body" : pointer; }

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

std::string child_pointer(const std::string& pointer, std::string_view key) {
  std::string out = pointer + "/";
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

std::string child_pointer(const std::string& pointer, std::size_t index) {
  return pointer + "/" + std::to_string(index);
}

std::string json_text(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

json parse_json(std::string_view text) {
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {
    throw ApiError(ErrorCode::kInvalidJson, "", std::string("body is not valid JSON: ") + e.what());
  }
}

double read_number(const json& j, const std::string& pointer, Range r) {
  if (!j.is_number())
    throw ApiError(ErrorCode::kInvalidType, pointer,
                   describe(pointer) + " must be a number, got " + type_name(j));
  const double v = j.get<double>();
  const bool below = r.lo_open ? !(v > r.lo) : !(v >= r.lo);
  const bool above = r.hi_open ? !(v < r.hi) : !(v <= r.hi);
  if (!std::isfinite(v) || below || above) {
    std::string range =
        std::string(r.lo_open ? "(" : "[") + fmt(r.lo) + ", " + fmt(r.hi) + (r.hi_open ? ")" : "]");
    throw ApiError(ErrorCode::kOutOfRange, pointer,
                   describe(pointer) + " = " + fmt(v) + " is outside " + range);
  }
  return v;
}

long long read_integer(const json& j, const std::string& pointer, long long lo, long long hi) {
  bool integral = j.is_number_integer() || j.is_number_unsigned();
  if (j.is_number_float()) {
    const double d = j.get<double>();
    // Integers beyond 64 bits reach us as doubles: too large (not fractional) when outside the
    // range; inside it, a double this large is not an exact integer.
    if (std::isfinite(d) && std::floor(d) == d && std::fabs(d) >= 9.0e15) {
      if (d < static_cast<double>(lo) || d > static_cast<double>(hi))
        throw ApiError(ErrorCode::kOutOfRange, pointer,
                       describe(pointer) + " = " + fmt(d) + " is outside [" + std::to_string(lo) +
                           ", " + std::to_string(hi) + "]");
      throw ApiError(ErrorCode::kInvalidType, pointer,
                     describe(pointer) + " must be an integer literal (" + fmt(d) +
                         " is a floating-point number too large to be exact)");
    }
    integral = std::isfinite(d) && std::floor(d) == d;
  }
  if (!integral)
    throw ApiError(ErrorCode::kInvalidType, pointer,
                   describe(pointer) + " must be an integer, got " +
                       (j.is_number() ? std::string("a fractional number") : type_name(j)));
  long long v;
  if (j.is_number_unsigned()) {
    const auto u = j.get<unsigned long long>();
    if (u > static_cast<unsigned long long>(hi))
      throw ApiError(ErrorCode::kOutOfRange, pointer,
                     describe(pointer) + " = " + std::to_string(u) + " is outside [" +
                         std::to_string(lo) + ", " + std::to_string(hi) + "]");
    v = static_cast<long long>(u);
  } else if (j.is_number_float()) {
    v = static_cast<long long>(j.get<double>());
  } else {
    v = j.get<long long>();
  }
  if (v < lo || v > hi)
    throw ApiError(ErrorCode::kOutOfRange, pointer,
                   describe(pointer) + " = " + std::to_string(v) + " is outside [" +
                       std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

const json& read_array(const json& j, const std::string& pointer, std::size_t min_size,
                       std::size_t max_size, bool count_bound) {
  if (!j.is_array())
    throw ApiError(ErrorCode::kInvalidType, pointer,
                   describe(pointer) + " must be an array, got " + type_name(j));
  if (j.size() > max_size)
    throw ApiError(count_bound ? ErrorCode::kTooMany : ErrorCode::kInvalidDimension, pointer,
                   describe(pointer) + " has " + std::to_string(j.size()) + " entries, at most " +
                       std::to_string(max_size) + " allowed");
  if (j.size() < min_size)
    throw ApiError(ErrorCode::kInvalidDimension, pointer,
                   describe(pointer) + " has " + std::to_string(j.size()) + " entries, at least " +
                       std::to_string(min_size) + " required");
  return j;
}

ObjectReader::ObjectReader(const json& j, std::string pointer, Nulls nulls)
    : j_(j), pointer_(std::move(pointer)), nulls_(nulls) {
  if (!j_.is_object())
    throw ApiError(ErrorCode::kInvalidType, pointer_,
                   describe(pointer_) + " must be an object, got " + type_name(j_));
}

bool ObjectReader::has(std::string_view key) const { return optional(key) != nullptr; }

const json* ObjectReader::optional(std::string_view key) const {
  const auto it = j_.find(key);
  if (it == j_.end() || (it->is_null() && nulls_ == Nulls::kAbsent)) return nullptr;
  if (it->is_null())
    throw ApiError(ErrorCode::kInvalidType, at(key),
                   describe(at(key)) + " is null (omit the field to take its default)");
  return &*it;
}

const json& ObjectReader::required(std::string_view key) const {
  const json* v = optional(key);
  if (!v)
    throw ApiError(ErrorCode::kMissingField, at(key), "required field " + at(key) + " is missing");
  return *v;
}

void ObjectReader::allow_only(std::initializer_list<std::string_view> keys) const {
  for (const auto& [k, v] : j_.items()) {
    bool known = false;
    for (auto allowed : keys) known = known || allowed == k;
    if (!known)
      throw ApiError(ErrorCode::kUnknownField, at(k),
                     "unknown field " + at(k) + " (check the spelling against openapi.yaml)");
  }
}

double ObjectReader::number(std::string_view key, Range r) const {
  return read_number(required(key), at(key), r);
}

std::optional<double> ObjectReader::opt_number(std::string_view key, Range r) const {
  const json* v = optional(key);
  if (!v) return std::nullopt;
  return read_number(*v, at(key), r);
}

double ObjectReader::number_or(std::string_view key, double fallback, Range r) const {
  return opt_number(key, r).value_or(fallback);
}

long long ObjectReader::integer(std::string_view key, long long lo, long long hi) const {
  return read_integer(required(key), at(key), lo, hi);
}

std::optional<long long> ObjectReader::opt_integer(std::string_view key, long long lo,
                                                   long long hi) const {
  const json* v = optional(key);
  if (!v) return std::nullopt;
  return read_integer(*v, at(key), lo, hi);
}

std::string ObjectReader::string(std::string_view key) const {
  const json& v = required(key);
  if (!v.is_string())
    throw ApiError(ErrorCode::kInvalidType, at(key),
                   at(key) + " must be a string, got " + type_name(v));
  return v.get<std::string>();
}

std::optional<std::string> ObjectReader::opt_string(std::string_view key) const {
  if (!has(key)) return std::nullopt;
  return string(key);
}

std::optional<bool> ObjectReader::opt_boolean(std::string_view key) const {
  if (!has(key)) return std::nullopt;
  const json& v = required(key);
  if (!v.is_boolean())
    throw ApiError(ErrorCode::kInvalidType, at(key),
                   at(key) + " must be a boolean, got " + type_name(v));
  return v.get<bool>();
}

}  // namespace hetuav::api
