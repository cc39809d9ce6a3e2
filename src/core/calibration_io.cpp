#include "maghead/calibration_io.hpp"

#include <Eigen/Dense>
#include <cmath>

#include "maghead/axes.hpp"
#include "maghead/error.hpp"
#include "maghead/json_input.hpp"

namespace maghead {

namespace {
nlohmann::json mat_rows(const Mat3& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2)});
  return rows;
}
// W is rejected when it is this close to singular (reciprocal condition number): the correction would amplify
// noise by more than 1e12.
constexpr double kMinReciprocalCondition = 1e-12;
// Agreement required between soft_iron and correction when a file gives both (dimensionless).
constexpr double kInverseAgreementTol = 1e-6;

// A soft-iron matrix maps the Earth's field onto the measured one continuously from W = I (no iron): its
// determinant is positive. A negative one is a reflection, i.e. a swapped or negated sensor axis, which belongs in
// the sensor axes (--sensor-axes), not in the calibration.
constexpr const char* kReflection =
    "determinant < 0: the matrix is a reflection (a swapped or negated axis), not a soft iron; give the axis "
    "mapping with --sensor-axes / sensor_axes instead";

// Largest magnitude of a calibration parameter, in any data unit: far beyond any sensor (1e100 counts or nT), and
// small enough that the corrected field of any finite reading stays finite.
constexpr double kMaxParameter = 1e100;

bool is_singular(const Mat3& m) {
  const Eigen::JacobiSVD<Mat3> svd(m);
  const Vec3& s = svd.singularValues();
  return !(s(2) > kMinReciprocalCondition * s(0));
}
}  // namespace

CalibrationFile calibration_file_from_json(const nlohmann::json& j, const std::string& source) {
  JsonObject o(j, source);
  // The output of a refused `maghead calibrate` has no parameters: say so, not "key 'hard_iron' missing".
  if (o.has("status") && o.string("status") == "refused") {
    std::string reason = "no reason given";
    if (j.contains("reason") && j["reason"].is_string()) reason = excerpt(j["reason"].get<std::string>(), 200);
    std::string advice = "calibrate again with more varied data";
    if (j.contains("suggested_model") && j["suggested_model"].is_string() && j["suggested_model"] != "none")
      advice += " or with --model " + excerpt(j["suggested_model"].get<std::string>(), 40);
    throw InputError(source + ": this calibration was refused (" + reason + "): it has no parameters to apply; " +
                     advice);
  }
  CalibrationFile file;
  MagCalibration& cal = file.calibration;
  cal.hard_iron_s = o.vec3("hard_iron");
  if (!(cal.hard_iron_s.cwiseAbs().maxCoeff() <= kMaxParameter))
    o.fail("hard_iron", "a component beyond 1e100 is no sensor's offset in any unit (a corrupted file?)");
  const bool has_w = o.has("soft_iron"), has_c = o.has("correction");
  Mat3 W = Mat3::Identity();  // a hard iron alone: no soft iron (W = I)
  if (has_w) W = o.mat3("soft_iron");
  if (has_c) {
    const Mat3 C = o.mat3("correction");
    if (is_singular(C)) o.fail("correction", "matrix is singular");
    if (!has_w && C.determinant() < 0.0) o.fail("correction", kReflection);
    if (has_w) {
      if ((W * C - Mat3::Identity()).cwiseAbs().maxCoeff() > kInverseAgreementTol)
        o.fail("correction", "is not the inverse of soft_iron");
    } else {
      W = C.inverse();
    }
  }
  if (!(W.cwiseAbs().maxCoeff() <= kMaxParameter))
    o.fail(has_w ? "soft_iron" : "correction", "an element beyond 1e100 (a corrupted file?)");
  if (is_singular(W)) o.fail("soft_iron", "matrix is singular and cannot be inverted");
  if (W.determinant() < 0.0) o.fail("soft_iron", kReflection);
  cal.W = W;
  if (o.has("field_magnitude")) {
    const double F = o.number("field_magnitude");
    if (!(F > 0.0)) o.fail("field_magnitude", "must be positive");
    file.field_magnitude = F;
  }
  if (o.has("mag_axes_fit")) {
    try {
      file.mag_axes_fit = parse_mag_axes(o.string("mag_axes_fit")).spec;
    } catch (const InputError& e) {
      o.fail("mag_axes_fit", e.what());
    }
  }
  // Informative keys: checked for type so a corrupted file is noticed, values not used.
  for (const char* k : {"residual_rms", "fit_error_percent", "coverage", "condition_number", "samples_used",
                        "heading_error_deg", "raw_residual_rms", "outliers", "repeated_rows_removed",
                        "heading_error_residual_deg", "heading_error_parameters_deg", "covariance_blocks"})
    if (o.has(k)) (void)o.number(k);
  for (const char* k : {"method", "status", "model", "unit", "model_selection", "reason"})
    if (o.has(k)) (void)o.string(k);
  for (const char* k : {"notes", "hard_iron_sigma", "soft_iron_sigma", "consistency", "deviation"})
    if (o.has(k)) (void)o.raw(k);
  o.finish();
  return file;
}

MagCalibration calibration_from_json(const nlohmann::json& j, const std::string& source) {
  return calibration_file_from_json(j, source).calibration;
}

CalibrationFile read_calibration_file(const std::string& path) {
  return calibration_file_from_json(load_json_file(path), path);
}

MagCalibration load_calibration_file(const std::string& path) { return read_calibration_file(path).calibration; }

nlohmann::json calibration_core_json(const MagCalibration& cal) {
  nlohmann::json j;
  j["hard_iron"] = {cal.hard_iron_s.x(), cal.hard_iron_s.y(), cal.hard_iron_s.z()};
  j["soft_iron"] = mat_rows(cal.W);
  j["correction"] = mat_rows(cal.correction());
  return j;
}

}  // namespace maghead
