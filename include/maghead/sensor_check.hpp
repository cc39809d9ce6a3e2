#pragma once
/// @file sensor_check.hpp
/// Are the gyro's unit and the magnetometer's axes what the user declared? (`maghead ahrs` and Python's
/// maghead.ahrs run it over a recording's first two minutes before the filter; their --no-sensor-checks /
/// sensor_checks=False skip it.)
//
// The gyro's unit (rad/s or deg/s): a physical consistency check that
// works for slow motion too, where the rate itself is plausible in either unit. Over a one-second stretch, the
// integrated gyro R(t) (body now to body at the stretch's start) must explain how the vectors fixed in the world
// move in sensor axes:
//  - accelerometer: f(t) = R(t)^T g + a(t): gravity fixed in the start frame, plus linear acceleration;
//  - magnetometer:  m(t) = R(t)^T m0 + b: the field fixed in the start frame, plus a body-fixed offset b (an
//    uncalibrated hard iron or an attached magnet does not matter: it is fitted too).
// For each vector the least-squares residual of that model is computed for both hypotheses, the declared unit and
// the other (a factor 180/pi apart). With the right unit the residual is linear acceleration (accelerometer) or
// noise, soft iron and field gradients (magnetometer); with the wrong one (57 times too much or too little
// rotation) the vector's own motion is left in it. A stretch votes for a hypothesis when its residual is below a
// quarter of the other's for one vector and the other vector does not vote against it; a clear majority of
// stretches decides. Rest, rotation that moves neither vector and mixed evidence stay undecided (nothing said).
// Frame-free: all three sensors in sensor axes.
//
// The same stretches answer a second question: are the magnetometer's axes those of the gyro (after --mag-axes)?
// A magnetometer on its own chip (the AK8963 of the MPU-9250, the AK09916 of the ICM-20948) reports in axes of its
// own. For the field model above, every rotation A among the signed permutations of the magnetometer's axes (24) is
// a hypothesis: A m(t) = R(t)^T m0 + b. (A reflection is -A of one of them and fits exactly as well, m0 and b taking
// the other sign: only the dip's sign tells the two apart, and the message says which dip the suggestion gives.)
// With the right axes the residual is what it is for the unit; with wrong ones the field turns the wrong way
// against the gyro and the residual is its motion. A stretch votes for the given axes when their residual is below a
// quarter of every other hypothesis's, against them when another's is below a quarter of theirs; a clear majority
// decides, as for the unit. Against: the suggestion is the hypothesis whose residuals, summed over the stretches
// against, are below a quarter of any other's (a turn about one axis leaves those that differ by a turn about it
// alike; other turns part them). Only with the gyro's unit as declared (no 1 in 4 votes against it).
#include <array>
#include <cstddef>
#include <optional>
#include <string>

#include "maghead/ahrs.hpp"
#include "maghead/option_style.hpp"
#include "maghead/orientation_error.hpp"
#include "maghead/types.hpp"

namespace maghead {

/// A verdict against the input: which setting is wrong, and the explanation that names its fix.
struct SensorCheckFinding {
  enum class Setting { gyro_unit, mag_axes } setting;
  std::string message;
};

class SensorCheck {
 public:
  enum class Verdict { pending, consistent, undecided, wrong_unit };
  /// declared_deg_s: the gyro was declared in deg/s (else rad/s); gravity_m_s2: the accelerometer's 1 g.
  explicit SensorCheck(bool declared_deg_s, double gravity_m_s2 = 9.80665);

  /// One good sample: gyro converted with the declared unit (rad/s), specific force (m/s^2), dt since the
  /// previous sample (s; <= 0 or non-finite for the first). Returns the verdict after it (pending until decided).
  /// mag: the magnetometer triple (any unit, in sensor axes: after --mag-axes), null when the row has none. The
  /// check goes on while either question is pending.
  Verdict add(const Vec3& gyr_rad_s, const Vec3& acc_m_s2, const Vec3* mag, double dt_s) noexcept;
  Verdict verdict() const noexcept { return verdict_; }
  /// The magnetometer's axes: pending, consistent, undecided, or wrong_axes (a hypothesis other than the given axes
  /// won); undecided when the unit is wrong.
  enum class AxesVerdict { pending, consistent, undecided, wrong_axes };
  AxesVerdict axes_verdict() const noexcept { return axes_verdict_; }
  /// Either question still open.
  bool pending() const noexcept { return verdict_ == Verdict::pending || axes_verdict_ == AxesVerdict::pending; }
  /// The input ended: the verdicts as far as the samples tell (a wrong_axes verdict as at the window's end).
  AxesVerdict finish() noexcept;
  /// No magnetometer in the input: the axes question is undecided from the start.
  void without_magnetometer() noexcept { axes_verdict_ = AxesVerdict::undecided; }
  /// For a wrong_axes verdict: the evidence and the --mag-axes that fixes it (the hypothesis that fits, applied to
  /// the sensor-axes readings, composed with C_s_m_given, the --mag-axes in effect).
  std::string explain_axes(const Mat3& C_s_m_given, OptionStyle style = OptionStyle::cli) const;
  /// The stretches that voted each way so far.
  std::size_t votes_declared() const noexcept { return votes_[0]; }
  std::size_t votes_other() const noexcept { return votes_[1]; }
  /// For a wrong_unit verdict: the evidence and the option that fixes it.
  std::string explain(OptionStyle style = OptionStyle::cli) const;

