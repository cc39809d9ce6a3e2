// The VQF peer (see vqf_peer.hpp for what it is and where the equations come from).
#include "vqf_peer.hpp"

#include <algorithm>
#include <cmath>

namespace vqf_peer {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Quaternion mul(const Quaternion& a, const Quaternion& b) noexcept {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1], a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

void normalize(Quaternion& q) noexcept {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (n > 0)
    for (double& c : q) c /= n;
}

// v' = q v q*, through the rotation matrix of q.
std::array<double, 3> rotate(const Quaternion& q, const double* v) noexcept {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {(1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y - w * z) * v[1] + 2 * (x * z + w * y) * v[2],
          2 * (x * y + w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z - w * x) * v[2],
          2 * (x * z - w * y) * v[0] + 2 * (y * z + w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2]};
}

double norm3(const double* v) noexcept { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

double wrap_pi(double a) noexcept {
  if (a > kPi) return a - 2 * kPi;
  if (a < -kPi) return a + 2 * kPi;
  return a;
}

// First-order gain of time constant tau at sampling time ts (tau < 0: off, tau = 0: no filtering).
double gain_from_tau(double tau, double ts) noexcept {
  if (tau < 0) return 0.0;
  if (tau == 0) return 1.0;
  return 1.0 - std::exp(-ts / tau);
}

// 3x3 row-major helpers for the bias Kalman filter.
using M3 = std::array<double, 9>;
M3 mat_mul(const M3& a, const M3& b) noexcept {
  M3 c{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j)
      c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
  return c;
}
M3 transpose(const M3& a) noexcept { return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]}; }
M3 inverse(const M3& a) noexcept {
  const double c0 = a[4] * a[8] - a[5] * a[7], c1 = a[5] * a[6] - a[3] * a[8], c2 = a[3] * a[7] - a[4] * a[6];
  const double det = a[0] * c0 + a[1] * c1 + a[2] * c2;
  const double s = det != 0 ? 1.0 / det : 0.0;
  return {c0 * s, (a[2] * a[7] - a[1] * a[8]) * s, (a[1] * a[5] - a[2] * a[4]) * s,
          c1 * s, (a[0] * a[8] - a[2] * a[6]) * s, (a[2] * a[3] - a[0] * a[5]) * s,
          c2 * s, (a[1] * a[6] - a[0] * a[7]) * s, (a[0] * a[4] - a[1] * a[3]) * s};
}

}  // namespace

template <std::size_t N>
void LowPass<N>::setup(double tau_s, double ts_s) noexcept {
  tau = tau_s;
  ts = ts_s;
  // Butterworth, cut-off chosen so that the non-oscillating part of the step response has time constant tau:
  // f_c = sqrt(2) / (2 pi tau); bilinear transform with pre-warping.
  const double fc = std::sqrt(2.0) / (2.0 * kPi * tau);
  const double c = std::tan(kPi * fc * ts);
  const double d = c * c + std::sqrt(2.0) * c + 1.0;
  b0 = c * c / d;
  b1 = 2 * b0;
  b2 = b0;
  a1 = 2 * (c * c - 1) / d;
  a2 = (1 - std::sqrt(2.0) * c + c * c) / d;
}

template <std::size_t N>
void LowPass<N>::step(double* x) noexcept {
  if (!running) {
    ++count;
    for (std::size_t i = 0; i < N; ++i) {
      sum[i] += x[i];
      x[i] = sum[i] / double(count);
    }
    if (double(count) * ts >= tau) {
      // Steady state for a constant input x: y = x in both state equations.
      for (std::size_t i = 0; i < N; ++i) z[i] = {x[i] * (1 - b0), x[i] * (b2 - a2)};
      running = true;
    }
    return;
  }
  for (std::size_t i = 0; i < N; ++i) {
    const double y = b0 * x[i] + z[i][0];
    z[i][0] = b1 * x[i] - a1 * y + z[i][1];
    z[i][1] = b2 * x[i] - a2 * y;
    x[i] = y;
  }
}

