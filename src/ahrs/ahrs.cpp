// The error-state Kalman filter of ahrs.hpp. Error state x = (delta_theta (NED), delta_b_g (body), delta_d_m (body)).
#include "maghead/ahrs.hpp"

#include "ahrs_internal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {

namespace {

using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;

constexpr const char* kFlagNames[kAhrsFlagCount] = {
    "init",     "rest",   "lin_acc",   "acc_rejected",      "mag_rejected", "mag_norm", "mag_dip", "mag_new_field",
    "mag_held", "no_mag", "hard_iron", "iron_unobservable", "gap",          "time",     "bad_row"};

// Quaternion of the rotation vector v (rad).
// Per-sample increments are small (|v| < 0.05 rad up to 14 rad/s at 285 Hz): there the series of cos(a/2) and
// sin(a/2)/a to a^4 is exact to a^6/46080 < 4e-13, and costs no library call.
Quat quat_exp(const Vec3& v) noexcept {
  const double a2 = v.squaredNorm();
  if (a2 < 0.0025) {
    const double c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0, s = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0;
    return Quat(c, s * v.x(), s * v.y(), s * v.z());
  }
  const double a = std::sqrt(a2), s = std::sin(0.5 * a) / a;
  return Quat(std::cos(0.5 * a), s * v.x(), s * v.y(), s * v.z());
}

// Scalar Kalman update with gain k (any gain: Joseph form), h = P H^T, s = H P H^T + R.
// P' = (I - k H) P (I - k H)^T + k R k^T = P - k h^T - h k^T + s k k^T.
// P -= a b^T, column by column (Eigen's generic outer product is slower for this fixed size).
inline void sub_outer(Mat9& P, const Vec9& a, const Vec9& b) noexcept {
  for (int j = 0; j < 9; ++j) P.col(j) -= a * b(j);
}

// With v = h - (s / 2) k this is P - k v^T - v k^T: two rank-one updates.
void joseph_update(Mat9& P, const Vec9& k, const Vec9& h, double s) noexcept {
  const Vec9 v = h - (0.5 * s) * k;
  for (int j = 0; j < 9; ++j) P.col(j) -= k * v(j) + v * k(j);
}

double lowpass_alpha(double dt, double tau) noexcept { return tau > 0.0 ? 1.0 - std::exp(-dt / tau) : 1.0; }

void require_finite(double v, const char* name) {
  if (!std::isfinite(v)) throw InputError(std::string("AHRS parameter ") + name + ": not a finite number");
}
void require_positive(double v, const char* name) {
  require_finite(v, name);
  if (!(v > 0.0)) throw InputError(std::string("AHRS parameter ") + name + ": must be > 0");
}
void require_nonnegative(double v, const char* name) {
  require_finite(v, name);
  if (v < 0.0) throw InputError(std::string("AHRS parameter ") + name + ": must be >= 0");
}

}  // namespace

const AhrsFilter::Alphas& AhrsFilter::alphas(double dt) noexcept {
  if (dt != alphas_.dt) {
    const AhrsParams& p = settings_.params;
    alphas_ = {dt, lowpass_alpha(dt, p.acc_tau_s), lowpass_alpha(dt, p.rest_filter_tau_s)};
  }
  return alphas_;
}

double AhrsFilter::mag_alpha(double dt) noexcept {
  if (dt != mag_alpha_dt_) {
    mag_alpha_dt_ = dt;
    mag_alpha_ = lowpass_alpha(dt, 1.0);
  }
  return mag_alpha_;
}

const char* ahrs_flag_name(int index) noexcept { return index >= 0 && index < kAhrsFlagCount ? kFlagNames[index] : ""; }

std::size_t format_ahrs_flags(std::uint32_t flags, char* out) noexcept {
  std::size_t n = 0;
  for (int i = 0; i < kAhrsFlagCount; ++i)
    if (flags & (1u << i)) {
      if (n) out[n++] = '|';
      for (const char* p = kFlagNames[i]; *p; ++p) out[n++] = *p;
    }
  out[n] = '\0';
  return n;
}

