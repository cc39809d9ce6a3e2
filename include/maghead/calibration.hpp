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
///
/// Every fit reports the 1-sigma of its parameters (hard_iron_sigma, soft_iron_sigma): the M-estimator's sandwich
/// covariance with the scores summed over contiguous blocks in time (residuals correlated over a block, e.g. a
/// disturbance passed slowly, count once per block, not once per sample). A fit whose hard-iron sigma is a large
/// fraction of H, or that makes the dip and norm spread per heading sector worse (calibrate() with the down
/// direction of each sample), has status poor.
///
/// A level swing (a vehicle or boat turned about the vertical, Groves 6.1.1) determines only the horizontal hard
/// iron and the 2x2 horizontal soft iron: calibrate_horizontal() levels each sample with its down direction and
/// fits an ellipse in the levelled plane; the vertical hard iron is unobservable and kept 0.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "maghead/deviation.hpp"
#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"

namespace maghead {

/// Which parameters are estimated.
enum class CalibrationModel {
  sphere,          ///< b_m and a scalar gain (W = s I_3): linear least squares on |m|^2, then robust refinement
  diagonal,        ///< b_m and axis scales (W diagonal)
  ellipsoid,       ///< b_m and symmetric W (Li & Griffiths 2004 initial fit, robust Levenberg-Marquardt refinement)
  attitude_aided,  ///< b_m and the full W (9 elements) from m_m^b = b_m + W C_n^b m^n, linear least squares
  horizontal,      ///< level swing: horizontal b_m and 2x2 soft iron in the levelled plane (vertical b_m kept 0)
};
/// "sphere", "diagonal", "ellipsoid", "attitude-aided", "horizontal".
const char* calibration_model_name(CalibrationModel m) noexcept;
/// Inverse of calibration_model_name; nullopt for anything else.
std::optional<CalibrationModel> parse_calibration_model(std::string_view name) noexcept;

/// ok; poor: a calibration was computed but is not to be trusted (message says why); refused: none computed.
enum class CalibrationStatus { ok, poor, refused };
const char* calibration_status_name(CalibrationStatus s) noexcept;  ///< "ok", "poor", "refused"

/// Why a calibration was refused.
enum class RefusalReason {
  none,
  too_few_samples,       ///< fewer than kMinSamplesPerParameter per estimated parameter
  single_axis_rotation,  ///< the field directions lie in one plane: the sensor turned about one axis only
  low_coverage,          ///< the directions cover too little of the sphere for the model (kMinCoverage*)
  not_an_ellipsoid,      ///< the algebraic fit is not an ellipsoid (or the sphere radius^2 is not positive)
  ill_conditioned,       ///< the parameters are not determined by the data (condition number above the limit)
  not_level,             ///< horizontal model: the tilt varies too much for a level swing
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
/// Horizontal model: fraction of the 36 heading sectors of 10 deg that the corrected horizontal directions hit
/// (an ellipse is determined by an arc, a swing through half the circle at least).
inline constexpr double kMinCoverageHorizontal = 0.5;

/// A hard-iron 1-sigma (norm of the three axes' sigmas) above this fraction of H makes a fit poor: it turns the
/// heading by up to sigma / H = 0.05 rad = 2.9 deg (1 sigma), more than a magnetic compass is usually trusted for.
inline constexpr double kMaxHardIronSigmaFractionOfH = 0.05;

/// Level swing: the field directions lie in a plane (planar spread ratio below kMinPlanarSpreadRatio) whose normal
/// is within kMaxSwingAxisTilt_deg of the mean down direction, and the down direction of 95 % of the samples is
/// within kMaxLevelSwingTilt_deg of the mean: the default model is then horizontal.
inline constexpr double kMaxSwingAxisTilt_deg = 10.0;
inline constexpr double kMaxLevelSwingTilt_deg = 5.0;
/// The horizontal model refuses recordings whose 95th-percentile tilt from the mean exceeds this: the unobservable
/// vertical hard iron b_z turns the levelled horizontal field by b_z sin(tilt).
inline constexpr double kMaxHorizontalTilt_deg = 15.0;

/// Time blocks of the sandwich covariance: at most kMaxCovarianceBlocks, at least kMinBlockSamples samples each.
inline constexpr int kMaxCovarianceBlocks = 64;
inline constexpr std::size_t kMinBlockSamples = 8;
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

/// Dip and norm spread per heading sector before and after a calibration (consistency check). The spread of a
/// quantity is sqrt(mean over the sectors hit of the mean square of (value - median over all samples)): each sector
/// counts equally, whatever its sample count, so a swing with heading is not hidden by a well-sampled sector.
struct ConsistencyCheck {
  std::size_t samples = 0;                  ///< samples used (quasi-static: |f| near its median, finite down)
  int sectors = 0;                          ///< heading sectors (of kConsistencySectors) with samples
  double dip_spread_before_deg = 0.0;       ///< raw data
  double dip_spread_after_deg = 0.0;        ///< calibrated data
  double norm_spread_before_percent = 0.0;  ///< of the median norm
  double norm_spread_after_percent = 0.0;
  bool dip_worse = false;   ///< after > kWorseFactor before + kDipWorseMargin_deg
  bool norm_worse = false;  ///< after > kWorseFactor before + kNormWorseMargin_percent
  /// The magnetometer's axes against the accelerometer's: the field keeps its angle to gravity in every
  /// orientation, so with the right axes the calibrated dip is steady. When another rotation A among the axes'
  /// signed permutations (axis_rotations()), applied to the calibrated readings, spreads the dip less than
  /// kAxesFitRatio times the given axes' spread, and theirs is above kAxesFitMinSpread_deg: that A (v_acc = A v_mag
  /// in the magnetometer's frame as given), its dip spread and its mean dip (the mapping -A gives the opposite dip).
  std::optional<Mat3> axes_fit;
  double axes_fit_dip_spread_deg = 0.0;
  double axes_fit_mean_dip_deg = 0.0;
};
inline constexpr int kConsistencySectors = 12;
/// Worse means more than 10 % and a margin above the raw spread (the margins are about the spread that the
/// accelerometer's levelling noise and a good calibration's own residual leave: 0.5 deg of dip, 0.5 % of norm).
inline constexpr double kWorseFactor = 1.1;
inline constexpr double kDipWorseMargin_deg = 0.5;
inline constexpr double kNormWorseMargin_percent = 0.5;
/// Another mapping of the magnetometer's axes fits when it keeps the dip 4 times steadier than the given one, and
/// the given one spreads it over more than 5 deg (a calibrated sensor with its right axes: 1 to 4 deg on BROAD).
inline constexpr double kAxesFitRatio = 0.25;
inline constexpr double kAxesFitMinSpread_deg = 5.0;

struct CalibrationResult {
  CalibrationStatus status = CalibrationStatus::refused;
  RefusalReason reason = RefusalReason::none;
  std::string message;                              ///< one line: why refused (empty when ok)
  std::optional<CalibrationModel> suggested_model;  ///< when refused: the most complete simpler model that
                                                    ///< calibrates the same data without refusal, if any
  CalibrationModel model = CalibrationModel::ellipsoid;
  MagCalibration calibration;      ///< b_m (sensor axes, data unit) and W; valid when status == ok
  double field_magnitude = 0.0;    ///< F, data unit
  double residual_rms = 0.0;       ///< RMS of |W^-1(m - b)| - F (attitude-aided: per-axis RMS of
                                   ///< W^-1(m - b) - C_n^b m^n), data unit, outliers excluded
  double raw_residual_rms = 0.0;   ///< RMS of |m| - mean|m| of the raw data, data unit
  double fit_error_percent = 0.0;  ///< 100 residual_rms / F (NXP's "fit error")
  double coverage = 0.0;           ///< fraction of the 100 equal-area direction cells hit, [0, 1]
  double condition_number = 0.0;   ///< of the column-scaled Jacobian (design matrix) at the solution
  double heading_error_deg = 0.0;  ///< expected 1-sigma heading error: atan(residual_rms / H)
  double horizontal_field = 0.0;   ///< H used for heading_error_deg, data unit
  std::size_t samples_given = 0;   ///< samples passed in
  std::size_t samples_used = 0;    ///< samples_given - outliers
  std::size_t outliers = 0;        ///< samples whose residual exceeds kOutlierSigmas robust sigma

