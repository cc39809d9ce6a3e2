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
    case CalibrationModel::horizontal:
      return 5;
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
    case CalibrationModel::horizontal:
      return kMinCoverageHorizontal;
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

// Field error (data unit, RMS per direction that matters for heading) caused by the parameter uncertainty.
//  - 3-D models, averaged over orientations: a hard-iron error db adds trace(Cov_b) / 3 per axis; a soft-iron
//    error dW turns a field of magnitude F into dW u F, whose mean square per axis over directions u is
//    F^2 sum_ij sigma_Wij^2 / 9.
//  - Horizontal model, averaged over heading psi at level: the component of the error across the horizontal field
//    H (cos psi, sin psi) turns the heading. Hard iron: (sigma_bx^2 + sigma_by^2) / 2. Symmetric 2x2 soft-iron
//    error [[a, c], [c, d]]: across-field component H (c cos 2psi + (d - a) / 2 sin 2psi), mean square
//    H^2 (c^2 + (d - a)^2 / 4) / 2, taken with a and d independent.
double parameter_field_error(const CalibrationResult& r) {
  const Vec3& sb = r.hard_iron_sigma;
  const Mat3& sW = r.soft_iron_sigma;
  if (r.model == CalibrationModel::horizontal) {
    const double H = r.horizontal_field;
    const double soft2 = sW(0, 1) * sW(0, 1) + 0.25 * (sW(0, 0) * sW(0, 0) + sW(1, 1) * sW(1, 1));
    return std::sqrt(0.5 * (sb.x() * sb.x() + sb.y() * sb.y()) + 0.5 * H * H * soft2);
  }
  const double F = r.field_magnitude;
  return std::sqrt(sb.squaredNorm() / 3.0 + F * F * sW.squaredNorm() / 9.0);
}

void fill_derived_figures(CalibrationResult& r, std::optional<double> horizontal_field) {
  r.fit_error_percent = r.field_magnitude > 0.0 ? 100.0 * r.residual_rms / r.field_magnitude : 0.0;
  r.horizontal_field_given = horizontal_field.has_value();
  r.horizontal_field = horizontal_field.value_or(r.field_magnitude);
  const double H = r.horizontal_field;
  if (!(H > 0.0)) return;
  const double p = parameter_field_error(r);
  r.heading_error_residual_deg = rad_to_deg(std::atan(r.residual_rms / H));
  r.heading_error_parameters_deg = rad_to_deg(std::atan(p / H));
  r.heading_error_deg = rad_to_deg(std::atan(std::hypot(r.residual_rms, p) / H));
}

void mark_poor(CalibrationResult& r, const std::string& reason) {
  r.status = CalibrationStatus::poor;
  r.message = r.message.empty() ? reason : r.message + "; " + reason;
}

void set_status_from_uncertainty(CalibrationResult& r, bool covariance_ok) {
  r.status = CalibrationStatus::ok;
  r.message.clear();
  if (!covariance_ok) {
    mark_poor(r, "the parameter covariance could not be estimated (singular): the parameters are not determined");
    return;
  }
  const double s = r.hard_iron_sigma.norm(), H = r.horizontal_field;
  if (H > 0.0 && s > kMaxHardIronSigmaFractionOfH * H)
    mark_poor(r, fmt::format("the hard iron is poorly determined: 1-sigma {:.3g} is {:.1f} % of the horizontal "
                             "field {:.4g}{} (maximum {:.0f} %)",
                             s, 100.0 * s / H, H, r.horizontal_field_given ? "" : " (H = F assumed)",
                             100.0 * kMaxHardIronSigmaFractionOfH));
}

bool fill_sigmas(CalibrationResult& r, const Eigen::MatrixXd& C, const Mat3& W_unnormalised, std::span<const Mat3> dS,
                 bool normalised) {
  const auto ns = static_cast<Eigen::Index>(dS.size());
  if (C.rows() != 3 + ns || C.cols() != 3 + ns) return false;
  for (int k = 0; k < 3; ++k) r.hard_iron_sigma(k) = std::sqrt(std::max(C(k, k), 0.0));
  const Mat3& W = W_unnormalised;
  const double c = std::cbrt(W.determinant());
  const Mat3 Winv = W.inverse();
  Eigen::MatrixXd G(9, ns);
  for (Eigen::Index k = 0; k < ns; ++k) {
    Mat3 dW = -W * dS[static_cast<std::size_t>(k)] * W;
    if (normalised) dW = (dW - W * ((Winv * dW).trace() / 3.0)) / c;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) G(3 * i + j, k) = dW(i, j);
  }
  const Eigen::MatrixXd CW = G * C.bottomRightCorner(ns, ns) * G.transpose();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.soft_iron_sigma(i, j) = std::sqrt(std::max(CW(3 * i + j, 3 * i + j), 0.0));
  return r.hard_iron_sigma.allFinite() && r.soft_iron_sigma.allFinite();
}

}  // namespace maghead::calib
