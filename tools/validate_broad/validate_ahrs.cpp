// Real-data validation of the AHRS on the 11 BROAD trials in ../shared/data/broad (CC BY 4.0, Laidig et al. 2021).
//
// For each trial: the AHRS in real time (causal) and smoothed, and the per-sample compass (HeadingPipeline, the
// `maghead heading` defaults), scored with BROAD's metric (orientation_error.hpp) over the movement samples:
// heading and inclination RMSE per trial, group means (undisturbed 02-18, disturbed 24-36), and the consistency of
// the AHRS heading sigma (fraction of errors within 1 and 2 sigma, median sigma, mean |error| in the tenth of
// samples with the smallest and the largest sigma).
//
// Frames: BROAD's q_ref rotates sensor vectors into ENU whose north is the IMU's MAGNETIC north (declination 0).
// Sensor axes: z up at rest (the accelerometer reads +g on z), x taken as forward: FLU, spec `x,-y,-z`. The
// reference is converted once to maghead's q_n_b (body FRD to NED), nav_from_body_from_enu_sensor().
//
// Modes: (none) the tables; --check: exit 1 when a figure leaves its regression bound (below), 77 without the
// data; --loo: leave-one-out over a small grid of physical parameters (docs/ahrs.md); --vqf: the VQF peer beside
// VQF 2.1.1's figures (print_vqf_peer), --vqf-check the same with exit 1 on a disagreement; --trace K [STEP FROM],
// --trace-smooth, --trace-backward, --trace-vqf: trial K's errors over time (filter, smoother, backward pass, VQF
// peer); --gyro-scale: the gyro's scale error against the reference (print_gyro_scale); --mag-delay: the
// magnetometer's latency (print_mag_delay); --diag: flag shares; --magnet-scale: an attached magnet's offset
// scaled 0.5-8x (print_magnet_scale);
// --residual-iron: a hard iron the calibration does not know, 0-4 uT (print_residual_iron); --translation-field:
// rotation trials re-played through the field a translation trial's path crosses (print_translation_field);
// --force-tilt: the fast tilt error fitted by the horizontal force and a time offset (print_force_tilt);
// --combined: rotation trials carried along a translation trial's path, its acceleration and field (print_combined);
// --set name=value: a parameter changed (a short name below or the library name; exploration only).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "maghead/ahrs.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/orientation_error.hpp"
#include "maghead/pipeline.hpp"
#include "vqf_peer.hpp"

namespace {

using maghead::Quat;
using maghead::Vec3;

constexpr int kExitSkipped = 77;  // CTest SKIP_RETURN_CODE

const char* const kTrials[] = {"02_undisturbed_slow_rotation_B",
                               "05_undisturbed_slow_rotation_with_breaks_B",
                               "07_undisturbed_fast_rotation_B",
                               "10_undisturbed_slow_translation_A",
                               "15_undisturbed_fast_translation_A",
                               "18_undisturbed_fast_translation_with_breaks_B",
                               "24_disturbed_tapping_A",
                               "27_disturbed_phone_vibration_B",
                               "30_disturbed_stationary_magnet_C",
                               "33_disturbed_attached_magnet_2cm",
                               "36_disturbed_attached_magnet_5cm"};
constexpr std::size_t kTrialCount = std::size(kTrials);
constexpr std::size_t kUndisturbed = 6;  // the first six

struct Trial {
  std::string name;
  std::vector<maghead::AhrsSample> samples;
  std::vector<Quat> ref;  // q_n_b of the reference; w = NaN where lost
  std::vector<char> movement;
  std::vector<Vec3> pos_n;  // reference position, NED axes (from BROAD's ENU), m; NaN where lost
};

Trial load(const std::string& dir, const char* name, const maghead::Mat3& C_b_s) {
  Trial t;
  t.name = name;
  const std::string path = dir + name + ".csv";
  std::ifstream in(path, std::ios::binary);
  maghead::CsvReader csv(in, path);
  const char* cols[] = {"t_s",        "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s", "acc_x_m_s2",  "acc_y_m_s2",
                        "acc_z_m_s2", "mag_x_uT",    "mag_y_uT",    "mag_z_uT",    "opt_qw",      "opt_qx",
                        "opt_qy",     "opt_qz",      "movement",    "opt_pos_x_m", "opt_pos_y_m", "opt_pos_z_m"};
  std::array<std::size_t, 18> c{};
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = csv.require(cols[i]);
  std::array<double, 18> v{};
  double t_prev = 0.0;
  bool first = true;
  while (csv.next()) {
    for (std::size_t i = 0; i < c.size(); ++i)
      if (maghead::parse_number(csv.field(c[i]), v[i]) != maghead::NumberStatus::ok) v[i] = std::nan("");
    maghead::AhrsSample s;
    s.gyr_s = Vec3(v[1], v[2], v[3]);
    s.acc_s = Vec3(v[4], v[5], v[6]);
    s.mag_s = Vec3(v[7], v[8], v[9]);
    s.has_mag = s.mag_s.allFinite();
    s.dt_s = first ? 0.0 : v[0] - t_prev;
    t_prev = v[0];
    first = false;
    t.samples.push_back(s);
    const Quat q_ref(v[10], v[11], v[12], v[13]);
    t.ref.push_back(std::isnan(v[10]) ? Quat(std::nan(""), 0, 0, 0)
                                      : maghead::nav_from_body_from_enu_sensor(q_ref, C_b_s));
    t.movement.push_back(v[14] != 0.0);
    t.pos_n.emplace_back(v[16], v[15], -v[17]);
  }
  return t;
}

// The index of a trial's first movement sample (its size when it has none).
std::size_t first_movement(const Trial& t) {
  return std::size_t(std::find(t.movement.begin(), t.movement.end(), 1) - t.movement.begin());
}

struct Score {
  double heading_rmse_deg = 0, incl_rmse_deg = 0;
  double within1 = 0, within2 = 0, median_sigma_deg = 0, err_low_tenth_deg = 0, err_high_tenth_deg = 0;
  std::vector<std::pair<double, double>> sigma_error;  ///< (sigma, |heading error|), deg, sorted by sigma
};

// Mean |heading error| of the tenth of the (sigma, error) pairs with the smallest and with the largest sigma.
std::pair<double, double> tenth_errors(const std::vector<std::pair<double, double>>& sorted) {
  const std::size_t tenth = std::max<std::size_t>(1, sorted.size() / 10);
  double lo = 0, hi = 0;
  for (std::size_t i = 0; i < tenth && i < sorted.size(); ++i) {
    lo += sorted[i].second;
    hi += sorted[sorted.size() - 1 - i].second;
  }
  return {lo / double(tenth), hi / double(tenth)};
}

Score score(const Trial& t, const std::vector<maghead::AhrsOutput>& out, bool sigma) {
  double sh = 0, si = 0;
  std::size_t n = 0, in1 = 0, in2 = 0;
  std::vector<std::pair<double, double>> sig_err;  // (sigma, |heading error|), deg
  for (std::size_t i = 0; i < t.samples.size(); ++i) {
    if (!t.movement[i] || std::isnan(t.ref[i].w())) continue;
    const auto e = maghead::orientation_error(out[i].q_n_b, t.ref[i]);
    sh += e.heading_rad * e.heading_rad;
    si += e.inclination_rad * e.inclination_rad;
    ++n;
    const double s = out[i].heading_sigma_rad;
    in1 += e.heading_rad <= s;
    in2 += e.heading_rad <= 2 * s;
    if (sigma) sig_err.emplace_back(maghead::rad_to_deg(s), maghead::rad_to_deg(e.heading_rad));
  }
  Score r;
  if (n == 0) return r;
  r.heading_rmse_deg = maghead::rad_to_deg(std::sqrt(sh / double(n)));
  r.incl_rmse_deg = maghead::rad_to_deg(std::sqrt(si / double(n)));
  r.within1 = double(in1) / double(n);
  r.within2 = double(in2) / double(n);
  if (sigma) {
    std::sort(sig_err.begin(), sig_err.end());
    r.median_sigma_deg = sig_err[sig_err.size() / 2].first;
    std::tie(r.err_low_tenth_deg, r.err_high_tenth_deg) = tenth_errors(sig_err);
    r.sigma_error = std::move(sig_err);
  }
  return r;
}

// The filter on the time-reversed trial alone (what the smoother combines), fed as smooth_ahrs feeds it.
std::vector<maghead::AhrsOutput> run_backward(const Trial& t, const maghead::AhrsSettings& settings) {
  const std::size_t n = t.samples.size();
  std::vector<maghead::AhrsOutput> out(n);
  maghead::AhrsSettings back = settings;
  back.params.mag_delay_s = 0.0;
  back.params.gyro_delay_s = 0.0;  // its extrapolation would run backwards in time: as the smoother's, in gyro time
  maghead::AhrsFilter b(back);
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = n - 1 - j;
    out[i] = b.update(maghead::reversed_ahrs_sample(t.samples, i, settings.params.mag_delay_s));
  }
  return out;
}

std::vector<maghead::AhrsOutput> run_ahrs(const Trial& t, const maghead::AhrsSettings& s, bool smooth) {
  std::vector<maghead::AhrsOutput> out(t.samples.size());
  if (smooth) {
    maghead::smooth_ahrs(s, t.samples, out);
  } else {
    maghead::AhrsFilter f(s);
    f.update(t.samples, out);
  }
  return out;
}

