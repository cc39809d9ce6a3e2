// Level-swing test, the default model of an input, the consistency check (dip and norm spread per heading sector
// before and after a calibration) and calibrate(), which ties them together.
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <vector>

#include "checks.hpp"
#include "level.hpp"
#include "maghead/axes.hpp"
#include "maghead/calibration.hpp"
#include "maghead/conventions.hpp"
#include "robust.hpp"
#include "scatter.hpp"

namespace maghead {

namespace {

// Samples whose down vector's norm is more than this fraction off the median are not used by the consistency
// check (the accelerometer sees linear acceleration: its direction is not down).
constexpr double kQuasiStaticTol = 0.05;
// The consistency check needs this many usable samples, and at least 3 in a sector for it to count.
constexpr std::size_t kMinConsistencySamples = 20;
constexpr std::size_t kMinSectorSamples = 3;

// Spread of x about its median over all samples, each heading sector weighted equally (ConsistencyCheck).
double sector_spread(std::span<const double> x, std::span<const int> sector, int& sectors_hit) {
  std::vector<double> tmp(x.begin(), x.end());
  const double ref = calib::median_of(tmp);
  std::array<double, kConsistencySectors> sum2{};
  std::array<std::size_t, kConsistencySectors> cnt{};
  for (std::size_t i = 0; i < x.size(); ++i) {
    const auto k = static_cast<std::size_t>(sector[i]);
    sum2[k] += (x[i] - ref) * (x[i] - ref);
    ++cnt[k];
  }
  double total = 0.0;
  sectors_hit = 0;
  for (std::size_t k = 0; k < kConsistencySectors; ++k) {
    if (cnt[k] < kMinSectorSamples) continue;
    total += sum2[k] / static_cast<double>(cnt[k]);
    ++sectors_hit;
  }
  return sectors_hit > 0 ? std::sqrt(total / sectors_hit) : 0.0;
}

// Planar spread ratio of the levelled measurements (the tilt's own contribution to the spread across the plane
// removed) and the angle between the plane's normal and the vertical, deg.
void levelled_planarity(std::span<const Vec3> m, std::span<const Vec3> down, double& ratio, double& axis_tilt_deg) {
  const Mat3 T = calib::mean_level_frame(down);
  std::vector<Vec3> l(m.size());
  Vec3 mean = Vec3::Zero();
  for (std::size_t i = 0; i < m.size(); ++i) mean += (l[i] = calib::level_rotation(T, down[i]) * m[i]);
  mean /= static_cast<double>(m.size());
  Mat3 C = Mat3::Zero();
  for (const Vec3& x : l) calib::add_outer_lower(C, Vec3(x - mean));
  C = C.selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
  const Vec3& ev = es.eigenvalues();
  ratio = ev(2) > 0.0 ? std::sqrt(std::max(ev(0), 0.0) / ev(2)) : 0.0;
  const Vec3 normal = es.eigenvectors().col(0);  // levelled frame: vertical is (0, 0, 1)
  axis_tilt_deg = rad_to_deg(std::acos(std::min(std::abs(normal.z()), 1.0)));
}

}  // namespace

LevelSwingTest level_swing_test(std::span<const Vec3> m_m_b, std::span<const Vec3> down_b) {
  LevelSwingTest t;
  if (down_b.size() != m_m_b.size() || m_m_b.size() < 2) return t;
  levelled_planarity(m_m_b, down_b, t.planar_spread_ratio, t.swing_axis_tilt_deg);
  std::vector<double> tilt = calib::tilt_from_mean(down_b);
  t.tilt_p95_deg = rad_to_deg(calib::quantile(tilt, 0.95));
  t.level_swing = t.planar_spread_ratio < kMinPlanarSpreadRatio && t.swing_axis_tilt_deg <= kMaxSwingAxisTilt_deg &&
                  t.tilt_p95_deg <= kMaxLevelSwingTilt_deg;
  return t;
}

ModelChoice choose_calibration_model(const CalibrationInput& in) {
  ModelChoice c;
  const bool attitudes = !in.C_b_n.empty() && in.C_b_n.size() == in.m_m_b.size();
  std::vector<Vec3> down_from_attitude;
  std::span<const Vec3> down = in.down_b;
  if (down.size() != in.m_m_b.size() && attitudes) {
    down_from_attitude.reserve(in.C_b_n.size());
    for (const Mat3& C : in.C_b_n) down_from_attitude.push_back(C.col(2));  // C_b_n (0, 0, 1): down in body axes
    down = down_from_attitude;
  }
  const LevelSwingTest t = level_swing_test(in.m_m_b, down);
  const std::string swing = fmt::format(
      "the field directions lie in a plane (spread ratio {:.3f}) about the vertical (axis {:.1f} deg from it) and "
      "the sensor stays level (95 % within {:.1f} deg)",
      t.planar_spread_ratio, t.swing_axis_tilt_deg, t.tilt_p95_deg);
  if (attitudes && in.m_n) {
    if (t.level_swing) {
      c.model = CalibrationModel::horizontal;
      c.reason = "level swing: " + swing +
                 "; the attitudes and the nav-frame field cannot determine the vertical parameters of a swing";
    } else {
      c.model = CalibrationModel::attitude_aided;
      c.reason =
          "attitude columns (roll_deg, pitch_deg, yaw_deg) and a nav-frame field are given: the full W "
          "(rotation included) is observable";
    }
    return c;
  }
  if (t.level_swing) {
    c.model = CalibrationModel::horizontal;
    c.reason = "level swing: " + swing;
    return c;
  }
  c.model = CalibrationModel::ellipsoid;
  if (attitudes)
    c.reason = "attitudes are given but no nav-frame field (--field-ned, or --lat/--lon/--date) to use them with";
  else if (down.size() == in.m_m_b.size())
    c.reason = fmt::format("no attitudes, and not a level swing (spread ratio {:.3f}, 95 % tilt {:.1f} deg)",
                           t.planar_spread_ratio, t.tilt_p95_deg);
  else
    c.reason = "magnetometer only (no attitude or accelerometer columns)";
  return c;
}

std::optional<ConsistencyCheck> consistency_check(std::span<const Vec3> m_m_b, std::span<const Vec3> down_b,
                                                  const MagCalibration& cal) {
  if (down_b.size() != m_m_b.size()) return std::nullopt;
  std::vector<double> dn;
  dn.reserve(down_b.size());
  for (const Vec3& d : down_b)
    if (d.allFinite()) dn.push_back(d.norm());
  const double med = calib::median_of(dn);
  if (!(med > 0.0)) return std::nullopt;
  std::vector<Vec3> m, c, d;
  const Mat3 Cinv = cal.correction();
  for (std::size_t i = 0; i < m_m_b.size(); ++i) {
    const double n = down_b[i].norm();
    if (!std::isfinite(n) || std::abs(n - med) > kQuasiStaticTol * med) continue;
    const Vec3 mc = Cinv * (m_m_b[i] - cal.hard_iron_s);
    if (!(m_m_b[i].norm() > 0.0) || !(mc.norm() > 0.0) || !mc.allFinite()) continue;
    m.push_back(m_m_b[i]);
    c.push_back(mc);
    d.push_back(down_b[i] / n);
  }
  if (m.size() < kMinConsistencySamples) return std::nullopt;
  const Mat3 T = calib::mean_level_frame(d);
  const std::size_t n = m.size();
  std::vector<int> sector(n);
  std::vector<double> dip_b(n), dip_a(n), norm_b(n), norm_a(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double psi = calib::levelled_heading(calib::level_rotation(T, d[i]) * c[i]);
    sector[i] = std::clamp(static_cast<int>((psi + kPi) / kTwoPi * kConsistencySectors), 0, kConsistencySectors - 1);
    dip_b[i] = rad_to_deg(std::asin(std::clamp(m[i].dot(d[i]) / m[i].norm(), -1.0, 1.0)));
    dip_a[i] = rad_to_deg(std::asin(std::clamp(c[i].dot(d[i]) / c[i].norm(), -1.0, 1.0)));
    norm_b[i] = m[i].norm();
    norm_a[i] = c[i].norm();
  }
  ConsistencyCheck k;
  k.samples = n;
  int hit = 0;
  k.dip_spread_before_deg = sector_spread(dip_b, sector, hit);
  k.dip_spread_after_deg = sector_spread(dip_a, sector, hit);
  k.sectors = hit;
  if (hit < 2) return std::nullopt;
  std::vector<double> tmp = norm_b;
  const double mb = calib::median_of(tmp);
  tmp = norm_a;
  const double ma = calib::median_of(tmp);
  for (double& x : norm_b) x *= 100.0 / mb;
  for (double& x : norm_a) x *= 100.0 / ma;
  k.norm_spread_before_percent = sector_spread(norm_b, sector, hit);
  k.norm_spread_after_percent = sector_spread(norm_a, sector, hit);
  k.dip_worse = k.dip_spread_after_deg > kWorseFactor * k.dip_spread_before_deg + kDipWorseMargin_deg;
  k.norm_worse = k.norm_spread_after_percent > kWorseFactor * k.norm_spread_before_percent + kNormWorseMargin_percent;
  if (k.dip_spread_after_deg > kAxesFitMinSpread_deg) {
    // The other axis mappings on the calibrated readings (the same sectors: only the spreads are compared).
    std::vector<double> dip_h(n);
    for (std::size_t h = 1; h < axis_rotations().size(); ++h) {
      const Mat3& A = axis_rotations()[h];
      double sum = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        dip_h[i] = rad_to_deg(std::asin(std::clamp((A * c[i]).dot(d[i]) / c[i].norm(), -1.0, 1.0)));
        sum += dip_h[i];
      }
      const double spread = sector_spread(dip_h, sector, hit);
      if (spread < kAxesFitRatio * k.dip_spread_after_deg && (!k.axes_fit || spread < k.axes_fit_dip_spread_deg)) {
        k.axes_fit = A;
        k.axes_fit_dip_spread_deg = spread;
        k.axes_fit_mean_dip_deg = sum / static_cast<double>(n);
      }
    }
  }
  return k;
}

