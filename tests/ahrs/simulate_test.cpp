// The recording simulator (maghead/simulate.hpp) against analytic identities of its own models, and `maghead
// simulate` end to end: its log through `ahrs` against the truth it carries.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "maghead/ahrs.hpp"
#include "maghead/axes.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/simulate.hpp"
#include "test_support.hpp"

namespace maghead {
namespace {

using test::run_cli;
using test::TempFile;

SimSettings noise_free() {
  SimSettings s;
  s.gyro_noise_rad_s_sqrt_hz = 0.0;
  s.acc_noise_m_s2 = 0.0;
  s.mag_noise_uT = 0.0;
  return s;
}

std::vector<SimRow> rows_of(const SimSettings& s) {
  RecordingSimulator sim(s);
  std::vector<SimRow> rows;
  SimRow r;
  while (sim.next(r)) rows.push_back(r);
  return rows;
}

// The rows as the AHRS's samples (appended to `in`, so that recordings can be joined), dt from the rate.
void append_samples(const std::vector<SimRow>& rows, double rate_hz, std::vector<AhrsSample>& in) {
  for (const SimRow& r : rows) {
    AhrsSample a;
    a.gyr_s = r.gyr_s;
    a.acc_s = r.acc_s;
    a.mag_s = r.mag_s;
    a.has_mag = r.has_mag;
    a.dt_s = in.empty() ? 0.0 : 1.0 / rate_hz;
    in.push_back(a);
  }
}

// Every row of the tour outside the shaking phase (80-105 s): the accelerometer reads gravity alone, so its norm
// is g and the angle between it and the field is 90 deg + dip, whatever the attitude (the dip is the field's angle
// below the horizontal: sin(dip) = m . down / |m|, down = -f / |f|); the field's norm is F; the gyro at rest reads
// the bias. Tolerance: rounding of a few operations on numbers of size 50, 1e-9 relative.
TEST(Simulate, NoiseFreeReadingsKeepGravityFieldAndDipInEveryAttitude) {
  SimSettings s = noise_free();
  s.F_uT = 48.0;
  s.dip_rad = deg_to_rad(66.0);
  const auto rows = rows_of(s);
  ASSERT_EQ(rows.size(), 12000u);
  constexpr double kRel = 1e-9;
  for (const SimRow& r : rows) {
    if (r.t_s >= 80.0 && r.t_s <= 105.0) continue;
    EXPECT_NEAR(r.acc_s.norm(), 9.80665, 9.8 * kRel);
    EXPECT_NEAR(r.mag_s.norm(), 48.0, 48.0 * kRel);
    const double sin_dip = -r.mag_s.dot(r.acc_s) / (r.mag_s.norm() * r.acc_s.norm());
    EXPECT_NEAR(sin_dip, std::sin(s.dip_rad), kRel);
    if (r.t_s < 10.0) {
      EXPECT_LT((r.gyr_s - s.gyro_bias_rad_s).norm(), 1e-12);
    }
  }
}

// The gyro, integrated (q_k = q_{k-1} exp(w dt), rotation vector w dt, as a strapdown does) after taking off the
// bias, gives the true attitude after the whole tour (12000 steps): the rate is the exact one of each interval.
// Bound: the rounding of 12000 quaternion products, 1e-9 rad.
TEST(Simulate, GyroIntegratesToTheTruth) {
  const SimSettings s = noise_free();
  const auto rows = rows_of(s);
  Quat q = rows.front().q_n_b;
  const double dt = 1.0 / s.rate_hz;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const Vec3 w = rows[k].gyr_s - s.gyro_bias_rad_s;
    const double a = w.norm() * dt;
    if (a > 0) q = (q * Quat(Eigen::AngleAxisd(a, w.normalized()))).normalized();
  }
  const double err = 2.0 * std::acos(std::min(1.0, std::abs(q.dot(rows.back().q_n_b))));
  EXPECT_LT(err, 1e-9);
  // The motion turned: two full turns and the coning pass through every heading.
  double max_rate = 0;
  for (const SimRow& r : rows) max_rate = std::max(max_rate, (r.gyr_s - s.gyro_bias_rad_s).norm());
  EXPECT_GT(max_rate, deg_to_rad(45.0));
}

// A latency: the row at t reads the motion at t - latency_s, so the gyro integrates to the truth of latency_s
// earlier (the same 1e-9 rad as above; 0.05 s = 5 rows at 100 Hz), while the truth column stays now's.
TEST(Simulate, LatencyDelaysTheReadingsNotTheTruth) {
  SimSettings s = noise_free();
  s.latency_s = 0.05;
  const auto rows = rows_of(s), now = rows_of(noise_free());
  const std::size_t late = 5;
  ASSERT_EQ(rows.size(), now.size());
  Quat q = sim_attitude(s.motion, s.heading_rad, -s.latency_s);
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const Vec3 w = rows[k].gyr_s - s.gyro_bias_rad_s;
    const double a = w.norm() / s.rate_hz;
    if (a > 0) q = (q * Quat(Eigen::AngleAxisd(a, w.normalized()))).normalized();
    if (k >= late && k % 1000 == 0) {
      // The angle from the vector part (acos of a dot product near 1 resolves only ~3e-8 rad).
      EXPECT_LT(2.0 * std::asin(std::min(1.0, (q.conjugate() * rows[k - late].q_n_b).vec().norm())), 1e-9) << k;
      EXPECT_EQ(rows[k].q_n_b.coeffs(), now[k].q_n_b.coeffs()) << k;
      EXPECT_LT((rows[k].acc_s - now[k - late].acc_s).norm(), 1e-9) << k;
      EXPECT_LT((rows[k].mag_s - now[k - late].mag_s).norm(), 1e-9) << k;
    }
  }
}

