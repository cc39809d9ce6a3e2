// The AHRS (ahrs.hpp): flag names, settings validation, initialisation (levelling and compass), the output of a
// state.
#include "maghead/ahrs.hpp"

#include "ahrs_internal.hpp"
#include "fast_trig.hpp"  // the pipeline layer's atan2 (1e-11 rad), src/ahrs/CMakeLists.txt

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {

namespace {

constexpr const char* kFlagNames[kAhrsFlagCount] = {
    "init",    "rest",          "lin_acc",  "acc_rejected", "mag_rejected",   "mag_norm",
    "mag_dip", "mag_new_field", "mag_held", "no_mag",       "hard_iron",      "iron_unobservable",
    "gap",     "time",          "bad_row",  "iron_dropped", "passes_disagree"};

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

using detail::lowpass_alpha;

namespace {
AhrsFilter::Alphas make_alphas(const AhrsParams& p, double dt) noexcept {
  AhrsFilter::Alphas a{dt, lowpass_alpha(dt, p.acc_tau_s), lowpass_alpha(dt, p.rest_filter_tau_s), 1.0, 0.0, 0.0};
  if (p.acc_tau_s > 0.0) {
    // Bilinear transform of the Butterworth H(s) = wc^2 / (s^2 + sqrt(2) wc s + wc^2), wc = sqrt(2) / tau (its
    // group delay at DC is tau, as the first-order filter's), prewarped: c = tan(wc dt / 2).
    const double c = std::tan(0.5 * dt * std::sqrt(2.0) / p.acc_tau_s), c2 = c * c;
    const double d = c2 + std::sqrt(2.0) * c + 1.0;
    a.acc_b0 = c2 / d;
    a.acc_a1 = 2.0 * (c2 - 1.0) / d;
    a.acc_a2 = (c2 - std::sqrt(2.0) * c + 1.0) / d;
  }
  return a;
}
}  // namespace

const AhrsFilter::Alphas& AhrsFilter::alphas(double dt) noexcept {
  if (dt != alphas_.dt) alphas_ = make_alphas(settings_.params, dt);
  return alphas_;
}

const AhrsFilter::Alphas& AhrsFilter::epoch_alphas(double dt) noexcept {
  if (dt != epoch_alphas_.dt) epoch_alphas_ = make_alphas(settings_.params, dt);
  return epoch_alphas_;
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
  require_nonnegative(p.gyro_heading_scale_sigma, "gyro_heading_scale_sigma");
  require_nonnegative(p.mag_delay_s, "mag_delay_s");
  require_nonnegative(p.gyro_delay_s, "gyro_delay_s");
  // Beyond 0.1 s a constant rate no longer predicts a hand-held motion: that is no latency to extrapolate over.
  if (p.gyro_delay_s > 0.1) throw InputError("AHRS parameter gyro_delay_s: must be <= 0.1 s");
  require_nonnegative(p.acc_tau_s, "acc_tau_s");
  if (p.acc_lowpass_order != 1 && p.acc_lowpass_order != 2)
    throw InputError("AHRS parameter acc_lowpass_order: must be 1 or 2");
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
  require_nonnegative(p.rest_confirm_s, "rest_confirm_s");
  require_nonnegative(p.rest_gate_sigma, "rest_gate_sigma");
  require_nonnegative(p.smooth_consistency_s, "smooth_consistency_s");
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
  if (!is_axis_mapping(settings_.mag_axes.C_s_m)) throw InputError("AHRS mag_axes: C_s_m is not a signed permutation");

  acc_second_order_ = p.acc_lowpass_order == 2 && p.acc_tau_s > 0.0;
  mag_matrix_ = settings_.axes.C_b_s * settings_.mag_axes.C_s_m * settings_.calibration.W.inverse();
  mag_offset_ = settings_.calibration.hard_iron_s;
  declination_ = settings_.declination_rad;
  coeff_.q_theta_white = p.gyro_noise_rad_s_sqrt_hz * p.gyro_noise_rad_s_sqrt_hz;
  coeff_.q_theta_rate = p.gyro_scale_sigma * p.gyro_scale_sigma * p.gyro_scale_tau_s;
  coeff_.q_heading_rate = p.gyro_heading_scale_sigma * p.gyro_heading_scale_sigma * p.gyro_scale_tau_s;
  coeff_.q_bias = p.gyro_bias_rw_rad_s2_sqrt_hz * p.gyro_bias_rw_rad_s2_sqrt_hz;
  coeff_.acc_sigma2 = p.acc_sigma_rad * p.acc_sigma_rad;
  // The Butterworth low-pass's gain at the motion frequency, 1 / sqrt(1 + (f / f_c)^(2 n)): f_c = sqrt(2) /
  // (2 pi tau) for the second order, 1 / (2 pi tau) for the first; no low-pass (tau 0) passes everything. So
  // that a changed acc_tau_s keeps the model consistent (with the old fixed 0.0056 and tau 0, BROAD's motion was
  // taken as gravity: 34 deg of heading error).
  double lin_frac = 1.0;
  if (p.acc_tau_s > 0.0) {
    const int n = p.acc_lowpass_order;
    const double f_c = (n == 2 ? std::sqrt(2.0) : 1.0) / (2.0 * kPi * p.acc_tau_s);
    lin_frac = 1.0 / std::sqrt(1.0 + std::pow(detail::kMotionHz / f_c, 2.0 * n));
  }
  coeff_.acc_lin_frac = p.acc_lin_gain * lin_frac;
  reset();
}

namespace {
constexpr AhrsParamField kParamFields[] = {
    {"gyro_noise_rad_s_sqrt_hz", &AhrsParams::gyro_noise_rad_s_sqrt_hz},
    {"gyro_bias_rw_rad_s2_sqrt_hz", &AhrsParams::gyro_bias_rw_rad_s2_sqrt_hz},
    {"gyro_bias_sigma0_rad_s", &AhrsParams::gyro_bias_sigma0_rad_s},
    {"gyro_scale_sigma", &AhrsParams::gyro_scale_sigma},
    {"gyro_scale_tau_s", &AhrsParams::gyro_scale_tau_s},
    {"gyro_heading_scale_sigma", &AhrsParams::gyro_heading_scale_sigma},
    {"acc_tau_s", &AhrsParams::acc_tau_s},
    {"acc_sigma_rad", &AhrsParams::acc_sigma_rad},
    {"acc_lin_gain", &AhrsParams::acc_lin_gain},
    {"acc_rate_gain_s", &AhrsParams::acc_rate_gain_s},
    {"acc_reject_rel", &AhrsParams::acc_reject_rel},
    {"gravity_m_s2", &AhrsParams::gravity_m_s2},
    {"mag_heading_sigma_rad", &AhrsParams::mag_heading_sigma_rad},
    {"mag_corr_time_s", &AhrsParams::mag_corr_time_s},
    {"mag_vector_sigma_rel", &AhrsParams::mag_vector_sigma_rel},
    {"mag_norm_tol", &AhrsParams::mag_norm_tol},
    {"mag_dip_tol_rad", &AhrsParams::mag_dip_tol_rad},
    {"mag_new_field_s", &AhrsParams::mag_new_field_s},
    {"mag_iron_rw_rel", &AhrsParams::mag_iron_rw_rel},
    {"mag_iron_open_rel", &AhrsParams::mag_iron_open_rel},
    {"mag_iron_rotation_rad", &AhrsParams::mag_iron_rotation_rad},
    {"mag_iron_open_after_s", &AhrsParams::mag_iron_open_after_s},
    {"mag_bias_gain", &AhrsParams::mag_bias_gain},
    {"mag_lag_s", &AhrsParams::mag_lag_s},
    {"mag_delay_s", &AhrsParams::mag_delay_s},
    {"gyro_delay_s", &AhrsParams::gyro_delay_s},
    {"mag_iron_observable_rel", &AhrsParams::mag_iron_observable_rel},
    {"mag_reference_time_s", &AhrsParams::mag_reference_time_s},
    {"rest_gyro_rad_s", &AhrsParams::rest_gyro_rad_s},
    {"rest_acc_m_s2", &AhrsParams::rest_acc_m_s2},
    {"rest_time_s", &AhrsParams::rest_time_s},
    {"rest_filter_tau_s", &AhrsParams::rest_filter_tau_s},
    {"rest_confirm_s", &AhrsParams::rest_confirm_s},
    {"rest_gate_sigma", &AhrsParams::rest_gate_sigma},
    {"smooth_consistency_s", &AhrsParams::smooth_consistency_s},
    {"init_tilt_sigma_rad", &AhrsParams::init_tilt_sigma_rad},
    {"init_heading_sigma_rad", &AhrsParams::init_heading_sigma_rad},
    {"init_time_s", &AhrsParams::init_time_s},
    {"max_dt_s", &AhrsParams::max_dt_s},
    {"update_interval_s", &AhrsParams::update_interval_s},
};
}  // namespace

std::span<const AhrsParamField> ahrs_param_fields() noexcept { return kParamFields; }

void set_ahrs_param(AhrsParams& params, std::string_view name, double value) {
  if (name == "acc_lowpass_order") {
    if (value != 1.0 && value != 2.0) throw InputError("AHRS parameter acc_lowpass_order: must be 1 or 2");
    params.acc_lowpass_order = int(value);
    return;
  }
  for (const AhrsParamField& f : kParamFields)
    if (name == f.name) {
      params.*(f.member) = value;
      return;
    }
  throw InputError("unknown AHRS parameter '" + std::string(name) + "' (docs/ahrs.md, Parameters)");
}

void AhrsFilter::reset() noexcept {
  state_ = AhrsState{};
  C_valid_ = false;
  if (settings_.reference.field_norm && settings_.reference.dip_rad) {
    state_.field_ref = *settings_.reference.field_norm;
    state_.dip_ref = *settings_.reference.dip_rad;
    state_.ref_known = true;
  }
  sample_flags_ = 0;
}

void AhrsFilter::set_state(const AhrsState& s) noexcept {
  state_ = s;
  state_.q_n_b.normalize();  // the propagation keeps a unit quaternion unit (detail::renormalized), given one
  C_valid_ = false;
  // The 6-state fast path (ahrs_internal.hpp) only while P's d_m rows are exactly zero.
  state_.iron_cov = s.iron_cov || s.iron_open || !s.P.bottomRows<3>().isZero(0.0);
}

void AhrsFilter::set_reference(double field_norm, double dip_rad) noexcept {
  state_.field_ref = field_norm;
  state_.dip_ref = dip_rad;
  state_.ref_known = true;
}

void AhrsFilter::set_references(std::optional<double> field_norm, std::optional<double> dip_rad) noexcept {
  if (!field_norm && !dip_rad) return;
  if (state_.ref_known || (field_norm && dip_rad)) {
    set_reference(field_norm.value_or(state_.field_ref), dip_rad.value_or(state_.dip_ref));
    state_.has_pending_norm = state_.has_pending_dip = false;
    return;
  }
  if (field_norm) state_.pending_norm = *field_norm;
  if (dip_rad) state_.pending_dip = *dip_rad;
  state_.has_pending_norm = state_.has_pending_norm || field_norm.has_value();
  state_.has_pending_dip = state_.has_pending_dip || dip_rad.has_value();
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
  state_.iron_cov = false;
  const double t2 = p.init_tilt_sigma_rad * p.init_tilt_sigma_rad;
  state_.P(0, 0) = t2;
  state_.P(1, 1) = t2;
  state_.P(2, 2) = heading_sigma * heading_sigma;
  const double b2 = p.gyro_bias_sigma0_rad_s * p.gyro_bias_sigma0_rad_s;
  for (int i = 3; i < 6; ++i) state_.P(i, i) = b2;
  // d_m: zero with zero covariance (the calibration is taken as given) until a disturbance opens it.
  C_valid_ = false;
  state_.acc_lp_n = state_.q_n_b * f_b;
  state_.rest_acc_lp = f_b;
  state_.initialized = true;
  state_.time_s = 0.0;
}

void AhrsFilter::restart_after_gap(const Vec3& f_b, const Vec3* m_b) noexcept {
  // What outlasts a gap: the gyro's bias (it drifts slowly; its covariance goes back to the prior), the field
  // references (the place's, learned or given) and the last magnetometer reading (held values stay held). The rest
  // starts again from this sample, as at the start: levelling, compass, a new low-pass, d_m closed.
  AhrsState fresh;
  fresh.bias_b = state_.bias_b;
  fresh.field_ref = state_.field_ref;
  fresh.dip_ref = state_.dip_ref;
  fresh.ref_known = state_.ref_known;
  fresh.ref_sum_norm = state_.ref_sum_norm;
  fresh.ref_sum_dip = state_.ref_sum_dip;
  fresh.ref_time_s = state_.ref_time_s;
  fresh.pending_norm = state_.pending_norm;
  fresh.pending_dip = state_.pending_dip;
  fresh.has_pending_norm = state_.has_pending_norm;
  fresh.has_pending_dip = state_.has_pending_dip;
  fresh.m_prev_s = state_.m_prev_s;
  fresh.has_prev_mag = state_.has_prev_mag;
  state_ = fresh;
  initialize(f_b, m_b);
}

AhrsOutput AhrsFilter::output() const noexcept {
  // The attitude covariance including the propagation not yet applied (first order: the noise of this epoch).
  Mat3 P_tt = state_.P.topLeftCorner<3, 3>();
  P_tt(0, 0) += state_.prop_q_theta;
  P_tt(1, 1) += state_.prop_q_theta;
  P_tt(2, 2) += state_.prop_q_heading;
  if (const double tau = settings_.params.gyro_delay_s; tau > 0.0 && state_.initialized) {
    // The attitude the latest sample gives is tau old: now's is it turned on by the last rate (the sample's rate
    // over its interval, the newest one known).
    return detail::ahrs_output(detail::extrapolated(state_.q_n_b, state_.rate_b, tau), P_tt, state_.bias_b,
                               declination_, sample_flags_);
  }
  return detail::ahrs_output(state_.q_n_b, C_n_b(), P_tt, state_.bias_b, declination_, sample_flags_);
}

namespace detail {
AhrsOutput ahrs_output(const Quat& q_n_b, const Mat3& P_tt, const Vec3& bias_b, double declination_rad,
                       std::uint32_t flags) noexcept {
  return ahrs_output(q_n_b, q_n_b.toRotationMatrix(), P_tt, bias_b, declination_rad, flags);
}

AhrsOutput ahrs_output(const Quat& q_n_b, const Mat3& C, const Mat3& P_tt, const Vec3& bias_b, double declination_rad,
                       std::uint32_t flags) noexcept {
  AhrsOutput o;
  Quat q = q_n_b;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  o.q_n_b = q;
  // Euler angles of C_b_n = C^T (conventions.hpp): roll = atan2(C32, C33), pitch = -asin(C31), yaw = atan2(C21, C11)
  // in C_n_b indices.
  // pitch = -asin(C31) = atan2(-C31, sqrt(C32^2 + C33^2)), the better-conditioned form near +-90 deg.
  o.roll_rad = detail::fast_atan2(C(2, 1), C(2, 2));
  o.pitch_rad = detail::fast_atan2(-C(2, 0), std::sqrt(C(2, 1) * C(2, 1) + C(2, 2) * C(2, 2)));
  const double yaw = detail::fast_atan2(C(1, 0), C(0, 0));  // [-pi, pi]
  o.true_heading_rad = yaw < 0.0 ? yaw + 2 * kPi : yaw;
  if (o.true_heading_rad >= 2 * kPi) o.true_heading_rad = 0.0;
  o.declination_rad = declination_rad;
  o.magnetic_heading_rad = wrap_heading_rad(o.true_heading_rad - declination_rad);
  o.heading_sigma_rad = std::sqrt(std::max(0.0, P_tt(2, 2)));
  o.inclination_sigma_rad = std::sqrt(std::max(0.0, P_tt(0, 0) + P_tt(1, 1)));
  o.gyro_bias_b = bias_b;
  o.flags = flags;
  return o;
}
}  // namespace detail

}  // namespace maghead
