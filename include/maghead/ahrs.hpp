#pragma once
/// @file ahrs.hpp
/// A gyro-aided attitude and heading reference system (AHRS): an error-state (multiplicative) Kalman filter in the
/// spirit of Groves ch. 6.1.8 / ch. 14, laid out like VQF (Params, Coefficients, State; update_gyr / update_acc /
/// update_mag, update(), a span batch call). Equations and tuning: docs/ahrs.md.
///
/// Nominal state: q_n_b (body FRD to NED with TRUE north, Hamilton, v_n = q v_b q*), gyro bias b_g (rad/s, body),
/// a change d_m of the magnetometer hard iron (body axes, data unit, Groves' b_m changing: an attached magnet).
/// Error state (9): delta_theta (attitude error, NED, C_n_b_true = (I + [delta_theta x]) C_n_b), delta_b_g, delta_d_m.
///
///  - gyro:    q <- q * exp(dt (w_b - b_g)); P_tt += -A P_bt - P_tb A^T + A P_bb A^T + Q_t, A = C_n_b dt, with
///             Q_t = (N_g^2 + (k_sf |w|)^2 tau_sf) dt (angle random walk and a rate-proportional scale-factor term),
///             Q_b = N_b^2 dt (bias random walk), Q_d = (N_d F_ref)^2 dt.
///  - acc:     f_b rotated to NED and low-passed there (time constant acc_tau_s; the low-pass is rotated along with
///             every attitude correction, so it lives in the gyro-integrated frame as in VQF); its horizontal
///             direction is the measurement of delta_theta_N, delta_theta_E, with a variance that reflects the
///             correlated linear acceleration (inflated with the low-passed | |f| - g | and the angular rate).
///  - mag:     heading only: the azimuth of C_n_b (m_b - d_m) against the declination, gain rows of roll and pitch
///             zeroed, the bias gain kept only along the vertical, covariance in Joseph form with this gain; and a
///             vector update that estimates d_m only (attitude and bias gains zeroed). A field whose norm or dip
///             leaves the reference is not fused (heading from the gyro, its sigma grows); d_m's covariance is
///             re-opened so that a body-fixed offset is learned through rotation; a new field that stays
///             consistent for mag_new_field_s is accepted as the new reference.
///  - rest:    gyro and accelerometer steady for rest_time_s: the gyro reading is a direct measurement of b_g.
///
/// Evaluation functions are noexcept and do not check their input (finite numbers; dt > 0 for update_gyr);
/// AhrsFilter::update() takes care of dt <= 0, gaps and missing / held magnetometer samples and flags them.
/// Nothing is allocated per sample.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "maghead/axes.hpp"
#include "maghead/orientation_error.hpp"
#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"

