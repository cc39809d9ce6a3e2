// Strict JSON reading: types, shapes, finiteness, unknown keys, and messages that name the file and key.
#include <gtest/gtest.h>

#include "maghead/error.hpp"
#include "maghead/json_input.hpp"

namespace maghead {
namespace {

std::string message_of(const std::string& text, const std::function<void(JsonObject&)>& read) {
  try {
    const auto j = parse_json_text(text, "f.json");
    JsonObject o(j, "f.json");
    read(o);
    o.finish();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(JsonInput, InvalidJsonNamesLineAndColumn) {
  const std::string m = message_of("{\n  \"a\": 1,\n  \"b\": ]\n}", [](JsonObject&) {});
  EXPECT_NE(m.find("f.json:3:"), std::string::npos) << m;
  EXPECT_NE(m.find("invalid JSON"), std::string::npos) << m;
}

TEST(JsonInput, NanLiteralIsRejected) {
  EXPECT_NE(message_of("{\"a\": NaN}", [](JsonObject& o) { o.number("a"); }).find("invalid JSON"), std::string::npos);
}

TEST(JsonInput, HugeNumberIsNotFinite) {
  const std::string m = message_of("{\"a\": 1e999}", [](JsonObject& o) { o.number("a"); });
  EXPECT_NE(m.find("number overflow"), std::string::npos) << m;
}

TEST(JsonInput, WrongTypeMissingKeyUnknownKey) {
  EXPECT_NE(message_of("{\"a\": \"x\"}", [](JsonObject& o) { o.number("a"); }).find("key 'a': expected a number"),
            std::string::npos);
  EXPECT_NE(message_of("{}", [](JsonObject& o) { o.number("a"); }).find("key 'a': required key is missing"),
            std::string::npos);
  EXPECT_NE(message_of("{\"a\": 1, \"typo\": 2}", [](JsonObject& o) { o.number("a"); }).find("key 'typo': unknown key"),
            std::string::npos);
}

TEST(JsonInput, NestedPathsAndShapes) {
  const std::string m = message_of("{\"x\": {\"m\": [[1,2,3],[4,5,6]]}}", [](JsonObject& o) {
    auto x = o.object("x");
    x.mat3("m");
  });
  EXPECT_NE(m.find("key 'x.m': expected a 3x3 matrix"), std::string::npos) << m;
  EXPECT_NE(m.find("2 rows"), std::string::npos) << m;
  const std::string v = message_of("{\"v\": [1, 2]}", [](JsonObject& o) { o.vec3("v"); });
  EXPECT_NE(v.find("array of 2"), std::string::npos) << v;
  const std::string e = message_of("{\"v\": [1, true, 3]}", [](JsonObject& o) { o.vec3("v"); });
  EXPECT_NE(e.find("key 'v[1]'"), std::string::npos) << e;
}

TEST(JsonInput, MissingFileIsNamed) {
  try {
    load_json_file("/nonexistent/dir/s.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open /nonexistent/dir/s.json: No such file or directory"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace maghead