// The compass: accelerometer levelling and eq. (6.6) per sample, as an attitude quaternion for the metric.
std::vector<maghead::AhrsOutput> run_compass(const Trial& t, const maghead::SensorAxes& axes) {
  maghead::PipelineSettings ps;
  ps.axes = axes;
  maghead::HeadingPipeline p(ps);
  std::vector<maghead::AhrsOutput> out(t.samples.size());
  for (std::size_t i = 0; i < t.samples.size(); ++i) {
    const auto& s = t.samples[i];
    if (!s.has_mag) {
      if (i) out[i] = out[i - 1];
      continue;
    }
    const auto r = p.process(s.mag_s, s.acc_s);
    out[i].q_n_b = Eigen::AngleAxisd(r.true_heading_rad, Vec3::UnitZ()) *
                   Eigen::AngleAxisd(r.pitch_rad, Vec3::UnitY()) * Eigen::AngleAxisd(r.roll_rad, Vec3::UnitX());
  }
  return out;
}

struct Figures {
  std::array<Score, kTrialCount> rt, sm, compass;
};

double mean(const std::array<Score, kTrialCount>& s, bool undisturbed, double Score::*m) {
  double a = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < kTrialCount; ++i)
    if ((i < kUndisturbed) == undisturbed) {
      a += s[i].*m;
      ++n;
    }
  return a / double(n);
}

// tenth_errors over a group's movement samples pooled over its trials.
std::pair<double, double> pooled_tenth_errors(const std::array<Score, kTrialCount>& s, bool undisturbed) {
  std::vector<std::pair<double, double>> pooled;
  for (std::size_t i = 0; i < kTrialCount; ++i)
    if ((i < kUndisturbed) == undisturbed)
      pooled.insert(pooled.end(), s[i].sigma_error.begin(), s[i].sigma_error.end());
  std::sort(pooled.begin(), pooled.end());
  return tenth_errors(pooled);
}

}  // namespace

// `--set name=value`: a parameter for exploring (the reported figures use the defaults).
bool set_param(maghead::AhrsParams& p, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos) return false;
  const std::string k = kv.substr(0, eq);
  const double v = std::stod(kv.substr(eq + 1));
  if (k == "acc_order") {
    p.acc_lowpass_order = int(v);
    return true;
  }
  struct Entry {
    const char* name;
    double maghead::AhrsParams::*m;
  };
  static const Entry entries[] = {
      {"gyro_noise", &maghead::AhrsParams::gyro_noise_rad_s_sqrt_hz},
      {"gyro_bias_rw", &maghead::AhrsParams::gyro_bias_rw_rad_s2_sqrt_hz},
      {"gyro_scale", &maghead::AhrsParams::gyro_scale_sigma},
      {"gyro_scale_tau", &maghead::AhrsParams::gyro_scale_tau_s},
      {"gyro_heading_scale", &maghead::AhrsParams::gyro_heading_scale_sigma},
      {"acc_tau", &maghead::AhrsParams::acc_tau_s},
      {"acc_sigma", &maghead::AhrsParams::acc_sigma_rad},
      {"acc_lin_gain", &maghead::AhrsParams::acc_lin_gain},
      {"acc_rate_gain", &maghead::AhrsParams::acc_rate_gain_s},
      {"acc_reject", &maghead::AhrsParams::acc_reject_rel},
      {"mag_sigma", &maghead::AhrsParams::mag_heading_sigma_rad},
      {"mag_corr", &maghead::AhrsParams::mag_corr_time_s},
      {"mag_vec", &maghead::AhrsParams::mag_vector_sigma_rel},
      {"mag_norm_tol", &maghead::AhrsParams::mag_norm_tol},
      {"mag_dip_tol", &maghead::AhrsParams::mag_dip_tol_rad},
      {"mag_new", &maghead::AhrsParams::mag_new_field_s},
      {"iron_rw", &maghead::AhrsParams::mag_iron_rw_rel},
      {"iron_open", &maghead::AhrsParams::mag_iron_open_rel},
      {"iron_obs", &maghead::AhrsParams::mag_iron_observable_rel},
      {"iron_after", &maghead::AhrsParams::mag_iron_open_after_s},
      {"mag_lag", &maghead::AhrsParams::mag_lag_s},
      {"mag_delay", &maghead::AhrsParams::mag_delay_s},
      {"gyro_delay", &maghead::AhrsParams::gyro_delay_s},
      {"iron_rot", &maghead::AhrsParams::mag_iron_rotation_rad},
      {"mag_bias_gain", &maghead::AhrsParams::mag_bias_gain},
      {"rest_confirm", &maghead::AhrsParams::rest_confirm_s},
      {"rest_gyro", &maghead::AhrsParams::rest_gyro_rad_s},
      {"rest_acc", &maghead::AhrsParams::rest_acc_m_s2},
      {"update_interval", &maghead::AhrsParams::update_interval_s},
  };
  for (const auto& e : entries)
    if (k == e.name) {
      p.*e.m = v;
      return true;
    }
  try {  // a library name (docs/ahrs.md, Parameters), as the CLI's --param
    maghead::set_ahrs_param(p, k, v);
    return true;
  } catch (const maghead::InputError&) {
    return false;
  }
}

// The VQF peer on a trial: its 9D quaternion (sensor to ENU, magnetic north) as q_n_b.
static std::vector<maghead::AhrsOutput> run_vqf(const Trial& t, const maghead::Mat3& C_b_s) {
  vqf_peer::Vqf vqf(t.samples.size() > 1 ? t.samples[1].dt_s : 1.0 / 285.714285714);
  std::vector<maghead::AhrsOutput> out(t.samples.size());
  for (std::size_t i = 0; i < t.samples.size(); ++i) {
    const auto& s = t.samples[i];
    vqf.update(s.gyr_s.data(), s.acc_s.data(), s.has_mag ? s.mag_s.data() : nullptr);
    const auto q = vqf.quat9d();
    out[i].q_n_b = maghead::nav_from_body_from_enu_sensor(Quat(q[0], q[1], q[2], q[3]), C_b_s);
    const auto& b = vqf.bias_rad_s();
    out[i].gyro_bias_b = C_b_s * Vec3(b[0], b[1], b[2]);
  }
  return out;
}

// --force-tilt: what the fast tilt error is made of. Per sample with a reference: e = the horizontal part of the
// error rotation vector log(q_est q_ref^-1) (NED), f = the horizontal specific force and w = the horizontal rate,
// both turned into NED with the reference attitude; all high-passed (minus their centred 1-s means, where the
// reference is valid over the whole second), over the movement samples. The least-squares fit
// e = K f + tau w dt (K 2 x 2, tau one number): k = (K_EN - K_NE) / 2 is a tilt about the horizontal axis
// perpendicular to the force, towards it (e = k (e_D x f)); tau (samples) is how far the estimate's turning lags
// the reference's (a time offset between the two). Printed with the fast tilt's RMS before and after removing the
// fit, and the RMS of the 1-s means (the slow tilt error). The gyro alone (the accelerometer and magnetometer
// updates off) shows what the gyro and the reference disagree on; the filter and VQF what each makes of it.
struct ForceTilt {
  double k = 0.0, lag_samples = 0.0, rms_rad = 0.0, rms_after_rad = 0.0, slow_rms_rad = 0.0;
};

static ForceTilt force_tilt(const Trial& t, const std::vector<maghead::AhrsOutput>& out, const maghead::Mat3& C_b_s) {
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using Mat5 = Eigen::Matrix<double, 5, 5>;
  using Vec5 = Eigen::Matrix<double, 5, 1>;
  const std::size_t n = t.samples.size(), half = 143;  // 0.5 s at 285.7 Hz
  const double dt = n > 1 ? t.samples[1].dt_s : 0.0035;
  std::vector<Vec6> x(n, Vec6::Zero()), sum(n + 1, Vec6::Zero());  // (e, f, w dt), horizontal
  std::vector<double> valid_sum(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const bool ok = !std::isnan(t.ref[i].w());
    if (ok) {
      Quat d = out[i].q_n_b * t.ref[i].inverse();
      if (d.w() < 0.0) d.coeffs() *= -1.0;
      const Vec3 f_n = t.ref[i] * (C_b_s * t.samples[i].acc_s), w_n = t.ref[i] * (C_b_s * t.samples[i].gyr_s);
      x[i] << 2.0 * d.x(), 2.0 * d.y(), f_n.x(), f_n.y(), w_n.x() * dt, w_n.y() * dt;
    }
    valid_sum[i + 1] = valid_sum[i] + (ok ? 1.0 : 0.0);
    sum[i + 1] = sum[i] + x[i];
  }
  Mat5 AtA = Mat5::Zero();
  Vec5 Atb = Vec5::Zero();
  double bb = 0.0, slow = 0.0;
  std::size_t m = 0;
  for (std::size_t i = half; i + half < n; ++i) {
    if (!t.movement[i] || valid_sum[i + half + 1] - valid_sum[i - half] < double(2 * half + 1)) continue;
    const Vec6 mean = (sum[i + half + 1] - sum[i - half]) / double(2 * half + 1);
    const Vec6 h = x[i] - mean;
    Vec5 r0, r1;  // the rows of e_N and e_E in (K_NN, K_NE, K_EN, K_EE, tau)
    r0 << h(2), h(3), 0.0, 0.0, h(4);
    r1 << 0.0, 0.0, h(2), h(3), h(5);
    AtA += r0 * r0.transpose() + r1 * r1.transpose();
    Atb += r0 * h(0) + r1 * h(1);
    bb += h(0) * h(0) + h(1) * h(1);
    slow += mean.head<2>().squaredNorm();
    ++m;
  }
  ForceTilt r;
  if (m == 0) return r;
  const Eigen::LDLT<Mat5> ldlt(AtA);
  if (ldlt.info() != Eigen::Success) return r;
  const Vec5 c = ldlt.solve(Atb);
  r.k = 0.5 * (c(2) - c(1));
  r.lag_samples = -c(4);  // e = tau w dt with tau < 0: the estimate is behind
  r.rms_rad = std::sqrt(bb / double(m));
  r.rms_after_rad = std::sqrt(std::max(0.0, bb - c.dot(Atb)) / double(m));  // residual: b'b - c'A'b
  r.slow_rms_rad = std::sqrt(slow / double(m));
  return r;
}

