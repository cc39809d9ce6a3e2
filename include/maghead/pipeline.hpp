#pragma once
/// @file pipeline.hpp
/// The per-sample heading pipeline, usable without the CLI:
///
///   raw m_s, f_s (sensor axes; the magnetometer in its own axes when mag_axes says they differ)
///     -> calibrate        m_c = W^-1 (m_s - b_m)                      (sensor_model.hpp, in the magnetometer's axes)
///     -> map axes         m_b = C_b_s C_s_m m_c,  f_b = C_b_s f_s     (axes.hpp)
///     -> level            roll, pitch from f_b (Groves eq. 5.101), or given roll/pitch
///     -> tilt-compensate  magnetic heading psi_mb (eq. 6.6), horizontal field H, vertical field V, dip atan2(V, H)
///     -> declination      psi_nb = psi_mb + alpha_nE (eq. 6.7)
///     -> checks           flags (below)
///
/// W^-1, C_s_m and C_b_s are folded into one matrix at construction; a sample costs a few multiplications, four square
/// roots, three divisions (two angles share one) and no library trigonometry (fast_trig in src/pipeline, accurate
/// to 1e-11 rad).
/// Nothing is allocated and nothing throws per sample; poor data is reported through the flags.
/// Recordings go faster through the span overloads of process(): they work in blocks of samples, computing the
/// stateless geometry of a whole block in one loop that the compiler vectorises, then the flags and the running
/// references in sample order. A span call gives the results and flags of the same samples passed one at a time,
/// in any chunking (to 1e-13 rad: on AVX-512 CPUs the vectorised loop fuses multiply-adds).
/// Any finite input magnitude is handled: samples whose norms fall outside [1e-140, 1e140] (where squares lose
/// range) are recomputed one at a time with scaled vectors, so 1e-300 or 1e300 give the same angles as 1; only a
/// field_norm beyond the largest double (components near 1e308 after calibration) is infinite, which callers can
/// test. A zero horizontal field has no heading: magnetic_heading_rad and true_heading_rad are NaN (and `weak_h`
/// is raised); a zero field has no dip either (dip_rad NaN, `dip` raised). A zero specific force levels (roll =
/// pitch = 0, `tilt` raised). Infinities or NaN in the input give NaN results (no trap).
///
/// Flags (bits of SampleResult::flags; names as written in the CLI's `flags` column, joined by '|'):
/// | flag     | raised when                                                              | default threshold |
/// |----------|--------------------------------------------------------------------------|-------------------|
/// | `norm`   | | |m_b| - F_ref | > norm_tol * F_ref                                     | 0.06 (6 %)        |
/// | `dip`    | | dip - dip_ref | > dip_tol_rad                                          | 4 deg             |
/// | `tilt`   | | |f_b| - g_ref | > tilt_tol * g_ref (accelerometer levelling only)      | 0.05 (5 %)        |
/// | `weak_h` | H < weak_h * F_ref: the heading noise sigma_m / H is large               | 0.15              |
/// | `stale`  | the raw magnetometer triple equals the previous sample's (a held value)  | exact equality    |
/// | `bad_row`| set by callers that could not read a row (the CLI); never by the pipeline|                   |
/// References: F_ref is ReferenceSettings::field_norm or the value given with set_reference_field_norm() (the CLI
/// passes the calibration's field_magnitude, scaled by the model's F), else a running estimate; dip_ref is the value
/// given with set_reference_dip_rad() (the geomagnetic model's inclination) or ReferenceSettings::dip_rad, else a
/// running estimate; g_ref is ReferenceSettings::gravity, else the unit of the first accelerometer norm within 0.5 to
/// 1.5 g of either unit: 1 (data in g) for a norm in [0.5, 1.5], 9.80665 (m/s^2) for one in [4.9, 14.7]. Until
/// such a norm arrives (zeros while a sensor boots) g_ref is unknown and every sample is flagged `tilt`.
/// A running estimate is the mean of the first `warmup_samples` usable samples (finite; for F, a non-zero field:
/// zero or non-finite samples are flagged and ignored, and a reference with no usable sample yet fails every
/// check), then follows the data by
/// at most `tracking_rate` per sample (relative for F, radians for dip), and only with samples that pass its check, so
/// that a disturbance does not drag the reference with it. After the warm-up the checks compare with the estimate
/// as it was a few samples earlier (refreshed at fixed sample counts from the first sample, so that consecutive
/// samples can be computed in parallel: the check value lags the estimate by a bounded number of tracking steps,
/// far below any threshold for the default tracking_rate). A disturbance present from the very start of a log is
/// taken as the reference: give field_norm / dip when that can happen.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "maghead/axes.hpp"
#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"