AhrsFilter::AhrsFilter(const AhrsSettings& settings) : settings_(settings) {
  const AhrsParams& p = settings_.params;
  require_positive(p.gyro_noise_rad_s_sqrt_hz, "gyro_noise_rad_s_sqrt_hz");
  require_nonnegative(p.gyro_bias_rw_rad_s2_sqrt_hz, "gyro_bias_rw_rad_s2_sqrt_hz");
  require_positive(p.gyro_bias_sigma0_rad_s, "gyro_bias_sigma0_rad_s");
  require_nonnegative(p.gyro_scale_sigma, "gyro_scale_sigma");
  require_nonnegative(p.gyro_scale_tau_s, "gyro_scale_tau_s");
  require_nonnegative(p.acc_tau_s, "acc_tau_s");
  require_positive(p.acc_sigma_rad, "acc_sigma_rad");
  require_nonnegative(p.acc_lin_gain, "acc_lin_gain");
  require_nonnegative(p.acc_rate_gain_s, "acc_rate_gain_s");
  require_positive(p.acc_reject_rel, "acc_reject_rel");
  require_positive(p.gravity_m_s2, "gravity_m_s2");
  require_positive(p.mag_heading_sigma_rad, "mag_heading_sigma_rad");
  require_nonnegative(p.mag_corr_time_s, "mag_corr_time_s");
  require_positive(p.mag_vector_sigma_rel, "mag_vector_sigma_rel");
  require_positive(p.mag_norm_tol, "mag_norm_tol");
  require_positive(p.mag_dip_tol_rad, "mag_dip_tol_rad");
  require_positive(p.mag_new_field_s, "mag_new_field_s");
  require_nonnegative(p.mag_iron_rw_rel, "mag_iron_rw_rel");
  require_positive(p.mag_iron_open_rel, "mag_iron_open_rel");
  require_nonnegative(p.mag_iron_open_after_s, "mag_iron_open_after_s");
  require_nonnegative(p.mag_lag_s, "mag_lag_s");
  require_nonnegative(p.mag_iron_rotation_rad, "mag_iron_rotation_rad");
  require_nonnegative(p.mag_bias_gain, "mag_bias_gain");
  if (p.mag_bias_gain > 1.0) throw InputError("AHRS parameter mag_bias_gain: must be <= 1");
  require_positive(p.mag_iron_observable_rel, "mag_iron_observable_rel");
  require_positive(p.mag_reference_time_s, "mag_reference_time_s");
  require_positive(p.rest_gyro_rad_s, "rest_gyro_rad_s");
  require_positive(p.rest_acc_m_s2, "rest_acc_m_s2");
  require_nonnegative(p.rest_time_s, "rest_time_s");
  require_positive(p.rest_filter_tau_s, "rest_filter_tau_s");
  require_positive(p.init_tilt_sigma_rad, "init_tilt_sigma_rad");
  require_positive(p.init_heading_sigma_rad, "init_heading_sigma_rad");
  require_nonnegative(p.init_time_s, "init_time_s");
  require_positive(p.max_dt_s, "max_dt_s");
  require_nonnegative(p.update_interval_s, "update_interval_s");
  require_finite(settings_.declination_rad, "declination_rad");
  if (settings_.reference.field_norm) require_positive(*settings_.reference.field_norm, "reference field_norm");
  if (settings_.reference.dip_rad) {
    require_finite(*settings_.reference.dip_rad, "reference dip_rad");
    if (std::abs(*settings_.reference.dip_rad) > kPi / 2)
      throw InputError("AHRS reference dip_rad: outside [-pi/2, pi/2]");
  }
  if (!settings_.calibration.W.allFinite() || !settings_.calibration.hard_iron_s.allFinite())
    throw InputError("AHRS calibration: not finite");
  const double det = settings_.calibration.W.determinant();
  if (!(std::abs(det) > 1e-9)) throw InputError("AHRS calibration: soft-iron matrix W is singular");

  mag_matrix_ = settings_.axes.C_b_s * settings_.calibration.W.inverse();
  mag_offset_ = settings_.calibration.hard_iron_s;
  declination_ = settings_.declination_rad;
  coeff_.q_theta_white = p.gyro_noise_rad_s_sqrt_hz * p.gyro_noise_rad_s_sqrt_hz;
  coeff_.q_theta_rate = p.gyro_scale_sigma * p.gyro_scale_sigma * p.gyro_scale_tau_s;
  coeff_.q_bias = p.gyro_bias_rw_rad_s2_sqrt_hz * p.gyro_bias_rw_rad_s2_sqrt_hz;
  coeff_.acc_sigma2 = p.acc_sigma_rad * p.acc_sigma_rad;
  reset();
}

