#pragma once
// Internal: plausibility hints over the samples of a run (`heading`; the coming `ahrs` feeds it the same way).
// Unit and frame mix-ups give results that look plausible but are wrong; these hints say what the data suggest,
// on stderr, one line each ("maghead: hint: ..."). They never change a result or the exit code.
//
// Detected (the thresholds are named and explained in hints.cpp):
// - field norms ~1000x the fixed norm reference (calibration's field_magnitude or --field-norm): nT against uT;
// - a mean dip of the other sign than the model's inclination at the site (gravity or a magnetometer axis
//   reversed);
// - gravity along +z of the z-down body (roll near 180 deg throughout): an accelerometer that reports gravity
//   instead of specific force (heading ~180 deg off), or a z-up board without --sensor-axes (the value to give is
//   suggested); with the site's inclination the two are told apart by the dip's sign.
#include <cmath>
#include <cstddef>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "maghead/axes.hpp"
#include "maghead/calibration.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/pipeline.hpp"
#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"

namespace maghead::cli {

/// What the hints compare the samples with.
struct HintContext {
  std::optional<double> reference_norm;  ///< a fixed reference field norm the norm flag uses, data units
  std::string reference_norm_source;     ///< how the user gave it ("the calibration's field_magnitude")
  std::optional<double> site_dip_rad;    ///< the geomagnetic model's inclination at the site
  bool accelerometer = true;             ///< roll and pitch from the accelerometer (else from columns)
  std::string sensor_axes = "x,y,z";     ///< the --sensor-axes in effect
};

/// Sums over the computed samples; add() is a few additions and comparisons (no trigonometry).
class PlausibilityEvidence {
 public:
  void add(double roll_rad, double field_norm, double dip_rad) noexcept {
    ++n_;
    n_upside_down_ += static_cast<std::size_t>(std::abs(roll_rad) > kRollUpsideDown_rad);
    if (field_norm > 0 && field_norm <= kMaxNorm) {
      ++n_norm_;
      sum_norm_ += field_norm;
    }
    if (dip_rad == dip_rad) {  // not NaN (no dip without a field)
      ++n_dip_;
      sum_dip_rad_ += dip_rad;
    }
  }
  void add(const SampleResult& r) noexcept { add(r.roll_rad, r.field_norm, r.dip_rad); }

  std::size_t samples() const noexcept { return n_; }
  /// The hint lines (without the "maghead: hint: " prefix), in a fixed order; empty when nothing looks wrong.
  std::vector<std::string> hints(const HintContext& c) const;

  /// |roll| beyond 90 deg: the body's z axis has an upward component, gravity lies along +z of the "z-down" body
  /// (a board upside down, roll near 180 deg when level, whatever its tilt below 90 deg).
  static constexpr double kRollUpsideDown_rad = kPi / 2;

 private:
  static constexpr double kMaxNorm = 1e300;  // finite norms only
  std::size_t n_ = 0, n_upside_down_ = 0, n_norm_ = 0, n_dip_ = 0;
  double sum_norm_ = 0, sum_dip_rad_ = 0;
};

/// The magnetometer's axes from the dip's steadiness (`heading` with the accelerometer): the field keeps its angle
/// to gravity in every orientation, so another mapping of the magnetometer's axes that keeps the calibrated dip four
/// times steadier than the given one is named (the calibration's consistency check, maghead/calibration.hpp, run
/// at the end over an even subsample of the run). add() keeps every stride-th sample, at most kMaxSamples: when
/// full, every other one is dropped and the stride doubles (no allocation after the first).
class DipEvidence {
 public:
  static constexpr std::size_t kMaxSamples = 8192;  // 12 heading sectors x ~700 samples: the spreads to 0.1 deg
  DipEvidence() {
    m_.reserve(kMaxSamples);
    f_.reserve(kMaxSamples);
  }
  /// A computed sample: the raw magnetometer reading (its own axes) and the specific force (sensor axes).
  void add(const Vec3& m_m, const Vec3& f_s) {
    if (seen_++ % stride_ != 0) return;
    if (m_.size() == kMaxSamples) {
      for (std::size_t i = 0; 2 * i < m_.size(); ++i) {
        m_[i] = m_[2 * i];
        f_[i] = f_[2 * i];
      }
      m_.resize((kMaxSamples + 1) / 2);
      f_.resize((kMaxSamples + 1) / 2);
      stride_ *= 2;
      if ((seen_ - 1) % stride_ != 0) return;
    }
    m_.push_back(m_m);
    f_.push_back(f_s);
  }
  std::size_t kept() const noexcept { return m_.size(); }
  /// The hint line when another mapping fits (`cal`: the run's calibration, in the magnetometer's axes; `given`:
  /// its --mag-axes), else nullopt.
  std::optional<std::string> hint(const MagCalibration& cal, const MagAxes& given) const;

 private:
  std::vector<Vec3> m_, f_;
  std::size_t stride_ = 1, seen_ = 0;
};

/// The hint's text for a mapping of the magnetometer's axes that steadies the dip (calibrate and heading): the dip's
/// spread with the given axes and with `s`, the mapping and its mirror, ending "give --mag-axes SPEC".
std::string dip_axes_text(double given_spread_deg, const MagAxesSuggestion& s);

/// The --sensor-axes value for the same sensor mounted upside down about its x axis (y and z reversed): "x,y,z"
/// gives "x,-y,-z", "y,x,-z" gives "y,-x,z". Tokens it does not understand are returned unchanged.
std::string flipped_about_x(const std::string& axes);

/// The calibration file records the magnetometer axes `calibrate` found the dip steadiest with (mag_axes_fit) and
/// the run's --mag-axes is neither that mapping nor its mirror image: the hint line (naming the file), else
/// nullopt.
std::optional<std::string> calibration_axes_hint(const std::string& path, const CalibrationFile& file,
                                                 const MagAxes& given);

/// Writes each hint as "maghead: hint: TEXT" on `err`.
void write_hints(std::ostream& err, const std::vector<std::string>& hints);

}  // namespace maghead::cli