  /// The front ends' use: one AHRS input sample (gyro rad/s, specific force m/s^2, the magnetometer in its own
  /// axes, which C_s_m maps into the sensor's as --mag-axes does; dt_s <= 0 for the first) through add() while
  /// pending(), and the finding when a verdict goes against the input.
  std::optional<SensorCheckFinding> check(const AhrsSample& s, const Mat3& C_s_m, OptionStyle style);
  /// The input ended: finish(), and the finding when the given axes are wrong as far as the samples tell.
  std::optional<SensorCheckFinding> check_end(const Mat3& C_s_m, OptionStyle style);

  // Decision constants (derivations in sensor_check.cpp).
  static constexpr double kStretch_s = 1.0;             // one stretch: the gyro integrated from its start
  static constexpr double kNearG = 0.15;                // mean |f| within 15 % of g (not a vehicle accelerating)
  static constexpr double kAccFloor = 0.1;              // the larger accelerometer residual > (0.32 m/s^2)^2
  static constexpr double kMagFloor = 0.05 * 0.05;      // the larger magnetometer residual > (5 % of |m|)^2
  static constexpr double kRatio = 0.25;                // a vote: one mean-square residual below this of the other
  static constexpr std::size_t kMinMag = 8;             // magnetometer samples for its vote in a stretch
  static constexpr std::size_t kVotes = 6;              // votes for a verdict, with a 4:1 majority
  static constexpr double kWindow_s = 120.0;            // the check looks at the first two minutes ...
  static constexpr std::size_t kWindowSamples = 65536;  // ... or this many samples, whichever ends first
  static constexpr double kAxesFloor = 0.025 * 0.025;   // the axes: the larger residual > (2.5 % of |m|)^2
  static constexpr int kAxesHypotheses = 24;            // rotations among the axes' signed permutations, [0] = given

 private:
  // Least-squares sums of v(t) = R(t)^T v0 [+ b] for one vector and one hypothesis.
  struct Fit {
    Mat3 sum_R = Mat3::Zero();
    Vec3 sum_Rv = Vec3::Zero(), sum_v = Vec3::Zero();
    double sum_vv = 0.0;
    std::size_t n = 0;
    void add(const Mat3& R, const Vec3& v) noexcept;
    double residual(bool offset, Vec3* v0 = nullptr) const noexcept;  // mean square; v0: the fitted v0
  };
  void end_stretch() noexcept;
  void vote_unit() noexcept;
  void end_stretch_axes() noexcept;
  void decide_axes(bool final) noexcept;
  int vote(const Fit (&fit)[2], bool offset, double floor) const noexcept;  // -1: none, else the hypothesis

  double scale_[2];  // rad/s per declared rad/s: [0] the declared unit (1), [1] the other unit
  double g_;
  Verdict verdict_ = Verdict::pending;
  double time_s_ = 0.0;
  std::size_t samples_ = 0;
  // The current stretch: rotation since its start per hypothesis, the fits.
  Quat q_[2] = {Quat::Identity(), Quat::Identity()};
  Fit acc_[2], mag_[2];
  double norm_sum_ = 0.0, stretch_s_ = 0.0;
  std::size_t n_ = 0;
  Vec3 m_prev_ = Vec3::Zero();
  bool has_m_prev_ = false;
  std::size_t votes_[2] = {0, 0};
  std::size_t votes_acc_ = 0, votes_mag_ = 0;  // which sensor cast the votes for the other unit
  // The magnetometer axes: over the stretch, T[k] = sum R(t) m_k(t) (the declared unit's R), from which every
  // hypothesis's sum R A m = sum_jk A_jk T[k] e_j follows; the other sums are the declared unit's fit, mag_[0].
  std::array<Mat3, 3> axes_T_ = {Mat3::Zero(), Mat3::Zero(), Mat3::Zero()};
  AxesVerdict axes_verdict_ = AxesVerdict::pending;
  std::size_t axes_votes_ = 0, axes_against_ = 0;       // stretches that the given axes won / lost
  std::array<double, kAxesHypotheses> axes_sum_{};      // each hypothesis's residuals summed over the lost ones
  std::array<double, kAxesHypotheses> axes_dip_sum_{};  // and the dips it gave there, rad (where near 1 g)
  std::size_t axes_dips_ = 0;
  std::size_t axes_top() const noexcept;        // the other hypothesis with the smallest sum
  std::size_t axes_runner_up() const noexcept;  // the one with the next smallest
};

}  // namespace maghead