// Shaking: the linear acceleration is the second derivative of a position that starts and ends at rest, so its
// integral (the velocity change) and its second integral over the phase vanish. Trapezoid rule at 10 kHz on a
// signal of up to 2.3 Hz: error ~ (2 pi 2.3)^2 dt^2 / 12 of the 7 m/s^2 amplitude over 25 s, below 1e-6.
TEST(Simulate, ShakingStartsAndEndsAtRest) {
  const double dt = 1e-4;
  Vec3 v = Vec3::Zero(), p = Vec3::Zero(), a_prev = sim_acceleration_n(SimMotion::tour, 80.0);
  double a_max = 0;
  for (int k = 1; k <= 250000; ++k) {
    const Vec3 a = sim_acceleration_n(SimMotion::tour, 80.0 + k * dt);
    const Vec3 v_new = v + 0.5 * (a + a_prev) * dt;
    p += 0.5 * (v + v_new) * dt;
    v = v_new;
    a_prev = a;
    a_max = std::max(a_max, a.norm());
  }
  EXPECT_LT(v.norm(), 1e-6);
  EXPECT_LT(p.norm(), 1e-6);
  EXPECT_GT(a_max, 3.0);  // the filter does see linear acceleration
  EXPECT_EQ(sim_acceleration_n(SimMotion::tour, 50.0), Vec3::Zero());
}

// A magnetometer at 20 Hz in a 100 Hz stream reads on every 5th row; held, the other rows repeat its reading
// exactly (as the Fusion log does); a mounting maps every reading (noise-free: exactly C_s_b times the body's).
TEST(Simulate, MagnetometerRateHoldAndSensorAxes) {
  SimSettings s = noise_free();
  s.duration_s = 2.0;
  s.mag_rate_hz = 20.0;
  auto rows = rows_of(s);
  for (std::size_t k = 0; k < rows.size(); ++k) EXPECT_EQ(rows[k].has_mag, k % 5 == 0) << k;
  s.mag_hold = true;
  rows = rows_of(s);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_TRUE(rows[k].has_mag);
    EXPECT_EQ(rows[k].mag_s, rows[k - k % 5].mag_s);
  }
  SimSettings body = noise_free(), mounted = noise_free();
  body.motion = mounted.motion = SimMotion::coning;
  body.duration_s = mounted.duration_s = 20.0;
  body.gyro_bias_rad_s = mounted.gyro_bias_rad_s = Vec3::Zero();
  mounted.C_b_s = parse_sensor_axes("x,-y,-z").C_b_s;
  const auto b = rows_of(body), m = rows_of(mounted);
  const Mat3 C_s_b = mounted.C_b_s.transpose();
  for (std::size_t k = 0; k < b.size(); k += 97) {
    EXPECT_LT((m[k].gyr_s - C_s_b * b[k].gyr_s).norm(), 1e-12);
    EXPECT_LT((m[k].acc_s - C_s_b * b[k].acc_s).norm(), 1e-12);
    EXPECT_LT((m[k].mag_s - C_s_b * b[k].mag_s).norm(), 1e-12);
  }
}

