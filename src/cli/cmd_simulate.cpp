// `maghead simulate`: a recording simulated from a known attitude history (maghead/simulate.hpp), as a CSV log
// that `ahrs`, `heading` and `calibrate` read, with the truth in ref_* columns.
#include <fmt/format.h>

#include <limits>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv_writer.hpp"
#include "io.hpp"
#include "maghead/axes.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/simulate.hpp"
#include "output.hpp"
#include "reference_cli.hpp"
#include "vector_option.hpp"

namespace maghead::cli {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct SimulateOptions {
  std::string output, motion = "tour", sensor_axes = "x,y,z";
  double duration_s = 120.0, rate_hz = 100.0, mag_rate_hz = 0.0, heading_deg = 30.0;
  bool mag_hold = false;
  double field_norm = 45.0, dip_deg = 40.0, declination_deg = 10.0;
  double lat_deg = 0, lon_deg = 0, height_km = 0;
  std::string date, model{geomag::kDefaultModel};
  bool extrapolate = false;
  std::string gyro_bias = "0.2,-0.3,0.25", hard_iron = "0,0,0", magnet = "0,0,0", anomaly = "0,0,0", window;
  double gyro_noise = 0.01, acc_noise = 0.02, mag_noise = 0.3, latency_s = 0.0;
  std::string seed = "1";
  CLI::Option *field_norm_opt = nullptr, *dip_opt = nullptr, *declination_opt = nullptr, *lat_opt = nullptr,
              *lon_opt = nullptr, *date_opt = nullptr, *model_opt = nullptr;
};

// The settings of the options; the field from the model at a place and date, or as given.
SimSettings make_settings(const SimulateOptions& o, std::string& field_source) {
  SimSettings s;
  s.motion = parse_sim_motion(o.motion);
  s.duration_s = o.duration_s;
  s.rate_hz = o.rate_hz;
  s.mag_rate_hz = o.mag_rate_hz;
  s.mag_hold = o.mag_hold;
  s.heading_rad = deg_to_rad(o.heading_deg);
  s.latency_s = o.latency_s;
  const bool place = o.lat_opt->count() || o.lon_opt->count() || o.date_opt->count();
  if (place) {
    if (o.field_norm_opt->count() || o.dip_opt->count() || o.declination_opt->count())
      throw InputError("give either --lat/--lon/--date or --field-norm/--dip-deg/--declination-deg, not both");
    if (!o.lat_opt->count() || !o.lon_opt->count() || !o.date_opt->count())
      throw InputError("the geomagnetic model needs all of --lat, --lon and --date");
    const geomag::Lookup l =
        geomag::lookup(o.model, o.lat_deg, o.lon_deg, o.height_km, o.date, o.extrapolate, "simulate");
    s.F_uT = nT_to_uT(l.point.F_nT);
    s.dip_rad = deg_to_rad(l.point.I_deg);
    s.declination_rad = deg_to_rad(l.point.D_deg);
    field_source = fmt::format("{} at lat {} deg, lon {} deg, {}", geomag::model_name(*l.model), round_trip(o.lat_deg),
                               round_trip(o.lon_deg), o.date);
  } else {
    if (o.model_opt->count()) throw InputError("--model needs --lat, --lon and --date");
    s.F_uT = o.field_norm;
    s.dip_rad = deg_to_rad(o.dip_deg);
    s.declination_rad = deg_to_rad(o.declination_deg);
    field_source =
        o.field_norm_opt->count() || o.dip_opt->count() || o.declination_opt->count() ? "as given" : "Example 6.1's";
  }
  s.gyro_bias_rad_s = parse_vector_option(o.gyro_bias, "--gyro-bias-deg-s", "X,Y,Z") * kRadPerDeg;
  s.gyro_noise_rad_s_sqrt_hz = deg_to_rad(o.gyro_noise);
  s.acc_noise_m_s2 = o.acc_noise;
  s.mag_noise_uT = o.mag_noise;
  s.hard_iron_s_uT = parse_vector_option(o.hard_iron, "--hard-iron-uT", "X,Y,Z");
  s.magnet_b_uT = parse_vector_option(o.magnet, "--magnet-uT", "X,Y,Z (body axes)");
  s.anomaly_n_uT = parse_vector_option(o.anomaly, "--anomaly-uT", "N,E,D");
  if (!o.window.empty()) {
    const std::vector<double> w = parse_numbers_option(o.window, "--disturbance-s", "FROM,TO in s", 2);
    s.disturbance_from_s = w[0];
    s.disturbance_to_s = w[1];
  }
  s.C_b_s = parse_sensor_axes(o.sensor_axes).C_b_s;
  // The seed: digits only (CLI11 would take "-1" as 2^64 - 1 for an unsigned option).
  const bool digits = !o.seed.empty() && o.seed.size() <= 20 &&
                      o.seed.find_first_not_of("0123456789") == std::string::npos &&
                      (o.seed.size() < 20 || o.seed <= "18446744073709551615");
  if (!digits) throw InputError(fmt::format("--seed: '{}' is not an integer in [0, 2^64)", excerpt(o.seed)));
  s.seed = std::stoull(o.seed);
  return s;
}

constexpr const char* kColumns[] = {"t_s",
                                    "gx",
                                    "gy",
                                    "gz",
                                    "ax",
                                    "ay",
                                    "az",
                                    "mx",
                                    "my",
                                    "mz",
                                    "ref_roll_deg",
                                    "ref_pitch_deg",
                                    "ref_heading_deg",
                                    "ref_q_w",
                                    "ref_q_x",
                                    "ref_q_y",
                                    "ref_q_z",
                                    "ref_disturbed"};

int run_simulate(Context& ctx, const SimulateOptions& o) {
  std::string field_source;
  const SimSettings s = make_settings(o, field_source);
  RecordingSimulator sim(s, OptionStyle::cli);  // every check before the first output byte
  Output output(o.output, ctx.out);
  CsvWriter out(output.stream(), output.name(), false);
  out.header(std::vector<std::string>(std::begin(kColumns), std::end(kColumns)));
  // t_s with 9 decimals (1 ns; rates are at most 100 kHz, a sample every 1e-5 s or more).
  SimRow r;
  const auto number = [&out](double x, int decimals) {
    out.comma();
    out.fixed(x, decimals);
  };
  while (sim.next(r)) {
    out.fixed(r.t_s, 9);
    for (int i = 0; i < 3; ++i) number(r.gyr_s(i), 9);
    for (int i = 0; i < 3; ++i) number(r.acc_s(i), 9);
    for (int i = 0; i < 3; ++i) number(r.has_mag ? r.mag_s(i) : kNaN, 6);  // NaN: an empty cell
    for (const double a : {r.roll_rad, r.pitch_rad, r.heading_rad}) number(rad_to_deg(a), 9);
    for (const double c : {r.q_n_b.w(), r.q_n_b.x(), r.q_n_b.y(), r.q_n_b.z()}) number(c, 12);
    out.text() += r.disturbed ? ",1" : ",0";
    out.end_row();
  }
  out.flush();
  output.finish();
  const Vec3& m = sim.field_n();
  ctx.err << fmt::format(
      "maghead: simulated {} row{} ({} motion, {} s at {} Hz); Earth field ({}) F {} uT, declination {} deg, dip "
      "{} deg (NED {}, {}, {} uT)",
      sim.size(), sim.size() == 1 ? "" : "s", sim_motion_name(s.motion), round_trip(o.duration_s),
      round_trip(o.rate_hz), field_source, fixed(s.F_uT, 3), fixed(rad_to_deg(s.declination_rad), 3),
      fixed(rad_to_deg(s.dip_rad), 3), fixed(m.x(), 3), fixed(m.y(), 3), fixed(m.z(), 3));
  if (s.magnet_b_uT.norm() > 0 || s.anomaly_n_uT.norm() > 0)
    ctx.err << fmt::format("; disturbance from {} to {} s", round_trip(sim.disturbance_from_s()),
                           round_trip(sim.disturbance_to_s()));
  if (s.latency_s > 0) ctx.err << fmt::format("; readings {} s late", round_trip(s.latency_s));
  ctx.err << '\n';
  return kExitOk;
}

}  // namespace

