// The calibration file: required keys, W/correction agreement, rejection of singular and unknown input.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "maghead/calibration_io.hpp"
#include "maghead/error.hpp"
#include "maghead/json_input.hpp"

namespace maghead {
namespace {

std::string error_of(const std::string& text) {
  try {
    calibration_from_json(parse_json_text(text, "cal.json"), "cal.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(CalibrationIo, RoundTripThroughJson) {
  MagCalibration cal;
  cal.hard_iron_s = Vec3(1.5, -2.25, 0.125);
  cal.W << 1.02, 0.01, -0.003, 0.01, 0.97, 0.002, -0.003, 0.002, 1.01;
  const auto j = calibration_core_json(cal);
  const MagCalibration back = calibration_from_json(parse_json_text(j.dump(), "x"), "x");
  EXPECT_EQ(back.hard_iron_s, cal.hard_iron_s);
  EXPECT_LT((back.W - cal.W).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(CalibrationIo, CorrectionAloneIsInverted) {
  const auto cal = calibration_from_json(
      parse_json_text(R"({"hard_iron":[0,0,0],"correction":[[2,0,0],[0,4,0],[0,0,0.5]]})", "x"), "x");
  EXPECT_NEAR(cal.W(0, 0), 0.5, 1e-15);
  EXPECT_NEAR(cal.W(1, 1), 0.25, 1e-15);
  EXPECT_NEAR(cal.W(2, 2), 2.0, 1e-15);
}

TEST(CalibrationIo, HardIronAloneMeansNoSoftIron) {
  const auto cal = calibration_from_json(parse_json_text(R"({"hard_iron":[1.5,-2,3]})", "x"), "x");
  EXPECT_EQ(cal.hard_iron_s, Vec3(1.5, -2, 3));
  EXPECT_EQ(cal.W, Mat3::Identity());
}

TEST(CalibrationIo, ReflectionIsNotASoftIron) {
  // det = -1: the y axis negated. Also as a correction alone.
  EXPECT_NE(error_of(R"({"hard_iron":[0,0,0],"soft_iron":[[1,0,0],[0,-1,0],[0,0,1]]})")
                .find("key 'soft_iron': determinant < 0"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"hard_iron":[0,0,0],"correction":[[0,1,0],[1,0,0],[0,0,1]]})")
                .find("key 'correction': determinant < 0"),
            std::string::npos);
}

TEST(CalibrationIo, MagnitudesNoSensorHasAreRejected) {
  EXPECT_NE(error_of(R"({"hard_iron":[1e300,0,0]})").find("key 'hard_iron': a component beyond 1e100"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"hard_iron":[0,0,0],"soft_iron":[[1e200,0,0],[0,1,0],[0,0,1]]})").find("beyond 1e100"),
            std::string::npos);
}

TEST(CalibrationIo, ARefusedCalibrationSaysSo) {
  // The shape `maghead calibrate --json` writes when it refuses (docs/calibration.md, "Refusal").
  const std::string e =
      error_of(R"({"status":"refused","reason":"coverage too low","suggested_model":"sphere","samples_used":40})");
  EXPECT_NE(e.find("this calibration was refused (coverage too low)"), std::string::npos) << e;
  EXPECT_NE(e.find("--model sphere"), std::string::npos) << e;
  EXPECT_EQ(e.find("hard_iron"), std::string::npos) << e;
}

TEST(CalibrationIo, DuplicatedKeyIsRejectedByName) {
  const std::string e = error_of(R"({"hard_iron":[0,0,0],"hard_iron":[1,1,1]})");
  EXPECT_NE(e.find("duplicated key 'hard_iron'"), std::string::npos) << e;
  // The same key in two different objects is fine; nested duplicates are found too.
  EXPECT_NO_THROW(parse_json_text(R"({"a":{"k":1},"b":{"k":2}})", "x"));
  EXPECT_THROW(parse_json_text(R"({"a":{"k":1,"k":2}})", "x"), InputError);
}

TEST(CalibrationIo, Rejections) {
  EXPECT_NE(error_of(R"({"soft_iron":[[1,0,0],[0,1,0],[0,0,1]]})").find("key 'hard_iron'"), std::string::npos);
  EXPECT_NE(error_of(R"({"hard_iron":[0,0,0],"soft_iron":[[1,0,0],[0,1,0],[0,0,0]]})").find("singular"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"hard_iron":[0,0,0],"soft_iron":[[1,0,0],[0,1,0],[0,0,1]],)"
                     R"("correction":[[2,0,0],[0,1,0],[0,0,1]]})")
                .find("not the inverse"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"hard_iron":[0,0,0],"soft_iron":[[1,0,0],[0,1,0],[0,0,1]],"hardiron":1})")
                .find("key 'hardiron': unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"hard_iron":[0,0,0],"soft_iron":[[1,0,0],[0,1,0],[0,0,1]],"residual_rms":"x"})")
                .find("key 'residual_rms'"),
            std::string::npos);
}

}  // namespace
}  // namespace maghead
