// The gyro-unit and magnetometer-axes consistency check (maghead/sensor_check.hpp).
//
// Why the constants hold (R(t): the gyro integrated over the stretch; residuals as mean squares per sample):
// - Right unit, accelerometer: the residual of f(t) = R(t)^T g is the spread of the linear acceleration, the same
//   in either hypothesis when the rotation is small, so both residuals are alike (no vote) unless the body tilts.
//   The gyro bias (MEMS: up to 0.01 rad/s) turns gravity by 0.01 rad over 1 s: (9.8 * 0.01)^2 / 12, nil.
// - Right unit, magnetometer: noise (BROAD 0.8 uT of 44 uT: 3e-4 of |m|^2), soft iron (a few % of |m|), field
//   gradients; a constant offset is fitted. The wrong unit leaves the rotation of the field in the residual:
//   57 times too much (deg/s read as rad/s: even the bias at rest turns the vectors by ~30 deg per second) or
//   57 times too little (rad/s read as deg/s: the body's whole rotation left). A floor of 5 % of |m| (3 deg of
//   rotation) and 0.32 m/s^2 (2 deg of tilt) for the larger residual, and the smaller one below a quarter of it.
// - A stretch votes only when its vectors do not disagree; rotation about the vertical moves only the field, and
//   the field is not moved by rotation about itself: with neither moved, nothing is said.
// - Stretches whose mean |f| is off g by more than 15 % (free fall, hard acceleration) give no accelerometer vote.
// - Held magnetometer values (a slower magnetometer repeated in the stream) enter once.
#include "maghead/sensor_check.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>

#include "maghead/axes.hpp"
#include "maghead/conventions.hpp"

