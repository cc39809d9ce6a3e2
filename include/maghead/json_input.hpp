#pragma once
/// @file json_input.hpp
/// Strict reading of JSON input files: every key is checked for type and finiteness, unknown keys are rejected
/// (a typo must not silently become a default), and every message names the file and the full key path.
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <string_view>

#include "maghead/types.hpp"

namespace maghead {

/// Parses a JSON document held in memory; `source` names it in messages. Throws InputError.
nlohmann::json parse_json_text(std::string_view text, const std::string& source);
/// Reads and parses a JSON file. Throws InputError naming the file (cannot open, invalid JSON with line/column).
nlohmann::json load_json_file(const std::string& path);

/// A view of one JSON object that records which keys were read. Call finish() to reject the keys never read.
class JsonObject {
 public:
  /// Throws InputError if j is not an object. `path` is the key path of this object ("" for the document root).
  JsonObject(const nlohmann::json& j, std::string source, std::string path = "");

  bool has(const std::string& key) const;
  const nlohmann::json& raw(const std::string& key);  ///< marks the key as read; throws if missing

  double number(const std::string& key);                      ///< required finite number
  double number_or(const std::string& key, double fallback);  ///< optional finite number
  std::string string(const std::string& key);                 ///< required string
  std::optional<std::string> optional_string(const std::string& key);
  Vec3 vec3(const std::string& key);  ///< required array of 3 finite numbers
  Vec3 vec3_or(const std::string& key, const Vec3& fallback);
  Mat3 mat3(const std::string& key);  ///< required 3x3 array of rows
  Mat3 mat3_or(const std::string& key, const Mat3& fallback);
  JsonObject object(const std::string& key);  ///< required nested object
  std::optional<JsonObject> optional_object(const std::string& key);

  /// Throws InputError naming the first key that was present but never read.
  void finish() const;

  /// "file: key 'a.b'" prefix for messages about `key` of this object.
  std::string where(const std::string& key) const;
  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;
  const std::string& source() const { return source_; }

 private:
  std::string key_path(const std::string& key) const;
  double to_number(const nlohmann::json& v, const std::string& key) const;

  const nlohmann::json* j_;
  std::string source_;
  std::string path_;
  std::set<std::string> used_;
};

}  // namespace maghead