namespace maghead {

namespace detail {
struct PipelineState;  // internal (src/pipeline/state.hpp)
}  // namespace detail

/// Bits of SampleResult::flags.
enum SampleFlag : std::uint32_t {
  kFlagNorm = 1u << 0,
  kFlagDip = 1u << 1,
  kFlagTilt = 1u << 2,
  kFlagWeakH = 1u << 3,
  kFlagStale = 1u << 4,
  kFlagBadRow = 1u << 5,
};
inline constexpr int kFlagCount = 6;
/// Name of flag bit `index` (0 = norm ... 5 = bad_row); "" outside [0, kFlagCount).
const char* flag_name(int index) noexcept;
/// Writes the names of the set flags joined by '|' into `out` (at least kMaxFlagsText chars); returns the length.
std::size_t format_flags(std::uint32_t flags, char* out) noexcept;
inline constexpr std::size_t kMaxFlagsText = 40;

/// Thresholds of the checks (see the table above). Named as the CLI options and the JSON summary (`--norm-tol`,
/// `norm_tol`; docs/cli.md, "Names"); up to 0.1.0 the members were norm_rel, dip_rad, tilt_rel and weak_h_rel.
struct FlagThresholds {
  double norm_tol = 0.06;  ///< fraction of F_ref. 6 % is ~4 sigma of the field-norm scatter of a good sphere fit
                           ///< (BROAD: 0.8 uT on 44 uT = 1.8 %) plus margin for soft-iron residue.
  double dip_tol_rad =
      0.069813170079773182;  ///< 4 deg: the dip error that accompanies a ~2.5 uT anomaly on a 44 uT field.
  double tilt_tol = 0.05;    ///< fraction of g: 0.05 g of linear acceleration tilts the levelling by up to ~2.9 deg.
  double weak_h = 0.15;      ///< fraction of F_ref: H < 0.15 F (dip > 81 deg) makes 1 % field noise ~4 deg of heading.
};

/// Where the check references come from (see the file comment).
struct ReferenceSettings {
  std::optional<double> field_norm;  ///< F_ref, unit of the magnetometer data after calibration; > 0
  std::optional<double> dip_rad;     ///< dip_ref, radians, positive down, in [-pi/2, pi/2]
  std::optional<double> gravity;     ///< g_ref, unit of the accelerometer data; > 0
  std::size_t warmup_samples = 200;  ///< samples averaged to start a running estimate; >= 1
  double tracking_rate = 1e-6;       ///< largest change of a running estimate per sample (relative for F, rad for
                                     ///< dip); 1e-6 lets it drift 1 % in 10^4 samples; >= 0
};

/// Everything the pipeline needs.
struct PipelineSettings {
  MagCalibration calibration;    ///< hard and soft iron in the magnetometer's axes and data units (identity = none)
  SensorAxes axes;               ///< sensor-to-body mapping
  MagAxes mag_axes;              ///< magnetometer-to-sensor mapping (identity: the accelerometer's axes)
  double declination_rad = 0.0;  ///< alpha_nE, positive east (any finite angle; used wrapped to (-pi, pi]);
                                 ///< change it per sample with set_declination_rad()
  FlagThresholds thresholds;
  ReferenceSettings reference;
};

/// One sample's results (angles in radians; fields in the unit of the magnetometer data).
struct SampleResult {
  double roll_rad = 0.0;              ///< (-pi, pi]
  double pitch_rad = 0.0;             ///< [-pi/2, pi/2]
  double magnetic_heading_rad = 0.0;  ///< psi_mb in [0, 2 pi); NaN when the horizontal field is zero
  double true_heading_rad = 0.0;      ///< psi_nb in [0, 2 pi); NaN when the horizontal field is zero
  double declination_rad = 0.0;       ///< the alpha_nE used
  double horizontal_field = 0.0;      ///< H in the levelled frame
  double field_norm = 0.0;            ///< |m_b|
  double dip_rad = 0.0;               ///< atan2(V, H), positive down; NaN when the field is zero
  std::uint32_t flags = 0;            ///< SampleFlag bits
};

/// The stateful per-sample pipeline (state: previous raw magnetometer triple, running references).
class HeadingPipeline {
 public:
  /// Validates the settings (finite, positive thresholds, invertible W); throws InputError naming the setting.
  explicit HeadingPipeline(const PipelineSettings& settings);