// A magnet attached in the window: the body-axes field changes by b_m there and nowhere else (noise-free, level
// rest, so the rest of the field is constant); the rows say so.
TEST(Simulate, DisturbanceWindowAndSeed) {
  SimSettings s = noise_free();
  s.motion = SimMotion::rest;
  s.duration_s = 20.0;
  s.gyro_bias_rad_s = Vec3::Zero();
  s.magnet_b_uT = Vec3(10, -5, 2);
  s.disturbance_from_s = 5.0;
  s.disturbance_to_s = 15.0;
  const auto rows = rows_of(s);
  const Vec3 m0 = rows.front().mag_s;
  for (const SimRow& r : rows) {
    if (std::abs(r.t_s - 5.0) < 0.005 || std::abs(r.t_s - 15.0) < 0.005) continue;  // the edges, up to rounding
    const bool inside = r.t_s > 5.0 && r.t_s < 15.0;
    EXPECT_EQ(r.disturbed, inside) << r.t_s;
    if (r.t_s >= 6.0 && r.t_s <= 14.0) {
      EXPECT_LT((r.mag_s - m0 - s.magnet_b_uT).norm(), 1e-9);
    }
    if (!inside) {
      EXPECT_LT((r.mag_s - m0).norm(), 1e-12);
    }
  }
  // The noise: the same seed gives the same rows, another seed others, with the configured scatter.
  SimSettings n;
  n.motion = SimMotion::rest;
  n.duration_s = 100.0;
  const auto a = rows_of(n), b = rows_of(n);
  n.seed = 2;
  const auto c = rows_of(n);
  EXPECT_EQ(a[500].mag_s, b[500].mag_s);
  EXPECT_NE(a[500].mag_s, c[500].mag_s);
  double ss = 0;
  for (const SimRow& r : a) ss += (r.acc_s - Vec3(0, 0, -9.80665)).squaredNorm();
  // 10000 rows x 3 axes: the sample standard deviation is within 2 % of 0.02 m/s^2 at 5 sigma (1 / sqrt(2 * 30000)).
  EXPECT_NEAR(std::sqrt(ss / (3.0 * double(a.size()))), 0.02, 0.02 * 0.02);
}

