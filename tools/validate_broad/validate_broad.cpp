// Real-data validation of the heading pipeline on BROAD trials (../shared/data/broad, CC BY 4.0, Laidig et al. 2021).
//
// For each trial: the accelerometer-levelled, tilt-compensated compass (HeadingPipeline with the CLI defaults)
// against the optical reference. The reference quaternion q rotates sensor vectors into ENU whose north is MAGNETIC
// north (data README), so no declination applies. Sensor axes: z up at rest (the accelerometer reads +g on z:
// specific force, the same sign convention as f_b = C_b_n (0, 0, -g)), x taken as forward: FLU, spec `x,-y,-z`.
// Reference heading of body x = sensor x: v = q e_x q^-1 (ENU), heading = atan2(v_E, v_N).
//
// `stale` (a held magnetometer value: BROAD's magnetometer updates slower than the 286 Hz log) is informative, not a
// disturbance, and is left out of the flag fractions.
// Prints a Markdown table (docs/heading.md). With --check, exits 1 unless the flags catch the majority of the
// samples with heading error > 10 deg in trials 30 and 36. Prints "skipped" when ../shared is absent and
// exits 0, or 77 with --check (CTest reports the test as skipped).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/pipeline.hpp"

namespace {

using maghead::Vec3;

struct Row {
  double t_s, err_deg;
  bool movement, flagged_any, flagged_norm_dip;  // any = norm, dip, tilt or weak_h (stale is not a disturbance)
};

// Heading of the sensor x axis in ENU rotated by q = (w, x, y, z): first column of the rotation matrix.
double reference_heading_rad(double w, double x, double y, double z) {
  const double e = 1 - 2 * (y * y + z * z);  // R(0,0): east component of sensor x
  const double n = 2 * (x * y + w * z);      // R(1,0): north component
  return std::atan2(e, n);
}

std::vector<Row> run_trial(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  maghead::CsvReader csv(in, path);
  const char* names[] = {"t_s",        "mag_x_uT", "mag_y_uT", "mag_z_uT", "acc_x_m_s2", "acc_y_m_s2",
                         "acc_z_m_s2", "opt_qw",   "opt_qx",   "opt_qy",   "opt_qz",     "movement"};
  std::array<std::size_t, 12> col{};
  for (std::size_t i = 0; i < col.size(); ++i) col[i] = csv.require(names[i]);
  maghead::PipelineSettings s;
  s.axes = maghead::parse_sensor_axes("x,-y,-z");
  maghead::HeadingPipeline p(s);
  std::vector<Row> rows;
  std::array<double, 12> v{};
  while (csv.next()) {
    bool ok = csv.size() == csv.header().size();
    for (std::size_t i = 0; ok && i < col.size(); ++i) {
      const auto st = maghead::parse_number(csv.field(col[i]), v[i]);
      if (st != maghead::NumberStatus::ok) {
        if (i < 7) ok = false;  // sensor data must be there
        v[i] = std::nan("");    // a lost optical reference: no error for this row
      }
    }
    if (!ok) {
      p.forget_previous();
      continue;
    }
    const auto r = p.process(Vec3(v[1], v[2], v[3]), Vec3(v[4], v[5], v[6]));
    if (std::isnan(v[7]) || std::isnan(v[8]) || std::isnan(v[9]) || std::isnan(v[10])) continue;
    const double ref = reference_heading_rad(v[7], v[8], v[9], v[10]);
    const double err = maghead::rad_to_deg(maghead::wrap_difference_rad(r.true_heading_rad - ref));
    constexpr std::uint32_t kDisturbance =
        maghead::kFlagNorm | maghead::kFlagDip | maghead::kFlagTilt | maghead::kFlagWeakH;
    rows.push_back({v[0], err, v[11] != 0.0, (r.flags & kDisturbance) != 0,
                    (r.flags & (maghead::kFlagNorm | maghead::kFlagDip)) != 0});
  }
  return rows;
}

struct Stats {
  std::size_t n = 0;
  double median = 0, p95 = 0, rms = 0, bias = 0;
};

template <class Pred>
Stats abs_error_stats(const std::vector<Row>& rows, Pred keep) {
  std::vector<double> a;
  double s2 = 0, s = 0;
  for (const auto& r : rows)
    if (keep(r)) {
      a.push_back(std::abs(r.err_deg));
      s2 += r.err_deg * r.err_deg;
      s += r.err_deg;
    }
  Stats st;
  st.n = a.size();
  if (a.empty()) return st;
  std::sort(a.begin(), a.end());
  st.median = a[a.size() / 2];
  st.p95 = a[std::min(a.size() - 1, a.size() * 95 / 100)];
  st.rms = std::sqrt(s2 / double(a.size()));
  st.bias = s / double(a.size());
  return st;
}

template <class Pred, class Flag>
double fraction(const std::vector<Row>& rows, Pred among, Flag flagged, std::size_t& count) {
  std::size_t n = 0, k = 0;
  for (const auto& r : rows)
    if (among(r)) {
      ++n;
      k += flagged(r) ? 1 : 0;
    }
  count = n;
  return n ? double(k) / double(n) : 0.0;
}

void print_stats(const char* trial, const char* phase, const Stats& s) {
  fmt::print("| {} | {} | {} | {:.2f} | {:.2f} | {:.2f} | {:+.2f} |\n", trial, phase, s.n, s.median, s.p95, s.rms,
             s.bias);
}

}  // namespace

