// The gyro-unit consistency check (gyro_unit_check.hpp).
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
#include "gyro_unit_check.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>

#include "maghead/conventions.hpp"

namespace maghead::cli {

namespace {

// The rotation of the rotation vector v (rad) as a quaternion.
Quat exp_quat(const Vec3& v) noexcept {
  const double a = v.norm();
  if (a < 1e-9) return Quat(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  const double s = std::sin(0.5 * a) / a;
  return Quat(std::cos(0.5 * a), s * v.x(), s * v.y(), s * v.z());
}

}  // namespace

void GyroUnitCheck::Fit::add(const Mat3& R, const Vec3& v) noexcept {
  sum_R += R;
  sum_Rv += R * v;
  sum_v += v;
  sum_vv += v.squaredNorm();
  ++n;
}

// min over v0 [, b] of sum |v - R^T v0 - b|^2 / n. Without the offset: v0 = mean(R v) (R orthogonal). With it,
// the normal equations [[n I, S_R], [S_R^T, n I]] (v0, b) = (S_Rv, S_v); a rank-deficient system (no rotation:
// v0 and b not separable) is solved in the least-norm sense, the residual is the same.
double GyroUnitCheck::Fit::residual(bool offset) const noexcept {
  if (n == 0) return 0.0;
  const double k = double(n);
  if (!offset) return std::max(0.0, sum_vv / k - (sum_Rv / k).squaredNorm());
  Eigen::Matrix<double, 6, 6> N;
  N << k * Mat3::Identity(), sum_R, sum_R.transpose(), k * Mat3::Identity();
  Eigen::Matrix<double, 6, 1> rhs;
  rhs << sum_Rv, sum_v;
  const Eigen::Matrix<double, 6, 1> x = N.completeOrthogonalDecomposition().solve(rhs);
  return std::max(0.0, (sum_vv - x.dot(rhs)) / k);
}

GyroUnitCheck::GyroUnitCheck(bool declared_deg_s, double gravity_m_s2)
    : scale_{1.0, declared_deg_s ? 1.0 / kRadPerDeg : kRadPerDeg}, g_(gravity_m_s2) {}

GyroUnitCheck::Verdict GyroUnitCheck::add(const Vec3& w, const Vec3& f, const Vec3* m, double dt) noexcept {
  if (verdict_ != Verdict::pending) return verdict_;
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
  if (verdict_ == Verdict::pending && (time_s_ >= kWindow_s || ++samples_ >= kWindowSamples))
    verdict_ = Verdict::undecided;
  return verdict_;
}

int GyroUnitCheck::vote(const Fit (&fit)[2], bool offset, double floor) const noexcept {
  const double r[2] = {fit[0].residual(offset), fit[1].residual(offset)};
  for (int h = 0; h < 2; ++h)
    if (r[1 - h] > floor && r[h] < kRatio * r[1 - h]) return h;
  return -1;
}

void GyroUnitCheck::end_stretch() noexcept {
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

std::string GyroUnitCheck::explain() const {
  const bool declared_deg = scale_[1] > 1.0;
  const char* declared = declared_deg ? "deg/s" : "rad/s";
  const char* other = declared_deg ? "rad/s" : "deg/s";
  return fmt::format(
      "the gyro does not fit the accelerometer and magnetometer in {0}: in {2} of {3} one-second stretches that "
      "tell, the way gravity (accelerometer: {4} stretches) or the magnetic field (magnetometer: {5}) turned in "
      "sensor axes is explained by the gyro read as {1} (a factor {6:.4g}), not as {0}: is the gyro in {1}? use "
      "--gyro-unit {1}",
      declared, other, votes_[1], votes_[0] + votes_[1], votes_acc_, votes_mag_, scale_[1]);
}

}  // namespace maghead::cli
