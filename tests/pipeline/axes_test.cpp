#include <gtest/gtest.h>

#include <array>
#include <string>

#include "maghead/axes.hpp"
#include "maghead/error.hpp"

namespace maghead {
namespace {

TEST(SensorAxes, IdentityAndIssueExamples) {
  EXPECT_TRUE(parse_sensor_axes("x,y,z").C_b_s.isIdentity());
  Mat3 flu;  // b_x = s_x, b_y = -s_y, b_z = -s_z
  flu << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const SensorAxes a = parse_sensor_axes("x,-y,-z");
  EXPECT_EQ(a.C_b_s, flu);
  EXPECT_EQ(a.spec, "x,-y,-z");
  Mat3 rfu;  // b_x = s_y, b_y = s_x, b_z = -s_z
  rfu << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  EXPECT_EQ(parse_sensor_axes("y,x,-z").C_b_s, rfu);
  // Spaces, '+' and upper case are accepted; the canonical spec drops them.
  EXPECT_EQ(parse_sensor_axes(" +Y , X ,-z").spec, "y,x,-z");
}

TEST(SensorAxes, MapsAVectorAsDocumented) {
  // A z-up, y-forward board (RFU): the sensor's +y is the body's forward axis, its +z points up (body -z).
  const Mat3 C = parse_sensor_axes("y,x,-z").C_b_s;
  EXPECT_EQ(C * Vec3(0, 1, 0), Vec3(1, 0, 0));
  EXPECT_EQ(C * Vec3(0, 0, 1), Vec3(0, 0, -1));
}

// All 48 signed permutations: exactly the 24 proper rotations are accepted (the rotation group of the cube).
TEST(SensorAxes, AcceptsExactlyTheProperRotations) {
  const std::array<std::array<int, 3>, 6> perms = {{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  int accepted = 0, rejected = 0;
  for (const auto& p : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      std::string spec;
      Mat3 C = Mat3::Zero();
      for (int i = 0; i < 3; ++i) {
        const bool neg = (signs >> i) & 1;
        if (i) spec += ',';
        spec += std::string(neg ? "-" : "") + char('x' + p[i]);
        C(i, p[i]) = neg ? -1 : 1;
      }
      if (C.determinant() > 0) {
        EXPECT_EQ(parse_sensor_axes(spec).C_b_s, C) << spec;
        ++accepted;
      } else {
        EXPECT_THROW(parse_sensor_axes(spec), InputError) << spec;
        ++rejected;
      }
    }
  }
  EXPECT_EQ(accepted, 24);
  EXPECT_EQ(rejected, 24);
}

void expect_message(const std::string& spec, const std::string& part) {
  try {
    parse_sensor_axes(spec);
    ADD_FAILURE() << spec << " accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
}

TEST(SensorAxes, RejectsMalformedSpecs) {
  expect_message("x,y,-z", "reflection");
  expect_message("x,x,z", "used twice");
  expect_message("x,y", "3 comma-separated");
  expect_message("x,y,z,x", "got more");
  expect_message("x,y,w", "x, y or z");
  expect_message("x,,z", "x, y or z");
  expect_message("", "3 comma-separated");
  expect_message("--x,y,z", "x, y or z");
}

}  // namespace
}  // namespace maghead
