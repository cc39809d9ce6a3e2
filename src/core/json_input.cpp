#include "maghead/json_input.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "maghead/error.hpp"

namespace maghead {

namespace {
const char* type_name(const nlohmann::json& v) { return v.type_name(); }
}  // namespace

nlohmann::json parse_json_text(std::string_view text, const std::string& source) {
  try {
    // The SAX parser rejects NaN/Infinity literals, which JSON does not have; huge literals overflow to inf and are
    // caught by the finiteness checks below.
    // Duplicated keys are rejected (nlohmann keeps the last one silently): one set of keys per open object.
    std::vector<std::set<std::string>> keys;
    const nlohmann::json::parser_callback_t check_keys = [&](int /*depth*/, nlohmann::json::parse_event_t event,
                                                             nlohmann::json& parsed) {
      using E = nlohmann::json::parse_event_t;
      if (event == E::object_start) {
        keys.emplace_back();
      } else if (event == E::object_end) {
        if (!keys.empty()) keys.pop_back();
      } else if (event == E::key && !keys.empty()) {
        const auto& k = parsed.get_ref<const std::string&>();
        if (!keys.back().insert(k).second)
          throw InputError(source + ": invalid JSON: duplicated key '" + excerpt(k) +
                           "' (each key may appear once in an object)");
      }
      return true;
    };
    return nlohmann::json::parse(text.begin(), text.end(), check_keys, /*allow_exceptions=*/true,
                                 /*ignore_comments=*/false);
  } catch (const nlohmann::json::parse_error& e) {
    // Turn the byte offset into a line and column for the user.
    const std::size_t pos = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i < pos; ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    const auto p = what.find("syntax error");
    throw InputError(source + ":" + std::to_string(line) + ":" + std::to_string(col) +
                     ": invalid JSON: " + excerpt(p == std::string::npos ? what : what.substr(p), 300));
  } catch (const nlohmann::json::exception& e) {
    // out_of_range.406: a number literal too large for a double.
    std::string what = e.what();
    const auto p = what.find("] ");
    throw InputError(source + ": invalid JSON: " + excerpt(p == std::string::npos ? what : what.substr(p + 2), 300));
  }
}

void refuse_directory(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) throw InputError(path + ": is a directory, not a file");
}

InputError cannot_open(const std::string& path) {
  const int e = errno;
  return InputError("cannot open " + path + ": " + (e != 0 ? std::strerror(e) : "unknown reason"));
}

nlohmann::json load_json_file(const std::string& path) {
  // read(2) directly: a failing read must be an error, and a std::ifstream hands a read error to `<<` as the end of
  // the file (the stream's state never shows it).
  refuse_directory(path);
  errno = 0;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw cannot_open(path);
  std::string text;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n > 0) {
      text.append(buf, static_cast<std::size_t>(n));
    } else if (n == 0) {
      break;
    } else if (errno != EINTR) {
      const int err = errno;
      ::close(fd);
      throw InputError("cannot read " + path + ": " + std::strerror(err));
    }
  }
  ::close(fd);
  return parse_json_text(text, path);
}

JsonObject::JsonObject(const nlohmann::json& j, std::string source, std::string path)
    : j_(&j), source_(std::move(source)), path_(std::move(path)) {
  if (!j.is_object()) {
    throw InputError(source_ + ": " + (path_.empty() ? std::string("document") : "key '" + path_ + "'") +
                     ": expected a JSON object, got " + type_name(j));
  }
}

std::string JsonObject::key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

std::string JsonObject::where(const std::string& key) const { return source_ + ": key '" + key_path(key) + "'"; }

void JsonObject::fail(const std::string& key, const std::string& reason) const {
  throw InputError(where(key) + ": " + reason);
}

bool JsonObject::has(const std::string& key) const { return j_->contains(key); }

const nlohmann::json& JsonObject::raw(const std::string& key) {
  auto it = j_->find(key);
  if (it == j_->end()) fail(key, "required key is missing");
  used_.insert(key);
  return *it;
}

double JsonObject::to_number(const nlohmann::json& v, const std::string& key) const {
  if (!v.is_number()) fail(key, std::string("expected a number, got ") + type_name(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(key, "number is not finite");
  return x;
}

double JsonObject::number(const std::string& key) { return to_number(raw(key), key); }

double JsonObject::number_or(const std::string& key, double fallback) { return has(key) ? number(key) : fallback; }

std::string JsonObject::string(const std::string& key) {
  const auto& v = raw(key);
  if (!v.is_string()) fail(key, std::string("expected a string, got ") + type_name(v));
  return v.get<std::string>();
}

std::optional<std::string> JsonObject::optional_string(const std::string& key) {
  if (!has(key)) return std::nullopt;
  return string(key);
}

Vec3 JsonObject::vec3(const std::string& key) {
  const auto& v = raw(key);
  if (!v.is_array() || v.size() != 3) {
    fail(key, std::string("expected an array of 3 numbers, got ") +
                  (v.is_array() ? "an array of " + std::to_string(v.size()) : std::string(type_name(v))));
  }
  Vec3 out;
  for (int i = 0; i < 3; ++i) out(i) = to_number(v[static_cast<std::size_t>(i)], key + "[" + std::to_string(i) + "]");
  return out;
}

Vec3 JsonObject::vec3_or(const std::string& key, const Vec3& fallback) { return has(key) ? vec3(key) : fallback; }

Mat3 JsonObject::mat3(const std::string& key) {
  const auto& v = raw(key);
  const auto shape_error = [&] {
    std::string got;
    if (!v.is_array()) {
      got = type_name(v);
    } else {
      got = std::to_string(v.size()) + " rows";
      for (const auto& r : v) {
        if (!r.is_array()) {
          got += " (a row is not an array)";
          break;
        }
        if (r.size() != 3) {
          got += " (a row of " + std::to_string(r.size()) + ")";
          break;
        }
      }
    }
    fail(key, "expected a 3x3 matrix as 3 rows of 3 numbers, got " + got);
  };
  if (!v.is_array() || v.size() != 3) shape_error();
  for (const auto& r : v)
    if (!r.is_array() || r.size() != 3) shape_error();
  Mat3 out;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      out(i, k) = to_number(v[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)],
                            key + "[" + std::to_string(i) + "][" + std::to_string(k) + "]");
  return out;
}

Mat3 JsonObject::mat3_or(const std::string& key, const Mat3& fallback) { return has(key) ? mat3(key) : fallback; }

JsonObject JsonObject::object(const std::string& key) { return JsonObject(raw(key), source_, key_path(key)); }

std::optional<JsonObject> JsonObject::optional_object(const std::string& key) {
  if (!has(key)) return std::nullopt;
  return object(key);
}

void JsonObject::finish() const {
  for (auto it = j_->begin(); it != j_->end(); ++it) {
    if (!used_.count(it.key())) fail(it.key(), "unknown key (check the spelling; see docs for the schema)");
  }
}

}  // namespace maghead
