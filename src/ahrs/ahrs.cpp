// The error-state Kalman filter of ahrs.hpp: strapdown, covariance propagation, accelerometer and rest updates,
// the per-sample driver. Error state x = (delta_theta (NED), delta_b_g (body), delta_d_m (body)).
#include "maghead/ahrs.hpp"

#include "ahrs_internal.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "maghead/conventions.hpp"

namespace maghead {

using detail::lowpass_alpha;
using detail::Mat9;
using detail::quat_exp;
using detail::sub_outer;
using detail::Vec9;

namespace {
// One step of the accelerometer's low-pass on x (a vector or a matrix, entrywise): second order (transposed direct
// form II, states s1, s2) or first order (alpha = al.acc); y is the output.
template <class V>
void lowpass_step(bool second, const AhrsFilter::Alphas& al, const V& x, V& y, V& s1, V& s2) noexcept {
  if (second) {
    y = al.acc_b0 * x + s1;
    s1 = 2.0 * al.acc_b0 * x - al.acc_a1 * y + s2;
    s2 = al.acc_b0 * x - al.acc_a2 * y;
  } else {
    y += al.acc * (x - y);
  }
}

// The second-order states at the steady state of output y (a constant input y).
template <class V>
void prime_lowpass(const AhrsFilter::Alphas& al, const V& y, V& s1, V& s2) noexcept {
  s1 = (1.0 - al.acc_b0) * y;
  s2 = (al.acc_b0 - al.acc_a2) * y;
}
}  // namespace

void AhrsFilter::correct(const Vec9& dx) noexcept {
  const Vec3 dth = dx.head<3>();
  const Quat dq = quat_exp(dth);
  state_.q_n_b = detail::renormalized(dq * state_.q_n_b);
  C_valid_ = false;
  // The low-pass and its states turn with the estimate (one rotation matrix for the three vectors), and by what the
  // bias correction changes in their history: the window was integrated with the old bias, and had the estimate
  // used the new one, each past attitude would differ from now's by (A(t) - A(s)) db (A the integral of C_n_b,
  // acc_measurement_n); low-passed, (lag_A - lowpass(lag_A)) db. Left in, the measurement would show the corrected
  // bias's drift again at every epoch: with a nearly exact accelerometer (gain near 1) the loop was unstable.
  const Vec3 phi = (state_.lag_A - state_.lag_lp) * dx.segment<3>(3);
  const Mat3 R = (quat_exp(phi) * dq).toRotationMatrix();
  state_.acc_lp_n = R * state_.acc_lp_n;
  if (acc_second_order_) {
    state_.acc_lp_s1_n = R * state_.acc_lp_s1_n;
    state_.acc_lp_s2_n = R * state_.acc_lp_s2_n;
  }
  state_.bias_b += dx.segment<3>(3);
  state_.iron_b += dx.tail<3>();
}

const Mat3& AhrsFilter::C_n_b() const noexcept {
  if (!C_valid_) {
    C_n_b_ = state_.q_n_b.toRotationMatrix();
    C_valid_ = true;
  }
  return C_n_b_;
}

void AhrsFilter::strapdown(const Vec3& w_b, double dt) noexcept {
  const Vec3 w = w_b - state_.bias_b;
  state_.rate_b = w;
  // Error propagation: d(delta_theta)/dt = -C_n_b delta_b_g (+ noise); bias and iron are random walks. Each step is
  // F_k = I + N_k with N_k = [[0, -A_k, 0], 0, 0], A_k = C_n_b dt; N_j N_k = 0, so the product over an epoch is
  // exactly I + sum N_k: the sum of A_k and of the noise is applied to P once per epoch (flush_propagation).
  state_.prop_A += C_n_b() * dt;
  const double w2 = w.squaredNorm();
  const double q_white = coeff_.q_theta_white * state_.gyro_noise_scale2;
  state_.prop_q_theta += (q_white + coeff_.q_theta_rate * w2) * dt;
  state_.prop_q_heading += (q_white + coeff_.q_heading_rate * w2) * dt;
  state_.prop_dt += dt;
  state_.q_n_b = detail::renormalized(state_.q_n_b * quat_exp(w * dt));
  C_valid_ = false;
  const double a = alphas(dt).acc, wn = std::sqrt(w2);
  state_.rate_lp += a * (wn - state_.rate_lp);
  if (state_.iron_open) state_.iron_rotation_rad += wn * dt;
  state_.time_s += dt;
}

void AhrsFilter::flush_propagation() noexcept {
  if (!(state_.prop_dt > 0.0)) return;
  if (state_.iron_cov)
    flush_propagation_n<9>();
  else
    flush_propagation_n<6>();
}

template <int N>
void AhrsFilter::flush_propagation_n() noexcept {
  Mat9& P = state_.P;
  const Mat3& A = state_.prop_A;
  const Eigen::Matrix<double, 3, N> AP = A * P.block<3, N>(3, 0);  // A * [P_bt P_bb (P_bd)]
  P.topLeftCorner<3, N>() -= AP;
  P.topLeftCorner<N, 3>() -= AP.transpose();
  P.topLeftCorner<3, 3>() += AP.template middleCols<3>(3) * A.transpose();
  // The accelerometer's low-pass on the integral of C_n_b (the measurement model's lag, acc_measurement_n), once
  // per epoch: A is smooth, and the filter's cutoff (0.075 Hz) is far below the epoch rate (50 Hz). lag_A grows
  // with time (|entries| <= t): its rounding stays below 1e-9 rad of tilt over 10^7 s.
  state_.lag_A += A;
  if (acc_lowpass_starting()) {
    // The same running mean as acc_prefilter's at the start (per epoch).
    state_.lag_lp += (state_.prop_dt / state_.time_s) * (state_.lag_A - state_.lag_lp);
    if (acc_second_order_) prime_lowpass(epoch_alphas(state_.prop_dt), state_.lag_lp, state_.lag_s1, state_.lag_s2);
  } else {
    lowpass_step(acc_second_order_, epoch_alphas(state_.prop_dt), state_.lag_A, state_.lag_lp, state_.lag_s1,
                 state_.lag_s2);
  }
  const double dt = state_.prop_dt;
  const double q_b = coeff_.q_bias * dt;
  const double Fd = state_.ref_known ? state_.field_ref : 1.0;
  const double q_d =
      state_.iron_open ? settings_.params.mag_iron_rw_rel * settings_.params.mag_iron_rw_rel * Fd * Fd * dt : 0.0;
  P(2, 2) += state_.prop_q_heading - state_.prop_q_theta;
  for (int i = 0; i < 3; ++i) {
    P(i, i) += state_.prop_q_theta;
    P(i + 3, i + 3) += q_b;
    P(i + 6, i + 6) += q_d;
  }
  state_.prop_A.setZero();
  state_.prop_q_theta = 0.0;
  state_.prop_q_heading = 0.0;
  state_.prop_dt = 0.0;
}

void AhrsFilter::update_gyr(const Vec3& w_b, double dt) noexcept {
  strapdown(w_b, dt);
  flush_propagation();
}

void AhrsFilter::acc_prefilter(const Vec3& f_b, double dt) noexcept {
  const AhrsParams& p = settings_.params;
  const double g = p.gravity_m_s2;
  const Vec3 f_n = C_n_b() * f_b;
  // Linear acceleration as the estimate sees it: |f_n - (0, 0, -g)| (horizontal accelerations included).
  const double lin = std::sqrt(f_n.x() * f_n.x() + f_n.y() * f_n.y() + (f_n.z() + g) * (f_n.z() + g));
  if (lin > 0.05 * g) sample_flags_ |= kAhrsLinAcc;
  const Alphas& al = alphas(dt);
  state_.lin_acc_lp += al.acc * (lin - state_.lin_acc_lp);
  // Every sample enters the low-pass (back-and-forth accelerations average out only if all of them do).
  if (acc_lowpass_starting()) {
    // The first acc_tau_s after the initialisation: the running mean of the samples since then, with the
    // second-order states held at its steady state. Started from the first sample instead, the low-pass would
    // carry that one sample's error for about tau, and the filter, which weighs its first measurements most,
    // would keep it for a minute at rest (BROAD 15: 0.35 deg of tilt 8 s in, where the mean has 0.22).
    state_.acc_lp_n += std::min(1.0, dt / state_.time_s) * (f_n - state_.acc_lp_n);
    if (acc_second_order_) prime_lowpass(al, state_.acc_lp_n, state_.acc_lp_s1_n, state_.acc_lp_s2_n);
  } else {
    lowpass_step(acc_second_order_, al, f_n, state_.acc_lp_n, state_.acc_lp_s1_n, state_.acc_lp_s2_n);
  }
  // What is measured is the low-passed vector, so that is what is tested: one sample far from 1 g (a tap, a step
  // of fast translation) is averaged with the others like any acceleration; a low-passed magnitude away from g
  // (free fall, a sustained vertical acceleration, spinning) means the window holds no clean gravity.
  if (std::abs(state_.acc_lp_n.norm() - g) > p.acc_reject_rel * g) sample_flags_ |= kAhrsAccRejected;
}

void AhrsFilter::acc_measurement(double dt) noexcept {
  // dt: the time since the previous accelerometer measurement update (the epoch).
  const AhrsParams& p = settings_.params;
  const double g = p.gravity_m_s2;
  const double n = state_.acc_lp_n.norm();
  if (!(std::abs(n - g) <= p.acc_reject_rel * g)) return;
  const Vec3 u = state_.acc_lp_n / n;  // estimate-frame direction of the specific force, ideally (0, 0, -1)
  // Variance of one epoch: each error's variance times the number of epochs over which it is correlated, so that
  // each correlation time brings about one independent measurement. The accelerometer's own error (bias,
  // misalignment) passes the low-pass whole and is correlated over its window, 2 tau. What survives of a linear
  // acceleration or a centripetal one is an oscillation at the motion's frequency f (detail::kMotionHz, where the
  // low-pass's gain is taken, AhrsCoefficients::acc_lin_frac): it changes sign every half period and is correlated
  // over about 1 / (2 pi f).
  const double sl = coeff_.acc_lin_frac * state_.lin_acc_lp / g, sr = p.acc_rate_gain_s * state_.rate_lp;
  const double R = coeff_.acc_sigma2 * std::max(1.0, 2.0 * p.acc_tau_s / dt) +
                   (sl * sl + sr * sr) * std::max(1.0, detail::kMotionResidualCorrS / dt);
  if (state_.iron_cov)
    acc_measurement_n<9>(u, R);
  else
    acc_measurement_n<6>(u, R);
}

namespace {
// A scalar measurement z = sign * x_j + H_b . delta_b_g + noise (variance R) of error-state component j (and the
// bias): the update of dx (the corrections so far in this epoch, so that measurements are processed in sequence)
// and of P's leading N x N block.
template <int N>
void scalar_update(Mat9& P, Vec9& dx, int j, double sign, const Vec3& Hb, double z, double R) noexcept {
  Vec9 h = Vec9::Zero(), k = Vec9::Zero();
  h.head<N>() = sign * P.col(j).head<N>() + P.block<N, 3>(0, 3) * Hb;
  const double s = sign * h(j) + Hb.dot(h.segment<3>(3)) + R;
  k.head<N>() = h.head<N>() * (1.0 / s);  // one division
  dx += k * (z - sign * dx(j) - Hb.dot(dx.segment<3>(3)));
  sub_outer<N>(P, k, h);
}
}  // namespace

template <int N>
void AhrsFilter::acc_measurement_n(const Vec3& u, double R) noexcept {
  // z_N = delta_theta_E, z_E = -delta_theta_N (linearised (I - [delta_theta x]) (0, 0, -1)), of the low-passed
  // tilt: lowpass(delta_theta) = delta_theta + (lag_A - lowpass(lag_A)) delta_b_g (the bias error turned the
  // estimate over the filter's window: d delta_theta / dt = -C_n_b delta_b_g).
  // Without it (the tilt error taken as current) a bias error turning with the body is seen up to 90 deg late and
  // corrected sideways: in a 20 deg/s coning turn with a 0.6 deg/s bias (ahrs_test.cpp) the bias ends 3.3e-3 rad/s
  // off and the tilt 1.2 deg; with it, 6e-5 rad/s and 0.17 deg.
  Vec9 dx = Vec9::Zero();
  const Mat3 D = state_.lag_A - state_.lag_lp;
  scalar_update<N>(state_.P, dx, 1, 1.0, D.row(1).transpose(), u.x(), R);
  scalar_update<N>(state_.P, dx, 0, -1.0, -D.row(0).transpose(), u.y(), R);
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
  if (state_.iron_cov)
    rest_update_n<9>(w_b, dt);
  else
    rest_update_n<6>(w_b, dt);
}

template <int N>
void AhrsFilter::rest_update_n(const Vec3& w_b, double dt) noexcept {
  const double R = rest_reading_variance(dt);
  Vec9 dx = Vec9::Zero();
  const Vec3 z = w_b - state_.bias_b;
  for (int i = 0; i < 3; ++i) scalar_update<N>(state_.P, dx, 3 + i, 1.0, Vec3::Zero(), z(i), R);
  correct(dx);
}

double AhrsFilter::rest_reading_variance(double dt) const noexcept {
  // The variance of a rest epoch's mean rate over dt: the gyro's white noise (the parameter's, or the larger one
  // the rests measured) over dt, plus a floor of (1.7e-4 rad/s)^2 for residual motion (0.01 deg/s).
  return coeff_.q_theta_white * state_.gyro_noise_scale2 / std::max(dt, 1e-6) + 3e-8;
}

void AhrsFilter::reset_rest_window() noexcept {
  state_.rest_win_n = 0;
  state_.rest_win_sum.setZero();
  state_.rest_win_sq.setZero();
  state_.rest_gate_fail_s = 0.0;
}

std::optional<double> AhrsFilter::gyro_noise_at_rest() const noexcept {
  if (!(state_.rest_noise_dof > 0.0)) return std::nullopt;
  return std::sqrt(state_.rest_noise_m2 / state_.rest_noise_dof);
}

bool AhrsFilter::rest_epoch_steady(const Vec3& w_mean, double dt) noexcept {
  // At rest the gyro reads its bias. An epoch whose mean rate is further from the bias estimate than
  // rest_gate_sigma sigma is motion the detector has not caught yet: a turn whose rate rises from zero stays under
  // its 2 deg/s for seconds, and fused as bias readings those epochs took 0.15 deg/s of a simulated turn. Such an
  // epoch, and the ones still waiting for confirmation, are dropped. sigma per axis: sqrt(P_bb + the epoch's
  // variance), that variance the larger of the noise's (N_g^2 / T + the residual-motion floor) and the scatter of
  // this rest's accepted epochs (a gyro noisier than N_g does not fail every epoch). Failures that persist for
  // kHoldS are no onset (the detector would have ended the rest): the bias itself has moved, and is measured again.
  constexpr int kMinEpochs = 10;
  constexpr double kHoldS = 5.0;
  constexpr double kNoiseDof = 300.0;  // 100 epochs (2 s) of rest on 3 axes: the noise to about 6 %
  auto& st = state_;
  const double k = settings_.params.rest_gate_sigma;
  if (k <= 0.0) return true;
  const double n = st.rest_win_n;
  const double R = rest_reading_variance(dt);
  bool steady = true;
  for (int i = 0; i < 3 && steady; ++i) {
    double var = R;
    if (st.rest_win_n >= kMinEpochs) {
      const double mean = st.rest_win_sum(i) / n;
      var = std::max(R, st.rest_win_sq(i) / n - mean * mean);
    }
    const double z = w_mean(i) - st.bias_b(i);
    steady = z * z <= k * k * (st.P(3 + i, 3 + i) + var);
  }
  if (steady) {
    st.rest_gate_fail_s = 0.0;
  } else {
    st.rest_gate_fail_s += dt;
    if (st.rest_gate_fail_s < kHoldS) return false;
    reset_rest_window();  // the bias moved: the rest starts over from this epoch (its scatter is about the new bias)
  }
  // The gyro's noise as the rest shows it, from the differences of consecutive rest epochs (each epoch mean
  // scatters by N^2 / T; a difference by twice that, and the slow tail of a motion or a drifting bias cancels in
  // it), pooled over rests and axes. A gyro noisier than gyro_noise_rad_s_sqrt_hz says so here, and its noise then
  // enters the propagation and the rest readings (never below the parameter), so that the filter neither
  // over-trusts the gyro nor reports a sigma too small for it.
  if (st.rest_win_n > 0) {
    st.rest_noise_m2 += 0.5 * (w_mean - st.rest_prev_epoch).squaredNorm() * dt;
    st.rest_noise_dof += 3.0;
    if (st.rest_noise_dof >= kNoiseDof) {
      const double scale2 = std::max(1.0, st.rest_noise_m2 / st.rest_noise_dof / coeff_.q_theta_white);
      if (scale2 > st.gyro_noise_scale2) {
        // The bias's covariance came from rest readings weighed with the smaller noise: it is as much too small
        // (P_bb -> D P_bb D, D = sqrt of the ratio on the bias rows and columns; a congruence keeps P positive).
        const double r = std::sqrt(scale2 / st.gyro_noise_scale2);
        st.P.middleRows<3>(3) *= r;
        st.P.middleCols<3>(3) *= r;
      }
      st.gyro_noise_scale2 = scale2;
    }
  }
  st.rest_prev_epoch = w_mean;
  st.rest_win_sum += w_mean;
  st.rest_win_sq += w_mean.cwiseProduct(w_mean);
  ++st.rest_win_n;
  return true;
}

void AhrsFilter::confirm_rest() noexcept {
  // This epoch's rest integral enters the ring; the oldest is fused once it is rest_confirm_s old and rest held.
  auto& ring = state_.rest_ring;
  const int cap = kAhrsRestRing;
  const int need = std::min(
      cap - 1, int(std::ceil(settings_.params.rest_confirm_s / std::max(settings_.params.update_interval_s, 1e-3))));
  const int tail = (state_.rest_ring_head + state_.rest_ring_count) % cap;
  ring[tail] << state_.rest_gyro_sum, state_.rest_sum_s;
  ++state_.rest_ring_count;
  while (state_.rest_ring_count > need) {
    const Eigen::Vector4d& e = ring[state_.rest_ring_head];
    rest_update(e.head<3>() / e.w(), e.w());
    state_.rest_ring_head = (state_.rest_ring_head + 1) % cap;
    --state_.rest_ring_count;
  }
}

Quat AhrsFilter::delayed_attitude(double delay_s) const noexcept {
  // The newest attitude at least delay_s - dt / 2 old (the nearest sample), or the oldest one kept.
  int j = state_.att_head;
  double age = 0.0;
  for (int k = 1; k < state_.att_count; ++k) {
    const double dt = state_.att_dt[j];
    if (age + 0.5 * dt >= delay_s) break;
    age += dt;
    j = (j + kAhrsAttitudeRing - 1) % kAhrsAttitudeRing;
  }
  return state_.att_count > 0 ? state_.att_ring[j] : state_.q_n_b;
}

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
    if (!(extra <= detail::kGapRestartRad)) {
      restart_after_gap(f_b, mag_new ? &m_b : nullptr);
      sample_flags_ |= kAhrsInit;
      return output();
    }
    for (int i = 0; i < 3; ++i) state_.P(i, i) += extra * extra;
  }
  strapdown(w_b, dt);
  if (p.mag_delay_s > 0.0) {
    state_.att_head = (state_.att_head + 1) % kAhrsAttitudeRing;
    state_.att_ring[state_.att_head] = state_.q_n_b;
    state_.att_dt[state_.att_head] = dt;
    state_.att_count = std::min(state_.att_count + 1, kAhrsAttitudeRing);
  }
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
    if (!still) {  // the last epochs' "rest" may already have been motion
      state_.rest_ring_count = 0;
      reset_rest_window();
    }
    if (state_.rest_time_s >= p.rest_time_s) {
      sample_flags_ |= kAhrsRest;
      state_.rest_gyro_sum += w_b * dt;
      state_.rest_sum_s += dt;
    }
  }
  state_.mag_elapsed_s += dt;
  if (mag_new) {
    state_.mag_pending = m_b;
    state_.mag_pending_q = p.mag_delay_s > 0.0 ? delayed_attitude(p.mag_delay_s) : state_.q_n_b;
    state_.has_mag_pending = true;
  }
  // Measurement updates once per epoch (update_interval_s): the low-passed gravity and the correlated
  // magnetometer errors carry no more information at a higher rate (their variances are scaled to the epoch).
  state_.epoch_s += dt;
  if (state_.epoch_s >= p.update_interval_s) {
    flush_propagation();
    acc_measurement(state_.epoch_s);
    if (state_.rest_sum_s > 0.0) {
      if (rest_epoch_steady(state_.rest_gyro_sum / state_.rest_sum_s, state_.rest_sum_s))
        confirm_rest();
      else
        state_.rest_ring_count = 0;  // motion after all: this epoch and the waiting ones are no bias readings
      state_.rest_gyro_sum.setZero();
      state_.rest_sum_s = 0.0;
    }
    if (state_.has_mag_pending) {
      // Against the attitude when the sample arrived: fused at the epoch's end, it would otherwise be compared
      // with an attitude up to an epoch later (and, in the smoother's backward pass, earlier). The propagation was
      // flushed at the start of the epoch.
      mag_update_at(state_.mag_pending, state_.mag_elapsed_s, state_.mag_pending_q);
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
