#pragma once
/// @file simulate.hpp
/// A sensor recording simulated from a known attitude history, for trying the estimators on data whose truth is
/// known (`maghead simulate`, `maghead.simulate`). Every reading comes from the project's measurement models:
///
///     gyro          w_s = C_s_b w_b + b_g + noise,   w_b = log(q_{k-1}^-1 q_k) / dt  (the exact rate over the
///                                                    interval: the inverse of the AHRS's strapdown step)
///     accelerometer f_s = C_s_b C_b_n (a_n - g_n) + noise,  g_n = (0, 0, 9.80665) m/s^2 (NED, down)
///     magnetometer  m_s = b_s + C_s_b (C_b_n (m_E^n + m_A^n) + b_m) + noise   (Groves eq. 6.9 with M_m = 0)
///
/// with q_k = q_n_b(t_k) the body's attitude (body FRD to NED with true north), m_E^n the Earth field of eq. (6.1)
/// from F, declination and dip, m_A^n an environmental anomaly and b_m a magnet attached to the body (both only
/// inside the disturbance window, faded in and out over 1 s), b_s the calibration's hard iron (sensor axes,
/// always there), and C_s_b = C_b_s^T the sensor's mounting (axes.hpp). Noise is white Gaussian: the gyro's as a
/// density (sigma per sample = density * sqrt(rate)), the accelerometer's and magnetometer's per sample and axis.
///
/// The motions (SimMotion) start at rest and repeat with a period (120 s for the tour, 40 s for a single kind):
/// | motion    | what the body does after a 10 s rest (the tour: each in turn, with rests between)          |
/// |-----------|---------------------------------------------------------------------------------------------|
/// | `turns`   | two full turns to the right in 30 s (up to 48 deg/s), banking up to 10 deg                  |
/// | `coning`  | roll +-30 deg, pitch +-20 deg and heading +-45 deg at 0.25, 0.37 and 0.15 Hz (30 s)        |
/// | `shaking` | translation at 1.1-2.3 Hz (up to 7 m/s^2 of linear acceleration) with +-5 deg of wobble (25 s) |
/// | `tumble`  | two full rolls and a full turn with the pitch swinging +-60 deg (30 s): a calibration swing    |
/// | `rest`    | nothing: the body stays level                                                              |
/// The tour is rest 10 s, turns 30 s, rest 5 s, coning 30 s, rest 5 s, shaking 25 s, rest 15 s (no tumble). Every
/// motion ends where it started (full turns and rolls come back), so the attitude is periodic and smooth.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "maghead/option_style.hpp"
#include "maghead/orientation_error.hpp"  // Quat
#include "maghead/types.hpp"