namespace maghead {

/// Bits of AhrsOutput::flags; names as in the CLI `flags` column (ahrs_flag_name).
enum AhrsFlag : std::uint32_t {
  kAhrsInit = 1u << 0,          ///< `init`: still converging after the start (or a reset)
  kAhrsRest = 1u << 1,          ///< `rest`: rest detected, bias measured
  kAhrsLinAcc = 1u << 2,        ///< `lin_acc`: linear acceleration, accelerometer trusted less
  kAhrsAccRejected = 1u << 3,   ///< `acc_rejected`: the low-passed |f| is not 1 g (free fall, sustained acceleration)
  kAhrsMagRejected = 1u << 4,   ///< `mag_rejected`: magnetometer not fused for heading (disturbed)
  kAhrsMagNorm = 1u << 5,       ///< `mag_norm`: |m| off the reference by more than mag_norm_tol
  kAhrsMagDip = 1u << 6,        ///< `mag_dip`: dip off the reference by more than mag_dip_tol_rad
  kAhrsMagNewField = 1u << 7,   ///< `mag_new_field`: a new field was accepted as the reference at this sample
  kAhrsMagHeld = 1u << 8,       ///< `mag_held`: the magnetometer triple repeats the previous one (not fused)
  kAhrsNoMag = 1u << 9,         ///< `no_mag`: no magnetometer sample
  kAhrsHardIron = 1u << 10,     ///< `hard_iron`: a hard-iron change |d_m| > 3 sigma is being estimated
  kAhrsIronUnobs = 1u << 11,    ///< `iron_unobservable`: d_m opened but the rotation is too small to learn it
  kAhrsGap = 1u << 12,          ///< `gap`: dt larger than max_dt_s (attitude uncertainty inflated)
  kAhrsTime = 1u << 13,         ///< `time`: dt <= 0 or not finite: the sample was not used
  kAhrsBadRow = 1u << 14,       ///< `bad_row`: set by callers that could not read a row; never by the filter
  kAhrsIronDropped = 1u << 15,  ///< `iron_dropped`: d_m dropped (learned: no longer fits; open: the field came back)
  kAhrsPassesDisagree = 1u << 16,  ///< `passes_disagree` (smooth_ahrs only): the forward and backward passes differ
                                   ///< by more than twice what their covariances allow (the sigma is scaled up)
};
inline constexpr int kAhrsFlagCount = 17;
/// Name of flag bit `index`; "" outside [0, kAhrsFlagCount).
const char* ahrs_flag_name(int index) noexcept;
/// Writes the names of the set flags joined by '|' into out (at least kMaxAhrsFlagsText chars); returns the length.
std::size_t format_ahrs_flags(std::uint32_t flags, char* out) noexcept;
inline constexpr std::size_t kMaxAhrsFlagsText = 192;

/// What the user tunes. Every field: unit, default, and which way it shifts trust.
struct AhrsParams {
  // --- gyroscope (defaults: a MEMS IMU; BROAD's myon aktos-t at rest, docs/ahrs.md) ---
  double gyro_noise_rad_s_sqrt_hz = 1.0e-4;     ///< angle random walk N_g, rad/s/sqrt(Hz); larger = trust gyro less
  double gyro_bias_rw_rad_s2_sqrt_hz = 2.0e-5;  ///< bias random walk N_b, rad/s/sqrt(s); larger = bias follows faster
  double gyro_bias_sigma0_rad_s = 0.01;         ///< initial bias 1-sigma (0.57 deg/s, MEMS turn-on bias)
  double gyro_scale_sigma = 0.005;              ///< k_sf: relative scale-factor/misalignment error (0.5 %)
  double gyro_scale_tau_s = 1.0;                ///< tau_sf: correlation time of that error's effect, s
  double gyro_heading_scale_sigma = 0.0015;     ///< k_sf for the heading (vertical) axis: the gyro's own error
                                                ///< (BROAD: gyro against the optical reference over 2-10 s of
                                                ///< motion, 0.0013-0.0015; docs/ahrs.md)
  double gyro_delay_s = 0.0;  ///< the gyro's latency, s: its samples give the attitude this long before their time
                              ///< stamps (an IMU's internal low-pass, or its clock against the time base); the
                              ///< output is that attitude extrapolated by the last rate over this time (the filter
                              ///< itself runs in the gyro's time). 0: unknown hardware; at most 0.1 s. BROAD:
                              ///< 0.0023 (docs/ahrs.md)
  // --- accelerometer ---
  double acc_tau_s = 3.0;         ///< low-pass time constant in the gyro-held frame, s; larger = trust acc less
  int acc_lowpass_order = 2;      ///< 2: second-order Butterworth (as VQF's), cutoff f_c = sqrt(2) / (2 pi acc_tau_s)
                                  ///< = 0.075 Hz, group delay acc_tau_s: a linear acceleration at f passes attenuated
                                  ///< by (f_c / f)^2; 1: first-order low-pass (f_c / f, 0.05 at 1 Hz)
  double acc_sigma_rad = 0.002;   ///< direction error of the low-passed gravity in quiet conditions, rad (the
                                  ///< accelerometer's residual bias and misalignment, ~2 mg; its noise averages out)
  double acc_lin_gain = 1.0;      ///< scales the linear-acceleration part of that sigma, acc_lin_gain |H(1 Hz)|
                                  ///< lowpass(|f_n - g_n|) / g: |H(1 Hz)| is what the low-pass passes of a ~1 Hz
                                  ///< back-and-forth acceleration, derived from acc_tau_s and acc_lowpass_order
                                  ///< (0.0056 at the defaults, 0.053 first order, 1 without low-pass); 0: none
  double acc_rate_gain_s = 0.0;   ///< adds acc_rate_gain_s * |w| (rad) (centripetal acceleration, lever arm)
  double acc_reject_rel = 0.1;    ///< | |lowpass(f)| - g | > acc_reject_rel * g: the window holds no clean gravity
                                  ///< (free fall, sustained vertical acceleration, spinning): no update
  double gravity_m_s2 = 9.80665;  ///< g, m/s^2 (the accelerometer input unit)
  // --- magnetometer ---
  double mag_heading_sigma_rad = 0.05;  ///< azimuth error of one magnetometer reading (noise + residual iron), rad
  double mag_corr_time_s = 1.0;         ///< correlation time of that error, s; larger = trust the magnetometer less
  double mag_vector_sigma_rel = 0.02;   ///< error of one reading, fraction of F, for the hard-iron (d_m) update
  double mag_norm_tol = 0.06;           ///< disturbed when | |m| - F_ref | > mag_norm_tol F_ref
  double mag_dip_tol_rad = 0.0698;      ///< disturbed when |dip - dip_ref| > 4 deg
  double mag_new_field_s = 20.0;        ///< a disturbed but steady field is accepted as the new reference after this, s
                                        ///< (and a d_m failing this soon after its learning is held closed this long)
  double mag_iron_rw_rel = 1.0e-4;      ///< d_m random walk, fraction of F per sqrt(s)
  double mag_iron_open_rel = 0.2;       ///< d_m 1-sigma when a disturbance opens it, fraction of F
  double mag_iron_rotation_rad = 0.5;   ///< d_m is trusted only after the body turned this far with a consistent fit
  double mag_iron_open_after_s = 1.0;   ///< a disturbance lasting this long opens d_m (shorter: only rejected), s
  double mag_bias_gain = 1.0;  ///< fraction of the Kalman gain of the heading update kept for the vertical bias
  double mag_lag_s = 0.02;     ///< timing mismatch magnetometer/gyro, s: adds rate * lag to the azimuth sigma
  double mag_delay_s = 0.0;    ///< the magnetometer's latency behind the gyro, s: a reading is compared with the
                               ///< attitude this long before it arrived (at most kAhrsAttitudeRing samples back)
  double mag_iron_observable_rel = 0.03;  ///< d_m counts as learned when its largest 1-sigma is below this, fraction
  double mag_reference_time_s = 2.0;      ///< learn F_ref and dip_ref over the first seconds (when not given), s
  // --- rest detection ---
  double rest_gyro_rad_s = 0.035;  ///< |w - b_g| (low-passed) below 2 deg/s
  double rest_acc_m_s2 = 0.5;      ///< |f - lowpass(f)| (low-passed) below this
  double rest_time_s = 1.5;        ///< for this long
  double rest_filter_tau_s = 0.5;  ///< low-pass of the rest detector, s
  double rest_confirm_s = 0.5;     ///< a rest epoch measures the bias only once rest still holds this much later, s
                                   ///< (the low-passed detector lags the onset of motion)
  double rest_gate_sigma = 4.0;    ///< a rest epoch's mean rate further than this many sigma from the bias (its
                                   ///< covariance and the larger of the noise and the rest's scatter) is dropped with
                                   ///< the waiting epochs: a slow motion's onset is not a bias (5 s of it in a row:
                                   ///< the bias moved, measured again; 0: off)
  // --- initialisation and timing ---
  double init_tilt_sigma_rad = 0.035;    ///< 2 deg
  double init_heading_sigma_rad = 0.17;  ///< 10 deg
  double init_time_s = 3.0;              ///< `init` flag at least this long
  double max_dt_s = 0.1;                 ///< dt above this is a gap
  double update_interval_s = 0.02;       ///< measurement epoch: accelerometer, rest and magnetometer updates at most
                                         ///< this often (every sample with 0); the strapdown runs every sample
  // --- smoother (smooth_ahrs) ---
  double smooth_consistency_s = 1.0;  ///< the passes' disagreement, normalised by its covariance, is averaged over
                                      ///< +- this (s); where above 1 it scales the smoothed sigma (0: never)
};

/// A tunable parameter by its C++ name (docs/ahrs.md, Parameters; the CLI's --param, Python's keywords).
struct AhrsParamField {
  const char* name;
  double AhrsParams::*member;
};
/// Every double field of AhrsParams (acc_lowpass_order, the one integer, is set by set_ahrs_param only).
std::span<const AhrsParamField> ahrs_param_fields() noexcept;
/// Sets the parameter `name`: a double field, or acc_lowpass_order (1 or 2). Throws InputError naming it when the
/// name is unknown or the order is not 1 or 2; every value's range is checked by AhrsFilter's constructor.
void set_ahrs_param(AhrsParams& params, std::string_view name, double value);

/// Constants derived once from the params (and the reference field when known).
struct AhrsCoefficients {
  double q_theta_white = 0.0;   ///< N_g^2, rad^2/s
  double q_theta_rate = 0.0;    ///< k_sf^2 tau_sf, s (times |w|^2 dt)
  double q_heading_rate = 0.0;  ///< the same for the heading axis
  double q_bias = 0.0;          ///< N_b^2, rad^2/s^3
  double acc_sigma2 = 0.0;      ///< acc_sigma_rad^2
  double acc_lin_frac = 0.0;    ///< acc_lin_gain times the low-pass's gain at detail::kMotionHz
};

/// Where the magnetic references come from.
struct AhrsReference {
  std::optional<double> field_norm;  ///< F_ref, data unit after calibration (e.g. model F scaled to field_magnitude)
  std::optional<double> dip_rad;     ///< dip_ref, rad, positive down
};

/// Everything the filter needs.
struct AhrsSettings {
  AhrsParams params;
  MagCalibration calibration;    ///< hard and soft iron in the magnetometer's axes (identity = uncalibrated)
  SensorAxes axes;               ///< sensor-to-body mapping
  MagAxes mag_axes;              ///< magnetometer-to-sensor mapping (identity: the gyro's and accelerometer's axes)
  double declination_rad = 0.0;  ///< alpha_nE (east +); set_declination_rad() per sample
  AhrsReference reference;
};

/// Capacity of the attitude history for mag_delay_s (samples).
inline constexpr int kAhrsAttitudeRing = 32;
/// Capacity of the rest-confirmation ring (epochs); rest_confirm_s / update_interval_s is capped by it.
inline constexpr int kAhrsRestRing = 64;

/// What changes per sample (get_state / set_state).
struct AhrsState {
  Quat q_n_b = Quat::Identity();
  Vec3 bias_b = Vec3::Zero();  ///< gyro bias, rad/s, body
  Vec3 iron_b = Vec3::Zero();  ///< d_m, data unit, body
  Eigen::Matrix<double, 9, 9> P = Eigen::Matrix<double, 9, 9>::Zero();
  Vec3 acc_lp_n = Vec3::Zero();  ///< low-passed specific force, NED, m/s^2
  /// Second-order low-pass: its two states, NED. For the first acc_tau_s after the initialisation acc_lp_n is the
  /// running mean of the samples (and lag_lp that of lag_A), the states at its steady state.
  Vec3 acc_lp_s1_n = Vec3::Zero(), acc_lp_s2_n = Vec3::Zero();
  /// The low-pass's lag in the measurement model: lag_A = integral of C_n_b dt, lag_lp its low-pass (the filter
  /// of acc_lp_n, run once per epoch on the epoch's sum of C_n_b dt; states lag_s1 / lag_s2); lag_A - lag_lp maps
  /// the bias error into the low-passed tilt.
  Mat3 lag_A = Mat3::Zero(), lag_lp = Mat3::Zero(), lag_s1 = Mat3::Zero(), lag_s2 = Mat3::Zero();
  Vec3 rest_acc_lp = Vec3::Zero();  ///< rest detector: low-passed f_b
  double rest_gyro_dev2 = 0.0, rest_acc_dev2 = 0.0, rest_time_s = 0.0;
  double lin_acc_lp = 0.0;     ///< low-passed | |f| - g |, m/s^2
  double rate_lp = 0.0;        ///< low-passed |w|, rad/s
  Vec3 rate_b = Vec3::Zero();  ///< the last sample's rate minus the bias, rad/s, body (gyro_delay_s's extrapolation)
  double field_ref = 0.0, dip_ref = 0.0;                           ///< references (0 until known)
  double ref_sum_norm = 0.0, ref_sum_dip = 0.0, ref_time_s = 0.0;  ///< learning the references
  double disturbed_s = 0.0;              ///< time the field has been continuously disturbed (and steady)
  double bad_time_s = 0.0;               ///< disturbed time, counted down while undisturbed (opens d_m)
  double new_norm = 0.0, new_dip = 0.0;  ///< running mean of the disturbed field (new-field acceptance)
  double iron_rotation_rad = 0.0;        ///< rotation angle turned since d_m was opened
  double iron_nis_lp = 0.0;              ///< low-passed normalised innovation squared of the d_m update (3 dof)
  double iron_doubt_s = 0.0;             ///< time the field has fitted the references without d_m (see drop_iron)
  double iron_learned_at_s = -1e300;     ///< time_s when d_m was last learned
  double iron_hold_s = 0.0;              ///< d_m held closed this long (its body-fixed hypothesis failed), s
  int iron_failures = 0;                 ///< learned d_m dropped within mag_new_field_s of its learning, in a row
  Vec3 m_prev_s = Vec3::Zero();
  double time_s = 0.0;         ///< time since initialisation
  Mat3 prop_A = Mat3::Zero();  ///< sum of C_n_b dt since the last covariance propagation
  double prop_q_theta = 0.0, prop_q_heading = 0.0, prop_dt = 0.0;  ///< tilt / heading noise of the epoch
  double epoch_s = 0.0;                                            ///< time since the last measurement epoch
  Vec3 rest_gyro_sum = Vec3::Zero();  ///< integral of the gyro at rest since the last epoch
  double rest_sum_s = 0.0;
  /// Rest epochs waiting for confirmation (rest still holds rest_confirm_s later): integral of the gyro (xyz) and
  /// the time (w), oldest at rest_ring_head. Motion discards them: the detector's low-pass lags the onset of motion.
  std::array<Eigen::Vector4d, kAhrsRestRing> rest_ring{};
  int rest_ring_head = 0, rest_ring_count = 0;
  /// The accepted epochs of the current rest (their mean rates: sum, sum of squares, count) and how long epochs
  /// have failed rest_gate_sigma in a row, s.
  Vec3 rest_win_sum = Vec3::Zero(), rest_win_sq = Vec3::Zero();
  int rest_win_n = 0;
  double rest_gate_fail_s = 0.0;
  /// The gyro's noise at rest: half the pooled squared differences of consecutive rest epochs (times their length),
  /// their number (three per epoch), the last epoch's mean rate; gyro_noise_scale2 = max(1, that estimate of N^2 /
  /// N_g^2) scales the gyro's white noise once 300 differences are in.
  double rest_noise_m2 = 0.0, rest_noise_dof = 0.0, gyro_noise_scale2 = 1.0;
  Vec3 rest_prev_epoch = Vec3::Zero();
  Vec3 mag_pending = Vec3::Zero();        ///< the newest magnetometer sample (body axes, calibrated) not yet fused
  Quat mag_pending_q = Quat::Identity();  ///< the attitude when it arrived (it is fused against that attitude)
  /// The last attitudes after each sample's strapdown and the sample intervals (mag_delay_s > 0), newest at att_head.
  std::array<Quat, kAhrsAttitudeRing> att_ring{};
  std::array<double, kAhrsAttitudeRing> att_dt{};
  int att_head = 0, att_count = 0;
  double mag_elapsed_s = 0.0;   ///< time since the last magnetometer sample that was fused
  std::uint32_t mag_flags = 0;  ///< flags of the last magnetometer decision (held until the next sample)
  double pending_norm = 0.0, pending_dip = 0.0;  ///< set_references() values waiting for the learned other one
  bool has_pending_norm = false, has_pending_dip = false;
  bool ref_known = false;
  bool iron_open = false;  ///< d_m re-opened by a disturbance and not yet learned
  bool iron_cov = false;   ///< P has nonzero d_m rows (d_m opened at least once since the initialisation)
  bool has_prev_mag = false;
  bool initialized = false;
  bool has_mag_pending = false;
};

/// One sample's output.
struct AhrsOutput {
  Quat q_n_b = Quat::Identity();      ///< body FRD to NED with true north, w >= 0
  double roll_rad = 0.0;              ///< (-pi, pi]
  double pitch_rad = 0.0;             ///< [-pi/2, pi/2]
  double magnetic_heading_rad = 0.0;  ///< [0, 2 pi)
  double true_heading_rad = 0.0;      ///< [0, 2 pi)
  double declination_rad = 0.0;
  double heading_sigma_rad = 0.0;      ///< 1-sigma of the heading error, sqrt(P_DD)
  double inclination_sigma_rad = 0.0;  ///< RMS of the tilt error, sqrt(P_NN + P_EE)
  Vec3 gyro_bias_b = Vec3::Zero();     ///< rad/s, body axes
  std::uint32_t flags = 0;
};

/// One input sample (sensor axes): gyro rad/s, specific force m/s^2, magnetometer any unit (has_mag false: none).
struct AhrsSample {
  Vec3 gyr_s = Vec3::Zero();
  Vec3 acc_s = Vec3::Zero();
  Vec3 mag_s = Vec3::Zero();
  double dt_s = 0.0;  ///< time since the previous sample, s (the first sample's dt is ignored)
  bool has_mag = true;
};

class AhrsFilter {
 public:
  /// Low-pass coefficients of a sample interval dt: 1 - exp(-dt / tau) (acc, rest) and the second-order
  /// Butterworth of the accelerometer (acc_b0, acc_a1, acc_a2; b1 = 2 b0, b2 = b0); internal.
  struct Alphas {
    double dt = -1.0, acc = 0.0, rest = 0.0, acc_b0 = 0.0, acc_a1 = 0.0, acc_a2 = 0.0;
  };
  /// Validates the settings (finite, positive where needed, invertible W); throws InputError naming the parameter.
  explicit AhrsFilter(const AhrsSettings& settings);