static int print_force_tilt(const std::vector<Trial>& trials, const maghead::AhrsSettings& settings) {
  maghead::AhrsSettings gyro_only = settings;
  gyro_only.params.acc_sigma_rad = 1.0;
  gyro_only.params.mag_heading_sigma_rad = 100.0;
  fmt::print(
      "Fast tilt error (1-s high-pass) fitted as K f + tau w dt, movement samples: k in 1e-4 rad per m/s^2 "
      "(e = k e_D x f), lag = -tau in samples; fast tilt RMS before -> after removing the fit, and the slow (1-s "
      "mean) tilt RMS, deg\n\n"
      "| trial | f RMS, m/s^2 | gyro alone: k, lag, fast, slow | filter | VQF |\n"
      "|---|---|---|---|---|\n");
  for (const Trial& t : trials) {
    const ForceTilt g = force_tilt(t, run_ahrs(t, gyro_only, false), settings.axes.C_b_s);
    const ForceTilt a = force_tilt(t, run_ahrs(t, settings, false), settings.axes.C_b_s);
    const ForceTilt v = force_tilt(t, run_vqf(t, settings.axes.C_b_s), settings.axes.C_b_s);
    double f2 = 0.0;
    std::size_t m = 0;
    for (std::size_t i = 0; i < t.samples.size(); ++i) {
      if (!t.movement[i] || std::isnan(t.ref[i].w())) continue;
      const Vec3 f_n = t.ref[i] * (settings.axes.C_b_s * t.samples[i].acc_s);
      f2 += f_n.head<2>().squaredNorm();
      ++m;
    }
    const auto cell = [](const ForceTilt& x) {
      return fmt::format("{:+.1f}, {:.2f}, {:.2f} -> {:.2f}, {:.2f}", 1e4 * x.k, x.lag_samples,
                         maghead::rad_to_deg(x.rms_rad), maghead::rad_to_deg(x.rms_after_rad),
                         maghead::rad_to_deg(x.slow_rms_rad));
    };
    fmt::print("| {} | {:.1f} | {} | {} | {} |\n", t.name.substr(0, 2), m ? std::sqrt(f2 / double(m)) : 0.0, cell(g),
               cell(a), cell(v));
  }
  return 0;
}

// --vqf: the VQF peer (bench/peer/vqf_peer.hpp, a re-implementation of VQF at its defaults) on the same trials,
// beside VQF 2.1.1's own real-time figures as issue 11 lists them (heading / inclination RMSE, deg), to show that
// the peer is faithful. VQF's 9D quaternion is sensor to ENU with magnetic north, BROAD's reference frame.
// With check (--vqf-check, a CTest): exit 1 when a trial's figure differs from VQF 2.1.1's by more than 0.02 deg
// (the figures are rounded to 0.01 deg: 0.005 deg, plus rounding-order differences of two implementations).
// --gyro-scale: the gyro's rate-proportional error, measured against the optical reference. Over windows of T s
// entirely in movement (reference valid at both ends), the gyro (bias: its mean over the first half's rest samples)
// is integrated and compared with the reference's rotation over the window; the error rotation in NED, split into
// its vertical (heading) and horizontal (tilt) parts. Its variance over the sum of tau_sf |w|^2 dt (tau_sf 1 s) is
// k_sf^2 of the filter's random-walk model (docs/ahrs.md: gyro_heading_scale_sigma, gyro_scale_sigma).
static int print_gyro_scale(const std::vector<Trial>& trials, const maghead::Mat3& C_b_s) {
  for (const double T : {2.0, 5.0, 10.0}) {
    double sum_h = 0.0, sum_t = 0.0, sum_w = 0.0;
    std::size_t windows = 0;
    for (const Trial& t : trials) {
      const std::size_t n = t.samples.size();
      Vec3 bias = Vec3::Zero();
      std::size_t rest = 0;
      for (std::size_t i = 0; i < n / 2; ++i)
        if (!t.movement[i]) {
          bias += C_b_s * t.samples[i].gyr_s;
          ++rest;
        }
      if (rest) bias /= double(rest);
      const double dt = t.samples.size() > 1 ? t.samples[1].dt_s : 0.0035;
      const auto len = std::size_t(T / dt);
      for (std::size_t s0 = 0; s0 + len < n; s0 += len) {
        const std::size_t s1 = s0 + len;
        if (std::isnan(t.ref[s0].w()) || std::isnan(t.ref[s1].w())) continue;
        bool moving = true;
        for (std::size_t i = s0; i <= s1 && moving; ++i) moving = t.movement[i] != 0;
        if (!moving) continue;
        Quat q = Quat::Identity();
        double w2 = 0.0;
        for (std::size_t i = s0 + 1; i <= s1; ++i) {
          const Vec3 w = C_b_s * t.samples[i].gyr_s - bias;
          const double h = t.samples[i].dt_s;
          w2 += w.squaredNorm() * h;
          const Vec3 v = w * h;
          q = (q * Quat(Eigen::AngleAxisd(v.norm(), v.norm() > 0 ? Vec3(v.normalized()) : Vec3::UnitX()))).normalized();
        }
        const Quat e_n = t.ref[s0] * (t.ref[s0].conjugate() * t.ref[s1]) * q.conjugate() * t.ref[s0].conjugate();
        const Eigen::AngleAxisd aa(e_n);
        const Vec3 v = aa.angle() * aa.axis();
        sum_h += v.z() * v.z();
        sum_t += 0.5 * (v.x() * v.x() + v.y() * v.y());
        sum_w += w2;  // tau_sf = 1 s
        ++windows;
      }
    }
    fmt::print("windows of {:4.1f} s: {:3d} windows, k_sf heading {:.4f}, tilt (per axis) {:.4f}\n", T, windows,
               std::sqrt(sum_h / sum_w), std::sqrt(sum_t / sum_w));
  }
  return 0;
}

// --mag-delay: the magnetometer's latency behind the gyro. In a field fixed in NED the body-axes reading turns as
// dm/dt = -w x m; over the movement samples of the undisturbed trials, the rate of the reading (a centred difference
// over 2 x 8 samples: the stream holds values) is compared with -w(t - s dt) x m for shifts s of the gyro, and the
// mean squared mismatch printed per shift: its minimum is the delay (docs/ahrs.md: mag_delay_s).
static int print_mag_delay(const std::vector<Trial>& trials, const maghead::Mat3& C_b_s) {
  constexpr int kHalf = 8, kMaxShift = 8;
  std::array<double, 2 * kMaxShift + 1> total{};
  for (std::size_t k = 0; k < kUndisturbed; ++k) {
    const auto& in = trials[k].samples;
    const std::size_t n = in.size();
    std::array<double, 2 * kMaxShift + 1> sum{};
    std::size_t count = 0;
    for (std::size_t i = kHalf + kMaxShift; i + kHalf + kMaxShift < n; ++i) {
      if (!trials[k].movement[i] || !in[i].has_mag || !in[i - kHalf].has_mag || !in[i + kHalf].has_mag) continue;
      double span = 0.0;
      for (std::size_t j = i - kHalf + 1; j <= i + kHalf; ++j) span += in[j].dt_s;
      const Vec3 m = C_b_s * in[i].mag_s;
      const Vec3 dm = C_b_s * (in[i + kHalf].mag_s - in[i - kHalf].mag_s) / span;
      for (int s = -kMaxShift; s <= kMaxShift; ++s) {
        const Vec3 w = C_b_s * in[std::size_t(std::ptrdiff_t(i) - s)].gyr_s;
        sum[std::size_t(s + kMaxShift)] += (dm + w.cross(m)).squaredNorm();
      }
      ++count;
    }
    int best = 0;
    for (int s = -kMaxShift; s <= kMaxShift; ++s) {
      const std::size_t j = std::size_t(s + kMaxShift);
      total[j] += sum[j] / double(count);
      if (sum[j] < sum[std::size_t(best + kMaxShift)]) best = s;
    }
    fmt::print("{}: the gyro {} samples ({:.1f} ms) earlier fits best\n", trials[k].name, best,
               1e3 * best * in[1].dt_s);
  }
  fmt::print("mean squared mismatch (uT/s)^2 by gyro shift (samples), undisturbed trials:");
  for (int s = -kMaxShift; s <= kMaxShift; ++s)
    fmt::print(" {}:{:.0f}", s, total[std::size_t(s + kMaxShift)] / double(kUndisturbed));
  fmt::print("\n");
  return 0;
}