TEST(Simulate, BadSettingsAreRefusedNamingTheOption) {
  const auto refused = [](const SimSettings& s, const char* what) {
    try {
      RecordingSimulator sim(s, OptionStyle::cli);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  SimSettings s;
  s.rate_hz = 0;
  refused(s, "--rate-hz");
  s = {};
  s.duration_s = std::nan("");
  refused(s, "--duration-s");
  s = {};
  s.duration_s = 1e7;
  s.rate_hz = 1e3;
  refused(s, "1e8 a recording");
  s = {};
  s.mag_rate_hz = 200;
  refused(s, "--mag-rate-hz");
  s = {};
  s.dip_rad = 2.0;
  refused(s, "--dip-deg");
  s = {};
  s.mag_noise_uT = -1;
  refused(s, "--mag-noise-uT");
  s = {};
  s.disturbance_from_s = 5;
  refused(s, "--disturbance-s");
  s.disturbance_to_s = 4;
  refused(s, "start < end");
  s = {};
  s.C_b_s(0, 0) = 2;
  refused(s, "--sensor-axes");
  s = {};
  s.latency_s = -0.001;
  refused(s, "--latency-s");
  s.latency_s = 2.0;
  refused(s, "--latency-s");
  EXPECT_THROW(parse_sim_motion("spin"), InputError);
}

// The AHRS on the default tour, from 5 s on (after its initialisation): the heading RMSE stays within twice the
// median heading sigma the filter reports for itself (0.58 deg here: a consistent filter's RMSE is about its
// sigma), and the gyro bias is found to a tenth of its size. Without the rest gate (rest_gate_sigma 0) the slow
// start of each turn, which the rest detector passes for its first 2 s, is taken for a bias of 0.15 deg/s and the
// heading drifts by several degrees: the test sees the difference.
TEST(Simulate, AhrsFollowsTheTourWithinItsOwnSigma) {
  SimSettings s;
  s.declination_rad = 0.0;
  const std::vector<SimRow> truth = rows_of(s);
  std::vector<AhrsSample> in;
  append_samples(truth, s.rate_hz, in);
  const auto heading_rmse = [&](const AhrsSettings& settings, double* median_sigma, Vec3* bias) {
    AhrsFilter f(settings);
    std::vector<AhrsOutput> out(in.size());
    f.update(in, out);
    double ss = 0;
    std::vector<double> sig;
    std::size_t n = 0;
    for (std::size_t i = 500; i < in.size(); ++i, ++n) {
      const double e = wrap_difference_rad(out[i].true_heading_rad - truth[i].heading_rad);
      ss += e * e;
      sig.push_back(out[i].heading_sigma_rad);
    }
    std::nth_element(sig.begin(), sig.begin() + std::ptrdiff_t(sig.size() / 2), sig.end());
    if (median_sigma) *median_sigma = sig[sig.size() / 2];
    if (bias) *bias = out.back().gyro_bias_b;
    return std::sqrt(ss / double(n));
  };
  double sigma = 0;
  Vec3 bias;
  const double rmse = heading_rmse(AhrsSettings{}, &sigma, &bias);
  EXPECT_LT(rmse, 2.0 * sigma) << rad_to_deg(rmse) << " deg against sigma " << rad_to_deg(sigma);
  EXPECT_LT((bias - s.gyro_bias_rad_s).norm(), 0.1 * s.gyro_bias_rad_s.norm());
  AhrsSettings ungated;
  ungated.params.rest_gate_sigma = 0.0;
  EXPECT_GT(heading_rmse(ungated, nullptr, nullptr), 2.0 * sigma);
}

// The RMSE of true_heading_deg against ref_heading_deg in an `ahrs` output, from row `from` on, deg.
double heading_rmse_deg(const std::string& path, std::size_t from) {
  std::ifstream f(path);
  std::string header, row;
  std::getline(f, header);
  std::vector<std::string> names;
  {
    std::stringstream hs(header);
    for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
  }
  const auto column = [&names](const char* name) {
    return std::size_t(std::find(names.begin(), names.end(), name) - names.begin());
  };
  const std::size_t est = column("true_heading_deg"), ref = column("ref_heading_deg");
  EXPECT_LT(est, names.size());
  EXPECT_LT(ref, names.size());
  double ss = 0;
  std::size_t n = 0;
  for (std::size_t line = 0; std::getline(f, row); ++line) {
    if (line < from) continue;
    std::vector<std::string> cells;
    std::stringstream cs(row);
    for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
    const double e = wrap_difference_deg(std::stod(cells.at(est)) - std::stod(cells.at(ref)));
    ss += e * e;
    ++n;
  }
  EXPECT_GT(n, 0u);
  return std::sqrt(ss / double(std::max<std::size_t>(n, 1)));
}

// The gate cannot lock the rest out: a gyro bias that steps by 0.3 deg/s about z in the middle of a 60 s rest (a
// temperature step; every epoch after it fails the gate against the old estimate) is measured again once the
// failures have lasted 5 s. How fast a filter that has sat at rest for 30 s follows a step is its own small gain
// (the rest's measured noise, 1.75 times N_g here, weighs each epoch): 25 s later the bias is within 10 % of the
// step (6 % here; the filter without the gate, which also skips the noise measurement, 4 %).
TEST(Simulate, RestGateMeasuresABiasThatMovedAtRest) {
  SimSettings a;
  a.motion = SimMotion::rest;
  a.duration_s = 30.0;
  SimSettings b = a;
  b.gyro_bias_rad_s.z() += deg_to_rad(0.3);
  b.seed = 2;
  std::vector<AhrsSample> in;
  for (const SimSettings* s : {&a, &b}) append_samples(rows_of(*s), s->rate_hz, in);
  const auto final_error = [&](double gate) {
    AhrsSettings settings;
    settings.params.rest_gate_sigma = gate;
    AhrsFilter f(settings);
    std::vector<AhrsOutput> out(in.size());
    f.update(in, out);
    EXPECT_LT(std::abs(out[2999].gyro_bias_b.z() - a.gyro_bias_rad_s.z()), 1e-4);  // before the step
    return std::abs(out.back().gyro_bias_b.z() - b.gyro_bias_rad_s.z());
  };
  const double step = deg_to_rad(0.3);
  EXPECT_LT(final_error(4.0), 0.1 * step);
}

// A gyro five times noisier than the filter's gyro_noise_rad_s_sqrt_hz (0.05 deg/s/sqrt(Hz), a cheap MEMS part): the
// rests measure its noise (1275 degrees of freedom from the first rest: 4 % at 1 sigma, so 15 % is 3.7 sigma), the
// filter takes it from there, and the heading stays within twice its own median sigma (with the parameter's noise
// throughout it was 1.8 deg RMS against a 0.6 deg sigma, 67 % of the errors within 2 sigma).
TEST(Simulate, AhrsMeasuresANoisierGyroAtRest) {
  SimSettings s;
  s.gyro_noise_rad_s_sqrt_hz = deg_to_rad(0.05);
  s.declination_rad = 0.0;
  const std::vector<SimRow> truth = rows_of(s);
  std::vector<AhrsSample> in;
  append_samples(truth, s.rate_hz, in);
  AhrsFilter f{AhrsSettings{}};
  std::vector<AhrsOutput> out(in.size());
  f.update(in, out);
  const AhrsState& st = f.get_state();
  ASSERT_GT(st.rest_noise_dof, 1000.0);
  EXPECT_NEAR(std::sqrt(st.rest_noise_m2 / st.rest_noise_dof), s.gyro_noise_rad_s_sqrt_hz,
              0.15 * s.gyro_noise_rad_s_sqrt_hz);
  double ss = 0;
  std::vector<double> sig;
  for (std::size_t i = 500; i < in.size(); ++i) {
    const double e = wrap_difference_rad(out[i].true_heading_rad - truth[i].heading_rad);
    ss += e * e;
    sig.push_back(out[i].heading_sigma_rad);
  }
  std::nth_element(sig.begin(), sig.begin() + std::ptrdiff_t(sig.size() / 2), sig.end());
  EXPECT_LT(std::sqrt(ss / double(sig.size())), 2.0 * sig[sig.size() / 2]);
}

// An IMU 20 ms late on the tour: the AHRS's attitude is then 20 ms old, off the truth by the rotation over that
// time in the turns and the coning (up to 48 deg/s: 1 deg); with gyro_delay_s set to the latency the output is
// extrapolated over it and the error is the filter's own again (within 1.2 times the run without latency: the
// extrapolation's residual, the rate's change over 20 ms, is 1e-4 rad).
TEST(Simulate, AhrsWithTheLatencyGivenUndoesIt) {
  SimSettings s;
  const auto rms_deg = [](const std::vector<SimRow>& truth, const AhrsParams& p) {
    std::vector<AhrsSample> in;
    append_samples(truth, 100.0, in);
    AhrsSettings settings;
    settings.params = p;
    settings.declination_rad = deg_to_rad(10.0);
    AhrsFilter f(settings);
    std::vector<AhrsOutput> out(in.size());
    f.update(in, out);
    double ss = 0;
    for (std::size_t i = 500; i < in.size(); ++i) {
      const Quat d = out[i].q_n_b * truth[i].q_n_b.conjugate();
      const double e = 2.0 * std::acos(std::min(1.0, std::abs(d.w())));
      ss += e * e;
    }
    return rad_to_deg(std::sqrt(ss / double(in.size() - 500)));
  };
  const double clean = rms_deg(rows_of(s), {});
  s.latency_s = 0.02;
  const auto late = rows_of(s);
  AhrsParams known;
  known.gyro_delay_s = s.latency_s;
  const double with = rms_deg(late, known), without = rms_deg(late, {});
  EXPECT_LT(with, 1.2 * clean);
  EXPECT_GT(without, 5.0 * with);
}

// `maghead simulate` writes a log that `ahrs` reads without --columns; the truth passes through beside the
// estimate. Bad options: exit 2 with the option's name; nothing written.
TEST(CliSimulate, LogRunsThroughAhrsWithTheTruthBeside) {
  const TempFile dir("", "unused");
  const std::string log = dir.dir() + "/sim.csv", out = dir.dir() + "/out.csv";
  auto r = run_cli({"simulate", "--duration-s", "30", "--motion", "turns", "--mag-rate-hz", "50", "--output", log});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("simulated 3000 rows (turns motion, 30 s at 100 Hz)"), std::string::npos) << r.err;
  std::ifstream f(log);
  std::string header, row;
  std::getline(f, header);
  EXPECT_EQ(header,
            "t_s,gx,gy,gz,ax,ay,az,mx,my,mz,ref_roll_deg,ref_pitch_deg,ref_heading_deg,ref_q_w,ref_q_x,ref_q_y,ref_q_z,"
            "ref_disturbed");
  std::getline(f, row);
  std::getline(f, row);  // the second row: no magnetometer reading at 50 Hz
  EXPECT_NE(row.find(",,,"), std::string::npos) << row;
  r = run_cli({"ahrs", "--input", log, "--declination-deg", "10", "--output", out});
  ASSERT_EQ(r.code, 0) << r.err;
  // The estimate against the truth in the same rows: heading RMSE from 5 s on within 2 deg (the tour test above
  // holds the filter to twice its sigma; here the columns are what is checked).
  std::ifstream g(out);
  std::getline(g, header);
  EXPECT_EQ(header.rfind("t_s,ref_roll_deg,ref_pitch_deg,ref_heading_deg,", 0), 0u) << header;
  EXPECT_LT(heading_rmse_deg(out, 500), 2.0);
  for (const auto& bad : std::vector<std::vector<std::string>>{
           {"simulate", "--rate-hz", "0"},
           {"simulate", "--motion", "spin"},
           {"simulate", "--gyro-bias-deg-s", "1,2"},
           {"simulate", "--lat", "50"},
           {"simulate", "--lat", "50", "--lon", "0", "--date", "2026-01-01", "--dip-deg", "60"},
           {"simulate", "--disturbance-s", "5"},
           {"simulate", "--seed", "-1"},
           {"simulate", "--seed", "18446744073709551616"}}) {
    r = run_cli(bad);
    EXPECT_EQ(r.code, 2) << bad[1] << ": " << r.err;
    EXPECT_TRUE(r.out.empty());
  }
}

}  // namespace
}  // namespace maghead