template struct LowPass<2>;
template struct LowPass<3>;
template struct LowPass<9>;

Vqf::Vqf(double ts_s, const Params& params) noexcept : p_(params), ts_(ts_s) {
  acc_lp_.setup(p_.tau_acc_s, ts_);
  r_lp_.setup(p_.tau_acc_s, ts_);
  bias_lp_.setup(p_.tau_acc_s, ts_);
  rest_gyr_lp_.setup(p_.rest_filter_tau_s, ts_);
  rest_acc_lp_.setup(p_.rest_filter_tau_s, ts_);
  norm_dip_lp_.setup(p_.mag_current_tau_s, ts_);
  k_mag_ = gain_from_tau(p_.tau_mag_s, ts_);
  k_mag_ref_ = gain_from_tau(p_.mag_ref_tau_s, ts_);
  // The bias filter works in units of (0.01 deg/s)^2 for its variances (the gain is unit-free).
  bias_p0_ = std::pow(p_.bias_sigma_init_deg_s * 100.0, 2);
  bias_v_ = std::pow(0.1 * 100.0, 2) * ts_ / p_.bias_forgetting_time_s;
  // Measurement variances chosen so that the steady state of P + V with that measurement is sigma^2.
  const double p_motion = std::pow(p_.bias_sigma_motion_deg_s * 100.0, 2);
  bias_motion_w_ = p_motion * p_motion / bias_v_ + p_motion;
  bias_vertical_w_ = bias_motion_w_ / std::max(p_.bias_vertical_forgetting_factor, 1e-10);
  const double p_rest = std::pow(p_.bias_sigma_rest_deg_s * 100.0, 2);
  bias_rest_w_ = p_rest * p_rest / bias_v_ + p_rest;
  bias_p_ = {bias_p0_, 0, 0, 0, bias_p0_, 0, 0, 0, bias_p0_};
  mag_reject_t_ = p_.mag_max_rejection_time_s;
}

Quaternion Vqf::quat6d() const noexcept { return mul(q_acc_, q_gyr_); }

Quaternion Vqf::quat9d() const noexcept {
  const Quaternion q = quat6d();
  const Quaternion turn{std::cos(delta_ / 2), 0, 0, std::sin(delta_ / 2)};
  return mul(turn, q);
}

void Vqf::update(const double* gyr, const double* acc, const double* mag) noexcept {
  update_gyr(gyr);
  update_acc(acc);
  if (mag) update_mag(mag);
}

void Vqf::update_gyr(const double* gyr) noexcept {
  if (p_.rest_bias_est || p_.mag_dist_rejection) {
    rest_gyr_out_ = {gyr[0], gyr[1], gyr[2]};
    rest_gyr_lp_.step(rest_gyr_out_.data());
    double dev = 0.0;
    bool over_clip = false;
    for (int i = 0; i < 3; ++i) {
      dev += std::pow(gyr[i] - rest_gyr_out_[i], 2);
      over_clip = over_clip || std::abs(rest_gyr_out_[i]) > p_.bias_clip_deg_s * kDeg;
    }
    if (dev >= std::pow(p_.rest_th_gyr_deg_s * kDeg, 2) || over_clip) {
      rest_t_ = 0.0;
      rest_ = false;
    }
  }
  const double w[3] = {gyr[0] - bias_[0], gyr[1] - bias_[1], gyr[2] - bias_[2]};
  const double n = norm3(w);
  if (n > 1e-300) {
    const double half = n * ts_ / 2, s = std::sin(half) / n;
    q_gyr_ = mul(q_gyr_, Quaternion{std::cos(half), s * w[0], s * w[1], s * w[2]});
    normalize(q_gyr_);
  }
}