void AhrsFilter::reset() noexcept {
  state_ = AhrsState{};
  if (settings_.reference.field_norm && settings_.reference.dip_rad) {
    state_.field_ref = *settings_.reference.field_norm;
    state_.dip_ref = *settings_.reference.dip_rad;
    state_.ref_known = true;
  }
  sample_flags_ = 0;
}

void AhrsFilter::set_reference(double field_norm, double dip_rad) noexcept {
  state_.field_ref = field_norm;
  state_.dip_ref = dip_rad;
  state_.ref_known = true;
}

void AhrsFilter::initialize(const Vec3& f_b, const Vec3* m_b) noexcept {
  const AhrsParams& p = settings_.params;
  // Levelling (Groves eq. 5.101) and, with a magnetometer, the compass (eq. 6.6, 6.7).
  const double fn = f_b.norm();
  double roll = 0.0, pitch = 0.0, yaw = 0.0;
  if (fn > 0.0) {
    roll = std::atan2(-f_b.y(), -f_b.z());
    pitch = std::atan2(f_b.x(), std::hypot(f_b.y(), f_b.z()));
  }
  const double heading_sigma = m_b ? p.init_heading_sigma_rad : kPi;
  if (m_b) {
    const double sr = std::sin(roll), cr = std::cos(roll), sp = std::sin(pitch), cp = std::cos(pitch);
    const Vec3& m = *m_b;
    const double y = -m.y() * cr + m.z() * sr;
    const double x = m.x() * cp + m.y() * sr * sp + m.z() * cr * sp;
    yaw = std::atan2(y, x) + declination_;
  }
  state_.q_n_b = (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
                  Eigen::AngleAxisd(roll, Vec3::UnitX()))
                     .normalized();
  state_.P.setZero();
  const double t2 = p.init_tilt_sigma_rad * p.init_tilt_sigma_rad;
  state_.P(0, 0) = t2;
  state_.P(1, 1) = t2;
  state_.P(2, 2) = heading_sigma * heading_sigma;
  const double b2 = p.gyro_bias_sigma0_rad_s * p.gyro_bias_sigma0_rad_s;
  for (int i = 3; i < 6; ++i) state_.P(i, i) = b2;
  // d_m: zero with zero covariance (the calibration is taken as given) until a disturbance opens it.
  state_.acc_lp_n = state_.q_n_b * f_b;
  state_.rest_acc_lp = f_b;
  state_.initialized = true;
  state_.time_s = 0.0;
}

void AhrsFilter::correct(const Vec9& dx) noexcept {
  const Vec3 dth = dx.head<3>();
  const Quat dq = quat_exp(dth);
  state_.q_n_b = (dq * state_.q_n_b).normalized();
  state_.acc_lp_n = dq * state_.acc_lp_n;
  state_.bias_b += dx.segment<3>(3);
  state_.iron_b += dx.tail<3>();
}

void AhrsFilter::strapdown(const Vec3& w_b, double dt) noexcept {
  const Vec3 w = w_b - state_.bias_b;
  // Error propagation: d(delta_theta)/dt = -C_n_b delta_b_g (+ noise); bias and iron are random walks. Each step is
  // F_k = I + N_k with N_k = [[0, -A_k, 0], 0, 0], A_k = C_n_b dt; N_j N_k = 0, so the product over an epoch is
  // exactly I + sum N_k: the sum of A_k and of the noise is applied to P once per epoch (flush_propagation).
  state_.prop_A += state_.q_n_b.toRotationMatrix() * dt;
  const double w2 = w.squaredNorm();
  state_.prop_q_theta += (coeff_.q_theta_white + coeff_.q_theta_rate * w2) * dt;
  state_.prop_dt += dt;
  state_.q_n_b = (state_.q_n_b * quat_exp(w * dt)).normalized();
  const double a = alphas(dt).acc, wn = std::sqrt(w2);
  state_.rate_lp += a * (wn - state_.rate_lp);
  if (state_.iron_open) state_.iron_rotation_rad += wn * dt;
  state_.time_s += dt;
}