// CTest's SKIP_RETURN_CODE for this test (the autotools convention): absent data is a skip, not a pass.
constexpr int kExitSkipped = 77;

int main(int argc, char** argv) {
  const bool check = argc > 1 && std::string(argv[1]) == "--check";
  const std::string dir = std::string(MAGHEAD_SHARED_DIR) + "/data/broad/";
  const std::string t02 = dir + "02_undisturbed_slow_rotation_B.csv",
                    t30 = dir + "30_disturbed_stationary_magnet_C.csv",
                    t36 = dir + "36_disturbed_attached_magnet_5cm.csv";
  for (const auto& f : {t02, t30, t36})
    if (!std::filesystem::exists(f)) {
      std::cout << "validate_broad: skipped (" << f << " absent)\n";
      return check ? kExitSkipped : 0;
    }
  const auto r02 = run_trial(t02), r30 = run_trial(t30), r36 = run_trial(t36);

  fmt::print("Heading error |true_heading - reference| (deg), accelerometer levelling, default flags:\n\n");
  fmt::print("| trial | samples | n | median | p95 | RMS | mean (signed) |\n|---|---|---|---|---|---|---|\n");
  const auto rest = [](const Row& r) { return !r.movement; };
  const auto move = [](const Row& r) { return r.movement; };
  const auto unflagged_move = [](const Row& r) { return r.movement && !r.flagged_any; };
  print_stats("02 undisturbed", "rest", abs_error_stats(r02, rest));
  print_stats("02 undisturbed", "movement", abs_error_stats(r02, move));
  print_stats("02 undisturbed", "movement, unflagged", abs_error_stats(r02, unflagged_move));
  for (const auto& [name, rows] : {std::pair{"30 stationary magnet", &r30}, std::pair{"36 attached magnet", &r36}}) {
    print_stats(name, "rest", abs_error_stats(*rows, rest));
    print_stats(name, "movement", abs_error_stats(*rows, move));
    print_stats(name, "all, unflagged", abs_error_stats(*rows, [](const Row& r) { return !r.flagged_any; }));
  }

  fmt::print("\nFlags against large errors (|error| > 10 deg) and false alarms:\n\n");
  fmt::print(
      "| trial | samples with error > 10 deg | flagged norm/dip | flagged norm/dip/tilt/weak_h | "
      "samples with error < 5 deg | wrongly flagged norm/dip | wrongly flagged norm/dip/tilt/weak_h |\n"
      "|---|---|---|---|---|---|---|\n");
  const auto big = [](const Row& r) { return std::abs(r.err_deg) > 10.0; };
  const auto small = [](const Row& r) { return std::abs(r.err_deg) < 5.0; };
  const auto nd = [](const Row& r) { return r.flagged_norm_dip; };
  const auto any = [](const Row& r) { return r.flagged_any; };
  bool ok = true;
  for (const auto& [name, rows] : {std::pair{"02 undisturbed", &r02}, std::pair{"30 stationary magnet", &r30},
                                   std::pair{"36 attached magnet", &r36}}) {
    std::size_t nb = 0, ns = 0;
    const double fb_nd = fraction(*rows, big, nd, nb), fb_any = fraction(*rows, big, any, nb);
    const double fs_nd = fraction(*rows, small, nd, ns), fs_any = fraction(*rows, small, any, ns);
    fmt::print("| {} | {} | {:.1f} % | {:.1f} % | {} | {:.1f} % | {:.1f} % |\n", name, nb, 100 * fb_nd, 100 * fb_any,
               ns, 100 * fs_nd, 100 * fs_any);
    if (rows != &r02 && !(fb_any > 0.5)) ok = false;
  }
  // Trial 36 outside the magnet window (attached roughly 40 s to 100 s; 5 s margins): undisturbed by construction.
  std::size_t n36 = 0;
  const double fa36 = fraction(
      r36, [](const Row& r) { return r.t_s < 35.0 || r.t_s > 105.0; }, any, n36);
  const double fn36 = fraction(
      r36, [](const Row& r) { return r.t_s < 35.0 || r.t_s > 105.0; }, nd, n36);
  fmt::print(
      "\nTrial 36 outside the magnet window (t < 35 s or t > 105 s, {} samples): flagged norm/dip {:.1f} %, "
      "norm/dip/tilt/weak_h {:.1f} %.\n",
      n36, 100 * fn36, 100 * fa36);
  std::size_t n02 = 0;
  fmt::print("Trial 02 (undisturbed): flagged norm/dip {:.1f} %, norm/dip/tilt/weak_h {:.1f} % of {} samples.\n",
             100 * fraction(
                       r02, [](const Row&) { return true; }, nd, n02),
             100 * fraction(
                       r02, [](const Row&) { return true; }, any, n02),
             n02);
  if (check && !ok) {
    std::cerr << "validate_broad: the flags miss the majority of the large-error samples\n";
    return 1;
  }
  return 0;
}