std::optional<MagAxesSuggestion> suggested_mag_axes(const ConsistencyCheck& check, const Mat3& C_s_m) {
  if (!check.axes_fit) return std::nullopt;
  Mat3 C = C_s_m * *check.axes_fit;
  double dip = check.axes_fit_mean_dip_deg;
  if (dip < 0.0) {  // the reflection -C fits as well and turns the dip's sign
    C = -C;
    dip = -dip;
  }
  return MagAxesSuggestion{axis_mapping_spec(C), axis_mapping_spec(-C), dip, check.axes_fit_dip_spread_deg};
}

CalibrationResult calibrate(const CalibrationInput& in, const CalibrationOptions& options, bool choose_model) {
  CalibrationOptions o = options;
  std::string choice;
  if (choose_model) {
    const ModelChoice mc = choose_calibration_model(in);
    o.model = mc.model;
    choice = mc.reason;
  } else {
    choice = fmt::format("model {} given by the caller", calibration_model_name(o.model));
  }
  std::vector<Vec3> down_from_attitude;
  std::span<const Vec3> down = in.down_b;
  if (down.size() != in.m_m_b.size() && in.C_b_n.size() == in.m_m_b.size() && !in.C_b_n.empty()) {
    for (const Mat3& C : in.C_b_n) down_from_attitude.push_back(C.col(2));
    down = down_from_attitude;
  }
  CalibrationResult r;
  if (o.model == CalibrationModel::attitude_aided) {
    if (!in.m_n) {
      r.model = o.model;
      r.samples_given = in.m_m_b.size();
      calib::refuse(r, RefusalReason::too_few_samples, "the attitude-aided model needs the nav-frame field m_n");
    } else {
      r = calibrate_with_attitude(in.m_m_b, in.C_b_n, *in.m_n, o);
    }
  } else if (o.model == CalibrationModel::horizontal) {
    r = calibrate_horizontal(in.m_m_b, down, o, in.C_b_n, in.m_n);
  } else {
    r = calibrate_magnetometer(in.m_m_b, o);
  }
  r.model_choice = choice;
  if (r.status == CalibrationStatus::refused || down.size() != in.m_m_b.size()) return r;
  r.consistency = consistency_check(in.m_m_b, down, r.calibration);
  if (r.consistency && r.consistency->dip_worse)
    calib::mark_poor(r, fmt::format("the calibration makes the dip less consistent: its spread over heading sectors "
                                    "grows from {:.2f} to {:.2f} deg",
                                    r.consistency->dip_spread_before_deg, r.consistency->dip_spread_after_deg));
  if (r.consistency && r.consistency->norm_worse)
    calib::mark_poor(r,
                     fmt::format("the calibration makes the field norm less consistent: its spread over heading "
                                 "sectors grows from {:.2f} to {:.2f} %",
                                 r.consistency->norm_spread_before_percent, r.consistency->norm_spread_after_percent));
  return r;
}

}  // namespace maghead