void AhrsFilter::flush_propagation() noexcept {
  if (!(state_.prop_dt > 0.0)) return;
  Mat9& P = state_.P;
  const Mat3& A = state_.prop_A;
  const Eigen::Matrix<double, 3, 9> AP = A * P.middleRows<3>(3);  // A * [P_bt P_bb P_bd]
  P.topRows<3>() -= AP;
  P.leftCols<3>() -= AP.transpose();
  P.topLeftCorner<3, 3>() += AP.middleCols<3>(3) * A.transpose();
  const double dt = state_.prop_dt;
  const double q_b = coeff_.q_bias * dt;
  const double Fd = state_.ref_known ? state_.field_ref : 1.0;
  const double q_d =
      state_.iron_open ? settings_.params.mag_iron_rw_rel * settings_.params.mag_iron_rw_rel * Fd * Fd * dt : 0.0;
  for (int i = 0; i < 3; ++i) {
    P(i, i) += state_.prop_q_theta;
    P(i + 3, i + 3) += q_b;
    P(i + 6, i + 6) += q_d;
  }
  state_.prop_A.setZero();
  state_.prop_q_theta = 0.0;
  state_.prop_dt = 0.0;
}

void AhrsFilter::update_gyr(const Vec3& w_b, double dt) noexcept {
  strapdown(w_b, dt);
  flush_propagation();
}

void AhrsFilter::acc_prefilter(const Vec3& f_b, double dt) noexcept {
  const AhrsParams& p = settings_.params;
  const double g = p.gravity_m_s2;
  const Vec3 f_n = state_.q_n_b * f_b;
  // Linear acceleration as the estimate sees it: |f_n - (0, 0, -g)| (horizontal accelerations included).
  const double lin = std::sqrt(f_n.x() * f_n.x() + f_n.y() * f_n.y() + (f_n.z() + g) * (f_n.z() + g));
  if (lin > 0.05 * g) sample_flags_ |= kAhrsLinAcc;
  const double a = alphas(dt).acc;
  state_.lin_acc_lp += a * (lin - state_.lin_acc_lp);
  // Every sample enters the low-pass (back-and-forth accelerations average out only if all of them do); a sample
  // far from 1 g (free fall, impact) only skips the update.
  state_.acc_lp_n += a * (f_n - state_.acc_lp_n);
  if (std::abs(f_b.norm() - g) > p.acc_reject_rel * g) {
    sample_flags_ |= kAhrsAccRejected;
  } else {
    state_.acc_usable = true;
  }
}

void AhrsFilter::acc_measurement(double dt) noexcept {
  // dt: the time since the previous accelerometer measurement update (the epoch).
  const AhrsParams& p = settings_.params;
  const double g = p.gravity_m_s2;
  if (!state_.acc_usable) return;
  state_.acc_usable = false;
  const double n = state_.acc_lp_n.norm();
  if (!(n > 0.1 * g)) return;
  const Vec3 u = state_.acc_lp_n / n;  // estimate-frame direction of the specific force, ideally (0, 0, -1)
  // Variance of one sample: the direction sigma, inflated by the linear acceleration and rate, times the number
  // of samples over which the low-passed errors are correlated (2 tau / dt), so that each tau brings about one
  // independent measurement.
  const double sl = p.acc_lin_gain * state_.lin_acc_lp / g, sr = p.acc_rate_gain_s * state_.rate_lp;
  const double R = (coeff_.acc_sigma2 + sl * sl + sr * sr) * std::max(1.0, 2.0 * p.acc_tau_s / dt);
  Mat9& P = state_.P;
  Vec9 dx = Vec9::Zero();
  // z_N = delta_theta_E, z_E = -delta_theta_N (linearised (I - [delta_theta x]) (0, 0, -1)).
  {
    const Vec9 h = P.col(1);
    const double s = h(1) + R;
    const Vec9 k = h / s;
    dx += k * (u.x() - dx(1));
    sub_outer(P, k, h);
  }
  {
    const Vec9 h = -P.col(0);
    const double s = -h(0) + R;
    const Vec9 k = h / s;
    dx += k * (u.y() + dx(0));
    sub_outer(P, k, h);
  }
  correct(dx);
}

