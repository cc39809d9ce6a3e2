// Magnetometer-only calibration (sphere, diagonal, ellipsoid), coverage, names and the result JSON.
#include "maghead/calibration.hpp"
#include "maghead/axes.hpp"
#include "maghead/calibration_json.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "algebraic_fit.hpp"
#include "checks.hpp"
#include "geometric_fit.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "robust.hpp"

namespace maghead {

const char* calibration_model_name(CalibrationModel m) noexcept {
  switch (m) {
    case CalibrationModel::sphere:
      return "sphere";
    case CalibrationModel::diagonal:
      return "diagonal";
    case CalibrationModel::ellipsoid:
      return "ellipsoid";
    case CalibrationModel::attitude_aided:
      return "attitude-aided";
    case CalibrationModel::horizontal:
      return "horizontal";
  }
  return "ellipsoid";
}

std::optional<CalibrationModel> parse_calibration_model(std::string_view name) noexcept {
  for (const CalibrationModel m : {CalibrationModel::sphere, CalibrationModel::diagonal, CalibrationModel::ellipsoid,
                                   CalibrationModel::attitude_aided, CalibrationModel::horizontal})
    if (name == calibration_model_name(m)) return m;
  return std::nullopt;
}

const char* calibration_status_name(CalibrationStatus s) noexcept {
  switch (s) {
    case CalibrationStatus::ok:
      return "ok";
    case CalibrationStatus::poor:
      return "poor";
    case CalibrationStatus::refused:
      return "refused";
  }
  return "refused";
}

const char* refusal_reason_name(RefusalReason r) noexcept {
  switch (r) {
    case RefusalReason::none:
      return "none";
    case RefusalReason::too_few_samples:
      return "too few samples";
    case RefusalReason::single_axis_rotation:
      return "rotation about one axis only";
    case RefusalReason::low_coverage:
      return "coverage too low";
    case RefusalReason::not_an_ellipsoid:
      return "not an ellipsoid";
    case RefusalReason::ill_conditioned:
      return "parameters not determined";
    case RefusalReason::not_level:
      return "not a level swing";
  }
  return "none";
}

std::optional<FieldUnitCheck> check_field_unit(std::span<const Vec3> m, double reference_magnitude) {
  if (m.empty() || !(reference_magnitude > 0.0)) return std::nullopt;
  std::vector<double> norms(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) norms[i] = m[i].norm();
  const auto mid = norms.begin() + static_cast<std::ptrdiff_t>(norms.size() / 2);
  std::nth_element(norms.begin(), mid, norms.end());
  const double ratio = *mid / reference_magnitude;
  if (ratio <= kPlausibleUnitFactor && ratio >= 1.0 / kPlausibleUnitFactor) return std::nullopt;
  FieldUnitCheck c{*mid, ratio, ""};
  if (ratio > 300.0 && ratio < 3000.0) c.suggestion = "the data look like nT against a reference in uT: divide by 1000";
  if (ratio > 3.0 && ratio < 30.0) c.suggestion = "the data may be in milligauss (1 mG = 0.1 uT)";
  if (ratio > 0.003 && ratio < 0.03) c.suggestion = "the data may be in gauss (1 G = 100 uT)";
  return c;
}

double direction_coverage(std::span<const Vec3> v) {
  constexpr int kBands = 10, kSectors = 10;  // equal height in z = equal area (Archimedes)
  std::array<bool, std::size_t{kBands} * kSectors> hit{};
  int count = 0;
  for (const Vec3& x : v) {
    const double n = x.norm();
    if (!(n > 0.0)) continue;
    const int band = std::clamp(static_cast<int>((x.z() / n + 1.0) * 0.5 * kBands), 0, kBands - 1);
    const int sector =
        std::clamp(static_cast<int>((std::atan2(x.y(), x.x()) + kPi) / kTwoPi * kSectors), 0, kSectors - 1);
    bool& h = hit[static_cast<std::size_t>(band) * kSectors + static_cast<std::size_t>(sector)];
    count += h ? 0 : 1;
    h = true;
  }
  return count / static_cast<double>(kBands * kSectors);
}

namespace {

using calib::ShapeParameters;

ShapeParameters shape_of(CalibrationModel m) {
  switch (m) {
    case CalibrationModel::sphere:
      return ShapeParameters::scalar;
    case CalibrationModel::diagonal:
      return ShapeParameters::diagonal;
    default:
      return ShapeParameters::symmetric;
  }
}

// Symmetric square root of a symmetric positive definite matrix.
Mat3 sqrt_spd(const Mat3& M) {
  const Eigen::SelfAdjointEigenSolver<Mat3> es(M);
  return es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
}

// Initial (b, S = W^-1) for the model and the magnitude F_ref it maps to. Returns false (r refused) when the
// algebraic fit has no ellipsoid.
bool initial_estimate(CalibrationResult& r, std::span<const Vec3> m, const calib::Normalisation& nrm,
                      const calib::SphereFit& sphere, const CalibrationOptions& o, Vec3& b, Mat3& S, double& F_ref) {
  if (r.model != CalibrationModel::ellipsoid) {
    F_ref = o.field_magnitude.value_or(sphere.radius);
    b = sphere.centre;
    S = (F_ref / sphere.radius) * Mat3::Identity();
    return true;
  }
  const calib::Scatter10 scatter = calib::ellipsoid_scatter(m, nrm);
  const calib::EllipsoidFit e = calib::fit_ellipsoid_li_griffiths(scatter, nrm);
  if (!e.ok || !calib::unconstrained_quadric_is_ellipsoid(scatter)) {
    calib::refuse(r, RefusalReason::not_an_ellipsoid,
                  "the algebraic fit is not an ellipsoid (the data are too noisy or too partial for a full "
                  "soft-iron fit)");
    return false;
  }
  // |M^(1/2) (m - c)| = 1; with det W = 1 the magnitude is det(M)^(-1/6).
  F_ref = o.field_magnitude.value_or(std::pow(e.M.determinant(), -1.0 / 6.0));
  b = e.centre;
  S = F_ref * sqrt_spd(e.M);
  return true;
}

CalibrationResult fit_model(std::span<const Vec3> m_m_b, const CalibrationOptions& o) {
  CalibrationResult r;
  r.model = o.model;
  r.samples_given = m_m_b.size();
  r.raw_residual_rms = calib::magnitude_spread_rms(m_m_b);
  if (o.model == CalibrationModel::attitude_aided)
    return calib::refuse(r, RefusalReason::too_few_samples,
                         "the attitude-aided model needs an attitude for every sample (calibrate_with_attitude)");
  if (o.model == CalibrationModel::horizontal)
    return calib::refuse(r, RefusalReason::too_few_samples,
                         "the horizontal model needs a down direction for every sample (calibrate_horizontal)");
  if (!calib::check_samples(r, m_m_b)) return r;

  const calib::Normalisation nrm = calib::normalisation(m_m_b);
  const calib::SphereFit sphere = calib::fit_sphere_linear(m_m_b, nrm);
  if (!sphere.ok)
    return calib::refuse(r, RefusalReason::not_an_ellipsoid, "the data do not lie on a sphere or an ellipsoid");
  {
    std::vector<Vec3> d(m_m_b.size());
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = m_m_b[i] - sphere.centre;
    r.coverage = direction_coverage(d);
  }
  if (!calib::check_coverage(r)) return r;

  Vec3 b0;
  Mat3 S0;
  double F_ref = 0.0;
  if (!initial_estimate(r, m_m_b, nrm, sphere, o, b0, S0, F_ref)) return r;
  const calib::GeometricFit g =
      calib::refine_geometric(m_m_b, b0, S0, F_ref, shape_of(o.model), o.loss, o.max_iterations);
  r.iterations = g.iterations;
  r.condition_number = g.condition_number;
  if (!calib::check_condition(r)) return r;

  Mat3 W = g.S.inverse();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (W + W.transpose()), Eigen::EigenvaluesOnly);
  if (!W.allFinite() || !(es.eigenvalues().minCoeff() > 0.0))
    return calib::refuse(r, RefusalReason::not_an_ellipsoid, "the refined fit is not an ellipsoid");
  double F = F_ref, residual_scale = 1.0;
  r.field_magnitude_given = o.field_magnitude.has_value();
  if (!r.field_magnitude_given) {
    const double c = std::cbrt(W.determinant());  // det(W / c) = 1; |(W / c)^-1 (m - b)| = c F_ref
    W /= c;
    F = c * F_ref;
    residual_scale = c;
  }
  r.calibration.hard_iron_s = g.b;
  r.calibration.W = W;
  r.field_magnitude = F;

