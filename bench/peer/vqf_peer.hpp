#pragma once
/// @file vqf_peer.hpp
/// A benchmark and validation PEER, not part of the maghead library (never installed): the VQF orientation filter
/// of D. Laidig and T. Seel, "VQF: Highly Accurate IMU Orientation Estimation with Bias Estimation and Magnetic
/// Disturbance Rejection", Information Fusion 91 (2023) 187-204, doi:10.1016/j.inffus.2022.10.014, re-implemented
/// here from the paper's equations and the parameter documentation of VQF 2.1.1 (vqf.readthedocs.io), for
/// comparing maghead's AHRS (issue 11) with VQF on the same inputs in the same run. VQF itself (MIT licence) is
/// not installable on this machine; none of its source text is used here. Only the real-time filter with one fixed
/// sampling time for all three sensors is implemented (VQF also supports multi-rate input and an offline variant).
///
/// Frames (VQF's): the quaternions rotate SENSOR vectors into an earth frame, v_e = q v_s q* (Hamilton, scalar
/// first). The 6D frame ("almost inertial" after the inclination correction) has its z axis up and an arbitrary
/// heading; the 9D frame is the 6D frame turned about z by the heading offset delta so that the horizontal
/// magnetic field points along +y: ENU with MAGNETIC north (the frame of BROAD's reference).
///
/// The filter, per sample (paper, section 3):
///  1. strapdown integration of the bias-corrected gyro: q_gyr <- q_gyr * exp(Ts (w - b) / 2);
///  2. the accelerometer rotated into the q_gyr frame, low-passed there with a second-order Butterworth filter of
///     time constant tauAcc, rotated with q_acc, normalised, and the shortest rotation that takes it onto +z
///     applied to q_acc (the inclination correction);
///  3. gyro bias: a 3-state Kalman filter. In motion its measurement is the correction rate the accelerometer
///     asks for (the low-passed rotation matrix of the 6D attitude and the low-passed rotated bias give the
///     measurement model), with a very large variance for the vertical component; at rest (gyro and accelerometer
///     steady for restMinT) the low-passed gyro is a direct measurement of the bias;
///  4. magnetometer: the horizontal azimuth of the field in the 6D frame against delta, a first-order filter of
///     time constant tauMag on delta; magnetic disturbance detection from the (low-passed) norm and dip against a
///     reference learned while undisturbed, rejection for up to magMaxRejectionTime, then a reduced gain; a new
///     field is accepted after magNewTime of consistent readings while rotating.
#include <array>
#include <cstddef>