void AhrsFilter::update_acc(const Vec3& f_b, double dt) noexcept {
  flush_propagation();
  acc_prefilter(f_b, dt);
  acc_measurement(dt);
}

void AhrsFilter::rest_update(const Vec3& w_b, double dt) noexcept {
  // At rest the gyro reads its bias: z = w_b - b_g = delta_b_g + noise, w_b the mean rate over dt, variance
  // N_g^2 / dt per axis (plus a floor of (1.7e-4 rad/s)^2 for residual motion, 0.01 deg/s).
  const double R = coeff_.q_theta_white / dt + 3e-8;
  Mat9& P = state_.P;
  Vec9 dx = Vec9::Zero();
  const Vec3 z = w_b - state_.bias_b;
  for (int i = 0; i < 3; ++i) {
    const Vec9 h = P.col(3 + i);
    const double s = h(3 + i) + R;
    const Vec9 k = h / s;
    dx += k * (z(i) - dx(3 + i));
    sub_outer(P, k, h);
  }
  correct(dx);
}

void AhrsFilter::iron_update(const Vec3& m_c, const Mat3& C_b_n, double dt) noexcept {
  // y = m_c - C_b_n m_ref_n = delta_d + C_b_n [m_ref x] delta_theta + noise; only the d rows of the gain are kept.
  const AhrsParams& p = settings_.params;
  const double F = state_.field_ref, cd = std::cos(state_.dip_ref);
  const Vec3 m_ref_n(F * cd * std::cos(declination_), F * cd * std::sin(declination_), F * std::sin(state_.dip_ref));
  const Vec3 y = m_c - C_b_n * m_ref_n;
  Mat3 mx;
  mx << 0, -m_ref_n.z(), m_ref_n.y(), m_ref_n.z(), 0, -m_ref_n.x(), -m_ref_n.y(), m_ref_n.x(), 0;
  const Mat3 Ht = C_b_n * mx;
  const double sv = p.mag_vector_sigma_rel * F;
  const double R = sv * sv;
  Mat9& P = state_.P;
  Vec9 dx = Vec9::Zero();
  double nis = 0.0;
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix<double, 1, 9> H = Eigen::Matrix<double, 1, 9>::Zero();
    H.head<3>() = Ht.row(i);
    H(6 + i) = 1.0;
    const Vec9 h = P.leftCols<3>() * Ht.row(i).transpose() + P.col(6 + i);  // P H^T, H sparse
    const double s = H.dot(h) + R;
    const double yi = y(i) - H.dot(dx);
    nis += yi * yi / s;
    // Gain on d only: the Joseph update P - k v^T - v k^T touches only the d rows and columns.
    const Vec3 k3 = h.tail<3>() / s;
    dx.tail<3>() += k3 * yi;
    Vec9 v = h;
    v.tail<3>() -= (0.5 * s) * k3;
    P.bottomRows<3>().noalias() -= k3 * v.transpose();
    P.rightCols<3>().noalias() -= v * k3.transpose();
  }
  correct(dx);
  // Consistency of the body-fixed hypothesis: the normalised innovation squared (3 dof), low-passed over 1 s.
  state_.iron_nis_lp += mag_alpha(dt) * (nis - state_.iron_nis_lp);
}