  std::vector<double> res = g.residuals;
  for (double& x : res) x *= residual_scale;
  const calib::ResidualSummary s = calib::summarize_residuals(res, g.robust_sigma * residual_scale);
  r.residual_rms = s.rms;
  r.outliers = s.outliers;
  r.samples_used = r.samples_given - s.outliers;
  {
    const Mat3 C = W.inverse();
    std::vector<Vec3> d(m_m_b.size());
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = C * (m_m_b[i] - g.b);
    r.coverage = direction_coverage(d);
  }
  const int shape_count = calib::shape_parameter_count(shape_of(o.model));
  std::vector<Mat3> dS;
  dS.reserve(static_cast<std::size_t>(std::max(shape_count, 0)));
  for (int k = 0; k < shape_count; ++k) dS.push_back(calib::shape_derivative(shape_of(o.model), k));
  const bool cov_ok = calib::fill_sigmas(r, g.covariance, g.S.inverse(), dS, !r.field_magnitude_given);
  r.covariance_blocks = g.covariance_blocks;
  calib::fill_derived_figures(r, o.horizontal_field);
  calib::set_status_from_uncertainty(r, cov_ok);
  return r;
}

}  // namespace

namespace calib {
std::optional<CalibrationModel> simpler_supported_model(std::span<const Vec3> m_m_b, const CalibrationOptions& o,
                                                        CalibrationModel refused) {
  const CalibrationModel order[] = {CalibrationModel::ellipsoid, CalibrationModel::diagonal, CalibrationModel::sphere};
  for (const CalibrationModel m : order) {
    if (parameter_count(m) >= parameter_count(refused)) continue;
    CalibrationOptions simpler = o;
    simpler.model = m;
    if (fit_model(m_m_b, simpler).status != CalibrationStatus::refused) return m;
  }
  return std::nullopt;
}
}  // namespace calib

