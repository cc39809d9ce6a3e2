#include "checks.hpp"
#include "scatter.hpp"

#include <fmt/format.h>

#include <cmath>

#include "maghead/conventions.hpp"

namespace maghead::calib {

int parameter_count(CalibrationModel m) noexcept {
  switch (m) {
    case CalibrationModel::sphere:
      return 4;
    case CalibrationModel::diagonal:
      return 6;
    case CalibrationModel::ellipsoid:
      return 9;
    case CalibrationModel::attitude_aided:
      return 12;
  }
  return 12;
}

double min_coverage(CalibrationModel m) noexcept {
  switch (m) {
    case CalibrationModel::sphere:
      return kMinCoverageSphere;
    case CalibrationModel::diagonal:
      return kMinCoverageDiagonal;
    case CalibrationModel::ellipsoid:
      return kMinCoverageEllipsoid;
    case CalibrationModel::attitude_aided:
      return kMinCoverageAttitudeAided;
  }
  return 1.0;
}

double planar_spread_ratio(std::span<const Vec3> v) {
  if (v.size() < 2) return 0.0;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& x : v) mean += x;
  mean /= static_cast<double>(v.size());
  Mat3 C = Mat3::Zero();
  for (const Vec3& x : v) add_outer_lower(C, Vec3(x - mean));
  C = C.selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(C, Eigen::EigenvaluesOnly);
  const Vec3& ev = es.eigenvalues();  // ascending
  if (!(ev(2) > 0.0)) return 0.0;
  return std::sqrt(std::max(ev(0), 0.0) / ev(2));
}

double magnitude_spread_rms(std::span<const Vec3> v) {
  if (v.empty()) return 0.0;
  double sum = 0.0, sum2 = 0.0;
  for (const Vec3& x : v) {
    const double n = x.norm();
    sum += n;
    sum2 += n * n;
  }
  const double n = static_cast<double>(v.size()), mean = sum / n;
  return std::sqrt(std::max(sum2 / n - mean * mean, 0.0));
}

CalibrationResult& refuse(CalibrationResult& r, RefusalReason reason, std::string message) {
  r.status = CalibrationStatus::refused;
  r.reason = reason;
  r.message = std::move(message);
  return r;
}

bool check_samples(CalibrationResult& r, std::span<const Vec3> directions) {
  const std::size_t need = kMinSamplesPerParameter * static_cast<std::size_t>(parameter_count(r.model));
  if (r.samples_given < need) {
    refuse(r, RefusalReason::too_few_samples,
           fmt::format("too few samples: {} given, the {} model needs at least {} ({} per parameter)", r.samples_given,
                       calibration_model_name(r.model), need, kMinSamplesPerParameter));
    return false;
  }
  const double ratio = planar_spread_ratio(directions);
  if (ratio < kMinPlanarSpreadRatio) {
    refuse(r, RefusalReason::single_axis_rotation,
           fmt::format("rotation about one axis only: the field directions lie in a plane (spread across it is "
                       "{:.3f} of the spread in it, minimum {}); turn the sensor about a second axis",
                       ratio, kMinPlanarSpreadRatio));
    return false;
  }
  return true;
}

bool check_coverage(CalibrationResult& r) {
  if (r.coverage >= min_coverage(r.model)) return true;
  refuse(r, RefusalReason::low_coverage,
         fmt::format("coverage too low for the {} model: {:.0f} % of the sphere of directions, minimum {:.0f} %",
                     calibration_model_name(r.model), 100.0 * r.coverage, 100.0 * min_coverage(r.model)));
  return false;
}

bool check_condition(CalibrationResult& r) {
  if (r.condition_number <= kMaxConditionNumber) return true;
  refuse(r, RefusalReason::ill_conditioned,
         fmt::format("the data do not determine the {} parameters: condition number {:.3g} (maximum {})",
                     calibration_model_name(r.model), r.condition_number, kMaxConditionNumber));
  return false;
}

void fill_derived_figures(CalibrationResult& r, std::optional<double> horizontal_field) {
  r.fit_error_percent = r.field_magnitude > 0.0 ? 100.0 * r.residual_rms / r.field_magnitude : 0.0;
  r.horizontal_field_given = horizontal_field.has_value();
  r.horizontal_field = horizontal_field.value_or(r.field_magnitude);
  r.heading_error_deg = r.horizontal_field > 0.0 ? rad_to_deg(std::atan(r.residual_rms / r.horizontal_field)) : 0.0;
}

}  // namespace maghead::calib