namespace maghead {

enum class SimMotion { tour, turns, coning, shaking, tumble, rest };

/// "tour", "turns", "coning", "shaking", "tumble", "rest".
const char* sim_motion_name(SimMotion m) noexcept;
/// The motion of a name; throws InputError naming the accepted ones.
SimMotion parse_sim_motion(std::string_view name);

/// What to simulate. Defaults: the tour for 120 s at 100 Hz in Example 6.1's Earth field (45 uT, declination
/// 10 deg, dip 40 deg), starting at a true heading of 30 deg, with a MEMS-class gyro bias of (0.2, -0.3, 0.25)
/// deg/s, 0.01 deg/s/sqrt(Hz) of gyro noise, 0.02 m/s^2 and 0.3 uT of accelerometer and magnetometer noise, no
/// hard iron and no disturbance.
struct SimSettings {
  SimMotion motion = SimMotion::tour;
  double duration_s = 120.0;                ///< the rows are t = 0, 1/rate, ... below duration_s (at least one)
  double rate_hz = 100.0;                   ///< gyro and accelerometer rate
  double mag_rate_hz = 0.0;                 ///< the magnetometer's own rate, <= rate_hz (0: every row)
  bool mag_hold = false;                    ///< between magnetometer samples: the last reading repeated (true) or none
  double heading_rad = 0.5235987755982988;  ///< true heading at the start (30 deg)
  double F_uT = 45.0;                       ///< Earth field magnitude
  double declination_rad = 0.17453292519943295;                         ///< 10 deg
  double dip_rad = 0.6981317007977318;                                  ///< 40 deg
  Vec3 gyro_bias_rad_s = Vec3(0.2, -0.3, 0.25) * 0.017453292519943295;  ///< b_g, sensor axes
  double gyro_noise_rad_s_sqrt_hz = 0.01 * 0.017453292519943295;        ///< white noise density
  double acc_noise_m_s2 = 0.02;                                         ///< per sample and axis
  double mag_noise_uT = 0.3;                                            ///< per sample and axis
  Vec3 hard_iron_s_uT = Vec3::Zero();  ///< b_s, sensor axes: what `maghead calibrate` should find
  Vec3 magnet_b_uT = Vec3::Zero();     ///< b_m of a magnet attached inside the disturbance window, body axes
  Vec3 anomaly_n_uT = Vec3::Zero();    ///< m_A^n inside the disturbance window, NED
  /// The disturbance window, s; both NaN: 40 % to 70 % of the duration.
  double disturbance_from_s = std::numeric_limits<double>::quiet_NaN();
  double disturbance_to_s = std::numeric_limits<double>::quiet_NaN();
  Mat3 C_b_s = Mat3::Identity();  ///< the sensor's mounting, v_b = C_b_s v_s (a --sensor-axes mapping)
  /// The IMU's latency, s, in [0, 1]: the readings of the row at t are the motion's (attitude, rate, acceleration,
  /// field) at t - latency_s, the truth the motion's at t (what `ahrs --param gyro_delay_s` undoes)
  double latency_s = 0.0;
  std::uint64_t seed = 1;  ///< of the noise: the same settings and seed give the same recording
};

/// One simulated row: the readings in sensor axes and the truth.
struct SimRow {
  double t_s = 0.0;
  Vec3 gyr_s = Vec3::Zero();      ///< rad/s
  Vec3 acc_s = Vec3::Zero();      ///< specific force, m/s^2
  Vec3 mag_s = Vec3::Zero();      ///< uT; meaningless when !has_mag
  bool has_mag = true;            ///< a magnetometer reading in this row (a held one counts)
  Quat q_n_b = Quat::Identity();  ///< true attitude, body FRD to NED with true north
  double roll_rad = 0.0, pitch_rad = 0.0, heading_rad = 0.0;  ///< its Euler angles, heading in [0, 2 pi)
  bool disturbed = false;  ///< the row's readings carry the magnet or the anomaly (any part of the fade)
};

/// The attitude of a motion at time t (periodic; any finite t), starting at true heading heading_rad, with its
/// Euler angles (roll, pitch, unwrapped yaw) in `euler` when given.
Quat sim_attitude(SimMotion motion, double heading_rad, double t, Vec3* euler = nullptr) noexcept;
/// The body's linear acceleration in NED at time t, m/s^2 (non-zero only while shaking).
Vec3 sim_acceleration_n(SimMotion motion, double t) noexcept;

/// Generates the rows one after the other in constant memory.
class RecordingSimulator {
 public:
  /// Largest number of rows (duration_s * rate_hz) accepted.
  static constexpr double kMaxRows = 1e8;

  /// Checks the settings (InputError naming the option as `style` spells it: finite values, rate_hz in
  /// (0, 100 kHz], mag_rate_hz in [0, rate_hz], duration_s > 0 and at most kMaxRows rows, F_uT > 0, dip in
  /// [-90, 90] deg, noises >= 0, a window with from < to, latency_s in [0, 1]; C_b_s must be a rotation, as
  /// parse_sensor_axes makes it).
  explicit RecordingSimulator(const SimSettings& s, OptionStyle style = OptionStyle::python);

  std::size_t size() const { return n_; }
  /// The Earth field m_E^n, NED, uT.
  const Vec3& field_n() const { return m_E_n_; }
  /// The disturbance window actually used, s.
  double disturbance_from_s() const { return from_; }
  double disturbance_to_s() const { return to_; }
  /// The next row; false when all size() rows have been given.
  bool next(SimRow& row);

 private:
  struct Rng {
    std::uint64_t state[4];
    double normal();
    bool have_spare = false;
    double spare = 0.0;
  };
  double fade(double t) const noexcept;
  SimSettings s_;
  std::size_t n_ = 0, k_ = 0;
  Vec3 m_E_n_ = Vec3::Zero();
  double from_ = 0.0, to_ = 0.0;
  double gyro_sigma_ = 0.0;
  Quat q_prev_ = Quat::Identity();
  Vec3 held_mag_ = Vec3::Zero();
  Rng rng_{};
};

}  // namespace maghead