  /// A sample with attitude from the accelerometer: m_s raw magnetometer, f_s specific force, both sensor axes.
  SampleResult process(const Vec3& m_s, const Vec3& f_s) noexcept;
  /// A sample with roll and pitch given (radians, body FRD relative to NED); no tilt check.
  SampleResult process_with_attitude(const Vec3& m_s, double roll_rad, double pitch_rad) noexcept;

  /// Samples in order, the fast way for recordings (see the file comment): out[i] for m_s[i], f_s[i].
  /// Processes min(sizes) samples and returns that count.
  std::size_t process(std::span<const Vec3> m_s, std::span<const Vec3> f_s, std::span<SampleResult> out) noexcept;
  /// Samples in order with roll and pitch given (radians): out[i] for m_s[i], roll_rad[i], pitch_rad[i].
  /// Processes min(sizes) samples and returns that count.
  std::size_t process_with_attitude(std::span<const Vec3> m_s, std::span<const double> roll_rad,
                                    std::span<const double> pitch_rad, std::span<SampleResult> out) noexcept;

  /// Declination for the following samples (radians, positive east; wrapped to (-pi, pi]).
  void set_declination_rad(double declination_rad) noexcept;
  /// Reference dip for the following samples (radians), e.g. the model's inclination; replaces the running estimate.
  void set_reference_dip_rad(double dip_rad) noexcept;
  /// Reference field norm for the following samples (data unit, > 0), e.g. the model's F scaled to the calibration;
  /// replaces the running estimate.
  void set_reference_field_norm(double field_norm) noexcept;
  /// Forgets the previous sample (for `stale`), e.g. after an unreadable row.
  void forget_previous() noexcept;

  /// Current references (after the samples processed so far; 0 before the first sample where estimated).
  double reference_field_norm() const noexcept;
  double reference_dip_rad() const noexcept;
  /// 0 while no plausible accelerometer norm has been seen (see the file comment).
  double reference_gravity() const noexcept;
  const PipelineSettings& settings() const noexcept { return settings_; }

  /// Copies carry the whole state (the next sample of a copy gives what it gives in the original). A moved-from
  /// pipeline may only be assigned to or destroyed.
  HeadingPipeline(const HeadingPipeline& other);
  HeadingPipeline& operator=(const HeadingPipeline& other);
  HeadingPipeline(HeadingPipeline&& other) noexcept;
  HeadingPipeline& operator=(HeadingPipeline&& other) noexcept;
  ~HeadingPipeline();

 private:
  PipelineSettings settings_;
  std::unique_ptr<detail::PipelineState> state_;  // kernel, running references, previous sample
};

}  // namespace maghead
