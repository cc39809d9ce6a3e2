#include <gtest/gtest.h>

#include <array>
#include <cmath>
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

// --mag-axes: the MPU-9250's AK8963 (sensor x, y, z = its y, x, -z) and the ICM-20948's AK09916 (x, -y, -z); a
// chip that reports one axis reversed is a reflection of the IMU's frame and is accepted (all 48 mappings are).
TEST(MagAxes, ChipsOfCommonImusAndReflections) {
  Mat3 mpu;  // s_x = m_y, s_y = m_x, s_z = -m_z
  mpu << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  EXPECT_EQ(parse_mag_axes("y,x,-z").C_s_m, mpu);
  EXPECT_EQ(parse_mag_axes("y,x,-z").C_s_m * Vec3(1, 2, 3), Vec3(2, 1, -3));
  EXPECT_EQ(parse_mag_axes(" X , -y,-Z ").spec, "x,-y,-z");
  EXPECT_TRUE(parse_mag_axes("x,y,z").C_s_m.isIdentity());
  const MagAxes mirrored = parse_mag_axes("-x,y,z");
  EXPECT_EQ(mirrored.C_s_m.determinant(), -1.0);
  EXPECT_EQ(mirrored.spec, "-x,y,z");
  const std::array<std::array<int, 3>, 6> perms = {{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  int accepted = 0;
  for (const auto& p : perms)
    for (int signs = 0; signs < 8; ++signs) {
      std::string spec;
      for (int i = 0; i < 3; ++i) spec += std::string(i ? "," : "") + ((signs >> i) & 1 ? "-" : "") + char('x' + p[i]);
      const MagAxes a = parse_mag_axes(spec);
      EXPECT_EQ(a.spec, spec);
      EXPECT_EQ(axis_mapping_spec(a.C_s_m), spec);
      EXPECT_TRUE(is_axis_mapping(a.C_s_m)) << spec;
      ++accepted;
    }
  EXPECT_EQ(accepted, 48);
}

TEST(MagAxes, MalformedSpecsNameTheMagnetometer) {
  const auto message = [](const std::string& spec) {
    try {
      parse_mag_axes(spec);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("x,x,z"), "magnetometer axes 'x,x,z': magnetometer axis x is used twice");
  EXPECT_EQ(message("x,y"), "magnetometer axes 'x,y': expected 3 comma-separated items (the sensor's x, y, z)");
  EXPECT_NE(message("x,y,z,x").find("got more"), std::string::npos);
  EXPECT_NE(message("x,y,q").find("each item must be x, y or z"), std::string::npos);
}

TEST(MagAxes, OnlySignedPermutationsAreAxisMappings) {
  EXPECT_TRUE(is_axis_mapping(Mat3::Identity()));
  EXPECT_FALSE(is_axis_mapping(Mat3::Zero()));
  EXPECT_FALSE(is_axis_mapping(2.0 * Mat3::Identity()));
  Mat3 two_in_a_row;
  two_in_a_row << 1, 1, 0, 0, 0, 0, 0, 0, 1;
  EXPECT_FALSE(is_axis_mapping(two_in_a_row));
  const double c = std::cos(0.3), s = std::sin(0.3);
  Mat3 turned;  // a rotation, but not between axes
  turned << c, -s, 0, s, c, 0, 0, 0, 1;
  EXPECT_FALSE(is_axis_mapping(turned));
}

}  // namespace
}  // namespace maghead