void Vqf::update_acc(const double* acc) noexcept {
  if (acc[0] == 0.0 && acc[1] == 0.0 && acc[2] == 0.0) return;
  if (p_.rest_bias_est) {
    rest_acc_out_ = {acc[0], acc[1], acc[2]};
    rest_acc_lp_.step(rest_acc_out_.data());
    double dev = 0.0;
    for (int i = 0; i < 3; ++i) dev += std::pow(acc[i] - rest_acc_out_[i], 2);
    if (dev >= p_.rest_th_acc_m_s2 * p_.rest_th_acc_m_s2) {
      rest_t_ = 0.0;
      rest_ = false;
    } else {
      rest_t_ += ts_;
      if (rest_t_ >= p_.rest_min_t_s) rest_ = true;
    }
  }
  // Low-pass in the gyro-integrated (almost inertial) frame, then into the 6D frame.
  acc_lp_out_ = rotate(q_gyr_, acc);
  acc_lp_.step(acc_lp_out_.data());
  std::array<double, 3> a = rotate(q_acc_, acc_lp_out_.data());
  const double an = norm3(a.data());
  for (double& c : a) c /= an;
  // The shortest rotation taking a onto +z.
  const double qw = std::sqrt((a[2] + 1) / 2);
  const Quaternion corr = qw > 1e-6 ? Quaternion{qw, 0.5 * a[1] / qw, -0.5 * a[0] / qw, 0} : Quaternion{0, 1, 0, 0};
  q_acc_ = mul(corr, q_acc_);
  normalize(q_acc_);
  if (p_.motion_bias_est || p_.rest_bias_est) bias_update(a.data());
}