  /// One sample: gyro, accelerometer, magnetometer (optional), all in sensor axes; dt since the previous sample.
  /// The first call initialises (levelling + compass). Returns the state after the sample.
  AhrsOutput update(const AhrsSample& s) noexcept;
  /// Samples in order; out[i] for in[i]. Processes min(sizes) samples and returns that count.
  std::size_t update(std::span<const AhrsSample> in, std::span<AhrsOutput> out) noexcept;

  /// The building blocks (body-frame inputs after the axes mapping and calibration; dt > 0):
  void update_gyr(const Vec3& w_b, double dt) noexcept;
  void update_acc(const Vec3& f_b, double dt) noexcept;
  void update_mag(const Vec3& m_b, double dt) noexcept;
  /// The output of the current state (flags of the last sample).
  AhrsOutput output() const noexcept;
  /// A magnetometer reading (sensor axes, AhrsSample::mag_s) calibrated and in body axes, before the estimated
  /// hard-iron change d_m: C_b_s C_s_m W^-1 (m - b_m).
  Vec3 magnetometer_body(const Vec3& mag_s) const noexcept { return mag_matrix_ * (mag_s - mag_offset_); }

  void set_declination_rad(double declination_rad) noexcept { declination_ = declination_rad; }
  /// Replaces the reference norm (data unit, > 0) / dip (rad) from now on.
  void set_reference(double field_norm, double dip_rad) noexcept;
  /// Replaces the references that are given from now on; one not given stays the filter's own (given in the
  /// settings or learned). While the filter is still learning its references (mag_reference_time_s), the given
  /// ones wait and replace the learned values when learning ends. Does not check its input (norm > 0, |dip| <= pi/2).
  void set_references(std::optional<double> field_norm, std::optional<double> dip_rad) noexcept;