namespace maghead {

namespace {

// The hypotheses are axis_rotations() (axes.hpp), the identity first. A and -A fit alike (m0 and b change sign with
// them), so the reflections, -A of a rotation A, are not separate hypotheses: the dip's sign tells them apart.
static_assert(SensorCheck::kAxesHypotheses == std::tuple_size_v<std::remove_cvref_t<decltype(axis_rotations())>>);

// The rotation of the rotation vector v (rad) as a quaternion.
Quat exp_quat(const Vec3& v) noexcept {
  const double a = v.norm();
  if (a < 1e-9) return Quat(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  const double s = std::sin(0.5 * a) / a;
  return Quat(std::cos(0.5 * a), s * v.x(), s * v.y(), s * v.z());
}

}  // namespace

void SensorCheck::Fit::add(const Mat3& R, const Vec3& v) noexcept {
  sum_R += R;
  sum_Rv += R * v;
  sum_v += v;
  sum_vv += v.squaredNorm();
  ++n;
}

// min over v0 [, b] of sum |v - R^T v0 - b|^2 / n. Without the offset: v0 = mean(R v) (R orthogonal). With it,
// the normal equations [[n I, S_R], [S_R^T, n I]] (v0, b) = (S_Rv, S_v); a rank-deficient system (no rotation:
// v0 and b not separable) is solved in the least-norm sense, the residual is the same.
double SensorCheck::Fit::residual(bool offset, Vec3* v0) const noexcept {
  if (n == 0) return 0.0;
  const double k = double(n);
  if (!offset) return std::max(0.0, sum_vv / k - (sum_Rv / k).squaredNorm());
  Eigen::Matrix<double, 6, 6> N;
  N << k * Mat3::Identity(), sum_R, sum_R.transpose(), k * Mat3::Identity();
  Eigen::Matrix<double, 6, 1> rhs;
  rhs << sum_Rv, sum_v;
  const Eigen::Matrix<double, 6, 1> x = N.completeOrthogonalDecomposition().solve(rhs);
  if (v0) *v0 = x.head<3>();
  return std::max(0.0, (sum_vv - x.dot(rhs)) / k);
}

SensorCheck::SensorCheck(bool declared_deg_s, double gravity_m_s2)
    : scale_{1.0, declared_deg_s ? 1.0 / kRadPerDeg : kRadPerDeg}, g_(gravity_m_s2) {}

SensorCheck::Verdict SensorCheck::add(const Vec3& w, const Vec3& f, const Vec3* m, double dt) noexcept {
  if (!pending()) return verdict_;
  if (!(dt > 0.0 && std::isfinite(dt))) dt = 0.0;  // the first sample (or a time fault): no rotation
  const bool new_m = m != nullptr && !(has_m_prev_ && *m == m_prev_);
  for (int h = 0; h < 2; ++h) {
    if (dt > 0.0 && n_ > 0) {
      q_[h] = q_[h] * exp_quat(scale_[h] * dt * w);
      q_[h].normalize();
    }
    const Mat3 R = q_[h].toRotationMatrix();
    acc_[h].add(R, f);
    if (new_m) mag_[h].add(R, *m);
    if (new_m && h == 0)
      for (int k = 0; k < 3; ++k) axes_T_[std::size_t(k)] += (*m)(k)*R;
  }
  if (m) {
    m_prev_ = *m;
    has_m_prev_ = true;
  }
  norm_sum_ += f.norm();
  ++n_;
  stretch_s_ += dt;
  time_s_ += dt;
  if (stretch_s_ >= kStretch_s) end_stretch();
  if (pending() && (time_s_ >= kWindow_s || ++samples_ >= kWindowSamples)) {
    if (verdict_ == Verdict::pending) verdict_ = Verdict::undecided;
    decide_axes(true);
  }
  return verdict_;
}

int SensorCheck::vote(const Fit (&fit)[2], bool offset, double floor) const noexcept {
  const double r[2] = {fit[0].residual(offset), fit[1].residual(offset)};
  for (int h = 0; h < 2; ++h)
    if (r[1 - h] > floor && r[h] < kRatio * r[1 - h]) return h;
  return -1;
}

void SensorCheck::end_stretch() noexcept {
  if (axes_verdict_ == AxesVerdict::pending) end_stretch_axes();
  if (verdict_ == Verdict::pending) vote_unit();
  for (int h = 0; h < 2; ++h) {
    q_[h] = Quat::Identity();
    acc_[h] = Fit{};
    mag_[h] = Fit{};
  }
  norm_sum_ = stretch_s_ = 0.0;
  n_ = 0;
  if (votes_[1] >= kVotes && votes_[1] >= 4 * votes_[0]) verdict_ = Verdict::wrong_unit;
  if (votes_[0] >= kVotes && votes_[0] >= 4 * votes_[1]) verdict_ = Verdict::consistent;
}

// The unit's vote of the stretch (sensor_check.hpp).
void SensorCheck::vote_unit() noexcept {
  const double n = double(n_);
  const int va = std::abs(norm_sum_ / n - g_) < kNearG * g_ ? vote(acc_, false, kAccFloor) : -1;
  int vm = -1;
  if (mag_[0].n >= kMinMag) {
    const double mean_m2 = mag_[0].sum_vv / double(mag_[0].n);
    vm = vote(mag_, true, kMagFloor * mean_m2);
  }
  const int v = va < 0 ? vm : (vm < 0 || vm == va ? va : -1);
  if (v >= 0) {
    ++votes_[v];
    if (v == 1) {
      votes_acc_ += va == 1;
      votes_mag_ += vm == 1;
    }
  }
}

// The magnetometer's axes over one stretch (the declared unit's rotation): each hypothesis's residual from the
// stretch's sums. The given axes win the stretch below kRatio of every other hypothesis, lose it when another is
// below kRatio of theirs; 4:1 over kVotes decides, as for the unit. A losing stretch adds each other hypothesis's
// residual to its sum and records the dip it gives: the field at the stretch's start (m0 of its fit) against the
// down direction there (the mean of R f, gravity in the start frame, when near 1 g).
void SensorCheck::end_stretch_axes() noexcept {
  const Fit& given = mag_[0];
  const std::array<Mat3, 3> T = axes_T_;
  for (Mat3& t : axes_T_) t.setZero();
  if (verdict_ == Verdict::wrong_unit) {  // the rotation is not the gyro's: nothing to test with
    axes_verdict_ = AxesVerdict::undecided;
    return;
  }
  if (4 * votes_[1] > votes_[0] || given.n < kMinMag) return;  // the unit not clearly as declared (yet)
  std::array<double, kAxesHypotheses> r{};
  std::array<Vec3, kAxesHypotheses> m0;
  for (std::size_t h = 0; h < std::size_t(kAxesHypotheses); ++h) {
    const Mat3& A = axis_rotations()[h];
    Fit f = given;
    f.sum_v = A * given.sum_v;
    f.sum_Rv = Vec3::Zero();
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        if (A(j, k) != 0.0) f.sum_Rv += A(j, k) * T[std::size_t(k)].col(j);
    r[h] = f.residual(true, &m0[h]);
  }
  std::size_t best = 1;  // the best of the other hypotheses
  for (std::size_t h = 2; h < r.size(); ++h)
    if (r[h] < r[best]) best = h;
  double others_min = r[best];
  if (!(std::max(r[0], others_min) > kAxesFloor * given.sum_vv / double(given.n))) return;  // the field hardly turned
  if (r[0] < kRatio * others_min) {
    ++axes_votes_;
  } else if (others_min < kRatio * r[0]) {
    // Against the given axes. Every other hypothesis's residual is summed over such stretches: a turn about one
    // axis leaves several alike, and the answer is the one that fits all of them, the smallest sum.
    ++axes_against_;
    for (std::size_t h = 1; h < r.size(); ++h) axes_sum_[h] += r[h];
    const double n = double(n_);
    const Vec3 down = -acc_[0].sum_Rv / n;
    if (std::abs(norm_sum_ / n - g_) < kNearG * g_ && down.norm() > 0.0) {
      ++axes_dips_;
      for (std::size_t h = 1; h < r.size(); ++h)
        if (m0[h].norm() > 0.0)
          axes_dip_sum_[h] += std::asin(std::clamp(m0[h].dot(down) / (m0[h].norm() * down.norm()), -1.0, 1.0));
    }
  } else {
    return;
  }
  decide_axes(false);
}

// Consistent: 4:1 for the given axes. Wrong: 4:1 against them, once one hypothesis fits those stretches better than
// any other by kRatio over their sum, or at the end of the check (the input's or the window's) whichever fits best.
void SensorCheck::decide_axes(bool final) noexcept {
  if (axes_verdict_ != AxesVerdict::pending) return;
  if (axes_votes_ >= kVotes && axes_votes_ >= 4 * axes_against_) axes_verdict_ = AxesVerdict::consistent;
  if (axes_against_ >= kVotes && axes_against_ >= 4 * axes_votes_ &&
      (final || axes_sum_[axes_top()] < kRatio * axes_sum_[axes_runner_up()]))
    axes_verdict_ = AxesVerdict::wrong_axes;
  if (final && axes_verdict_ == AxesVerdict::pending) axes_verdict_ = AxesVerdict::undecided;
}

SensorCheck::AxesVerdict SensorCheck::finish() noexcept {
  decide_axes(true);
  if (verdict_ == Verdict::pending) verdict_ = Verdict::undecided;
  return axes_verdict_;
}

std::size_t SensorCheck::axes_top() const noexcept {
  std::size_t top = 1;
  for (std::size_t h = 2; h < axes_sum_.size(); ++h)
    if (axes_sum_[h] < axes_sum_[top]) top = h;
  return top;
}

std::size_t SensorCheck::axes_runner_up() const noexcept {
  const std::size_t top = axes_top();
  std::size_t runner = top == 1 ? 2 : 1;
  for (std::size_t h = 1; h < axes_sum_.size(); ++h)
    if (h != top && axes_sum_[h] < axes_sum_[runner]) runner = h;
  return runner;
}

std::string SensorCheck::explain_axes(const Mat3& C_s_m_given, OptionStyle style) const {
  const std::size_t top = axes_top();
  Mat3 C = axis_rotations()[top] * C_s_m_given;
  double dip = axes_dips_ > 0 ? axes_dip_sum_[top] / double(axes_dips_) : 0.0;
  double sign = 1.0;
  if (dip < 0.0) {  // the mirrored mapping gives the field's dip the sign north of the magnetic equator
    sign = -1.0;
    C = -C;
    dip = -dip;
  }
  const std::string spec = axis_mapping_spec(C), mirrored = axis_mapping_spec(-C);
  const std::string dip_text =
      axes_dips_ > 0 ? fmt::format(
                           "; with it the field dips {:.1f} deg below the horizontal, as north of the magnetic "
                           "equator (south of it: {}, the same axes mirrored)",
                           rad_to_deg(dip), option_text(style, "mag_axes", mirrored))
                     : fmt::format("; should the heading then read 180 deg off: {}, the same axes mirrored",
                                   option_text(style, "mag_axes", mirrored));
  const std::size_t runner = axes_runner_up();
  const double ratio = axes_sum_[runner] / std::max(axes_sum_[top], std::numeric_limits<double>::min());
  std::string tie;
  if (!(ratio * kRatio > 1.0))  // decided at the end of the check: name the runner-up
    tie = fmt::format(
        "; the motion leaves {} close ({:.2g} times the residual of {}): turning about another axis tells them apart",
        axis_mapping_spec(sign * axis_rotations()[runner] * C_s_m_given), ratio, spec);
  return fmt::format(
      "the magnetometer does not turn with the gyro: in {} of {} one-second stretches that tell, the way the field "
      "turned in sensor axes is not explained with the magnetometer's axes taken as {}; over them the axes taken as "
      "{} (sensor x, y, z = those magnetometer axes) fit best: is the magnetometer a chip with axes of its own? use "
      "{}{}{}",
      axes_against_, axes_against_ + axes_votes_, axis_mapping_spec(C_s_m_given), spec,
      option_text(style, "mag_axes", spec), dip_text, tie);
}

std::string SensorCheck::explain(OptionStyle style) const {
  const bool declared_deg = scale_[1] > 1.0;
  const char* declared = declared_deg ? "deg/s" : "rad/s";
  const char* other = declared_deg ? "rad/s" : "deg/s";
  return fmt::format(
      "the gyro does not fit the accelerometer and magnetometer in {0}: in {2} of {3} one-second stretches that "
      "tell, the way gravity (accelerometer: {4} stretches) or the magnetic field (magnetometer: {5}) turned in "
      "sensor axes is explained by the gyro read as {1} (a factor {6:.4g}), not as {0}: is the gyro in {1}? use "
      "{7}",
      declared, other, votes_[1], votes_[0] + votes_[1], votes_acc_, votes_mag_, scale_[1],
      option_text(style, "gyro_unit", other));
}

std::optional<SensorCheckFinding> SensorCheck::check(const AhrsSample& s, const Mat3& C_s_m, OptionStyle style) {
  if (!pending()) return std::nullopt;
  const Vec3 m_s = C_s_m * s.mag_s;
  if (add(s.gyr_s, s.acc_s, s.has_mag ? &m_s : nullptr, s.dt_s) == Verdict::wrong_unit)
    return SensorCheckFinding{SensorCheckFinding::Setting::gyro_unit, explain(style)};
  if (axes_verdict_ == AxesVerdict::wrong_axes)
    return SensorCheckFinding{SensorCheckFinding::Setting::mag_axes, explain_axes(C_s_m, style)};
  return std::nullopt;
}

std::optional<SensorCheckFinding> SensorCheck::check_end(const Mat3& C_s_m, OptionStyle style) {
  if (!pending() || finish() != AxesVerdict::wrong_axes) return std::nullopt;
  return SensorCheckFinding{SensorCheckFinding::Setting::mag_axes, explain_axes(C_s_m, style)};
}

}  // namespace maghead
