// The magnetometer updates of the AHRS (ahrs.hpp): disturbance checks against the reference norm and dip, the
// heading-only azimuth update, and the hard-iron change d_m learned through rotation.
#include "maghead/ahrs.hpp"

#include "ahrs_internal.hpp"
#include "fast_trig.hpp"  // the pipeline layer's atan2 (1e-11 rad), src/ahrs/CMakeLists.txt

#include <algorithm>
#include <cmath>
#include <limits>

#include "maghead/conventions.hpp"

namespace maghead {

using detail::joseph_update;
using detail::lowpass_alpha;
using detail::Mat9;
using detail::quat_exp;
using detail::Vec9;

namespace {
// While d_m is being learned, the heading is fused only when the body-fixed hypothesis fits the data (mean
// normalised innovation below 3 x its expected 3); an environmental field seen from a turning body does not.
constexpr double kIronNisMax = 9.0;
// ... and frozen (learned) only below 2 x: an offset still moving (a magnet being brought in) can pass the first
// test for a moment; learned there, it would stop explaining the field as soon as the magnet settled.
constexpr double kIronNisLearn = 6.0;

// d_m's variance per axis when a disturbance opens it (and the floor it is put back to while the offset still moves).
double iron_open_variance(const AhrsParams& p, double F) noexcept {
  return (p.mag_iron_open_rel * F) * (p.mag_iron_open_rel * F);
}
}  // namespace

void AhrsFilter::drop_iron() noexcept {
  // d_m back to zero with zero covariance and closed, as at the start. Dropped within mag_new_field_s of its learning,
  // the learned offset stopped explaining the field soon after it seemed to: it was not body-fixed (a field that
  // changes with position, seen over a short turn while the body also moves). d_m is then held closed for
  // mag_new_field_s, twice that after a second such failure in a row and so on (iron_failures; cleared once a learned
  // d_m keeps explaining the field for mag_new_field_s), so that it is not learned and fused wrong again at every turn;
  // the changing field is meanwhile rejected by its norm and dip as any environmental disturbance.
  state_.iron_b.setZero();
  state_.P.bottomRows<3>().setZero();
  state_.P.rightCols<3>().setZero();
  state_.iron_open = false;
  state_.iron_cov = false;
  state_.bad_time_s = 0.0;
  state_.iron_doubt_s = 0.0;
  if (iron_recently_learned())
    state_.iron_hold_s = settings_.params.mag_new_field_s * std::ldexp(1.0, std::min(state_.iron_failures++, 6));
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

template <int N>
void AhrsFilter::heading_update_n(const Eigen::Matrix<double, 1, 9>& H, double y, double R, const Vec3& u_b) noexcept {
  Mat9& P = state_.P;
  Vec9 h = Vec9::Zero(), k = Vec9::Zero();
  h.head<N>() = P.topLeftCorner<N, 3>() * H.head<3>().transpose();
  if constexpr (N == 9) h += P.rightCols<3>() * H.tail<3>().transpose();
  const double s = H.dot(h) + R;
  k.head<N>() = h.head<N>() * (1.0 / s);  // one division
  k(0) = 0.0;                             // never tilt roll/pitch
  k(1) = 0.0;
  // The bias: only along the body-axes direction of nav down (the component that turns the heading), scaled by
  // mag_bias_gain (0: none; a wrong bias from a disturbed field would leak into roll/pitch as the body turns).
  k.segment<3>(3) = u_b * (settings_.params.mag_bias_gain * u_b.dot(k.segment<3>(3)));
  joseph_update<N>(P, k, h, s);
  correct(k * y);
}

void AhrsFilter::update_mag(const Vec3& m_b, double dt) noexcept {
  flush_propagation();
  mag_update_at(m_b, dt, state_.q_n_b);
}

void AhrsFilter::mag_update_at(const Vec3& m_b, double dt, const Quat& q_n_b) noexcept {
  const AhrsParams& p = settings_.params;
  const Vec3 m_c = m_b - state_.iron_b;
  const Mat3 C_n_b = q_n_b.toRotationMatrix();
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
      state_.field_ref = state_.has_pending_norm
                             ? state_.pending_norm
                             : settings_.reference.field_norm.value_or(state_.ref_sum_norm / state_.ref_time_s);
      state_.dip_ref = state_.has_pending_dip
                           ? state_.pending_dip
                           : settings_.reference.dip_rad.value_or(state_.ref_sum_dip / state_.ref_time_s);
      state_.has_pending_norm = state_.has_pending_dip = false;
      state_.ref_known = true;
    }
  }
  bool fuse = Hh > 1e-9 * norm;
  bool dropped_now = false;
  const auto iron_verified_now = [&] {
    return state_.iron_rotation_rad > p.mag_iron_rotation_rad && state_.iron_nis_lp < kIronNisMax;
  };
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
    const auto dip_off = [&](const Vec3& v_n, double h) {
      return v_n.z() < h * tan_dip_lo_ || v_n.z() > h * tan_dip_hi_;
    };
    const bool bad_dip = dip_off(m_n, Hh);
    if (bad_norm) flags |= kAhrsMagNorm;
    if (bad_dip) flags |= kAhrsMagDip;
    // A d_m that the field no longer needs: dropped (zero with zero covariance from the next sample on, as at the
    // start) once the uncorrected field has fitted the references for half of mag_iron_open_after_s net (counted up
    // while so and down otherwise: single readings are noisy).
    // - Learned, while the corrected field is off the references (the attached magnet was removed, or d_m had
    //   absorbed an environmental gradient seen from a body that hardly turned); dropped before the disturbance
    //   would re-open d_m, which, at rest, could not be learned again.
    // - Open and not yet verified by turning (the disturbance that opened it has gone: a magnet taken away before
    //   the body turned enough to learn it; at rest that can be never). Left open, the magnetometer stayed rejected
    //   until the body turned half a radian (BROAD 33, the smoother's backward pass, where the magnet goes at rest:
    //   the whole first rest, 32 s, without a heading update).
    const bool learned = !state_.iron_open && state_.iron_b.squaredNorm() > 0.0;
    const bool unverified = state_.iron_open && !iron_verified_now();
    if (learned || unverified) {
      bool raw_fits = false;
      if (unverified || bad_norm || bad_dip) {
        const Vec3 r_n = C_n_b * m_b;
        const double rh = std::sqrt(r_n.x() * r_n.x() + r_n.y() * r_n.y());
        raw_fits = std::abs(m_b.norm() - F) <= p.mag_norm_tol * F && !dip_off(r_n, rh);
      }
      state_.iron_doubt_s = raw_fits ? state_.iron_doubt_s + dt : std::max(0.0, state_.iron_doubt_s - dt);
      if (state_.iron_doubt_s > 0.5 * p.mag_iron_open_after_s) {
        drop_iron();
        flags |= kAhrsIronDropped;
        dropped_now = unverified;  // this reading's m_n was corrected with the open d_m just dropped
      }
    }
    // Held closed for iron_hold_s after a failure (drop_iron); a learned d_m that has kept explaining the field for
    // mag_new_field_s clears the failures.
    if (state_.iron_hold_s > 0.0) {
      state_.iron_hold_s = std::max(0.0, state_.iron_hold_s - dt);
    } else if (!state_.iron_open && state_.iron_b.squaredNorm() > 0.0 && !iron_recently_learned()) {
      state_.iron_failures = 0;
    }
    if (bad_norm || bad_dip) {
      dip = std::atan2(m_n.z(), Hh);
      fuse = false;
      flags |= kAhrsMagRejected;
      if (state_.disturbed_s == 0.0) {
        state_.new_norm = norm;
        state_.new_dip = dip;
      }
      // A norm disturbance that lasts (bad_time_s, counted up while the norm is off and down while the field
      // fits) may be a body-fixed offset (hard-iron change): re-open d_m so that the vector update can learn it.
      // The dip alone does not count: it is computed with the attitude, and in fast rotation the timing of the
      // magnetometer against the gyro (rate x ~10 ms) and the tilt error move it by degrees with no offset at all
      // (BROAD 07, fast rotation, undisturbed: 26 % of the samples off in dip, 5 % in norm).
      if (bad_norm) state_.bad_time_s += dt;
      if (!state_.iron_open && state_.bad_time_s > p.mag_iron_open_after_s) {
        if (state_.iron_b.squaredNorm() > 0.0 && iron_recently_learned()) {
          // A learned d_m whose corrected field is disturbed again for that long, within mag_new_field_s of its
          // learning: the offset was not body-fixed (a field that changes with position, seen over a short turn
          // while the body also moves: it stops explaining the field as the body turns on): dropped, not re-opened.
          drop_iron();
          flags |= kAhrsIronDropped;
        } else if (state_.iron_hold_s == 0.0) {
          const double o2 = iron_open_variance(p, F);
          for (int i = 6; i < 9; ++i) state_.P(i, i) += o2;
          state_.iron_open = true;
          state_.iron_cov = true;
          state_.iron_doubt_s = 0.0;
          state_.iron_nis_lp = 3.0;
          state_.iron_rotation_rad = 0.0;
        }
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
  if (dropped_now) fuse = false;
  const bool iron_verified = iron_verified_now();
  if (state_.iron_open && !iron_verified) {
    if (fuse) flags |= kAhrsMagRejected;
    fuse = false;
  }
  if (fuse) {
    // Heading-only azimuth update: y = azimuth(C_n_b m_c) - declination.
    double y = detail::fast_atan2(m_n.y(), m_n.x()) - declination_;  // (-pi - |decl|, pi + |decl|]: wrap once
    if (y > kPi) y -= 2 * kPi;
    if (y <= -kPi) y += 2 * kPi;
    Eigen::Matrix<double, 1, 9> H = Eigen::Matrix<double, 1, 9>::Zero();
    H(0) = m_n.x() * m_n.z() / H2;
    H(1) = m_n.y() * m_n.z() / H2;
    H(2) = -1.0;
    const Vec3 g_n(-m_n.y() / H2, m_n.x() / H2, 0.0);
    H.tail<3>() = (C_n_b.transpose() * g_n).transpose();
    const double corr = std::max(1.0, 2.0 * p.mag_corr_time_s / dt);
    // Reading noise (correlated over mag_corr_time_s) and the timing mismatch with the gyro under rotation.
    const double lag = p.mag_lag_s * state_.rate_lp;
    const double R = (p.mag_heading_sigma_rad * p.mag_heading_sigma_rad + lag * lag) * corr;
    const Vec3 u_b = C_n_b.row(2).transpose();
    if (state_.iron_cov)
      heading_update_n<9>(H, y, R, u_b);
    else
      heading_update_n<6>(H, y, R, u_b);
  }
  if (state_.ref_known && state_.iron_open) {
    iron_update(m_c, C_n_b.transpose(), dt);
    // Normalised innovations well above their expected 3 (the 1-s mean above 3 x that): the offset is not the one d_m
    // has converged to with its covariance, it is still changing (a magnet being attached: its offset moves by tens
    // of uT within seconds, far more than d_m's random walk). d_m's variance is put back to at least the prior it was
    // opened with, so that d_m re-learns the offset as it is now instead of creeping toward it for tens of seconds
    // with the heading unfused meanwhile. The d rows only: the vector update never moves the attitude.
    if (state_.iron_nis_lp > kIronNisMax) {
      const double o2 = iron_open_variance(p, state_.field_ref);
      for (int i = 6; i < 9; ++i) state_.P(i, i) = std::max(state_.P(i, i), o2);
      state_.iron_nis_lp = 3.0;
      state_.iron_rotation_rad = 0.0;  // the turning so far tested another offset
    }
    // Learned (frozen from now on) when its uncertainty is down to the observable level plus what the attitude
    // uncertainty leaves (F times the attitude sigma), and the hypothesis fits (kIronNisLearn).
    const double F = state_.field_ref;
    const Mat9& P = state_.P;
    const double att = std::sqrt(std::max({P(0, 0), P(1, 1), P(2, 2)}));
    const double ob = p.mag_iron_observable_rel * F + F * att;
    const double dmax = std::max({P(6, 6), P(7, 7), P(8, 8)});
    if (dmax < ob * ob && iron_verified && state_.iron_nis_lp < kIronNisLearn) {
      state_.iron_open = false;
      state_.iron_learned_at_s = state_.time_s;
    } else {
      flags |= kAhrsIronUnobs;
    }
  }
  {
    const Vec3 d = state_.iron_b;
    const double F = state_.field_ref;
    if (state_.ref_known && d.squaredNorm() > (p.mag_iron_observable_rel * F) * (p.mag_iron_observable_rel * F))
      flags |= kAhrsHardIron;
  }
  state_.mag_flags = flags;
}

}  // namespace maghead
