#include "level.hpp"

#include <algorithm>
#include <cmath>

namespace maghead::calib {

namespace {
Vec3 mean_direction(std::span<const Vec3> down_b) {
  Vec3 s = Vec3::Zero();
  for (const Vec3& d : down_b) {
    const double n = d.norm();
    if (n > 0.0 && std::isfinite(n)) s += d / n;
  }
  const double n = s.norm();
  return n > 0.0 ? Vec3(s / n) : Vec3::UnitZ();
}
// |x . down| above which the body x axis counts as nearly vertical (75 deg from the horizontal).
constexpr double kNearlyVertical = 0.97;
}  // namespace

Mat3 mean_level_frame(std::span<const Vec3> down_b) {
  const Vec3 e3 = mean_direction(down_b);
  Vec3 ref = Vec3::UnitX();
  if (std::abs(ref.dot(e3)) > kNearlyVertical) ref = Vec3::UnitY();
  const Vec3 e1 = (ref - ref.dot(e3) * e3).normalized();
  const Vec3 e2 = e3.cross(e1);
  Mat3 T;
  T.row(0) = e1.transpose();
  T.row(1) = e2.transpose();
  T.row(2) = e3.transpose();
  return T;
}

Mat3 level_rotation(const Mat3& T, const Vec3& down_b) {
  const double n = down_b.norm();
  if (!(n > 0.0) || !std::isfinite(n)) return T;
  const Vec3 a = T * (down_b / n);
  const Vec3 v = a.cross(Vec3::UnitZ());
  const double c = a.z();
  if (!(c > -0.999999)) return T;  // upside down against the mean: leave unlevelled
  Mat3 K;
  K << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  const Mat3 R = Mat3::Identity() + K + K * K / (1.0 + c);
  return R * T;
}

double levelled_heading(const Vec3& l) noexcept { return std::atan2(-l.y(), l.x()); }

std::vector<double> tilt_from_mean(std::span<const Vec3> down_b) {
  const Vec3 d0 = mean_direction(down_b);
  std::vector<double> t;
  t.reserve(down_b.size());
  for (const Vec3& d : down_b) {
    const double n = d.norm();
    if (!(n > 0.0) || !std::isfinite(n)) continue;
    t.push_back(std::atan2(d.cross(d0).norm(), d.dot(d0)));
  }
  return t;
}

double quantile(std::vector<double>& v, double p) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::lround(std::clamp(p, 0.0, 1.0) * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace maghead::calib
