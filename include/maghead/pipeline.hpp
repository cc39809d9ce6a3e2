#pragma once
/// @file pipeline.hpp
/// The per-sample heading pipeline, usable without the CLI:
///
///   raw m_s, f_s (sensor axes)
///     -> calibrate        m_c = W^-1 (m_s - b_m)                      (sensor_model.hpp, in sensor axes)
///     -> map axes         m_b = C_b_s m_c,  f_b = C_b_s f_s           (axes.hpp)
///     -> level            roll, pitch from f_b (Groves eq. 5.101), or given roll/pitch
///     -> tilt-compensate  magnetic heading psi_mb (eq. 6.6), horizontal field H, vertical field V, dip atan2(V, H)
///     -> declination      psi_nb = psi_mb + alpha_nE (eq. 6.7)
///     -> checks           flags (below)
///
/// W^-1 and C_b_s are folded into one matrix at construction; a sample costs a few multiplications, four square
/// roots, three divisions (two angles share one) and no library trigonometry (fast_trig in src/pipeline, accurate
/// to 1e-11 rad).
/// Nothing is allocated and nothing throws per sample; poor data is reported through the flags.
/// Recordings go faster through the span overloads of process(): they work in blocks of 64 samples, computing the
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
/// | `norm`   | | |m_b| - F_ref | > norm_rel * F_ref                                     | 0.06 (6 %)        |
/// | `dip`    | | dip - dip_ref | > dip_rad                                              | 4 deg             |
/// | `tilt`   | | |f_b| - g_ref | > tilt_rel * g_ref (accelerometer levelling only)      | 0.05 (5 %)        |
/// | `weak_h` | H < weak_h_rel * F_ref: the heading noise sigma_m / H is large           | 0.15              |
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
/// as it was at the start of the current run of 64 samples (counted from the first sample; it lags by at most
/// 64 tracking steps), which lets consecutive samples be computed in parallel. A disturbance present from the very
/// start of a log is taken as the reference: give field_norm / dip when that can happen.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>

#include "maghead/axes.hpp"
#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"

namespace maghead {

namespace detail {
/// Internal: the constants of the per-sample geometry, as row-major arrays for the vectorised loops.
struct PipelineKernel {
  double a[9];         ///< C_b_s W^-1
  double c[9];         ///< C_b_s (accelerometer)
  double b[3];         ///< hard iron b_m, sensor axes
  double declination;  ///< alpha_nE in (-pi, pi]
};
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

/// Thresholds of the checks (see the table above).
struct FlagThresholds {
  double norm_rel = 0.06;  ///< fraction of F_ref. 6 % is ~4 sigma of the field-norm scatter of a good sphere fit
                           ///< (BROAD: 0.8 uT on 44 uT = 1.8 %) plus margin for soft-iron residue.
  double dip_rad = 0.069813170079773182;  ///< 4 deg: the dip error that accompanies a ~2.5 uT anomaly on a 44 uT field.
  double tilt_rel = 0.05;    ///< fraction of g: 0.05 g of linear acceleration tilts the levelling by up to ~2.9 deg.
  double weak_h_rel = 0.15;  ///< fraction of F_ref: H < 0.15 F (dip > 81 deg) makes 1 % field noise ~4 deg of heading.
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
  MagCalibration calibration;    ///< hard and soft iron in SENSOR axes and data units (identity = uncalibrated)
  SensorAxes axes;               ///< sensor-to-body mapping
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
  void forget_previous() noexcept { has_previous_ = false; }

  /// Current references (after the samples processed so far; 0 before the first sample where estimated).
  double reference_field_norm() const noexcept { return field_ref_.value; }
  double reference_dip_rad() const noexcept { return dip_ref_.value; }
  /// 0 while no plausible accelerometer norm has been seen (see the file comment).
  double reference_gravity() const noexcept { return gravity_known_ ? gravity_ : 0.0; }
  const PipelineSettings& settings() const noexcept { return settings_; }

 private:
  /// A reference given or estimated from the data (see the file comment).
  struct Reference {
    double value = 0.0;  // the estimate (or the given value)
    double check = 0.0;  // the value the checks use (see refresh)
    bool fixed = false;
    std::size_t count = 0;
    static Reference given(double v) noexcept { return {v, v, true, 0}; }
    // Before the checks of a sample: the first sample starts the estimate; during the warm-up the checks use the
    // mean so far, afterwards the estimate as it was at the start of the current epoch of kCheckEpoch samples.
    // Samples that are not `usable` (non-finite, a zero field) neither start nor feed the estimate.
    void refresh(double x, bool usable, bool epoch_start, std::size_t warmup) noexcept;
    // After the checks: warm-up mean of the samples that are not held values, then a step of at most `step`
    // towards x for samples that passed.
    void update(double x, bool passed, bool held, bool usable, std::size_t warmup, double step) noexcept;
  };
  // The checks of a tracked reference use its value refreshed every kCheckEpoch samples: the decision to track
  // then does not wait for the previous sample's update, so consecutive samples do not form one long chain of
  // dependent operations. The check value lags the estimate by at most kCheckEpoch * tracking_rate.
  static constexpr std::size_t kCheckEpoch = 64;

  struct Block;
  // One block of at most kBlock samples: f_s == nullptr means roll/pitch given.
  void process_block(const Vec3* m_s, const Vec3* f_s, const double* roll_rad, const double* pitch_rad, std::size_t n,
                     SampleResult* out) noexcept;
  // The ordered stage: flags and running references of the samples of a block.
  void finish_block(const Block& b, const Vec3* m_s, bool accelerometer, std::size_t begin, std::size_t n,
                    SampleResult* out) noexcept;
  // One sample's checks and reference updates, in order (the single-sample calls and the warm-up).
  std::uint32_t check_sample(double norm, double dip, double horizontal, double f_norm, bool accelerometer,
                             const Vec3& m_s) noexcept;
  void init_gravity(double f_norm) noexcept;

  PipelineSettings settings_;
  detail::PipelineKernel kernel_{};
  double gravity_ = std::numeric_limits<double>::quiet_NaN();  // NaN until known: every tilt check fails
  bool gravity_known_ = false;
  Reference field_ref_, dip_ref_;
  Vec3 previous_m_s_ = Vec3::Zero();
  bool has_previous_ = false;
  std::size_t samples_ = 0;  // processed so far (epochs of the check references)
};

}  // namespace maghead
