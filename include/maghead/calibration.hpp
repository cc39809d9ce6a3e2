#pragma once
/// @file calibration.hpp
/// Estimation of hard iron b_m and soft iron W = I_3 + M_m from a recording, with quality figures and a refusal
/// diagnostic. Model, Groves eq. (6.9):
///
///     m_m^b = b_m + W C_n^b m^n + w_m,        correction:  m^b = W^-1 (m_m^b - b_m)
///
/// (Fusion/Magneto convention m_c = S (m - h): S = W^-1, h = b_m.)
///
/// Magnetometer only (the sensor is turned through many attitudes in a homogeneous field), the corrected field has
/// a constant magnitude F: |W^-1 (m_m^b - b_m)| = F. Any rotation R gives the same magnitudes for W R, so the
/// rotation part of W is unobservable: W is returned symmetric positive definite. The scale of W is fixed by a
/// reference magnitude F (options.field_magnitude); without one, W is normalised to det W = 1 and the fitted F is
/// reported. With an attitude reference (C_n^b per sample) and the nav-frame field m^n, all nine elements of W are
/// observable and are estimated by linear least squares.
///
/// Units: the field values in any one consistent unit (uT, nT, counts); every field-valued output is in that unit.
/// Poor data never throws: the result carries status, reason and a suggestion of a simpler model.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"