void register_simulate_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* c = app.add_subcommand(
      "simulate", "A sensor log simulated from a known motion (CSV: t_s, gx..mz, and the truth in ref_* columns)");
  c->add_option("--output", o->output, "Output CSV (default: standard output)");
  c->add_option("--motion", o->motion, "tour (default), turns, coning, shaking, tumble or rest (docs/simulate.md)");
  c->add_option("--duration-s", o->duration_s, "Length, s (default 120)");
  c->add_option("--rate-hz", o->rate_hz, "Gyro and accelerometer rate, Hz (default 100)");
  c->add_option("--mag-rate-hz", o->mag_rate_hz, "The magnetometer's own rate, Hz (default: every row)");
  c->add_flag("--mag-hold", o->mag_hold, "Between magnetometer samples repeat the last reading (default: empty cells)");
  c->add_option("--heading-deg", o->heading_deg, "True heading at the start, deg (default 30)");
  o->field_norm_opt = c->add_option("--field-norm", o->field_norm, "Earth field magnitude, uT (default 45)");
  o->dip_opt = c->add_option("--dip-deg", o->dip_deg, "Dip, deg, positive down (default 40)");
  o->declination_opt =
      c->add_option("--declination-deg", o->declination_deg, "Declination, deg, positive east (default 10)");
  add_site_options(c, *o, "Latitude, deg: the field from the geomagnetic model", "Height above WGS84, km (default 0)");
  c->add_option("--gyro-bias-deg-s", o->gyro_bias, "Gyro bias X,Y,Z, deg/s, sensor axes (default 0.2,-0.3,0.25)");
  c->add_option("--gyro-noise-deg-s-sqrt-hz", o->gyro_noise, "Gyro white noise density, deg/s/sqrt(Hz) (default 0.01)");
  c->add_option("--acc-noise-m-s2", o->acc_noise, "Accelerometer noise per sample and axis, m/s^2 (default 0.02)");
  c->add_option("--mag-noise-uT", o->mag_noise, "Magnetometer noise per sample and axis, uT (default 0.3)");
  c->add_option("--hard-iron-uT", o->hard_iron, "Hard iron X,Y,Z, uT, sensor axes, always present (default 0,0,0)");
  c->add_option("--magnet-uT", o->magnet,
                "A magnet attached in the disturbance window: its field X,Y,Z, uT, body axes");
  c->add_option("--anomaly-uT", o->anomaly, "An environmental anomaly in the disturbance window: N,E,D, uT");
  c->add_option("--disturbance-s", o->window, "The disturbance window FROM,TO, s (default 40 % to 70 % of the length)");
  c->add_option("--sensor-axes", o->sensor_axes,
                "The sensor's mounting as ahrs --sensor-axes reads it (e.g. x,-y,-z: a z-up board); default x,y,z");
  c->add_option("--latency-s", o->latency_s,
                "The IMU's latency, s: each row's readings are the motion's this long before its time (default 0)");
  c->add_option("--seed", o->seed, "Seed of the noise, an integer >= 0 (default 1)");
  c->callback([o, &ctx] { ctx.exit_code = run_simulate(ctx, *o); });
}

}  // namespace maghead::cli
