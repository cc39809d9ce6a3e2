#pragma once
/// @file plausibility.hpp
/// Plausibility over a run's samples: unit and frame mix-ups give results that look plausible but are wrong; the
/// hints say what the samples suggest and name the fix (`maghead heading` and `maghead ahrs` print them as
/// "maghead: hint: ..." lines, Python's heading() and ahrs() warn with them). They never change a result.
///
/// Detected (the thresholds are named and explained in plausibility.cpp):
/// - field norms ~1000x the fixed norm reference (calibration's field_magnitude or a given field norm): nT
///   against uT;
/// - a mean dip of the other sign than the model's inclination at the site (gravity or a magnetometer axis
///   reversed);
/// - gravity along +z of the z-down body (roll near 180 deg throughout): an accelerometer that reports gravity
///   instead of specific force (heading ~180 deg off), or a z-up board without the sensor axes (the value to give
///   is suggested); with the site's inclination the two are told apart by the dip's sign.
#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "maghead/conventions.hpp"
#include "maghead/option_style.hpp"
#include "maghead/types.hpp"

namespace maghead {

/// What the hints compare the samples with, and how the front end names things.
struct PlausibilityContext {
  std::optional<double> reference_norm;  ///< a fixed reference field norm the norm check uses, data units
  std::string reference_norm_source;     ///< how the user gave it ("the calibration's field_magnitude")
  std::optional<double> site_dip_rad;    ///< the geomagnetic model's inclination at the site
  bool accelerometer = true;             ///< roll and pitch from the accelerometer (else given)
  bool ahrs = false;                     ///< the AHRS's run (its norm check rejects the magnetometer; heading's
                                         ///< flags the rows norm): what a reference in the wrong unit does
  std::string sensor_axes = "x,y,z";     ///< the sensor axes in effect
  OptionStyle style = OptionStyle::cli;  ///< how the fix is spelled
};

/// One hint: what it is about, and its text (without a prefix).
struct PlausibilityHint {
  enum class Kind { field_unit, frame } kind;  ///< the magnetometer's unit; the attitude's frame or a sign
  std::string text;
};

/// Sums over the computed samples: add() is a few additions and comparisons (no trigonometry); add_estimate() adds a
/// rotation and an atan2 on every kFieldStride-th magnetometer sample.
class PlausibilityEvidence {
 public:
  /// One sample: its roll, the calibrated field's norm (data unit; <= 0 or NaN: not known for this sample) and dip
  /// (rad, positive down; NaN: not known).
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

  /// One sample of an attitude estimator (`ahrs`): its roll; with has_mag, from every kFieldStride-th magnetometer
  /// sample, the norm of the calibrated field m_b() (body axes, data unit; called only then) and its dip against
  /// the estimated q_n_b (a mean over an even eighth is the mean to well within what the hints look for: a factor
  /// 1000, a dip's sign).
  template <class BodyField>
  void add_estimate(double roll_rad, const Eigen::Quaterniond& q_n_b, bool has_mag, BodyField&& m_b) {
    double norm = 0.0, dip = std::numeric_limits<double>::quiet_NaN();
    if (has_mag && field_samples_++ % kFieldStride == 0) {
      const Vec3 m_n = q_n_b * m_b();
      norm = m_n.norm();
      if (norm > 0.0) dip = std::atan2(m_n.z(), std::hypot(m_n.x(), m_n.y()));
    }
    add(roll_rad, norm, dip);
  }
  static constexpr std::size_t kFieldStride = 8;

  std::size_t samples() const noexcept { return n_; }
  /// The hints in a fixed order (the unit first); empty when nothing looks wrong.
  std::vector<PlausibilityHint> hints(const PlausibilityContext& c) const;

  /// |roll| beyond 90 deg: the body's z axis has an upward component, gravity lies along +z of the "z-down" body
  /// (a board upside down, roll near 180 deg when level, whatever its tilt below 90 deg).
  static constexpr double kRollUpsideDown_rad = kPi / 2;

 private:
  static constexpr double kMaxNorm = 1e300;  // finite norms only
  std::size_t n_ = 0, n_upside_down_ = 0, n_norm_ = 0, n_dip_ = 0, field_samples_ = 0;
  double sum_norm_ = 0, sum_dip_rad_ = 0;
};

/// The sensor-axes value for the same sensor mounted upside down about its x axis (y and z reversed): "x,y,z"
/// gives "x,-y,-z", "y,x,-z" gives "y,-x,z". Tokens it does not understand are returned unchanged.
std::string flipped_about_x(const std::string& axes);

}  // namespace maghead