CalibrationResult calibrate_magnetometer(std::span<const Vec3> m_m_b, const CalibrationOptions& o) {
  CalibrationResult r = fit_model(m_m_b, o);
  if (r.status == CalibrationStatus::refused && o.model != CalibrationModel::attitude_aided &&
      o.model != CalibrationModel::horizontal)
    r.suggested_model = calib::simpler_supported_model(m_m_b, o, o.model);
  return r;
}

namespace {
nlohmann::json deviation_json(const DeviationCurve& d) {
  return {{"A_deg", rad_to_deg(d.A_rad)}, {"B_deg", rad_to_deg(d.B_rad)},
          {"C_deg", rad_to_deg(d.C_rad)}, {"D_deg", rad_to_deg(d.D_rad)},
          {"E_deg", rad_to_deg(d.E_rad)}, {"rms_residual_deg", rad_to_deg(d.rms_residual_rad)}};
}
nlohmann::json mat_rows_json(const Mat3& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2)});
  return rows;
}
}  // namespace

nlohmann::json consistency_json(const ConsistencyCheck& k) {
  nlohmann::json j = {{"samples", k.samples},
                      {"sectors", k.sectors},
                      {"dip_spread_before_deg", k.dip_spread_before_deg},
                      {"dip_spread_after_deg", k.dip_spread_after_deg},
                      {"norm_spread_before_percent", k.norm_spread_before_percent},
                      {"norm_spread_after_percent", k.norm_spread_after_percent},
                      {"dip_worse", k.dip_worse},
                      {"norm_worse", k.norm_worse}};
  if (k.axes_fit)
    j["axes_fit"] = {{"mapping", axis_mapping_spec(*k.axes_fit)},
                     {"dip_spread_deg", k.axes_fit_dip_spread_deg},
                     {"mean_dip_deg", k.axes_fit_mean_dip_deg}};
  return j;
}