  // Parameter uncertainty (sandwich covariance over time blocks; see the file comment).
  Vec3 hard_iron_sigma = Vec3::Zero();        ///< 1-sigma of b_m per axis, data unit (horizontal: z is 0, unobservable)
  Mat3 soft_iron_sigma = Mat3::Zero();        ///< 1-sigma of each element of W (horizontal: third row/column 0)
  double heading_error_residual_deg = 0.0;    ///< atan(residual_rms / H)
  double heading_error_parameters_deg = 0.0;  ///< what the parameter 1-sigma does to heading at H (see docs)

  std::optional<ConsistencyCheck> consistency;  ///< set by calibrate() when down directions are given
  /// Horizontal model: the deviation curve of the raw data (before) and of the calibrated data (after). Against
  /// the attitude's yaw when attitudes and the field are given (deviation_against_truth), else before is raw minus
  /// calibrated heading and after is the 1-sigma of the coefficients that the parameter uncertainty leaves.
  std::optional<DeviationCurve> deviation_before, deviation_after;

  /// Which model was fitted and why (one line): chosen from the input (choose_model), or "given by the caller".
  std::string model_choice;

  // Small members last (no padding between the larger ones).
  int iterations = 0;                         ///< refinement iterations
  int covariance_blocks = 0;                  ///< time blocks of the covariance estimate
  bool rotation_observable = false;           ///< true only for attitude-aided (otherwise W is symmetric)
  bool field_magnitude_given = false;         ///< F was a reference (else fitted, with det W = 1)
  bool horizontal_field_given = false;        ///< false: H = F was assumed (a lower bound of the error)
  bool vertical_hard_iron_observable = true;  ///< false for the horizontal model (b_m z kept 0)
  bool deviation_against_truth = false;
};

/// Residuals beyond this many robust standard deviations (1.4826 MAD) count as outliers.
inline constexpr double kOutlierSigmas = 4.0;

/// Magnetometer-only calibration with options.model sphere, diagonal or ellipsoid (attitude_aided is refused
/// here: use calibrate_with_attitude). m_m_b: raw measurements, sensor axes (the result is in the same axes), one
/// unit.
CalibrationResult calibrate_magnetometer(std::span<const Vec3> m_m_b, const CalibrationOptions& options);

/// Attitude-aided calibration: m_m_b[i] measured at attitude C_b_n[i] (Groves C_n^b) in the field m_n (NED, same
/// unit). The spans must have the same size (else refused with too_few_samples for the shorter).
CalibrationResult calibrate_with_attitude(std::span<const Vec3> m_m_b, std::span<const Mat3> C_b_n, const Vec3& m_n,
                                          const CalibrationOptions& options);

/// Horizontal (level-swing) calibration: down_b[i] is the down direction of sample i in body axes (any length
/// > 0: -f_b from the accelerometer, or C_b_n e_3 from roll and pitch); m_n, when given, fixes H = |(N, E)| and
/// the heading truth of the deviation curve together with C_b_n (empty: no truth). Vertical b_m is kept 0.
CalibrationResult calibrate_horizontal(std::span<const Vec3> m_m_b, std::span<const Vec3> down_b,
                                       const CalibrationOptions& options, std::span<const Mat3> C_b_n = {},
                                       const std::optional<Vec3>& m_n = std::nullopt);

/// What a recording offers to the calibration. Spans are empty when absent; non-empty spans have the size of m_m_b.
struct CalibrationInput {
  std::span<const Vec3> m_m_b;
  std::span<const Mat3> C_b_n;   ///< attitudes (roll, pitch, yaw)
  std::span<const Vec3> down_b;  ///< down direction per sample (accelerometer -f_b, or from roll and pitch)
  std::optional<Vec3> m_n;       ///< nav-frame field (NED, data unit)
};

/// Level-swing test of a recording (see kMaxSwingAxisTilt_deg).
struct LevelSwingTest {
  bool level_swing = false;
  double planar_spread_ratio = 0.0;  ///< of the field directions
  double swing_axis_tilt_deg = 0.0;  ///< angle between the plane's normal and the mean down direction
  double tilt_p95_deg = 0.0;         ///< 95th percentile of the angle between down_b[i] and the mean
};
LevelSwingTest level_swing_test(std::span<const Vec3> m_m_b, std::span<const Vec3> down_b);

/// The default model for an input, and why: attitudes and m_n -> attitude-aided (unless the attitudes show a level
/// swing, which determines only the horizontal parameters); a level swing (down directions given) -> horizontal;
/// otherwise ellipsoid.
struct ModelChoice {
  CalibrationModel model = CalibrationModel::ellipsoid;
  std::string reason;
};
ModelChoice choose_calibration_model(const CalibrationInput& in);

/// Dip and norm spread per heading sector before and after applying `cal` (nullopt when fewer than 2 sectors or
/// 20 samples are usable). Samples whose down vector's norm is more than 5 % off the median are not used (the
/// accelerometer sees linear acceleration there).
std::optional<ConsistencyCheck> consistency_check(std::span<const Vec3> m_m_b, std::span<const Vec3> down_b,
                                                  const MagCalibration& cal);

/// The magnetometer axes a consistency check's axes_fit names, as a --mag-axes / mag_axes spec: axes_fit composed
/// with the mapping the calibration was made with (C_s_m' = C_s_m A: the fit is in the magnetometer's frame as
/// given), the variant whose mean dip is positive (north of the magnetic equator) in `spec`, its mirror image (for a
/// site south of it) in `mirror_spec`. nullopt when the check found no better mapping.
struct MagAxesSuggestion {
  std::string spec;
  std::string mirror_spec;
  double dip_deg = 0.0;         ///< mean calibrated dip with `spec` (>= 0)
  double dip_spread_deg = 0.0;  ///< with `spec` (the mirror's is the same)
};
std::optional<MagAxesSuggestion> suggested_mag_axes(const ConsistencyCheck& check, const Mat3& C_s_m);

/// The whole calibration of a recording: the model (options.model, or chosen from the input when choose_model),
/// the fit, and with down directions the consistency check; a fit that makes the spreads worse is poor.
CalibrationResult calibrate(const CalibrationInput& in, const CalibrationOptions& options, bool choose_model);

/// Fraction of the 100 equal-area cells of the unit sphere (10 bands of equal height in z times 10 sectors of
/// longitude) that the directions of the vectors hit. Zero vectors are ignored.
double direction_coverage(std::span<const Vec3> v);

/// A unit mix-up check of a recording against a reference field magnitude (the geomagnetic model's F in uT, or one
/// the caller gave): nullopt when the median norm of m is within kPlausibleUnitFactor of the reference either way
/// (a calibration changes norms by tens of percent at most), else the median, the ratio and what the ratio
/// suggests (empty when no common unit fits).
struct FieldUnitCheck {
  double median_norm = 0.0;
  double ratio = 0.0;      ///< median norm / reference
  std::string suggestion;  ///< e.g. "the data look like nT against a reference in uT: divide by 1000"
};
inline constexpr double kPlausibleUnitFactor = 3.0;
std::optional<FieldUnitCheck> check_field_unit(std::span<const Vec3> m, double reference_magnitude);

/// The result as JSON (the calibration file): calibration_result_json in maghead/calibration_json.hpp.

}  // namespace maghead