namespace maghead {
namespace {

// The chain a user follows: a hard iron (12, -7, 4) uT, a calibration swing (tumble), `calibrate` on it, `ahrs`
// with and without the calibration. The fit finds the offset to 0.1 uT (the 0.3 uT noise over 12 000 samples
// gives a 1-sigma of about 0.01 uT; 0.1 leaves room for the fit's small soft-iron terms). Uncalibrated, the
// offset's 12 uT against the 34.5 uT horizontal field is a heading error of up to 20 deg in some attitudes; with
// the calibration the heading is within 0.5 deg RMS.
TEST(CliSimulate, CalibrationSwingCalibratesAndTheAhrsUsesIt) {
  const TempFile dir("", "unused");
  const std::string log = dir.dir() + "/swing.csv", cal = dir.dir() + "/cal.json", out = dir.dir() + "/out.csv";
  ASSERT_EQ(run_cli({"simulate", "--motion", "tumble", "--hard-iron-uT", "12,-7,4", "--output", log}).code, 0);
  auto r = run_cli({"calibrate", "--input", log, "--output", cal});
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream f(cal);
  const nlohmann::json j = nlohmann::json::parse(f);
  const Vec3 b(j.at("hard_iron")[0].get<double>(), j.at("hard_iron")[1].get<double>(),
               j.at("hard_iron")[2].get<double>());
  EXPECT_LT((b - Vec3(12, -7, 4)).norm(), 0.1) << b.transpose();
  ASSERT_EQ(run_cli({"ahrs", "--input", log, "--declination-deg", "10", "--output", out}).code, 0);
  const double raw = heading_rmse_deg(out, 500);
  ASSERT_EQ(run_cli({"ahrs", "--input", log, "--declination-deg", "10", "--calibration", cal, "--output", out}).code,
            0);
  const double calibrated = heading_rmse_deg(out, 500);
  EXPECT_LT(calibrated, 0.5);
  EXPECT_GT(raw, 1.0);
}

}  // namespace
}  // namespace maghead