void AhrsFilter::update_mag(const Vec3& m_b, double dt) noexcept {
  flush_propagation();
  const AhrsParams& p = settings_.params;
  const Vec3 m_c = m_b - state_.iron_b;
  const Mat3 C_n_b = state_.q_n_b.toRotationMatrix();
  const Vec3 m_n = C_n_b * m_c;
  const double H2 = m_n.x() * m_n.x() + m_n.y() * m_n.y();
  const double Hh = std::sqrt(H2), norm = m_c.norm();
  double dip = 0.0;  // atan2(V, H), computed only where needed (the check compares V / H with tangent bounds)
  std::uint32_t flags = 0;
  if (!state_.ref_known) {  // learn the references from the (assumed undisturbed) start
    dip = std::atan2(m_n.z(), Hh);
    state_.ref_sum_norm += norm * dt;
    state_.ref_sum_dip += dip * dt;
    state_.ref_time_s += dt;
    if (state_.ref_time_s >= p.mag_reference_time_s) {
      state_.field_ref = settings_.reference.field_norm.value_or(state_.ref_sum_norm / state_.ref_time_s);
      state_.dip_ref = settings_.reference.dip_rad.value_or(state_.ref_sum_dip / state_.ref_time_s);
      state_.ref_known = true;
    }
  }
  bool fuse = Hh > 1e-9 * norm;
  if (state_.ref_known) {
    const double F = state_.field_ref;
    const bool bad_norm = std::abs(norm - F) > p.mag_norm_tol * F;
    if (state_.dip_ref != dip_bounds_ref_) {
      dip_bounds_ref_ = state_.dip_ref;
      const double lo = state_.dip_ref - p.mag_dip_tol_rad, hi = state_.dip_ref + p.mag_dip_tol_rad;
      const double inf = std::numeric_limits<double>::infinity();
      tan_dip_lo_ = lo <= -kPi / 2 ? -inf : std::tan(lo);
      tan_dip_hi_ = hi >= kPi / 2 ? inf : std::tan(hi);
    }
    // |dip - dip_ref| > tol  <=>  V / H outside [tan(dip_ref - tol), tan(dip_ref + tol)]  (H >= 0).
    const bool bad_dip = m_n.z() < Hh * tan_dip_lo_ || m_n.z() > Hh * tan_dip_hi_;
    if (bad_norm) flags |= kAhrsMagNorm;
    if (bad_dip) flags |= kAhrsMagDip;
    if (bad_norm || bad_dip) {
      dip = std::atan2(m_n.z(), Hh);
      fuse = false;
      flags |= kAhrsMagRejected;
      if (state_.disturbed_s == 0.0) {
        state_.new_norm = norm;
        state_.new_dip = dip;
      }
      // A disturbance that lasts (bad_time_s, counted up while disturbed and down while not) may be a body-fixed
      // offset (hard-iron change): re-open d_m so that the vector update can learn it.
      state_.bad_time_s += dt;
      if (!state_.iron_open && state_.bad_time_s > p.mag_iron_open_after_s) {
        const double o2 = (p.mag_iron_open_rel * F) * (p.mag_iron_open_rel * F);
        for (int i = 6; i < 9; ++i) state_.P(i, i) += o2;
        state_.iron_open = true;
        state_.iron_nis_lp = 3.0;
        state_.iron_rotation_rad = 0.0;
      }
      // New-field acceptance: a field that stays steady (within the tolerances of its own running mean).
      if (std::abs(norm - state_.new_norm) > p.mag_norm_tol * F || std::abs(dip - state_.new_dip) > p.mag_dip_tol_rad) {
        state_.disturbed_s = dt * 1e-3;  // restart the clock (nonzero: not an onset)
        state_.new_norm = norm;
        state_.new_dip = dip;
      } else {
        state_.disturbed_s += dt;
        const double a = mag_alpha(dt);
        state_.new_norm += a * (norm - state_.new_norm);
        state_.new_dip += a * (dip - state_.new_dip);
      }
      if (state_.disturbed_s >= p.mag_new_field_s) {
        state_.field_ref = state_.new_norm;
        state_.dip_ref = state_.new_dip;
        state_.disturbed_s = 0.0;
        flags |= kAhrsMagNewField;
        fuse = Hh > 1e-9 * norm;
      }
    } else {
      state_.disturbed_s = 0.0;
      state_.bad_time_s = std::max(0.0, state_.bad_time_s - dt);
    }
  }
  // While d_m is being learned, the heading is fused only when the body-fixed hypothesis fits the data (mean
  // normalised innovation below 3 x its expected 3); an environmental field seen from a turning body does not.
  constexpr double kIronNisMax = 9.0;
  const bool iron_verified = state_.iron_rotation_rad > p.mag_iron_rotation_rad && state_.iron_nis_lp < kIronNisMax;
  if (state_.iron_open && !iron_verified) {
    if (fuse) flags |= kAhrsMagRejected;
    fuse = false;
  }
  Mat9& P = state_.P;
  if (fuse) {
    // Heading-only azimuth update: y = azimuth(C_n_b m_c) - declination.
    const double y = wrap_difference_rad(std::atan2(m_n.y(), m_n.x()) - declination_);
    Eigen::Matrix<double, 1, 9> H = Eigen::Matrix<double, 1, 9>::Zero();
    H(0) = m_n.x() * m_n.z() / H2;
    H(1) = m_n.y() * m_n.z() / H2;
    H(2) = -1.0;
    const Vec3 g_n(-m_n.y() / H2, m_n.x() / H2, 0.0);
    H.tail<3>() = (C_n_b.transpose() * g_n).transpose();
    const Vec9 h = P.leftCols<3>() * H.head<3>().transpose() + P.rightCols<3>() * H.tail<3>().transpose();
    const double corr = std::max(1.0, 2.0 * p.mag_corr_time_s / dt);
    // Reading noise (correlated over mag_corr_time_s) and the timing mismatch with the gyro under rotation.
    const double lag = p.mag_lag_s * state_.rate_lp;
    const double s = H.dot(h) + (p.mag_heading_sigma_rad * p.mag_heading_sigma_rad + lag * lag) * corr;
    Vec9 k = h / s;
    k(0) = 0.0;  // never tilt roll/pitch
    k(1) = 0.0;
    // The bias: only along the body-axes direction of nav down (the component that turns the heading), scaled by
    // mag_bias_gain (0: none; a wrong bias from a disturbed field would leak into roll/pitch as the body turns).
    const Vec3 u_b = C_n_b.row(2).transpose();
    k.segment<3>(3) = u_b * (p.mag_bias_gain * u_b.dot(k.segment<3>(3)));
    const Vec9 dx = k * y;
    joseph_update(P, k, h, s);
    correct(dx);
  }
  if (state_.ref_known && state_.iron_open) {
    iron_update(m_c, C_n_b.transpose(), dt);
    // Learned (frozen from now on) when its uncertainty is down to the observable level plus what the attitude
    // uncertainty leaves (F times the attitude sigma), and the hypothesis fits.
    const double F = state_.field_ref;
    const double att = std::sqrt(std::max({P(0, 0), P(1, 1), P(2, 2)}));
    const double ob = p.mag_iron_observable_rel * F + F * att;
    const double dmax = std::max({P(6, 6), P(7, 7), P(8, 8)});
    if (dmax < ob * ob && iron_verified)
      state_.iron_open = false;
    else
      flags |= kAhrsIronUnobs;
  }
  {
    const Vec3 d = state_.iron_b;
    const double F = state_.field_ref;
    if (state_.ref_known && d.squaredNorm() > (p.mag_iron_observable_rel * F) * (p.mag_iron_observable_rel * F))
      flags |= kAhrsHardIron;
  }
  state_.mag_flags = flags;
}