namespace maghead {

/// Which parameters are estimated.
enum class CalibrationModel {
  sphere,          ///< b_m and a scalar gain (W = s I_3): linear least squares on |m|^2, then robust refinement
  diagonal,        ///< b_m and axis scales (W diagonal)
  ellipsoid,       ///< b_m and symmetric W (Li & Griffiths 2004 initial fit, robust Levenberg-Marquardt refinement)
  attitude_aided,  ///< b_m and the full W (9 elements) from m_m^b = b_m + W C_n^b m^n, linear least squares
};
/// "sphere", "diagonal", "ellipsoid", "attitude-aided".
const char* calibration_model_name(CalibrationModel m) noexcept;
/// Inverse of calibration_model_name; nullopt for anything else.
std::optional<CalibrationModel> parse_calibration_model(std::string_view name) noexcept;

enum class CalibrationStatus { ok, refused };
const char* calibration_status_name(CalibrationStatus s) noexcept;  ///< "ok", "refused"

/// Why a calibration was refused.
enum class RefusalReason {
  none,
  too_few_samples,       ///< fewer than kMinSamplesPerParameter per estimated parameter
  single_axis_rotation,  ///< the field directions lie in one plane: the sensor turned about one axis only
  low_coverage,          ///< the directions cover too little of the sphere for the model (kMinCoverage*)
  not_an_ellipsoid,      ///< the algebraic fit is not an ellipsoid (or the sphere radius^2 is not positive)
  ill_conditioned,       ///< the parameters are not determined by the data (condition number above the limit)
};
/// "too few samples", "rotation about one axis only", ...
const char* refusal_reason_name(RefusalReason r) noexcept;

/// Loss applied to the residuals in the iterative refinement (iteratively reweighted least squares).
enum class RobustLoss {
  squared,  ///< plain least squares
  huber,    ///< Huber, threshold 1.345 sigma
  cauchy,   ///< Cauchy (Lorentzian), scale 2.385 sigma: gross outliers get weight ~0
};

/// Samples per estimated parameter below which a calibration is refused.
inline constexpr std::size_t kMinSamplesPerParameter = 3;
/// Spread across the best plane over spread in it (sqrt of the smallest over the largest eigenvalue of the
/// covariance of the field directions) below which the rotation counts as about one axis only.
inline constexpr double kMinPlanarSpreadRatio = 0.1;
/// Minimum coverage (fraction of the 100 equal-area cells hit) for each model.
inline constexpr double kMinCoverageSphere = 0.10;
inline constexpr double kMinCoverageDiagonal = 0.15;
inline constexpr double kMinCoverageEllipsoid = 0.20;
inline constexpr double kMinCoverageAttitudeAided = 0.05;
/// Condition number (of the column-scaled Jacobian at the solution) above which a fit is refused. Simulated
/// ellipsoid fits (3000 samples, 0.2 uT noise, partial rotations) give hard-iron errors of 0.02 uT at condition
/// 13, 0.24 uT at 31, 0.8 uT at 66, 1.6 uT at 81 and tens of uT beyond 100.
inline constexpr double kMaxConditionNumber = 50.0;

struct CalibrationOptions {
  CalibrationModel model = CalibrationModel::ellipsoid;
  /// Reference magnitude F of the field, data unit. Without it W is normalised to det W = 1 (ignored by the
  /// attitude-aided model, whose scale is |m^n|).
  std::optional<double> field_magnitude;
  /// Horizontal component H of the field, data unit, for the expected heading error; without it H = F is used
  /// (the error at the magnetic equator, a lower bound: divide by cos(dip)).
  std::optional<double> horizontal_field;
  RobustLoss loss = RobustLoss::cauchy;
  int max_iterations = 50;
  /// Attitude-aided: refine the linear least squares by reweighting (the same robust loss) when true.
  bool refine = true;
};

struct CalibrationResult {
  CalibrationStatus status = CalibrationStatus::refused;
  RefusalReason reason = RefusalReason::none;
  std::string message;                              ///< one line: why refused (empty when ok)
  std::optional<CalibrationModel> suggested_model;  ///< when refused: the most complete simpler model that
                                                    ///< calibrates the same data without refusal, if any
  CalibrationModel model = CalibrationModel::ellipsoid;
  MagCalibration calibration;           ///< b_m (data unit) and W; valid when status == ok
  bool rotation_observable = false;     ///< true only for attitude-aided (otherwise W is symmetric)
  bool field_magnitude_given = false;   ///< F was a reference (else fitted, with det W = 1)
  double field_magnitude = 0.0;         ///< F, data unit
  double residual_rms = 0.0;            ///< RMS of |W^-1(m - b)| - F (attitude-aided: per-axis RMS of
                                        ///< W^-1(m - b) - C_n^b m^n), data unit, outliers excluded
  double raw_residual_rms = 0.0;        ///< RMS of |m| - mean|m| of the raw data, data unit
  double fit_error_percent = 0.0;       ///< 100 residual_rms / F (NXP's "fit error")
  double coverage = 0.0;                ///< fraction of the 100 equal-area direction cells hit, [0, 1]
  double condition_number = 0.0;        ///< of the column-scaled Jacobian (design matrix) at the solution
  double heading_error_deg = 0.0;       ///< expected 1-sigma heading error: atan(residual_rms / H)
  double horizontal_field = 0.0;        ///< H used for heading_error_deg, data unit
  bool horizontal_field_given = false;  ///< false: H = F was assumed (a lower bound of the error)
  std::size_t samples_given = 0;        ///< samples passed in
  std::size_t samples_used = 0;         ///< samples_given - outliers
  std::size_t outliers = 0;             ///< samples whose residual exceeds kOutlierSigmas robust sigma
  int iterations = 0;                   ///< refinement iterations
};

/// Residuals beyond this many robust standard deviations (1.4826 MAD) count as outliers.
inline constexpr double kOutlierSigmas = 4.0;

/// Magnetometer-only calibration with options.model sphere, diagonal or ellipsoid (attitude_aided is refused
/// here: use calibrate_with_attitude). m_m_b: raw measurements, body axes, one unit.
CalibrationResult calibrate_magnetometer(std::span<const Vec3> m_m_b, const CalibrationOptions& options);

/// Attitude-aided calibration: m_m_b[i] measured at attitude C_b_n[i] (Groves C_n^b) in the field m_n (NED, same
/// unit). The spans must have the same size (else refused with too_few_samples for the shorter).
CalibrationResult calibrate_with_attitude(std::span<const Vec3> m_m_b, std::span<const Mat3> C_b_n, const Vec3& m_n,
                                          const CalibrationOptions& options);

/// Fraction of the 100 equal-area cells of the unit sphere (10 bands of equal height in z times 10 sectors of
/// longitude) that the directions of the vectors hit. Zero vectors are ignored.
double direction_coverage(std::span<const Vec3> v);

/// The result as JSON (the calibration file): calibration_result_json in maghead/calibration_json.hpp.

}  // namespace maghead