void Vqf::bias_update(const double* a) noexcept {
  const double clip = p_.bias_clip_deg_s * kDeg;
  const Quaternion q = quat6d();
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  M3 R{1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
       2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
       2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
  // R b (horizontal part) and R low-passed like the accelerometer, so that the model matches the measurement.
  double rb[2] = {R[0] * bias_[0] + R[1] * bias_[1] + R[2] * bias_[2],
                  R[3] * bias_[0] + R[4] * bias_[1] + R[5] * bias_[2]};
  r_lp_.step(R.data());
  bias_lp_.step(rb);
  double e[3] = {0, 0, 0};
  double wv[3] = {-1, -1, -1};
  if (rest_ && p_.rest_bias_est) {
    for (int i = 0; i < 3; ++i) e[i] = rest_gyr_out_[i] - bias_[i];
    R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    wv[0] = wv[1] = wv[2] = bias_rest_w_;
  } else if (p_.motion_bias_est) {
    // The inclination correction expressed as an angular rate (x: -a_y / Ts, y: a_x / Ts), vertical: 0.
    e[0] = -a[1] / ts_ + rb[0] - (R[0] * bias_[0] + R[1] * bias_[1] + R[2] * bias_[2]);
    e[1] = a[0] / ts_ + rb[1] - (R[3] * bias_[0] + R[4] * bias_[1] + R[5] * bias_[2]);
    e[2] = -(R[6] * bias_[0] + R[7] * bias_[1] + R[8] * bias_[2]);
    wv[0] = wv[1] = bias_motion_w_;
    wv[2] = bias_vertical_w_;
  } else {
    wv[0] = -1;
  }
  // Prediction: the variance grows until it reaches the initial one.
  for (int i : {0, 4, 8})
    if (bias_p_[i] < bias_p0_) bias_p_[i] += bias_v_;
  if (wv[0] < 0) return;
  for (double& c : e) c = std::clamp(c, -clip, clip);
  const M3 Rt = transpose(R);
  M3 S = mat_mul(R, mat_mul(bias_p_, Rt));
  S[0] += wv[0];
  S[4] += wv[1];
  S[8] += wv[2];
  const M3 K = mat_mul(bias_p_, mat_mul(Rt, inverse(S)));
  for (std::size_t i = 0; i < 3; ++i) bias_[i] += K[3 * i] * e[0] + K[3 * i + 1] * e[1] + K[3 * i + 2] * e[2];
  const M3 KRP = mat_mul(K, mat_mul(R, bias_p_));
  for (int i = 0; i < 9; ++i) bias_p_[i] -= KRP[i];
  for (double& c : bias_) c = std::clamp(c, -clip, clip);
}

void Vqf::update_mag(const double* mag) noexcept {
  if (mag[0] == 0.0 && mag[1] == 0.0 && mag[2] == 0.0) return;
  const std::array<double, 3> m = rotate(quat6d(), mag);
  if (p_.mag_dist_rejection) {
    const double n = norm3(m.data());
    double nd[2] = {n, -std::asin(m[2] / n)};
    if (p_.mag_current_tau_s > 0) norm_dip_lp_.step(nd);
    const double dip_th = p_.mag_dip_th_deg * kDeg;
    if (std::abs(nd[0] - mag_ref_norm_) < p_.mag_norm_th * mag_ref_norm_ && std::abs(nd[1] - mag_ref_dip_) < dip_th) {
      mag_undisturbed_t_ += ts_;
      if (mag_undisturbed_t_ >= p_.mag_min_undisturbed_time_s) {
        mag_dist_ = false;
        mag_ref_norm_ += k_mag_ref_ * (nd[0] - mag_ref_norm_);
        mag_ref_dip_ += k_mag_ref_ * (nd[1] - mag_ref_dip_);
      }
    } else {
      mag_undisturbed_t_ = 0.0;
      mag_dist_ = true;
    }
    // A new field: consistent readings while rotating, for long enough.
    if (std::abs(nd[0] - mag_cand_norm_) < p_.mag_norm_th * mag_cand_norm_ &&
        std::abs(nd[1] - mag_cand_dip_) < dip_th) {
      if (norm3(rest_gyr_out_.data()) >= p_.mag_new_min_gyr_deg_s * kDeg) mag_cand_t_ += ts_;
      mag_cand_norm_ += k_mag_ref_ * (nd[0] - mag_cand_norm_);
      mag_cand_dip_ += k_mag_ref_ * (nd[1] - mag_cand_dip_);
      if (mag_dist_ &&
          (mag_cand_t_ >= p_.mag_new_time_s || (mag_ref_norm_ == 0.0 && mag_cand_t_ >= p_.mag_new_first_time_s))) {
        mag_ref_norm_ = mag_cand_norm_;
        mag_ref_dip_ = mag_cand_dip_;
        mag_dist_ = false;
        mag_undisturbed_t_ = p_.mag_min_undisturbed_time_s;
      }
    } else {
      mag_cand_t_ = 0.0;
      mag_cand_norm_ = nd[0];
      mag_cand_dip_ = nd[1];
    }
  }
  // Heading disagreement: the field's azimuth from +y (north) towards +x, against delta.
  const double dis = wrap_pi(std::atan2(m[0], m[1]) - delta_);
  double k = k_mag_;
  if (p_.mag_dist_rejection) {
    if (mag_dist_) {
      if (mag_reject_t_ <= p_.mag_max_rejection_time_s) {
        mag_reject_t_ += ts_;
        k = 0.0;
      } else {
        k /= p_.mag_rejection_factor;
      }
    } else {
      mag_reject_t_ = std::max(mag_reject_t_ - p_.mag_rejection_factor * ts_, 0.0);
    }
  }
  // Fast start: the gain is at least 1/n for the n-th sample until 1/n falls below Ts / tauMag.
  if (k_mag_init_ != 0.0) {
    k = std::max(k, k_mag_init_);
    k_mag_init_ = k_mag_init_ / (k_mag_init_ + 1);
    if (k_mag_init_ * p_.tau_mag_s < ts_) k_mag_init_ = 0.0;
  }
  delta_ = wrap_pi(delta_ + k * dis);
}

}  // namespace vqf_peer