AhrsOutput AhrsFilter::output() const noexcept {
  // The attitude covariance including the propagation not yet applied (first order: the noise of this epoch).
  Mat3 P_tt = state_.P.topLeftCorner<3, 3>();
  P_tt.diagonal().array() += state_.prop_q_theta;
  return detail::ahrs_output(state_.q_n_b, P_tt, state_.bias_b, declination_, sample_flags_);
}

namespace detail {
AhrsOutput ahrs_output(const Quat& q_n_b, const Mat3& P_tt, const Vec3& bias_b, double declination_rad,
                       std::uint32_t flags) noexcept {
  AhrsOutput o;
  Quat q = q_n_b;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  o.q_n_b = q;
  const Mat3 C = q.toRotationMatrix();  // C_n_b
  // Euler angles of C_b_n = C^T (conventions.hpp): roll = atan2(C32, C33), pitch = -asin(C31), yaw = atan2(C21, C11)
  // in C_n_b indices.
  o.roll_rad = std::atan2(C(2, 1), C(2, 2));
  o.pitch_rad = -std::asin(std::clamp(C(2, 0), -1.0, 1.0));
  const double yaw = std::atan2(C(1, 0), C(0, 0));
  o.true_heading_rad = wrap_heading_rad(yaw);
  o.declination_rad = declination_rad;
  o.magnetic_heading_rad = wrap_heading_rad(yaw - declination_rad);
  o.heading_sigma_rad = std::sqrt(std::max(0.0, P_tt(2, 2)));
  o.inclination_sigma_rad = std::sqrt(std::max(0.0, P_tt(0, 0) + P_tt(1, 1)));
  o.gyro_bias_b = bias_b;
  o.flags = flags;
  return o;
}
}  // namespace detail