  const AhrsState& get_state() const noexcept { return state_; }
  /// The gyro's white noise as the rests have measured it, rad/s/sqrt(Hz) (AhrsState::rest_noise_m2); none before
  /// the first two accepted rest epochs.
  std::optional<double> gyro_noise_at_rest() const noexcept;
  void set_state(const AhrsState& s) noexcept;
  const AhrsCoefficients& coefficients() const noexcept { return coeff_; }
  const AhrsSettings& settings() const noexcept { return settings_; }
  /// Back to the uninitialised state (the next sample initialises).
  void reset() noexcept;

 private:
  void initialize(const Vec3& f_b, const Vec3* m_b) noexcept;
  /// After a gap whose unknown rotation exceeds detail::kGapRestartRad: initialises again from this sample,
  /// keeping the gyro bias, the field references and the last magnetometer reading.
  void restart_after_gap(const Vec3& f_b, const Vec3* m_b) noexcept;
  void drop_iron() noexcept;
  /// d_m was learned less than mag_new_field_s ago (a failure then counts against the body-fixed hypothesis).
  bool iron_recently_learned() const noexcept {
    return state_.time_s - state_.iron_learned_at_s < settings_.params.mag_new_field_s;
  }
  /// The first acc_tau_s after the initialisation, where the accelerometer low-pass is a running mean.
  bool acc_lowpass_starting() const noexcept { return state_.time_s <= settings_.params.acc_tau_s; }
  void strapdown(const Vec3& w_b, double dt) noexcept;
  void flush_propagation() noexcept;
  void acc_prefilter(const Vec3& f_b, double dt) noexcept;
  void acc_measurement(double dt) noexcept;
  template <int N>
  void acc_measurement_n(const Vec3& u, double R) noexcept;
  template <int N>
  void rest_update_n(const Vec3& w_b, double dt) noexcept;
  template <int N>
  void flush_propagation_n() noexcept;
  template <int N>
  void heading_update_n(const Eigen::Matrix<double, 1, 9>& H, double y, double R, const Vec3& u_b) noexcept;
  void correct(const Eigen::Matrix<double, 9, 1>& dx) noexcept;
  void rest_update(const Vec3& w_b, double dt) noexcept;
  void confirm_rest() noexcept;
  /// rest_gate_sigma: whether a rest epoch (mean rate w_mean over dt) reads the bias (and adds it to the rest's).
  bool rest_epoch_steady(const Vec3& w_mean, double dt) noexcept;
  /// The variance of a rest epoch's mean rate over dt (rest readings and rest_gate_sigma).
  double rest_reading_variance(double dt) const noexcept;
  void reset_rest_window() noexcept;
  void mag_update_at(const Vec3& m_b, double dt, const Quat& q_n_b) noexcept;
  Quat delayed_attitude(double delay_s) const noexcept;
  void iron_update(const Vec3& m_c, const Mat3& C_b_n, double dt) noexcept;

