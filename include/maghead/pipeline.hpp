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
/// W^-1 and C_b_s are folded into one matrix at construction; a sample costs a few multiplications, three square
/// roots, one division per angle and no library trigonometry (fast_trig in src/pipeline, accurate to 1e-11 rad).
/// Nothing is allocated and nothing throws per sample; poor data is reported through the flags.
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
/// References: F_ref is ReferenceSettings::field_norm when given, else a running estimate; dip_ref is the value given
/// with set_reference_dip_rad() (the geomagnetic model's inclination) or ReferenceSettings::dip_rad, else a running
/// estimate; g_ref is ReferenceSettings::gravity, else 9.80665 when the first accelerometer norm exceeds 3, else 1
/// (data in g). A running estimate is the mean of the first `warmup_samples` samples, then follows the data by at
/// most `tracking_rate` per sample (relative for F, radians for dip), and only with samples that pass its check, so
/// that a disturbance does not drag the reference with it. A disturbance present from the very start of a log is
/// taken as the reference: give field_norm / dip when that can happen.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "maghead/axes.hpp"
#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"

namespace maghead {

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
  double magnetic_heading_rad = 0.0;  ///< psi_mb in [0, 2 pi)
  double true_heading_rad = 0.0;      ///< psi_nb in [0, 2 pi)
  double declination_rad = 0.0;       ///< the alpha_nE used
  double horizontal_field = 0.0;      ///< H in the levelled frame
  double field_norm = 0.0;            ///< |m_b|
  double dip_rad = 0.0;               ///< atan2(V, H), positive down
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

  /// Declination for the following samples (radians, positive east; wrapped to (-pi, pi]).
  void set_declination_rad(double declination_rad) noexcept;
  /// Reference dip for the following samples (radians), e.g. the model's inclination; replaces the running estimate.
  void set_reference_dip_rad(double dip_rad) noexcept;
  /// Forgets the previous sample (for `stale`), e.g. after an unreadable row.
  void forget_previous() noexcept { has_previous_ = false; }

  /// Current references (after the samples processed so far; 0 before the first sample where estimated).
  double reference_field_norm() const noexcept { return field_ref_.value; }
  double reference_dip_rad() const noexcept { return dip_ref_.value; }
  double reference_gravity() const noexcept { return gravity_; }
  const PipelineSettings& settings() const noexcept { return settings_; }

 private:
  /// A reference given or estimated from the data (see the file comment).
  struct Reference {
    double value = 0.0;
    bool fixed = false;
    std::size_t count = 0;
    void update(double x, bool passed, std::size_t warmup, double step) noexcept;
  };

  struct Tilt {
    double sin_roll, cos_roll, sin_pitch, cos_pitch;
  };
  SampleResult finish(const Vec3& m_s, const Tilt& t) noexcept;

  PipelineSettings settings_;
  Mat3 A_;          // C_b_s W^-1
  Mat3 C_b_s_;      // axis mapping for the accelerometer
  Vec3 hard_iron_;  // b_m (sensor axes)
  double declination_rad_;
  double gravity_ = 0.0;
  bool gravity_known_ = false;
  Reference field_ref_, dip_ref_;
  Vec3 previous_m_s_ = Vec3::Zero();
  bool has_previous_ = false;
};

}  // namespace maghead