// The magnetometer's azimuth error with the reference attitude over the movement samples (rad; NaN elsewhere),
// minus its mean over them when demean, and the sample count. BROAD's reference north is magnetic north as this IMU
// sees it at rest, so without demean it is the error a perfect attitude would leave in the heading.
static std::pair<std::vector<double>, std::size_t> mag_azimuth_error(const Trial& t, const maghead::Mat3& C_b_s,
                                                                     bool demean) {
  const std::size_t n = t.samples.size();
  std::vector<double> az(n, std::numeric_limits<double>::quiet_NaN());
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!t.movement[i] || std::isnan(t.ref[i].w()) || !t.samples[i].has_mag) continue;
    const Vec3 m_n = t.ref[i].toRotationMatrix() * (C_b_s * t.samples[i].mag_s);
    az[i] = std::atan2(m_n.y(), m_n.x());
    sum += az[i];
    ++count;
  }
  const double mean_az = count && demean ? sum / double(count) : 0.0;
  for (double& a : az)
    if (!std::isnan(a)) a = std::remainder(a - mean_az, 2 * maghead::kPi);
  return {az, count};
}

// Means of az over consecutive windows of len samples that hold more than min_valid valid (non-NaN) samples:
// (first sample of the window, mean over its valid samples).
static std::vector<std::pair<std::size_t, double>> window_means(const std::vector<double>& az, std::size_t len,
                                                                std::size_t min_valid) {
  std::vector<std::pair<std::size_t, double>> means;
  for (std::size_t a = 0; len > 0 && a + len <= az.size(); a += len) {
    double m = 0.0;
    std::size_t k = 0;
    for (std::size_t i = a; i < a + len; ++i)
      if (!std::isnan(az[i])) {
        m += az[i];
        ++k;
      }
    if (k > min_valid) means.emplace_back(a, m / double(k));
  }
  return means;
}

// --mag-corr: the magnetometer's azimuth error and how fast it decorrelates in motion. With the reference attitude
// (so that no estimator error enters), the error is azimuth(C_n_b m_b) minus its trial mean (the reference's north
// is magnetic north as this IMU sees it at rest, up to an alignment constant). The filter's heading update models
// it as sigma^2 correlated over tau (mag_heading_sigma_rad, mag_corr_time_s): the mean of a window of W seconds has
// variance sigma^2 2 tau / W. Printed per trial: the error's standard deviation and, for W = 0.5, 1, 2 and 5 s
// wholly in movement, var(window means) W / 2, the sigma^2 tau the data show (the defaults: 0.05^2 x 1 s =
// 2.5e-3 rad^2 s).
static int print_mag_corr(const std::vector<Trial>& trials, const maghead::Mat3& C_b_s) {
  constexpr std::array<double, 4> kWindows_s = {0.5, 1.0, 2.0, 5.0};
  fmt::print("| trial | sd (deg) | sigma^2 tau (rad^2 s), W = 0.5 s | 1 s | 2 s | 5 s |\n|---|---|---|---|---|---|\n");
  for (const Trial& t : trials) {
    const auto [az, count] = mag_azimuth_error(t, C_b_s, true);
    if (count == 0) continue;
    double var = 0.0;
    for (const double a : az)
      if (!std::isnan(a)) var += a * a;
    fmt::print("| {} | {:.1f} |", t.name.substr(0, 2), maghead::rad_to_deg(std::sqrt(var / double(count))));
    const double rate_hz = 1.0 / t.samples[1].dt_s;
    for (const double W : kWindows_s) {
      const std::size_t len = std::size_t(W * rate_hz);
      double s1 = 0.0, s2 = 0.0;
      const auto means = window_means(az, len, len - 1);  // windows wholly in movement
      for (const auto& [a, m] : means) {
        s1 += m;
        s2 += m * m;
      }
      const double w = double(means.size());
      const double v = means.size() > 1 ? (s2 - s1 * s1 / w) / (w - 1.0) : 0.0;
      fmt::print(" {:.1e} |", v * W / 2);
    }
    fmt::print("\n");
  }
  return 0;
}

// --mag-error K [W]: trial K's magnetometer azimuth error against the reference's north, averaged over each W
// seconds (default 5) of movement, deg: where the magnetometer itself is off, whatever the estimator does.
static int print_mag_error(const Trial& t, const maghead::Mat3& C_b_s, double W) {
  const auto [az, count] = mag_azimuth_error(t, C_b_s, false);
  const std::size_t len = std::max<std::size_t>(1, std::size_t(W / t.samples[1].dt_s));
  for (const auto& [a, m] : window_means(az, len, len / 2))  // windows at least half in movement
    fmt::print("{:7.1f} {:+6.2f}\n", double(a) * t.samples[1].dt_s, maghead::rad_to_deg(m));
  return count ? 0 : 1;
}

// --magnet-scale: how the estimators degrade with the strength of an attached magnet. BROAD holds attached
// magnets at 1 to 5 cm (trials 32-36); 33 (2 cm) and 36 (5 cm) are here. In each, the magnet's offset in sensor axes
// is measured with the reference attitude: d = m_s - C_s_n m_ref_n, m_ref_n the field at the first rest (2 s in to
// 5 s before the first movement), d averaged over 0.5 s; where |d| > 3 uT (three times the undisturbed residual, whose
// median is 1 uT) the magnet is on, and its body-fixed offset is the componentwise median of d there. The trial is
// then re-played with (k - 1) times that offset added where the magnet is on (the on/off mask averaged over 0.5 s:
// attaching takes about that long), so that the offset is k times the measured one: a physical body-fixed magnet of
// another strength (k = 1: the recording itself). Printed: the offset's size, the AHRS's real-time and smoothed
// heading, its sigma's 1 / 2-sigma shares, and the VQF peer on the same samples.
// Not the stationary magnet (30): its anomaly is position-dependent, so it would be scaled sample by sample as
// measured, and the measurement carries the reference's own misalignment to the IMU (about 1 uT, orientation-
// dependent: inconsistent with the gyro). Scaled, that is no physical field: with the anomaly scaled to 0 the
// filters score worse than with it (3.7 / 2.8 deg against 1.7 / 2.3). A body-fixed offset is one constant vector,
// the median over the whole attachment, which such errors do not move.
static Trial scaled_magnet(const Trial& t, const maghead::Mat3& C_b_s, double k) {
  const std::size_t n = t.samples.size();
  const double dt = t.samples[1].dt_s;
  const std::size_t first_move = first_movement(t);
  const std::size_t rest_end = first_move > std::size_t(5.0 / dt) ? first_move - std::size_t(5.0 / dt) : 0;
  Vec3 m_ref_n = Vec3::Zero();
  std::size_t count = 0;
  for (std::size_t i = std::size_t(2.0 / dt); i < rest_end; ++i)
    if (!std::isnan(t.ref[i].w()) && t.samples[i].has_mag) {
      m_ref_n += t.ref[i].toRotationMatrix() * (C_b_s * t.samples[i].mag_s);
      ++count;
    }
  if (count == 0) throw std::runtime_error(t.name + ": no rest samples with a reference before the movement");
  m_ref_n /= double(count);
  // d per sample (held where the reference or the magnetometer is missing), then centred 0.5-s means via prefix sums.
  std::vector<Vec3> prefix(n + 1, Vec3::Zero());
  Vec3 d = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isnan(t.ref[i].w()) && t.samples[i].has_mag)
      d = t.samples[i].mag_s - C_b_s.transpose() * (t.ref[i].toRotationMatrix().transpose() * m_ref_n);
    prefix[i + 1] = prefix[i] + d;
  }
  const std::size_t half = std::size_t(0.25 / dt);
  const auto centred = [&](const auto& pre, std::size_t i) {
    const std::size_t a = i > half ? i - half : 0, b = std::min(n, i + half + 1);
    return (pre[b] - pre[a]) / double(b - a);
  };
  std::vector<double> on_prefix(n + 1, 0.0);
  std::array<std::vector<double>, 3> on_d;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 lp = centred(prefix, i);
    const bool on = lp.norm() > 3.0;
    on_prefix[i + 1] = on_prefix[i] + (on ? 1.0 : 0.0);
    if (on)
      for (int c = 0; c < 3; ++c) on_d[std::size_t(c)].push_back(lp(c));
  }
  if (on_d[0].empty()) throw std::runtime_error(t.name + ": no magnet found (|d| never above 3 uT)");
  Vec3 d_med;
  for (int c = 0; c < 3; ++c) {
    auto& v = on_d[std::size_t(c)];
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    d_med(c) = v[v.size() / 2];
  }
  // A held reading (the magnetometer samples slower than the gyro and repeats its value) stays held: its addition is
  // the one of the reading it repeats, so that the filter sees new readings only where the sensor made them.
  Trial s = t;
  Vec3 add = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    if (!s.samples[i].has_mag) continue;
    if (i == 0 || !t.samples[i - 1].has_mag || t.samples[i].mag_s != t.samples[i - 1].mag_s)
      add = (k - 1.0) * centred(on_prefix, i) * d_med;
    s.samples[i].mag_s += add;
  }
  s.name = fmt::format("{:.1f} uT", k * d_med.norm());
  return s;
}