  // Low-pass coefficients (Alphas), recomputed only when dt changes (fixed-rate logs: never).
  const Alphas& alphas(double dt) noexcept;
  const Alphas& epoch_alphas(double dt) noexcept;  // the same for the epoch's interval (the lag model's low-pass)
  double mag_alpha(double dt) noexcept;            // tau 1 s, for the magnetometer's own sampling interval

  AhrsSettings settings_;
  AhrsCoefficients coeff_{};
  Alphas alphas_, epoch_alphas_;
  double mag_alpha_dt_ = -1.0, mag_alpha_ = 0.0;
  double dip_bounds_ref_ = std::numeric_limits<double>::quiet_NaN(), tan_dip_lo_ = 0.0, tan_dip_hi_ = 0.0;
  Mat3 mag_matrix_ = Mat3::Identity();  // C_b_s W^-1
  Vec3 mag_offset_ = Vec3::Zero();      // b_m (sensor axes)
  double declination_ = 0.0;
  AhrsState state_;
  std::uint32_t sample_flags_ = 0;
  bool acc_second_order_ = false;  // acc_lowpass_order 2 with acc_tau_s > 0 (else first order, or none at tau 0)
  // C_n_b of state_.q_n_b, computed once per attitude change (strapdown, correction) and shared by the
  // propagation, the accelerometer and the output.
  const Mat3& C_n_b() const noexcept;
  mutable Mat3 C_n_b_ = Mat3::Identity();
  mutable bool C_valid_ = false;
};

/// Offline smoothing of a whole recording: the filter forward, the same filter on the time-reversed recording
/// (gyro negated), and the two estimates combined sample by sample by their covariances (a two-filter smoother on
/// the attitude and bias). Where the two disagree by more than their covariances allow (smooth_consistency_s), the
/// smoothed heading and inclination sigmas are scaled up accordingly (flag passes_disagree beyond twice).
/// out must have in.size() elements. Memory: the forward pass keeps 4 doubles and 12 floats per sample, the
/// consistency 2 doubles. Flags: the forward filter's, and passes_disagree.
void smooth_ahrs(const AhrsSettings& settings, std::span<const AhrsSample> in, std::span<AhrsOutput> out);

/// References that change along a recording (per-row positions on a route): from sample `index` on, the
/// declination and the given references (AhrsFilter::set_references; nullopt = the filter's own).
struct AhrsReferenceChange {
  std::size_t index = 0;
  double declination_rad = 0.0;
  std::optional<double> field_norm;
  std::optional<double> dip_rad;
};
/// smooth_ahrs with references changing along the recording: `changes` sorted by index (throws InputError
/// otherwise); both passes use at each sample the references valid there.
void smooth_ahrs(const AhrsSettings& settings, std::span<const AhrsSample> in, std::span<AhrsOutput> out,
                 std::span<const AhrsReferenceChange> changes);

/// Sample i of the time-reversed recording, as smooth_ahrs's backward pass takes it (the backward filter runs with
/// mag_delay_s 0): the inverse of the forward step from i to i + 1 (gyro of sample i + 1 negated, its dt; at the
/// last sample its own gyro, negated), the accelerometer of sample i, and the magnetometer reading measured at
/// sample i: the one that arrived mag_delay_s later (the nearest sample, within kAhrsAttitudeRing samples and
/// over valid intervals). A held reading (equal to the one before it) was measured when it first appeared: it is
/// dropped (has_mag false) at its repeats. i < in.size().
AhrsSample reversed_ahrs_sample(std::span<const AhrsSample> in, std::size_t i, double mag_delay_s) noexcept;

}  // namespace maghead