namespace vqf_peer {

/// VQF 2.1.1's parameters and defaults (angles and rates in degrees and deg/s, as VQF documents them).
struct Params {
  double tau_acc_s = 3.0;                         ///< accelerometer low-pass time constant
  double tau_mag_s = 9.0;                         ///< heading correction time constant
  bool motion_bias_est = true;                    ///< bias estimation in motion
  bool rest_bias_est = true;                      ///< bias estimation at rest
  bool mag_dist_rejection = true;                 ///< magnetic disturbance detection and rejection
  double bias_sigma_init_deg_s = 0.5;             ///< initial bias standard deviation
  double bias_forgetting_time_s = 100.0;          ///< time for the bias variance to grow from 0 to (0.1 deg/s)^2
  double bias_clip_deg_s = 2.0;                   ///< bias estimate and disagreement clipped to +-this
  double bias_sigma_motion_deg_s = 0.1;           ///< steady-state bias sigma in motion
  double bias_vertical_forgetting_factor = 1e-4;  ///< vertical measurement variance = motion variance / this
  double bias_sigma_rest_deg_s = 0.03;            ///< steady-state bias sigma at rest
  double rest_min_t_s = 1.5;                      ///< steady this long = rest
  double rest_filter_tau_s = 0.5;                 ///< low-pass of gyro and accelerometer for rest detection
  double rest_th_gyr_deg_s = 2.0;                 ///< rest: gyro deviation from its low-pass below this
  double rest_th_acc_m_s2 = 0.5;                  ///< rest: accelerometer deviation from its low-pass below this
  double mag_current_tau_s = 0.05;                ///< low-pass of the norm and dip used for disturbance detection
  double mag_ref_tau_s = 20.0;                    ///< time constant of the reference norm and dip
  double mag_norm_th = 0.1;                       ///< relative norm threshold
  double mag_dip_th_deg = 10.0;                   ///< dip threshold
  double mag_new_time_s = 20.0;                   ///< a new field is accepted after this long (of rotation)
  double mag_new_first_time_s = 5.0;              ///< the same for the first field
  double mag_new_min_gyr_deg_s = 20.0;            ///< the candidate time only counts while rotating faster than this
  double mag_min_undisturbed_time_s = 0.5;        ///< undisturbed this long before fusing again
  double mag_max_rejection_time_s = 60.0;         ///< longest full rejection; then the gain is only reduced
  double mag_rejection_factor = 2.0;              ///< gain divisor after that; rejection time recovers at this rate
};

using Quaternion = std::array<double, 4>;  ///< w, x, y, z

/// Second-order Butterworth low-pass of N channels (direct form II transposed); the first samples (for tau) are
/// averaged and the average starts the filter in its steady state (how VQF 2.1.1 starts its filters).
template <std::size_t N>
struct LowPass {
  double b0 = 0, b1 = 0, b2 = 0, a1 = 0, a2 = 0, tau = 0, ts = 0;
  std::array<std::array<double, 2>, N> z{};
  std::array<double, N> sum{};
  std::size_t count = 0;
  bool running = false;
  void setup(double tau_s, double ts_s) noexcept;
  /// Filters x in place.
  void step(double* x) noexcept;
};

class Vqf {
 public:
  explicit Vqf(double ts_s, const Params& params = Params{}) noexcept;
  /// One sample: gyro (rad/s), accelerometer (m/s^2), magnetometer (any unit; nullptr = none).
  void update(const double* gyr, const double* acc, const double* mag) noexcept;
  Quaternion quat6d() const noexcept;
  Quaternion quat9d() const noexcept;
  const std::array<double, 3>& bias_rad_s() const noexcept { return bias_; }
  bool rest_detected() const noexcept { return rest_; }
  bool mag_dist_detected() const noexcept { return mag_dist_; }
  double delta_rad() const noexcept { return delta_; }

 private:
  void update_gyr(const double* gyr) noexcept;
  void update_acc(const double* acc) noexcept;
  void update_mag(const double* mag) noexcept;
  void bias_update(const double* acc_earth) noexcept;

  Params p_;
  double ts_;
  // coefficients
  double k_mag_, k_mag_ref_, bias_p0_, bias_v_, bias_motion_w_, bias_vertical_w_, bias_rest_w_;
  // state
  Quaternion q_gyr_{1, 0, 0, 0}, q_acc_{1, 0, 0, 0};
  double delta_ = 0.0;
  bool rest_ = false, mag_dist_ = true;
  LowPass<3> acc_lp_, rest_gyr_lp_, rest_acc_lp_;
  LowPass<9> r_lp_;
  LowPass<2> bias_lp_, norm_dip_lp_;
  std::array<double, 3> acc_lp_out_{}, rest_gyr_out_{}, rest_acc_out_{};
  double k_mag_init_ = 1.0;
  std::array<double, 3> bias_{};
  std::array<double, 9> bias_p_{};
  double rest_t_ = 0.0;
  double mag_ref_norm_ = 0.0, mag_ref_dip_ = 0.0, mag_undisturbed_t_ = 0.0, mag_reject_t_ = 0.0;
  double mag_cand_norm_ = -1.0, mag_cand_dip_ = 0.0, mag_cand_t_ = 0.0;
};

}  // namespace vqf_peer