AhrsOutput AhrsFilter::update(const AhrsSample& s) noexcept {
  const AhrsParams& p = settings_.params;
  sample_flags_ = 0;
  const Vec3 w_b = settings_.axes.C_b_s * s.gyr_s;
  const Vec3 f_b = settings_.axes.C_b_s * s.acc_s;
  Vec3 m_b = Vec3::Zero();
  bool mag_new = false;
  if (!s.has_mag) {
    sample_flags_ |= kAhrsNoMag;
  } else if (state_.has_prev_mag && s.mag_s == state_.m_prev_s) {
    sample_flags_ |= kAhrsMagHeld;
  } else {
    m_b = mag_matrix_ * (s.mag_s - mag_offset_);
    mag_new = true;
  }
  if (s.has_mag) {
    state_.m_prev_s = s.mag_s;
    state_.has_prev_mag = true;
  }
  if (!state_.initialized) {
    initialize(f_b, mag_new ? &m_b : nullptr);
    sample_flags_ |= kAhrsInit;
    return output();
  }
  const double dt = s.dt_s;
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    sample_flags_ |= kAhrsTime | kAhrsInit * (state_.time_s < p.init_time_s);
    return output();
  }
  if (dt > p.max_dt_s) {
    // A gap: the rotation in between is unknown beyond what the current rate suggests.
    sample_flags_ |= kAhrsGap;
    const double extra = (w_b - state_.bias_b).norm() * dt + 0.01 * dt;
    for (int i = 0; i < 3; ++i) state_.P(i, i) += extra * extra;
  }
  strapdown(w_b, dt);
  acc_prefilter(f_b, dt);
  // Rest detection on the low-passed deviations.
  {
    const double a = alphas(dt).rest;
    state_.rest_acc_lp += a * (f_b - state_.rest_acc_lp);
    state_.rest_gyro_dev2 += a * ((w_b - state_.bias_b).squaredNorm() - state_.rest_gyro_dev2);
    state_.rest_acc_dev2 += a * ((f_b - state_.rest_acc_lp).squaredNorm() - state_.rest_acc_dev2);
    const bool still = state_.rest_gyro_dev2 < p.rest_gyro_rad_s * p.rest_gyro_rad_s &&
                       state_.rest_acc_dev2 < p.rest_acc_m_s2 * p.rest_acc_m_s2;
    state_.rest_time_s = still ? state_.rest_time_s + dt : 0.0;
    if (state_.rest_time_s >= p.rest_time_s) {
      sample_flags_ |= kAhrsRest;
      state_.rest_gyro_sum += w_b * dt;
      state_.rest_sum_s += dt;
    }
  }
  state_.mag_elapsed_s += dt;
  if (mag_new) {
    state_.mag_pending = m_b;
    state_.has_mag_pending = true;
  }
  // Measurement updates once per epoch (update_interval_s): the low-passed gravity and the correlated
  // magnetometer errors carry no more information at a higher rate (their variances are scaled to the epoch).
  state_.epoch_s += dt;
  if (state_.epoch_s >= p.update_interval_s) {
    flush_propagation();
    acc_measurement(state_.epoch_s);
    if (state_.rest_sum_s > 0.0) {
      rest_update(state_.rest_gyro_sum / state_.rest_sum_s, state_.rest_sum_s);
      state_.rest_gyro_sum.setZero();
      state_.rest_sum_s = 0.0;
    }
    if (state_.has_mag_pending) {
      update_mag(state_.mag_pending, state_.mag_elapsed_s);
      state_.mag_elapsed_s = 0.0;
      state_.has_mag_pending = false;
    }
    state_.epoch_s = 0.0;
  }
  sample_flags_ |= state_.mag_flags;
  if (state_.time_s < p.init_time_s) sample_flags_ |= kAhrsInit;
  return output();
}

std::size_t AhrsFilter::update(std::span<const AhrsSample> in, std::span<AhrsOutput> out) noexcept {
  const std::size_t n = std::min(in.size(), out.size());
  for (std::size_t i = 0; i < n; ++i) out[i] = update(in[i]);
  return n;
}

}  // namespace maghead
