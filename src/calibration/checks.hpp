#pragma once
// Internal: the checks and quality figures shared by the magnetometer-only and the attitude-aided calibration.
#include <Eigen/Dense>
#include <span>
#include <string>

#include "maghead/calibration.hpp"

namespace maghead::calib {

/// Estimated parameters of a model.
int parameter_count(CalibrationModel m) noexcept;
/// Minimum coverage required by a model (kMinCoverage*).
double min_coverage(CalibrationModel m) noexcept;

/// sqrt(smallest / largest eigenvalue) of the covariance of the vectors: 0 when they lie in one plane.
double planar_spread_ratio(std::span<const Vec3> v);
/// RMS of |v| - mean |v|.
double magnitude_spread_rms(std::span<const Vec3> v);

/// Marks r refused and returns it.
CalibrationResult& refuse(CalibrationResult& r, RefusalReason reason, std::string message);
/// The most complete magnetometer-only model simpler than `refused` that calibrates m_m_b without refusal (each
/// is tried, with the other options of o), or nullopt. Defined in calibration.cpp.
std::optional<CalibrationModel> simpler_supported_model(std::span<const Vec3> m_m_b, const CalibrationOptions& o,
                                                        CalibrationModel refused);

/// The sample-count and one-axis checks common to every model; `directions` are the vectors whose spread shows
/// the rotation (measurements, or the reference field in body axes). Returns false (r refused) when one fails.
bool check_samples(CalibrationResult& r, std::span<const Vec3> directions);
/// The coverage check of r.model with r.coverage set. Returns false (r refused) when it fails.
bool check_coverage(CalibrationResult& r);
/// The condition number check. Returns false (r refused) when it fails.
bool check_condition(CalibrationResult& r);

/// fit_error_percent and heading_error_deg from residual_rms, the parameter sigmas, field_magnitude and the
/// horizontal field H (F when H is not known).
void fill_derived_figures(CalibrationResult& r, std::optional<double> horizontal_field);

/// Sets r ok, or poor when the parameter covariance is missing or the hard-iron sigma is more than
/// kMaxHardIronSigmaFractionOfH of H (fill_derived_figures first).
void set_status_from_uncertainty(CalibrationResult& r, bool covariance_ok);

/// Marks r poor (keeping an earlier reason) with the reason appended.
void mark_poor(CalibrationResult& r, const std::string& reason);

/// hard_iron_sigma and soft_iron_sigma from the covariance C of (b, s) where W = S(s)^-1, dS/ds_k = dS[k];
/// normalised: W / cbrt(det W) is reported. Returns false when C is empty.
bool fill_sigmas(CalibrationResult& r, const Eigen::MatrixXd& C, const Mat3& W_unnormalised, std::span<const Mat3> dS,
                 bool normalised);

}  // namespace maghead::calib
