// Recordings simulated from a known attitude history (simulate.hpp).
#include "maghead/simulate.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>

#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/field.hpp"

namespace maghead {

namespace {

constexpr double kG = 9.80665;  // standard gravity, m/s^2
constexpr double kFadeS = 1.0;  // a disturbance fades in and out over this time, s

enum class Kind { rest, turns, coning, shaking, tumble };
struct Phase {
  double start_s, length_s;
  Kind kind;
};

// The tour (period 120 s) and the single motions (period 40 s): each starts with a rest.
constexpr std::array<Phase, 7> kTour{{{0, 10, Kind::rest},
                                      {10, 30, Kind::turns},
                                      {40, 5, Kind::rest},
                                      {45, 30, Kind::coning},
                                      {75, 5, Kind::rest},
                                      {80, 25, Kind::shaking},
                                      {105, 15, Kind::rest}}};
constexpr double kTourPeriodS = 120.0;
constexpr double kSingleRestS = 10.0, kSinglePeriodS = 40.0;

// The phase at time t (any finite t; periodic), and the time since its start.
Phase phase_at(SimMotion m, double t, double& tau) {
  if (m == SimMotion::rest) {
    tau = 0.0;
    return {0, 1, Kind::rest};
  }
  if (m == SimMotion::tour) {
    double u = std::fmod(t, kTourPeriodS);
    if (u < 0) u += kTourPeriodS;
    for (const Phase& p : kTour)
      if (u < p.start_s + p.length_s) {
        tau = u - p.start_s;
        return p;
      }
    tau = 0.0;
    return kTour.back();
  }
  double u = std::fmod(t, kSinglePeriodS);
  if (u < 0) u += kSinglePeriodS;
  const Kind k = m == SimMotion::turns    ? Kind::turns
                 : m == SimMotion::coning ? Kind::coning
                 : m == SimMotion::tumble ? Kind::tumble
                                          : Kind::shaking;
  if (u < kSingleRestS) {
    tau = u;
    return {0, kSingleRestS, Kind::rest};
  }
  tau = u - kSingleRestS;
  return {kSingleRestS, kSinglePeriodS - kSingleRestS, k};
}

double sine(double amplitude, double hz, double tau) { return amplitude * std::sin(kTwoPi * hz * tau); }

// Euler angles (roll, pitch, unwrapped yaw) at time tau into a phase of length T.
Vec3 phase_euler(const Phase& p, double tau, double heading) {
  const double T = p.length_s, u = tau / T;
  const double w = std::sin(kPi * u) * std::sin(kPi * u);  // envelope: 0 at both ends with zero slope
  switch (p.kind) {
    case Kind::turns: {
      // Two full turns: yaw = 4 pi (u - sin(2 pi u) / (2 pi)), rate 0 at both ends, peak 8 pi / T.
      const double yaw = 2.0 * kTwoPi * (u - std::sin(kTwoPi * u) / kTwoPi);
      return {deg_to_rad(10.0) * w, 0.0, heading + yaw};
    }
    case Kind::coning:
      return {w * sine(deg_to_rad(30.0), 0.25, tau), w * sine(deg_to_rad(20.0), 0.37, tau),
              heading + w * sine(deg_to_rad(45.0), 0.15, tau)};
    case Kind::shaking:
      return {w * sine(deg_to_rad(5.0), 0.4, tau), w * sine(deg_to_rad(4.0), 0.55, tau),
              heading + w * sine(deg_to_rad(10.0), 0.3, tau)};
    case Kind::tumble: {
      // Two full rolls and one full turn (monotone, rate 0 at both ends) with the pitch swinging +-60 deg: the
      // field's direction in the body covers the sphere, as a calibration wants.
      const double s = u - std::sin(kTwoPi * u) / kTwoPi;
      return {2.0 * kTwoPi * s, w * sine(deg_to_rad(60.0), 3.0 / T, tau), heading + kTwoPi * s};
    }
    case Kind::rest:
      break;
  }
  return {0.0, 0.0, heading};
}

// Shaking: position p = w(u) (A_i sin(2 pi f_i tau)); its second derivative, exact.
constexpr std::array<double, 3> kShakeAmplitudeM{0.10, 0.06, 0.03};
constexpr std::array<double, 3> kShakeHz{1.1, 1.7, 2.3};

Quat quat_from_euler(const Vec3& e) {
  return Quat(Eigen::AngleAxisd(e.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(e.y(), Vec3::UnitY()) *
              Eigen::AngleAxisd(e.x(), Vec3::UnitX()));
}

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

const char* sim_motion_name(SimMotion m) noexcept {
  switch (m) {
    case SimMotion::tour:
      return "tour";
    case SimMotion::turns:
      return "turns";
    case SimMotion::coning:
      return "coning";
    case SimMotion::shaking:
      return "shaking";
    case SimMotion::tumble:
      return "tumble";
    case SimMotion::rest:
      return "rest";
  }
  return "tour";
}

SimMotion parse_sim_motion(std::string_view name) {
  for (SimMotion m :
       {SimMotion::tour, SimMotion::turns, SimMotion::coning, SimMotion::shaking, SimMotion::tumble, SimMotion::rest})
    if (name == sim_motion_name(m)) return m;
  throw InputError(fmt::format("motion '{}' is not one of tour, turns, coning, shaking, tumble, rest", name));
}

Quat sim_attitude(SimMotion motion, double heading_rad, double t, Vec3* euler) noexcept {
  double tau = 0.0;
  const Phase p = phase_at(motion, t, tau);
  const Vec3 e = phase_euler(p, tau, heading_rad);
  if (euler) *euler = e;
  return quat_from_euler(e);
}

Vec3 sim_acceleration_n(SimMotion motion, double t) noexcept {
  double tau = 0.0;
  const Phase p = phase_at(motion, t, tau);
  if (p.kind != Kind::shaking) return Vec3::Zero();
  const double T = p.length_s, u = tau / T;
  // w = sin^2(pi u) = (1 - cos(2 pi u)) / 2: w' = (pi / T) sin(2 pi u), w'' = (2 pi^2 / T^2) cos(2 pi u).
  const double w = std::sin(kPi * u) * std::sin(kPi * u);
  const double w1 = kPi / T * std::sin(kTwoPi * u), w2 = 2.0 * kPi * kPi / (T * T) * std::cos(kTwoPi * u);
  Vec3 a;
  for (int i = 0; i < 3; ++i) {
    const double om = kTwoPi * kShakeHz[static_cast<std::size_t>(i)], A = kShakeAmplitudeM[static_cast<std::size_t>(i)];
    const double g0 = A * std::sin(om * tau), g1 = A * om * std::cos(om * tau), g2 = -A * om * om * std::sin(om * tau);
    a(i) = w2 * g0 + 2.0 * w1 * g1 + w * g2;
  }
  return a;
}

double RecordingSimulator::Rng::normal() {
  // xoshiro256** and Box-Muller: the same numbers on every platform (std::normal_distribution is not).
  if (have_spare) {
    have_spare = false;
    return spare;
  }
  const auto next = [this] {
    const std::uint64_t r = rotl(state[1] * 5, 7) * 9, t = state[1] << 17;
    state[2] ^= state[0];
    state[3] ^= state[1];
    state[1] ^= state[2];
    state[0] ^= state[3];
    state[2] ^= t;
    state[3] = rotl(state[3], 45);
    return r;
  };
  const double u1 = (double(next() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
  const double u2 = double(next() >> 11) * 0x1.0p-53;          // [0, 1)
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare = r * std::sin(kTwoPi * u2);
  have_spare = true;
  return r * std::cos(kTwoPi * u2);
}

RecordingSimulator::RecordingSimulator(const SimSettings& s, OptionStyle style) : s_(s) {
  const auto name = [style](const char* n) { return option_name(style, n); };
  const auto finite3 = [&](const Vec3& v, const char* n) {
    if (!v.allFinite()) throw InputError(name(n) + ": the components must be finite numbers");
  };
  const auto non_negative = [&](double x, double shown, const char* n) {
    if (!std::isfinite(x) || x < 0) throw InputError(fmt::format("{}: {} is not a finite number >= 0", name(n), shown));
  };
  if (!std::isfinite(s.rate_hz) || !(s.rate_hz > 0) || s.rate_hz > 1e5)
    throw InputError(fmt::format("{}: {} Hz is not in (0, 100000]", name("rate_hz"), s.rate_hz));
  if (!std::isfinite(s.duration_s) || !(s.duration_s > 0))
    throw InputError(fmt::format("{}: {} s is not a finite time > 0", name("duration_s"), s.duration_s));
  const double rows = std::ceil(s.duration_s * s.rate_hz);
  if (rows > kMaxRows)
    throw InputError(fmt::format("{} * {}: {} rows, more than the 1e8 a recording may have", name("duration_s"),
                                 name("rate_hz"), rows));
  n_ = std::max<std::size_t>(1, static_cast<std::size_t>(rows));
  if (!std::isfinite(s.mag_rate_hz) || s.mag_rate_hz < 0 || s.mag_rate_hz > s.rate_hz)
    throw InputError(
        fmt::format("{}: {} Hz is not in [0, {}] (0: every row)", name("mag_rate_hz"), s.mag_rate_hz, name("rate_hz")));
  if (!std::isfinite(s.heading_rad)) throw InputError(name("heading_deg") + ": the heading must be a finite number");
  if (!std::isfinite(s.F_uT) || !(s.F_uT > 0) || s.F_uT > 1e6)
    throw InputError(fmt::format("{}: {} uT is not in (0, 1e6]", name("field_norm"), s.F_uT));
  if (!std::isfinite(s.dip_rad) || std::abs(s.dip_rad) > kPi / 2)
    throw InputError(fmt::format("{}: {} deg is not in [-90, 90]", name("dip_deg"), rad_to_deg(s.dip_rad)));
  if (!std::isfinite(s.declination_rad) || std::abs(s.declination_rad) > kPi)
    throw InputError(
        fmt::format("{}: {} deg is not in [-180, 180]", name("declination_deg"), rad_to_deg(s.declination_rad)));
  finite3(s.gyro_bias_rad_s, "gyro_bias_deg_s");
  non_negative(s.gyro_noise_rad_s_sqrt_hz, rad_to_deg(s.gyro_noise_rad_s_sqrt_hz), "gyro_noise_deg_s_sqrt_hz");
  non_negative(s.acc_noise_m_s2, s.acc_noise_m_s2, "acc_noise_m_s2");
  non_negative(s.mag_noise_uT, s.mag_noise_uT, "mag_noise_uT");
  finite3(s.hard_iron_s_uT, "hard_iron_uT");
  finite3(s.magnet_b_uT, "magnet_uT");
  finite3(s.anomaly_n_uT, "anomaly_uT");
  const bool from_given = !std::isnan(s.disturbance_from_s), to_given = !std::isnan(s.disturbance_to_s);
  if (from_given != to_given)
    throw InputError(name("disturbance_s") + ": give both the start and the end of the window");
  from_ = from_given ? s.disturbance_from_s : 0.4 * s.duration_s;
  to_ = to_given ? s.disturbance_to_s : 0.7 * s.duration_s;
  if (!std::isfinite(from_) || !std::isfinite(to_) || !(from_ < to_))
    throw InputError(
        fmt::format("{}: the window {} to {} s needs finite times, start < end", name("disturbance_s"), from_, to_));
  if (!std::isfinite(s.latency_s) || s.latency_s < 0 || s.latency_s > 1.0)
    throw InputError(fmt::format("{}: {} s is not in [0, 1]", name("latency_s"), s.latency_s));
  if (!s.C_b_s.allFinite() || !(s.C_b_s * s.C_b_s.transpose()).isIdentity(1e-9) ||
      std::abs(s.C_b_s.determinant() - 1.0) > 1e-9)
    throw InputError(name("sensor_axes") + ": the mounting is not a rotation");
  m_E_n_ = field_ned(s.F_uT, s.declination_rad, s.dip_rad);
  gyro_sigma_ = s.gyro_noise_rad_s_sqrt_hz * std::sqrt(s.rate_hz);
  std::uint64_t x = s.seed;
  for (auto& w : rng_.state) w = splitmix64(x);
  q_prev_ = sim_attitude(s.motion, s.heading_rad, -1.0 / s.rate_hz - s.latency_s);
}

double RecordingSimulator::fade(double t) const noexcept {
  const auto smoothstep = [](double x) {
    x = std::clamp(x, 0.0, 1.0);
    return x * x * (3.0 - 2.0 * x);
  };
  if (t < from_ || t > to_) return 0.0;
  const double ramp = std::min(kFadeS, 0.5 * (to_ - from_));
  return smoothstep((t - from_) / ramp) * smoothstep((to_ - t) / ramp);
}

bool RecordingSimulator::next(SimRow& row) {
  if (k_ >= n_) return false;
  const double dt = 1.0 / s_.rate_hz, t = double(k_) * dt;
  Vec3 e;
  const Quat q = sim_attitude(s_.motion, s_.heading_rad, t, &e);
  // The sensors read the motion latency_s ago (ts); the truth is now's.
  const double ts = t - s_.latency_s;
  const Quat q_s = s_.latency_s > 0.0 ? sim_attitude(s_.motion, s_.heading_rad, ts) : q;
  Quat dq = q_prev_.conjugate() * q_s;
  if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
  const Eigen::AngleAxisd aa(dq);
  const Vec3 w_b = aa.angle() * aa.axis() / dt;
  const Mat3 C_s_b = s_.C_b_s.transpose();
  const Mat3 C_b_n = q_s.toRotationMatrix().transpose();
  const auto noise = [this](double sigma) {
    const double x = rng_.normal(), y = rng_.normal(), z = rng_.normal();
    return Vec3(sigma * x, sigma * y, sigma * z);
  };
  row.t_s = t;
  row.gyr_s = C_s_b * w_b + s_.gyro_bias_rad_s + noise(gyro_sigma_);
  row.acc_s = C_s_b * (C_b_n * (sim_acceleration_n(s_.motion, ts) - Vec3(0, 0, kG))) + noise(s_.acc_noise_m_s2);
  const double f = fade(ts);
  row.disturbed = f > 0.0 && (s_.magnet_b_uT.squaredNorm() > 0.0 || s_.anomaly_n_uT.squaredNorm() > 0.0);
  const Vec3 m_s = s_.hard_iron_s_uT + C_s_b * (C_b_n * (m_E_n_ + f * s_.anomaly_n_uT) + f * s_.magnet_b_uT) +
                   noise(s_.mag_noise_uT);
  // A magnetometer of its own rate reads at the first row of each of its periods.
  const bool reads =
      s_.mag_rate_hz <= 0.0 || k_ == 0 ||
      std::floor(double(k_) * s_.mag_rate_hz / s_.rate_hz) > std::floor(double(k_ - 1) * s_.mag_rate_hz / s_.rate_hz);
  if (reads) held_mag_ = m_s;
  row.mag_s = held_mag_;
  row.has_mag = reads || s_.mag_hold;
  row.q_n_b = q;
  if (q.w() < 0) row.q_n_b.coeffs() = -q.coeffs();
  row.roll_rad = e.x();
  row.pitch_rad = e.y();
  row.heading_rad = wrap_heading_rad(e.z());
  q_prev_ = q_s;
  ++k_;
  return true;
}

}  // namespace maghead