static int print_magnet_scale(const std::vector<Trial>& trials, const maghead::AhrsSettings& settings) {
  fmt::print(
      "| trial | k | offset | AHRS heading | AHRS incl. | within 1 sigma | within 2 sigma | smoothed heading | VQF "
      "heading | VQF incl. |\n|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::size_t trial : {std::size_t(9), std::size_t(10)})
    for (const double k : {0.5, 1.0, 2.0, 4.0, 8.0}) {
      Trial s;
      try {
        s = scaled_magnet(trials[trial], settings.axes.C_b_s, k);
      } catch (const std::runtime_error& e) {  // a recording without the expected magnet: the data, not the call
        std::cerr << "validate_ahrs: " << e.what() << '\n';
        return 1;
      }
      const Score rt = score(s, run_ahrs(s, settings, false), false);
      const Score sm = score(s, run_ahrs(s, settings, true), false);
      const Score vq = score(s, run_vqf(s, settings.axes.C_b_s), false);
      fmt::print("| {} | {:.1f} | {} | {:.2f} | {:.2f} | {:.0f} % | {:.0f} % | {:.2f} | {:.2f} | {:.2f} |\n",
                 trials[trial].name.substr(0, 2), k, s.name, rt.heading_rmse_deg, rt.incl_rmse_deg, 100 * rt.within1,
                 100 * rt.within2, sm.heading_rmse_deg, vq.heading_rmse_deg, vq.incl_rmse_deg);
    }
  return 0;
}

// --residual-iron: what an outdated calibration costs. Every trial is re-played with a constant offset added to its
// magnetometer readings from the first sample on (sensor axes; a hard iron the calibration does not know, e.g. a
// phone or a battery mounted after calibrating: trial 27's phone is about 2 uT), along the fixed direction
// (1, -2, 1.67) / |.| for each size, and the group means of the AHRS (real time, smoothed) and the VQF peer are
// printed. Nothing in the data flags such an offset: it is part of the references learned at the start, and the
// field's norm moves by at most its size as the body turns.
static int print_residual_iron(const std::vector<Trial>& trials, const maghead::AhrsSettings& settings) {
  const Vec3 dir = Vec3(1.0, -2.0, 1.67).normalized();
  fmt::print("| offset | AHRS heading, undisturbed / disturbed | smoothed | VQF heading |\n|---|---|---|---|\n");
  for (const double size_uT : {0.0, 1.0, 2.0, 4.0}) {
    std::array<std::array<double, 3>, 2> sums{};  // [undisturbed, disturbed][AHRS, smoothed, VQF]
    for (std::size_t i = 0; i < trials.size(); ++i) {
      Trial t = trials[i];
      for (auto& s : t.samples) s.mag_s += size_uT * dir;
      auto& m = sums[i < kUndisturbed ? 0 : 1];
      m[0] += score(t, run_ahrs(t, settings, false), false).heading_rmse_deg;
      m[1] += score(t, run_ahrs(t, settings, true), false).heading_rmse_deg;
      m[2] += score(t, run_vqf(t, settings.axes.C_b_s), false).heading_rmse_deg;
    }
    const double nu = double(kUndisturbed), nd = double(trials.size() - kUndisturbed);
    fmt::print("| {:.0f} uT | {:.2f} / {:.2f} | {:.2f} / {:.2f} | {:.2f} / {:.2f} |\n", size_uT, sums[0][0] / nu,
               sums[1][0] / nd, sums[0][1] / nu, sums[1][1] / nd, sums[0][2] / nu, sums[1][2] / nd);
  }
  return 0;
}

// --translation-field: rotation and translation at once (BROAD's combined trials, 19-23, none of them here). The
// field's change with position is measured on a translation trial: a least-squares fit m_n = m_0 + G (p - p_mean)
// over its samples with a reference (m_n the reading turned into NED with the reference attitude), G made
// curl- and divergence-free ((G + G^T) / 2 minus its trace / 3: the field of sources outside the volume). A rotation
// trial is then re-played with the field that the translation trial's own path would add, k G (p(j) - p(j0)), from
// each trial's first movement on (j - j0 = i - i0, the path's last position held after its end), turned into sensor
// axes with the rotation trial's reference attitude: the rotation trial's motion through the translation trial's
// field. The inertial sensors do not see the translation (the magnetometer is what is probed). Printed: the AHRS in
// real time, with d_m never opened (mag_iron_open_after_s 1e9: the field change only rejected, never taken for a
// body-fixed offset), smoothed, the VQF peer, and the share of movement samples flagged hard_iron.
static Trial with_translation_field(const Trial& rot, const Trial& path, const maghead::Mat3& G_n,
                                    const maghead::Mat3& C_b_s, double k) {
  const std::size_t i0 = first_movement(rot), j0 = first_movement(path);
  Vec3 p0 = path.pos_n[j0];
  for (std::size_t j = j0; !p0.allFinite() && j < path.pos_n.size(); ++j) p0 = path.pos_n[j];
  Trial s = rot;
  Vec3 add = Vec3::Zero(), p = p0;
  Quat q = Quat::Identity();
  bool have_q = false;
  for (std::size_t i = 0; i < s.samples.size(); ++i) {
    if (!std::isnan(rot.ref[i].w())) {
      q = rot.ref[i];
      have_q = true;
    }
    if (!s.samples[i].has_mag) continue;
    const bool held = i > 0 && rot.samples[i - 1].has_mag && rot.samples[i].mag_s == rot.samples[i - 1].mag_s;
    if (!held && i >= i0 && have_q) {
      const std::size_t j = std::min(j0 + (i - i0), path.pos_n.size() - 1);
      if (path.pos_n[j].allFinite()) p = path.pos_n[j];
      add = C_b_s.transpose() * (q.toRotationMatrix().transpose() * (k * (G_n * (p - p0))));
    }
    s.samples[i].mag_s += add;
  }
  return s;
}

static maghead::Mat3 field_gradient_n(const Trial& t, const maghead::Mat3& C_b_s) {
  // Least squares of m_n on (1, p - p_mean): normal equations of the 4 regressors, one right-hand side per axis.
  std::vector<std::pair<Vec3, Vec3>> pm;  // (p_n, m_n)
  for (std::size_t i = 0; i < t.samples.size(); ++i)
    if (!std::isnan(t.ref[i].w()) && t.samples[i].has_mag && t.pos_n[i].allFinite())
      pm.emplace_back(t.pos_n[i], t.ref[i].toRotationMatrix() * (C_b_s * t.samples[i].mag_s));
  Vec3 pbar = Vec3::Zero();
  for (const auto& e : pm) pbar += e.first;
  pbar /= double(pm.size());
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 3> B = Eigen::Matrix<double, 4, 3>::Zero();
  for (const auto& e : pm) {
    Eigen::Vector4d x;
    x << 1.0, e.first - pbar;
    A += x * x.transpose();
    B += x * e.second.transpose();
  }
  const Eigen::Matrix<double, 4, 3> coef = A.ldlt().solve(B);
  const maghead::Mat3 G = coef.bottomRows<3>().transpose();  // G(r, c) = d m_r / d p_c
  maghead::Mat3 S = 0.5 * (G + G.transpose());
  S -= (S.trace() / 3.0) * maghead::Mat3::Identity();
  return S;
}

// The rotation trials and translation paths of --translation-field, k = 1 and 2: (base, path, k).
constexpr std::array<std::tuple<std::size_t, std::size_t, double>, 12> kTranslationCases = {{{0, 3, 1.0},
                                                                                             {0, 3, 2.0},
                                                                                             {1, 3, 1.0},
                                                                                             {1, 3, 2.0},
                                                                                             {2, 3, 1.0},
                                                                                             {2, 3, 2.0},
                                                                                             {0, 4, 1.0},
                                                                                             {0, 4, 2.0},
                                                                                             {1, 4, 1.0},
                                                                                             {1, 4, 2.0},
                                                                                             {2, 4, 1.0},
                                                                                             {2, 4, 2.0}}};

// For --check: the mean real-time heading RMSE over kTranslationCases of the AHRS and of the same filter with d_m
// never opened (pure rejection), deg.
static std::pair<double, double> translation_field_means(const std::vector<Trial>& trials,
                                                         const maghead::AhrsSettings& settings) {
  maghead::AhrsSettings closed = settings;
  closed.params.mag_iron_open_after_s = 1e9;
  const maghead::Mat3& C_b_s = settings.axes.C_b_s;
  const std::array<maghead::Mat3, 2> G = {field_gradient_n(trials[3], C_b_s), field_gradient_n(trials[4], C_b_s)};
  double a = 0.0, c = 0.0;
  for (const auto& [base, src, k] : kTranslationCases) {
    const Trial t = with_translation_field(trials[base], trials[src], G[src - 3], C_b_s, k);
    a += score(t, run_ahrs(t, settings, false), false).heading_rmse_deg;
    c += score(t, run_ahrs(t, closed, false), false).heading_rmse_deg;
  }
  const double n = double(kTranslationCases.size());
  return {a / n, c / n};
}

static int print_translation_field(const std::vector<Trial>& trials, const maghead::AhrsSettings& settings) {
  fmt::print(
      "| rotation trial | path of | k | field change, p95 | AHRS heading | d_m never opened | smoothed | VQF heading | "
      "hard_iron |\n|---|---|---|---|---|---|---|---|---|\n");
  maghead::AhrsSettings closed = settings;
  closed.params.mag_iron_open_after_s = 1e9;
  const maghead::Mat3& C_b_s = settings.axes.C_b_s;
  const std::array<maghead::Mat3, 2> G = {field_gradient_n(trials[3], C_b_s), field_gradient_n(trials[4], C_b_s)};
  for (const auto& [base, src, k] : kTranslationCases) {
    const Trial t = with_translation_field(trials[base], trials[src], G[src - 3], C_b_s, k);
    std::vector<double> change;
    for (std::size_t i = 0; i < t.samples.size(); ++i)
      if (t.movement[i] && t.samples[i].has_mag)
        change.push_back((t.samples[i].mag_s - trials[base].samples[i].mag_s).norm());
    std::sort(change.begin(), change.end());
    const auto out = run_ahrs(t, settings, false);
    std::size_t moving = 0, iron = 0;
    for (std::size_t i = 0; i < t.samples.size(); ++i)
      if (t.movement[i]) {
        ++moving;
        iron += (out[i].flags & maghead::kAhrsHardIron) != 0;
      }
    fmt::print("| {} | {} | {:.0f} | {:.1f} uT | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.0f} % |\n",
               trials[base].name.substr(0, 2), trials[src].name.substr(0, 2), k,
               change.empty() ? 0.0 : change[change.size() * 95 / 100], score(t, out, false).heading_rmse_deg,
               score(t, run_ahrs(t, closed, false), false).heading_rmse_deg,
               score(t, run_ahrs(t, settings, true), false).heading_rmse_deg,
               score(t, run_vqf(t, C_b_s), false).heading_rmse_deg, 100.0 * double(iron) / double(moving));
  }
  return 0;
}

// --combined: BROAD's combined trials (19-23: rotation and translation at once, none of them here) made from a
// rotation trial and a translation trial, for the accelerometer what --translation-field is for the magnetometer.
// The translation trial's linear acceleration in NED, a_n = C_n_b f_b - f_n0 (its accelerometer turned into NED with
// its reference attitude, the last valid one held where the reference is lost; f_n0 its mean over the trial's first
// rest, which takes out gravity and the accelerometer's bias as it sits at rest), is added to the rotation trial's
// accelerometer from each trial's first movement on (j - j0 = i - i0, nothing after the path's end), turned into
// sensor axes with the rotation trial's reference attitude: the rotation trial's turning carried along the
// translation trial's path. The gyro is the rotation trial's. "+ field" adds the field change of --translation-field
// (k = 1) as well: the whole combined motion, for the paths whose fit is a field (checked first on the translation
// trial itself). Printed: the AHRS in real time (heading / inclination), smoothed, and the VQF peer, each on the
// rotation trial alone, with the acceleration, and with the acceleration and the field.
static Trial with_translation_accel(const Trial& rot, const Trial& path, const maghead::Mat3& C_b_s) {
  const std::size_t i0 = first_movement(rot), j0 = first_movement(path);
  Vec3 f0 = Vec3::Zero();
  std::size_t n0 = 0;
  for (std::size_t j = 0; j < j0; ++j)
    if (!std::isnan(path.ref[j].w())) {
      f0 += path.ref[j].toRotationMatrix() * (C_b_s * path.samples[j].acc_s);
      ++n0;
    }
  if (n0 == 0) throw std::runtime_error(path.name + ": no reference in the first rest");
  f0 /= double(n0);
  Trial s = rot;
  Quat q_rot = Quat::Identity(), q_path = Quat::Identity();
  bool have_rot = false, have_path = false;
  for (std::size_t i = 0; i < s.samples.size(); ++i) {
    if (!std::isnan(rot.ref[i].w())) {
      q_rot = rot.ref[i];
      have_rot = true;
    }
    if (i < i0 || !have_rot) continue;
    const std::size_t j = j0 + (i - i0);
    if (j >= path.samples.size()) break;
    for (std::size_t jj = j; !have_path && jj > 0; --jj)  // the path's attitude at the start of its movement
      if (!std::isnan(path.ref[jj].w())) {
        q_path = path.ref[jj];
        have_path = true;
      }
    if (!std::isnan(path.ref[j].w())) q_path = path.ref[j];
    const Vec3 a_n = q_path.toRotationMatrix() * (C_b_s * path.samples[j].acc_s) - f0;
    s.samples[i].acc_s += C_b_s.transpose() * (q_rot.toRotationMatrix().transpose() * a_n);
  }
  return s;
}

static int print_combined(const std::vector<Trial>& trials, const maghead::AhrsSettings& settings) {
  const maghead::Mat3& C_b_s = settings.axes.C_b_s;
  // Whether a translation trial's fit is its field: the trial re-played with the fitted change taken out (k = -1).
  // A field fit cleans the readings; a fit that has absorbed something else (the reference's own errors that move with
  // the path) makes them worse, and its path then gets no "+ field" below.
  fmt::print(
      "The fitted field on its own translation trial: heading RMSE as recorded and with the fitted change taken out\n\n"
      "| trial | AHRS as recorded | taken out | VQF as recorded | taken out | a field |\n|---|---|---|---|---|---|\n");
  std::array<maghead::Mat3, 3> G{};
  std::array<bool, 3> is_field{};
  for (std::size_t k = 0; k < 3; ++k) {
    const Trial& t = trials[3 + k];
    G[k] = field_gradient_n(t, C_b_s);
    const Trial clean = with_translation_field(t, t, G[k], C_b_s, -1.0);
    const double a0 = score(t, run_ahrs(t, settings, false), false).heading_rmse_deg;
    const double a1 = score(clean, run_ahrs(clean, settings, false), false).heading_rmse_deg;
    const double v0 = score(t, run_vqf(t, C_b_s), false).heading_rmse_deg;
    const double v1 = score(clean, run_vqf(clean, C_b_s), false).heading_rmse_deg;
    is_field[k] = v1 < v0;  // VQF follows the readings closely: they got better
    fmt::print("| {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {} |\n", t.name.substr(0, 2), a0, a1, v0, v1,
               is_field[k] ? "yes" : "no");
  }
  fmt::print(
      "\nRotation trials carried along a translation trial's path (heading / inclination RMSE, deg, movement "
      "samples)\n\n"
      "| rotation | path | added force, RMS | AHRS: alone | + acceleration | + field | smoothed: alone | + acc. | "
      "+ field | VQF: alone | + acc. | + field | AHRS + field, within 1 / 2 sigma |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  // [ahrs, smoothed, vqf][alone h, i, acc h, i, field h, i]; the AHRS + field's shares within 1 and 2 sigma
  std::array<std::array<double, 6>, 3> sum{};
  std::array<double, 2> within{};
  std::size_t cases = 0, field_cases = 0;
  for (std::size_t base : {0u, 1u, 2u}) {
    const std::array<Score, 3> alone = {score(trials[base], run_ahrs(trials[base], settings, false), false),
                                        score(trials[base], run_ahrs(trials[base], settings, true), false),
                                        score(trials[base], run_vqf(trials[base], C_b_s), false)};
    for (std::size_t k = 0; k < 3; ++k) {
      const Trial& path = trials[3 + k];
      const Trial acc = with_translation_accel(trials[base], path, C_b_s);
      double f2 = 0;
      std::size_t nf = 0;
      for (std::size_t i = 0; i < acc.samples.size(); ++i)
        if (acc.movement[i]) {
          f2 += (acc.samples[i].acc_s - trials[base].samples[i].acc_s).squaredNorm();
          ++nf;
        }
      const std::array<Score, 3> with_acc = {score(acc, run_ahrs(acc, settings, false), false),
                                             score(acc, run_ahrs(acc, settings, true), false),
                                             score(acc, run_vqf(acc, C_b_s), false)};
      std::array<Score, 3> with_field{};
      if (is_field[k]) {
        const Trial both = with_translation_field(acc, path, G[k], C_b_s, 1.0);
        with_field = {score(both, run_ahrs(both, settings, false), true),
                      score(both, run_ahrs(both, settings, true), false), score(both, run_vqf(both, C_b_s), false)};
      }
      fmt::print("| {} | {} | {:.1f} m/s^2 |", trials[base].name.substr(0, 2), path.name.substr(0, 2),
                 std::sqrt(f2 / double(std::max<std::size_t>(nf, 1))));
      for (std::size_t e = 0; e < 3; ++e) {
        fmt::print(" {:.2f} / {:.2f} | {:.2f} / {:.2f} |", alone[e].heading_rmse_deg, alone[e].incl_rmse_deg,
                   with_acc[e].heading_rmse_deg, with_acc[e].incl_rmse_deg);
        if (is_field[k])
          fmt::print(" {:.2f} / {:.2f} |", with_field[e].heading_rmse_deg, with_field[e].incl_rmse_deg);
        else
          fmt::print(" - |");
        sum[e][0] += alone[e].heading_rmse_deg;
        sum[e][1] += alone[e].incl_rmse_deg;
        sum[e][2] += with_acc[e].heading_rmse_deg;
        sum[e][3] += with_acc[e].incl_rmse_deg;
        sum[e][4] += with_field[e].heading_rmse_deg;
        sum[e][5] += with_field[e].incl_rmse_deg;
      }
      if (is_field[k]) {
        fmt::print(" {:.0f} / {:.0f} % |\n", 100 * with_field[0].within1, 100 * with_field[0].within2);
        within[0] += with_field[0].within1;
        within[1] += with_field[0].within2;
        ++field_cases;
      } else {
        fmt::print(" - |\n");
      }
      ++cases;
    }
  }
  fmt::print("| mean | | |");
  const double nf = double(std::max<std::size_t>(field_cases, 1));
  for (const auto& s : sum)
    fmt::print(" {:.2f} / {:.2f} | {:.2f} / {:.2f} | {:.2f} / {:.2f} |", s[0] / double(cases), s[1] / double(cases),
               s[2] / double(cases), s[3] / double(cases), s[4] / nf, s[5] / nf);
  fmt::print(" {:.0f} / {:.0f} % |\n", 100 * within[0] / nf, 100 * within[1] / nf);
  return 0;
}

static int print_vqf_peer(const std::vector<Trial>& trials, const maghead::Mat3& C_b_s, bool check) {
  constexpr double kTolDeg = 0.02;
  bool ok = true;
  const double official[kTrialCount][2] = {{1.31, 0.43}, {0.92, 0.35}, {1.43, 1.02}, {1.78, 0.30},
                                           {2.26, 0.47}, {0.53, 0.61}, {1.42, 0.61}, {6.72, 0.37},
                                           {2.25, 1.25}, {3.70, 0.60}, {2.22, 0.88}};
  fmt::print(
      "VQF peer vs VQF 2.1.1 (issue 11), real-time, BROAD metric over the movement samples (deg)\n\n"
      "| trial | peer heading | VQF heading | diff | peer incl. | VQF incl. | diff |\n|---|---|---|---|---|---|---|\n");
  std::array<std::array<double, 4>, 2> sums{};  // [undisturbed, disturbed][peer h, vqf h, peer i, vqf i]
  for (std::size_t k = 0; k < trials.size(); ++k) {
    const Trial& t = trials[k];
    const Score sc = score(t, run_vqf(t, C_b_s), false);
    const double* o = official[k];
    if (std::abs(sc.heading_rmse_deg - o[0]) > kTolDeg || std::abs(sc.incl_rmse_deg - o[1]) > kTolDeg) {
      std::cerr << "validate_ahrs: VQF peer on " << t.name << " differs from VQF 2.1.1 by more than 0.02 deg\n";
      ok = false;
    }
    fmt::print("| {} | {:.2f} | {:.2f} | {:+.2f} | {:.2f} | {:.2f} | {:+.2f} |\n", t.name.substr(0, 2),
               sc.heading_rmse_deg, o[0], sc.heading_rmse_deg - o[0], sc.incl_rmse_deg, o[1], sc.incl_rmse_deg - o[1]);
    auto& m = sums[k < kUndisturbed ? 0 : 1];
    m[0] += sc.heading_rmse_deg;
    m[1] += o[0];
    m[2] += sc.incl_rmse_deg;
    m[3] += o[1];
  }
  for (int g = 0; g < 2; ++g) {
    const double n = g == 0 ? double(kUndisturbed) : double(kTrialCount - kUndisturbed);
    const auto& m = sums[g];
    fmt::print("| {} mean | {:.2f} | {:.2f} | {:+.2f} | {:.2f} | {:.2f} | {:+.2f} |\n",
               g == 0 ? "undisturbed" : "disturbed", m[0] / n, m[1] / n, (m[0] - m[1]) / n, m[2] / n, m[3] / n,
               (m[2] - m[3]) / n);
  }
  return check && !ok ? 1 : 0;
}

static int run(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  const bool check = mode == "--check" || mode == "--vqf-check";
  const std::string dir = std::string(MAGHEAD_SHARED_DIR) + "/data/broad/";
  for (const char* name : kTrials)
    if (!std::filesystem::exists(dir + name + ".csv")) {
      std::cout << "validate_ahrs: skipped (" << dir << name << ".csv absent)\n";
      return check ? kExitSkipped : 0;
    }
  const maghead::SensorAxes axes = maghead::parse_sensor_axes("x,-y,-z");
  std::vector<Trial> trials;
  for (const char* name : kTrials) trials.push_back(load(dir, name, axes.C_b_s));
  maghead::AhrsSettings settings;
  settings.axes = axes;
  for (int a = 1; a + 1 < argc; ++a)
    if (std::string(argv[a]) == "--set" && !set_param(settings.params, argv[a + 1])) {
      std::cerr << "validate_ahrs: unknown --set " << argv[a + 1] << '\n';
      return 2;
    }
  const bool diag = mode == "--diag";
  if (mode == "--vqf" || mode == "--vqf-check") return print_vqf_peer(trials, axes.C_b_s, mode == "--vqf-check");
  if (mode == "--gyro-scale") return print_gyro_scale(trials, axes.C_b_s);
  if (mode == "--mag-delay") return print_mag_delay(trials, axes.C_b_s);
  if (mode == "--mag-corr") return print_mag_corr(trials, axes.C_b_s);
  if (mode == "--magnet-scale") return print_magnet_scale(trials, settings);
  if (mode == "--residual-iron") return print_residual_iron(trials, settings);
  if (mode == "--translation-field") return print_translation_field(trials, settings);
  if (mode == "--force-tilt") return print_force_tilt(trials, settings);
  if (mode == "--combined") return print_combined(trials, settings);
  if (mode == "--mag-error")
    return print_mag_error(trials.at(std::stoul(argc > 2 ? argv[2] : "")), axes.C_b_s,
                           argc > 3 ? std::stod(argv[3]) : 5.0);

  if (mode == "--loo") {
    // Leave-one-out over a grid of four physical parameters: for each trial, the grid point with the lowest mean
    // real-time heading RMSE over the other ten, scored on the held-out trial.
    const double acc_tau[] = {1.5, 3.0, 6.0};
    const double mag_sigma[] = {0.025, 0.05, 0.1};
    const double mag_corr[] = {0.3, 1.0, 3.0};
    const double heading_scale[] = {0.0015, 0.0025, 0.0035};
    struct Point {
      double a, s, c, k;
      std::array<double, kTrialCount> h;
    };
    std::vector<Point> grid;
    for (double a : acc_tau)
      for (double s : mag_sigma)
        for (double c : mag_corr)
          for (double ks : heading_scale) {
            Point p{a, s, c, ks, {}};
            auto st = settings;
            st.params.gyro_heading_scale_sigma = ks;
            st.params.acc_tau_s = a;
            st.params.mag_heading_sigma_rad = s;
            st.params.mag_corr_time_s = c;
            for (std::size_t i = 0; i < kTrialCount; ++i)
              p.h[i] = score(trials[i], run_ahrs(trials[i], st, false), false).heading_rmse_deg;
            fmt::print("acc_tau {:.1f} s, mag_sigma {:.3f} rad, mag_corr {:.1f} s, heading_scale {:.4f}:", a, s, c, ks);
            for (double h : p.h) fmt::print(" {:.2f}", h);
            fmt::print("\n");
            grid.push_back(p);
          }
    double loo_u = 0, loo_d = 0;
    for (std::size_t k = 0; k < kTrialCount; ++k) {
      const Point* best = nullptr;
      double best_m = 1e300;
      for (const auto& p : grid) {
        double m = 0;
        for (std::size_t i = 0; i < kTrialCount; ++i)
          if (i != k) m += p.h[i];
        if (m < best_m) {
          best_m = m;
          best = &p;
        }
      }
      fmt::print(
          "held out {}: best on the others acc_tau {:.1f} s, mag_sigma {:.3f}, mag_corr {:.1f} s, heading_scale "
          "{:.4f} -> {:.2f} deg\n",
          trials[k].name, best->a, best->s, best->c, best->k, best->h[k]);
      (k < kUndisturbed ? loo_u : loo_d) += best->h[k];
    }
    fmt::print("leave-one-out heading RMSE mean: undisturbed {:.2f} deg, disturbed {:.2f} deg\n",
               loo_u / double(kUndisturbed), loo_d / double(kTrialCount - kUndisturbed));
    return 0;
  }

  if (mode == "--trace" || mode == "--trace-smooth" || mode == "--trace-backward" || mode == "--trace-vqf") {
    // --trace K [STEP FROM]: every 0.5 s of trial K (0-10): the filter, the smoother, the backward pass or VQF
    const std::size_t k = std::stoul(argc > 2 ? argv[2] : "");
    if (k >= trials.size()) throw std::out_of_range("trial index " + std::to_string(k));
    const auto out = mode == "--trace"            ? run_ahrs(trials[k], settings, false)
                     : mode == "--trace-smooth"   ? run_ahrs(trials[k], settings, true)
                     : mode == "--trace-backward" ? run_backward(trials[k], settings)
                                                  : run_vqf(trials[k], axes.C_b_s);
    const std::size_t step = argc > 3 ? std::stoul(argv[3]) : 143, from = argc > 4 ? std::stoul(argv[4]) : 0;
    for (std::size_t i = from; i < out.size(); i += step) {
      const auto e = maghead::orientation_error(out[i].q_n_b, trials[k].ref[i]);
      char fl[maghead::kMaxAhrsFlagsText];
      maghead::format_ahrs_flags(out[i].flags, fl);
      fmt::print("{:7.2f} {} h {:6.2f} i {:5.2f} sig {:5.2f} hdg {:6.1f} bias {:+.4f} {:+.4f} {:+.4f} {}\n",
                 double(i) / 285.714, trials[k].movement[i] ? 'M' : '-', maghead::rad_to_deg(e.heading_rad),
                 maghead::rad_to_deg(e.inclination_rad), maghead::rad_to_deg(out[i].heading_sigma_rad),
                 maghead::rad_to_deg(out[i].true_heading_rad), out[i].gyro_bias_b.x(), out[i].gyro_bias_b.y(),
                 out[i].gyro_bias_b.z(), fl);
    }
    return 0;
  }
  if (mode == "--backward") {  // the filter on the time-reversed trials alone (what the smoother combines)
    for (std::size_t k = 0; k < kTrialCount; ++k) {
      const auto out = run_backward(trials[k], settings);
      const auto sc = score(trials[k], out, true);
      fmt::print("{} backward h {:.2f} i {:.2f} within1 {:.0f} % median sigma {:.2f}\n", trials[k].name.substr(0, 2),
                 sc.heading_rmse_deg, sc.incl_rmse_deg, 100 * sc.within1, sc.median_sigma_deg);
    }
    return 0;
  }
  if (diag) {
    for (std::size_t i = 0; i < kTrialCount; ++i) {
      const auto out = run_ahrs(trials[i], settings, false);
      std::array<std::size_t, maghead::kAhrsFlagCount> cnt{};
      std::size_t n = 0;
      for (std::size_t k = 0; k < out.size(); ++k) {
        if (!trials[i].movement[k]) continue;
        ++n;
        for (int b = 0; b < maghead::kAhrsFlagCount; ++b) cnt[b] += (out[k].flags >> b) & 1u;
      }
      const auto sc = score(trials[i], out, true);
      fmt::print("{} h {:.2f} i {:.2f}:", trials[i].name.substr(0, 2), sc.heading_rmse_deg, sc.incl_rmse_deg);
      for (int b = 0; b < maghead::kAhrsFlagCount; ++b)
        if (cnt[b]) fmt::print(" {} {:.0f}%", maghead::ahrs_flag_name(b), 100.0 * double(cnt[b]) / double(n));
      fmt::print("\n");
    }
    return 0;
  }
  Figures f;
  for (std::size_t i = 0; i < kTrialCount; ++i) {
    f.rt[i] = score(trials[i], run_ahrs(trials[i], settings, false), true);
    f.sm[i] = score(trials[i], run_ahrs(trials[i], settings, true), true);
    f.compass[i] = score(trials[i], run_compass(trials[i], axes), false);
  }
  fmt::print(
      "BROAD metric over the movement samples (deg): AHRS real-time, AHRS smoothed (--smooth), compass (heading)\n\n"
      "| trial | AHRS heading | AHRS incl. | smoothed heading | smoothed incl. | compass heading | compass incl. | "
      "within 1 sigma | within 2 sigma | median sigma | mean err, 10 % smallest sigma | 10 % largest |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (std::size_t i = 0; i < kTrialCount; ++i) {
    const auto &r = f.rt[i], &s = f.sm[i], &c = f.compass[i];
    fmt::print(
        "| {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.0f} % | {:.0f} % | {:.2f} | {:.2f} | {:.2f} "
        "|\n",
        trials[i].name.substr(0, 2), r.heading_rmse_deg, r.incl_rmse_deg, s.heading_rmse_deg, s.incl_rmse_deg,
        c.heading_rmse_deg, c.incl_rmse_deg, 100 * r.within1, 100 * r.within2, r.median_sigma_deg, r.err_low_tenth_deg,
        r.err_high_tenth_deg);
  }
  // The group rows' last two columns: the tenths of the group's movement samples pooled over its trials.
  for (bool u : {true, false}) {
    const auto [lo, hi] = pooled_tenth_errors(f.rt, u);
    fmt::print(
        "| {} mean | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.0f} % | {:.0f} % | {:.2f} | {:.2f} | "
        "{:.2f} |\n",
        u ? "undisturbed" : "disturbed", mean(f.rt, u, &Score::heading_rmse_deg), mean(f.rt, u, &Score::incl_rmse_deg),
        mean(f.sm, u, &Score::heading_rmse_deg), mean(f.sm, u, &Score::incl_rmse_deg),
        mean(f.compass, u, &Score::heading_rmse_deg), mean(f.compass, u, &Score::incl_rmse_deg),
        100 * mean(f.rt, u, &Score::within1), 100 * mean(f.rt, u, &Score::within2),
        mean(f.rt, u, &Score::median_sigma_deg), lo, hi);
  }
  fmt::print(
      "\n| smoothed sigma | within 1 sigma | within 2 sigma | median sigma | mean err, 10 % smallest sigma | 10 % "
      "largest |\n|---|---|---|---|---|---|\n");
  for (bool u : {true, false}) {
    const auto [lo, hi] = pooled_tenth_errors(f.sm, u);
    fmt::print("| {} mean | {:.0f} % | {:.0f} % | {:.2f} | {:.2f} | {:.2f} |\n", u ? "undisturbed" : "disturbed",
               100 * mean(f.sm, u, &Score::within1), 100 * mean(f.sm, u, &Score::within2),
               mean(f.sm, u, &Score::median_sigma_deg), lo, hi);
  }
  if (!check) return 0;
  // Regression bounds (loose; from physics, not from this program's output): the AHRS must stay several times
  // better than the compass, whose error is the linear acceleration through the dip (~2.6x tilt into heading);
  // heading within 3 deg undisturbed and 6 deg disturbed, inclination within 1.5 deg (a quarter of the 0.05 g
  // tilt limit of the compass, 2.9 deg, halved).
  bool ok = true;
  const auto bound = [&](bool cond, const std::string& what) {
    if (!cond) {
      std::cerr << "validate_ahrs: " << what << '\n';
      ok = false;
    }
  };
  bound(mean(f.rt, true, &Score::heading_rmse_deg) < 3.0, "real-time undisturbed heading RMSE >= 3 deg");
  bound(mean(f.rt, false, &Score::heading_rmse_deg) < 6.0, "real-time disturbed heading RMSE >= 6 deg");
  bound(mean(f.rt, true, &Score::incl_rmse_deg) < 1.5, "real-time undisturbed inclination RMSE >= 1.5 deg");
  bound(mean(f.sm, true, &Score::heading_rmse_deg) < 3.0, "smoothed undisturbed heading RMSE >= 3 deg");
  bound(mean(f.sm, false, &Score::heading_rmse_deg) < 4.0, "smoothed disturbed heading RMSE >= 4 deg");
  for (const bool u : {true, false})  // the smoother has every reading the filter had, and the later ones
    bound(mean(f.sm, u, &Score::heading_rmse_deg) < mean(f.rt, u, &Score::heading_rmse_deg),
          u ? "smoothed undisturbed heading not below the real-time one"
            : "smoothed disturbed heading not below the real-time one");
  for (std::size_t i = 0; i < kTrialCount; ++i)
    bound(f.rt[i].heading_rmse_deg < 0.5 * f.compass[i].heading_rmse_deg,
          trials[i].name + ": AHRS heading not better than half the compass's");
  bound(mean(f.rt, true, &Score::within2) > 0.7, "fewer than 70 % of the heading errors within 2 sigma");
  // Turning while moving through the room's gradient (--translation-field): the field is environmental, so the
  // body-fixed hypothesis (d_m) may cost at most its learning phases against pure rejection, 15 % (the coning test's
  // bound, ahrs_test.cpp). Before the failure rule: 1.76 against 1.22 deg.
  const auto [tf_ahrs, tf_closed] = translation_field_means(trials, settings);
  bound(tf_ahrs < 1.15 * tf_closed,
        fmt::format("--translation-field: AHRS {:.2f} deg, more than 1.15 x pure rejection's {:.2f}", tf_ahrs,
                    tf_closed));
  return ok ? 0 : 1;
}

int main(int argc, char** argv) {
  // A developer's tool, but its arguments are input like any other: a malformed number or index is a message.
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    const bool nan = dynamic_cast<const std::invalid_argument*>(&e) != nullptr;
    std::cerr << "validate_ahrs: bad argument (" << (nan ? "not a number" : e.what())
              << "); modes: (none: the figures), --check, --loo, --vqf, --backward, --diag, --gyro-scale, --mag-delay, "
                 "--mag-corr, --magnet-scale, --residual-iron, --translation-field, --force-tilt, --combined, "
                 "--mag-error K [W], --trace|--trace-smooth|--trace-backward|--trace-vqf K [STEP [FROM]], each with "
                 "--set name=value after them\n";
    return 2;
  }
}