nlohmann::json calibration_result_json(const CalibrationResult& r) {
  nlohmann::json j =
      r.status != CalibrationStatus::refused ? calibration_core_json(r.calibration) : nlohmann::json::object();
  j["method"] = calibration_model_name(r.model);
  j["status"] = calibration_status_name(r.status);
  if (!r.model_choice.empty()) j["model_selection"] = r.model_choice;
  if (r.status == CalibrationStatus::refused) {
    j["reason"] = r.message;
    j["suggested_model"] = r.suggested_model ? calibration_model_name(*r.suggested_model) : "none";
    j["samples_used"] = r.samples_given;
    if (r.coverage > 0.0) j["coverage"] = r.coverage;
    return j;
  }
  if (r.status == CalibrationStatus::poor) j["reason"] = r.message;
  j["field_magnitude"] = r.field_magnitude;
  j["hard_iron_sigma"] = {r.hard_iron_sigma.x(), r.hard_iron_sigma.y(), r.hard_iron_sigma.z()};
  j["soft_iron_sigma"] = mat_rows_json(r.soft_iron_sigma);
  j["residual_rms"] = r.residual_rms;
  j["raw_residual_rms"] = r.raw_residual_rms;
  j["fit_error_percent"] = r.fit_error_percent;
  j["coverage"] = r.coverage;
  j["condition_number"] = r.condition_number;
  j["heading_error_deg"] = r.heading_error_deg;
  j["heading_error_residual_deg"] = r.heading_error_residual_deg;
  j["heading_error_parameters_deg"] = r.heading_error_parameters_deg;
  j["covariance_blocks"] = r.covariance_blocks;
  j["samples_used"] = r.samples_used;
  j["outliers"] = r.outliers;
  if (r.consistency) j["consistency"] = consistency_json(*r.consistency);
  if (r.deviation_before && r.deviation_after) {
    j["deviation"] = {{"reference", r.deviation_against_truth ? "attitude yaw minus declination"
                                                              : "calibrated heading (after: 1-sigma left by the "
                                                                "parameter uncertainty)"},
                      {"before", deviation_json(*r.deviation_before)},
                      {"after", deviation_json(*r.deviation_after)}};
  }
  nlohmann::json notes = nlohmann::json::array();
  switch (r.model) {
    case CalibrationModel::attitude_aided:
      notes.push_back("W is the full 3x3 matrix (rotation observable from the attitude reference)");
      break;
    case CalibrationModel::horizontal:
      notes.push_back(
          "level swing: the vertical hard iron is not observable and is kept 0 (the component of hard_iron along "
          "the mean down direction: hard_iron z for a board swung level)");
      notes.push_back(
          "W acts on the levelled horizontal plane only (2x2 symmetric soft iron; vertical row and column "
          "are those of I); good for headings near level");
      break;
    default:
      notes.push_back("W is symmetric positive definite: its rotation part is not observable from field magnitudes");
      if (!r.field_magnitude_given)
        notes.push_back("no reference field magnitude: W is normalised to det W = 1 and field_magnitude is fitted");
      break;
  }
  if (!r.horizontal_field_given)
    notes.push_back(
        "heading_error_deg assumes a horizontal field equal to field_magnitude (the magnetic equator); "
        "divide it by cos(dip)");
  j["notes"] = notes;
  return j;
}

}  // namespace maghead
