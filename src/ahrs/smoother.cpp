// Two-filter smoother (ahrs.hpp, smooth_ahrs): forward filter, the same filter on the time-reversed recording, and
// a covariance-weighted combination of the two attitude and bias estimates at each sample.
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "ahrs_internal.hpp"
#include "maghead/ahrs.hpp"
#include "maghead/error.hpp"

namespace maghead {

namespace {
// What the combination needs of the forward pass beyond its output: the attitude and bias covariances (upper
// triangles, float: their square roots are used to ~1e-4 relative, far below any tuning).
struct ForwardCov {
  std::array<float, 6> P_tt;
  std::array<float, 6> P_bb;
};
std::array<float, 6> pack(const Mat3& m) {
  return {float(m(0, 0)), float(m(0, 1)), float(m(0, 2)), float(m(1, 1)), float(m(1, 2)), float(m(2, 2))};
}
Mat3 unpack(const std::array<float, 6>& a) {
  Mat3 m;
  m << a[0], a[1], a[2], a[1], a[3], a[4], a[2], a[4], a[5];
  return m;
}

// The combination P_s = P_f - K P_f holds if both passes are right. Where their disagreement delta exceeds its
// covariance P_f + P_b, one of them is over-confident (which one, the data cannot say), and so is P_s: sigma is
// scaled by the root of delta's normalised square averaged over +- window_s, where that mean is above 1 (a common
// factor on P_f and P_b leaves K, and so the estimate, unchanged); beyond 4 the sample is flagged. nis_*[i + 1]:
// sample i's value; turned into prefix sums here.
void inflate_by_disagreement(double window_s, std::span<const AhrsSample> in, std::vector<double>& nis_h,
                             std::vector<double>& nis_t, std::span<AhrsOutput> out) {
  const std::size_t n = out.size();
  if (!(window_s > 0.0) || n == 0) return;
  double span = 0.0;
  std::size_t steps = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (in[i].dt_s > 0.0 && std::isfinite(in[i].dt_s)) {
      span += in[i].dt_s;
      ++steps;
    }
  const std::size_t half = steps > 0 ? std::size_t(std::lround(window_s * double(steps) / span)) : 0;
  for (std::size_t i = 0; i < n; ++i) {
    nis_h[i + 1] += nis_h[i];
    nis_t[i + 1] += nis_t[i];
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i > half ? i - half : 0, b = std::min(n, i + half + 1);
    const double inv = 1.0 / double(b - a), nu_h = (nis_h[b] - nis_h[a]) * inv, nu_t = (nis_t[b] - nis_t[a]) * inv;
    // Flagged beyond twice the disagreement's own sigma (nu 4): mere chance stays below that.
    if (nu_h > 4.0 || nu_t > 4.0) out[i].flags |= kAhrsPassesDisagree;
    out[i].heading_sigma_rad *= std::sqrt(std::max(1.0, nu_h));
    out[i].inclination_sigma_rad *= std::sqrt(std::max(1.0, nu_t));
  }
}
}  // namespace

AhrsSample reversed_ahrs_sample(std::span<const AhrsSample> in, std::size_t i, double mag_delay_s) noexcept {
  const std::size_t n = in.size();
  AhrsSample s = in[i];
  if (i + 1 < n) {
    s.gyr_s = -in[i + 1].gyr_s;
    s.dt_s = in[i + 1].dt_s;
  } else {
    s.gyr_s = -in[i].gyr_s;
  }
  // late: the most samples after i whose intervals sum to at most mag_delay_s + dt / 2 (the nearest sample), over
  // valid intervals and within the forward filter's attitude history; i + late is the sample whose reading was
  // measured at sample i.
  std::size_t late = 0;
  if (mag_delay_s > 0.0) {
    double age = 0.0;
    while (i + late + 1 < n && late + 1 < std::size_t(kAhrsAttitudeRing)) {
      const double dt = in[i + late + 1].dt_s;
      if (!(dt > 0.0) || !std::isfinite(dt) || age + 0.5 * dt > mag_delay_s) break;
      age += dt;
      ++late;
    }
  }
  const std::size_t im = i + late;
  s.mag_s = in[im].mag_s;
  s.has_mag = in[im].has_mag;
  // Going backwards a held value is fused where it first appeared, not at its last repeat (a timing error of the
  // whole hold).
  if (s.has_mag && im > 0 && in[im - 1].has_mag && in[im - 1].mag_s == in[im].mag_s) s.has_mag = false;
  return s;
}

void smooth_ahrs(const AhrsSettings& settings, std::span<const AhrsSample> in, std::span<AhrsOutput> out) {
  smooth_ahrs(settings, in, out, {});
}

void smooth_ahrs(const AhrsSettings& settings, std::span<const AhrsSample> in, std::span<AhrsOutput> out,
                 std::span<const AhrsReferenceChange> changes) {
  for (std::size_t k = 1; k < changes.size(); ++k)
    if (changes[k].index < changes[k - 1].index) throw InputError("smooth_ahrs: reference changes not sorted by index");
  const std::size_t n = std::min(in.size(), out.size());
  if (n == 0) return;
  const auto apply = [](AhrsFilter& f, const AhrsReferenceChange& c) {
    f.set_declination_rad(c.declination_rad);
    f.set_references(c.field_norm, c.dip_rad);
  };
  // Both passes run in the gyro's time; the combination is extrapolated over gyro_delay_s at the end, with the rate
  // of the interval that follows each sample (known offline).
  AhrsSettings fwd = settings;
  fwd.params.gyro_delay_s = 0.0;
  std::vector<ForwardCov> cov(n);
  {
    AhrsFilter f(fwd);
    std::size_t next = 0;
    for (std::size_t i = 0; i < n; ++i) {
      for (; next < changes.size() && changes[next].index <= i; ++next) apply(f, changes[next]);
      out[i] = f.update(in[i]);
      const auto& P = f.get_state().P;
      cov[i] = {pack(P.topLeftCorner<3, 3>()), pack(P.block<3, 3>(3, 3))};
    }
  }
  // The backward filter cannot look back for the attitude a late reading belongs to (that attitude comes later in
  // its time): it is handed each reading at the sample it was measured at, mag_delay_s before its arrival.
  AhrsSettings back = fwd;
  back.params.mag_delay_s = 0.0;
  // The passes' disagreement, normalised by its covariance per degree of freedom (heading, tilt), at [i + 1]; summed
  // into prefix sums once the backward pass is done.
  std::vector<double> nis_h(n + 1, 0.0), nis_t(n + 1, 0.0);
  AhrsFilter b(back);
  // Backwards, sample i uses the last change at or before i: `active` counts the changes with index <= i.
  std::size_t active = 0;
  while (active < changes.size() && changes[active].index <= n - 1) ++active;
  std::size_t applied = changes.size() + 1;  // none yet
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = n - 1 - j;
    while (active > 0 && changes[active - 1].index > i) --active;
    if (active > 0 && applied != active - 1) {
      applied = active - 1;
      apply(b, changes[applied]);
    } else if (active == 0 && applied < changes.size()) {  // before the first change: the settings' references
      applied = changes.size();
      apply(b, {0, settings.declination_rad, settings.reference.field_norm, settings.reference.dip_rad});
    }
    const AhrsSample s = reversed_ahrs_sample(in.first(n), i, settings.params.mag_delay_s);
    const AhrsOutput ob = b.update(s);
    const auto& Pb = b.get_state().P;
    const Mat3 Pf_tt = unpack(cov[i].P_tt), Pf_bb = unpack(cov[i].P_bb);
    const Mat3 Pb_tt = Pb.topLeftCorner<3, 3>(), Pb_bb = Pb.block<3, 3>(3, 3);
    // Attitude: delta = log(q_b q_f^-1) in NED; q_s = exp(K delta) q_f, K = P_f (P_f + P_b)^-1.
    const Quat qf = out[i].q_n_b;
    Quat d = ob.q_n_b * qf.conjugate();
    if (d.w() < 0) d.coeffs() = -d.coeffs();
    const Eigen::AngleAxisd aa(d);
    const Vec3 delta = aa.angle() * aa.axis();
    const Mat3 Pd = Pf_tt + Pb_tt;  // the covariance of delta, were both passes right
    const Mat3 K = Pf_tt * Pd.inverse();
    const Vec3 ds = K * delta;
    Quat qs = (Eigen::AngleAxisd(ds.norm(), ds.norm() > 0 ? Vec3(ds.normalized()) : Vec3::UnitZ()) * qf).normalized();
    const Mat3 Ps = Pf_tt - K * Pf_tt;
    nis_h[i + 1] = delta.z() * delta.z() / Pd(2, 2);
    nis_t[i + 1] = 0.5 * delta.head<2>().dot(Pd.topLeftCorner<2, 2>().inverse() * delta.head<2>());
    // Bias: the reversed gyro reads -w - b_g, so the backward filter estimates -b_g.
    const Mat3 Kb = Pf_bb * (Pf_bb + Pb_bb).inverse();
    const Vec3 bs = out[i].gyro_bias_b + Kb * (-ob.gyro_bias_b - out[i].gyro_bias_b);
    if (const double tau = settings.params.gyro_delay_s; tau > 0.0)
      qs = detail::extrapolated(qs, settings.axes.C_b_s * in[std::min(i + 1, n - 1)].gyr_s - bs, tau);
    out[i] = detail::ahrs_output(qs, Mat3(0.5 * (Ps + Ps.transpose())), bs, out[i].declination_rad, out[i].flags);
  }
  inflate_by_disagreement(settings.params.smooth_consistency_s, in.first(n), nis_h, nis_t, out.first(n));
}

}  // namespace maghead
