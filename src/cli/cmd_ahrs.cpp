// `maghead ahrs`: a CSV log of gyro, accelerometer and (optional per row) magnetometer samples to attitude and
// heading with 1-sigma and flags, through maghead::AhrsFilter (causal, row by row) or maghead::smooth_ahrs
// (--smooth, the whole recording). Options and wiring only; the estimator is the library's (ahrs.hpp).
//
// Reading, writing and bad rows go through the CLI's shared modules: LogInput (--input, '-' = stdin, --columns
// roles, pass-through, values), BadRows ("maghead: warning: FILE:LINE: REASON (row skipped)", exit 2 at the end),
// Output + CsvWriter (--output, checked writes; each row written as soon as it is computed when the input is live).
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "csv_writer.hpp"
#include "io.hpp"
#include "log_input.hpp"
#include "maghead/ahrs.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

struct AhrsOptions {
  std::string input, output, calibration, columns, model{geomag::kDefaultModel}, date;
  std::string sensor_axes = "x,y,z", gyro_unit = "rad/s";
  double declination_deg = 0.0, lat_deg = 0.0, lon_deg = 0.0, height_km = 0.0, rate_hz = 0.0;
  bool smooth = false, json_summary = false, extrapolate = false;
  std::size_t max_messages = 20;
  CLI::Option *declination_opt = nullptr, *lat_opt = nullptr, *lon_opt = nullptr, *date_opt = nullptr,
              *model_opt = nullptr, *rate_opt = nullptr;
};

constexpr std::array<const char*, 15> kOutputColumns = {"roll_deg",
                                                        "pitch_deg",
                                                        "magnetic_heading_deg",
                                                        "true_heading_deg",
                                                        "declination_deg",
                                                        "heading_sigma_deg",
                                                        "inclination_sigma_deg",
                                                        "q_w",
                                                        "q_x",
                                                        "q_y",
                                                        "q_z",
                                                        "gyro_bias_x_rad_s",
                                                        "gyro_bias_y_rad_s",
                                                        "gyro_bias_z_rad_s",
                                                        "flags"};

// Rates beyond 2000 deg/s (the largest full scale of MEMS gyros) are not rad/s readings of a real motion.
constexpr double kMaxPlausibleRate_rad_s = 2000.0 * kRadPerDeg;
constexpr double kStandardGravity = 9.80665;

struct Layout {
  std::optional<std::size_t> t;
  std::array<std::size_t, 3> g{}, a{};
  std::optional<std::array<std::size_t, 3>> m;
  std::vector<std::size_t> pass;  // passed-through columns
  std::vector<std::string> pass_names;
};

constexpr std::array<std::string_view, 10> kRoles = {"t_s", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz"};

Layout find_layout(const LogInput& in) {
  Layout L;
  L.t = in.find("t_s");
  const char* g[] = {"gx", "gy", "gz"};
  const char* a[] = {"ax", "ay", "az"};
  for (int i = 0; i < 3; ++i) {
    L.g[i] = in.require(g[i]);
    L.a[i] = in.require(a[i]);
  }
  if (in.find("mx") || in.find("my") || in.find("mz"))
    L.m = std::array<std::size_t, 3>{in.require("mx"), in.require("my"), in.require("mz")};
  std::vector<std::size_t> used;
  if (L.t) used.push_back(*L.t);
  for (int i = 0; i < 3; ++i) {
    used.push_back(L.g[i]);
    used.push_back(L.a[i]);
    if (L.m) used.push_back((*L.m)[i]);
  }
  std::vector<std::string_view> outputs(kOutputColumns.begin(), kOutputColumns.end());
  if (L.t) outputs.push_back(in.header()[*L.t]);
  const Passthrough p = in.passthrough(used, outputs);
  L.pass = p.columns;
  L.pass_names = p.names;
  return L;
}

// One row read: the sample, or why it cannot be used.
struct Row {
  AhrsSample sample;
  double t_s = 0.0;
  std::string reason;  // empty: good
};

class AhrsRun {
 public:
  AhrsRun(const AhrsOptions& o, Context& ctx) : o_(o), ctx_(ctx) {}
  int run();

 private:
  Row read_row(const LogInput& in, const Layout& L);
  void write_row(CsvWriter& w, const std::string& prefix, const AhrsOutput& r);

  const AhrsOptions& o_;
  Context& ctx_;
  std::size_t rows_ = 0;
  std::array<std::size_t, kAhrsFlagCount> per_flag_{};
  double gyro_scale_ = 1.0, acc_scale_ = 0.0;  // acc_scale_ 0: not yet detected
  std::optional<double> t_prev_;
  std::size_t index_ = 0;
  std::optional<double> calibration_F_;
  MagCalibration calibration_;
  bool calibration_checked_ = false;
};

Row AhrsRun::read_row(const LogInput& in, const Layout& L) {
  Row r;
  if (!in.complete()) {
    r.reason = in.problem();
    return r;
  }
  const auto where = [&] { return fmt::format("{}:{}: ", in.name(), in.line()); };
  const auto number = [&](std::size_t col, const char* role, double& v) {
    if (!in.number(col, role, v, r.reason)) return false;
    if (std::abs(v) > kMaxSensorValue) {
      r.reason = fmt::format("column '{}': {}", role, kTooLarge);
      return false;
    }
    return true;
  };
  const char* gn[] = {"gx", "gy", "gz"};
  const char* an[] = {"ax", "ay", "az"};
  const char* mn[] = {"mx", "my", "mz"};
  for (int i = 0; i < 3; ++i)
    if (!number(L.g[i], gn[i], r.sample.gyr_s[i]) || !number(L.a[i], an[i], r.sample.acc_s[i])) return r;
  r.sample.gyr_s *= gyro_scale_;
  if (L.m) {
    int empty = 0;
    for (int i = 0; i < 3; ++i) empty += in.field((*L.m)[i]).find_first_not_of(" \t") == std::string_view::npos;
    if (empty == 3) {
      r.sample.has_mag = false;
    } else {
      for (int i = 0; i < 3; ++i)
        if (!number((*L.m)[i], mn[i], r.sample.mag_s[i])) return r;
    }
  } else {
    r.sample.has_mag = false;
  }
  if (L.t) {
    if (!number(*L.t, "t_s", r.t_s)) return r;
  } else {
    r.t_s = double(index_) / o_.rate_hz;
  }
  if (t_prev_ && !(r.t_s > *t_prev_)) {
    r.reason = fmt::format("t_s = {} does not increase (previous row {})", round_trip(r.t_s), round_trip(*t_prev_));
    return r;
  }
  const double rate = r.sample.gyr_s.cwiseAbs().maxCoeff();
  if (rate > kMaxPlausibleRate_rad_s)
    throw InputError(fmt::format(
        "{}gyro rate {} rad/s is implausible (above 2000 deg/s = 34.9 rad/s): {}", where(), round_trip(rate),
        o_.gyro_unit == "rad/s" ? "is the gyro in deg/s? use --gyro-unit deg/s" : "check the gyro columns and unit"));
  if (acc_scale_ == 0.0) acc_scale_ = r.sample.acc_s.norm() > 3.0 ? 1.0 : kStandardGravity;  // m/s^2 or g
  r.sample.acc_s *= acc_scale_;
  if (!calibration_checked_ && r.sample.has_mag && calibration_F_) {
    calibration_checked_ = true;
    const double n = apply_calibration(calibration_, r.sample.mag_s).norm();
    if (!(n > 0.5 * *calibration_F_ && n < 2.0 * *calibration_F_))
      throw InputError(
          fmt::format("{}the calibration does not fit the data: calibrated |m| = {} against its field_magnitude {} "
                      "(another sensor, unit or file?)",
                      where(), fixed(n, 3), fixed(*calibration_F_, 3)));
  }
  r.sample.dt_s = t_prev_ ? r.t_s - *t_prev_ : 0.0;
  t_prev_ = r.t_s;
  return r;
}

void AhrsRun::write_row(CsvWriter& w, const std::string& prefix, const AhrsOutput& r) {
  for (int b = 0; b < kAhrsFlagCount; ++b) per_flag_[b] += (r.flags >> b) & 1u;
  if (!w.enabled()) return;
  w.text() += prefix;  // t_s and the passed-through fields, escaped
  const auto put = [&](double x, int decimals) {
    w.fixed(x, decimals);
    w.comma();
  };
  put(rad_to_deg(r.roll_rad), 6);
  put(rad_to_deg(r.pitch_rad), 6);
  put(rad_to_deg(r.magnetic_heading_rad), 6);
  put(rad_to_deg(r.true_heading_rad), 6);
  put(rad_to_deg(r.declination_rad), 6);
  put(rad_to_deg(r.heading_sigma_rad), 6);
  put(rad_to_deg(r.inclination_sigma_rad), 6);
  put(r.q_n_b.w(), 9);
  put(r.q_n_b.x(), 9);
  put(r.q_n_b.y(), 9);
  put(r.q_n_b.z(), 9);
  put(r.gyro_bias_b.x(), 9);
  put(r.gyro_bias_b.y(), 9);
  put(r.gyro_bias_b.z(), 9);
  char flags[kMaxAhrsFlagsText];
  w.text().append(flags, format_ahrs_flags(r.flags, flags));
  w.end_row();
}

int AhrsRun::run() {
  if (o_.gyro_unit == "deg/s")
    gyro_scale_ = kRadPerDeg;
  else if (o_.gyro_unit != "rad/s")
    throw InputError("--gyro-unit '" + o_.gyro_unit + "': use rad/s or deg/s");
  AhrsSettings s;
  s.axes = parse_sensor_axes(o_.sensor_axes);
  if (!o_.calibration.empty()) {
    const CalibrationFile file = read_calibration_file(o_.calibration);
    s.calibration = file.calibration;
    calibration_ = file.calibration;
    calibration_F_ = file.field_magnitude;
    if (file.field_magnitude) s.reference.field_norm = *file.field_magnitude;
  }
  std::string declination_source = "none (true heading = magnetic heading)";
  if (o_.declination_opt->count()) {
    if (o_.lat_opt->count() || o_.lon_opt->count() || o_.date_opt->count())
      throw InputError("give either --declination-deg or --lat/--lon/--date, not both");
    s.declination_rad = deg_to_rad(o_.declination_deg);
    declination_source = "--declination-deg";
  } else if (o_.lat_opt->count() || o_.lon_opt->count() || o_.date_opt->count()) {
    if (!(o_.lat_opt->count() && o_.lon_opt->count() && o_.date_opt->count()))
      throw InputError("the geomagnetic model needs all of --lat, --lon and --date");
    const geomag::Lookup look = [&] {
      try {
        return geomag::lookup(o_.model, o_.lat_deg, o_.lon_deg, o_.height_km, o_.date, o_.extrapolate,
                              "--lat/--lon/--height-km/--date: ");
      } catch (const geomag::OutsideValidity& e) {
        throw InputError(std::string(e.what()) + " (--extrapolate evaluates it anyway)");
      }
    }();
    const geomag::FieldPoint& fp = look.point;
    const auto& model = look.model;
    s.declination_rad = deg_to_rad(fp.D_deg);
    s.reference.dip_rad = deg_to_rad(fp.I_deg);
    declination_source = "model " + geomag::model_name(*model) + " at --lat/--lon/--date";
  } else if (o_.model_opt->count()) {
    throw InputError("--model needs --lat, --lon and --date");
  } else {
    ctx_.err << "maghead: note: no declination given (--declination-deg or --lat/--lon/--date): "
                "true_heading_deg equals magnetic_heading_deg\n";
  }
  if (o_.rate_opt->count() && !(o_.rate_hz > 0.0 && std::isfinite(o_.rate_hz)))
    throw InputError("--rate-hz: must be a positive number");

  refuse_same_file(o_.input, o_.output);
  LogInput in(o_.input, o_.columns, kRoles);
  const Layout L = find_layout(in);
  if (!L.t && !o_.rate_opt->count())
    throw InputError(in.name() + ": no t_s column: give the sample rate with --rate-hz");
  if (!L.m) ctx_.err << "maghead: note: " << in.name() << ": no mx,my,mz columns: the heading is not referenced\n";
  AhrsFilter filter(s);  // validates the settings before any output
  Output out(o_.output, ctx_.out, !o_.json_summary);
  CsvWriter w(out.stream(), out.name(), in.live());
  {
    std::vector<std::string> names;
    if (L.t) names.push_back(in.header()[*L.t]);
    names.insert(names.end(), L.pass_names.begin(), L.pass_names.end());
    names.insert(names.end(), kOutputColumns.begin(), kOutputColumns.end());
    w.header(names);
  }
  BadRows bad(ctx_.err, in.name(), o_.max_messages, "row skipped");
  // --smooth keeps the good rows (sample, and the text before the results) until the end.
  std::vector<AhrsSample> samples;
  std::vector<std::string> kept_text;
  std::string prefix;
  while (in.next()) {
    ++rows_;
    const Row r = read_row(in, L);
    ++index_;
    if (!r.reason.empty()) {
      bad.add(in.line(), r.reason);
      continue;
    }
    prefix.clear();
    if (L.t) {
      append_csv_field(prefix, in.field(*L.t));
      prefix.push_back(',');
    }
    for (const std::size_t c : L.pass) {
      append_csv_field(prefix, in.field(c));
      prefix.push_back(',');
    }
    if (o_.smooth) {
      samples.push_back(r.sample);
      kept_text.push_back(prefix);
      continue;
    }
    write_row(w, prefix, filter.update(r.sample));
  }
  AhrsOutput last = filter.output();
  if (o_.smooth && !samples.empty()) {
    std::vector<AhrsOutput> res(samples.size());
    smooth_ahrs(s, samples, res);
    for (std::size_t i = 0; i < res.size(); ++i) write_row(w, kept_text[i], res[i]);
    last = res.back();
  }
  w.flush();
  out.finish();
  bad.finish(rows_, "skipped");
  if (o_.json_summary) {
    nlohmann::json flags = nlohmann::json::object();
    for (int b = 0; b < kAhrsFlagCount; ++b) flags[ahrs_flag_name(b)] = per_flag_[b];
    const AhrsState& st = filter.get_state();
    nlohmann::json j = {
        {"rows", rows_},
        {"bad_rows", bad.count()},
        {"flags", flags},
        {"mode", o_.smooth ? "smoothed" : "real-time"},
        {"final",
         {{"true_heading_deg", rad_to_deg(last.true_heading_rad)},
          {"heading_sigma_deg", rad_to_deg(last.heading_sigma_rad)},
          {"gyro_bias_rad_s", {last.gyro_bias_b.x(), last.gyro_bias_b.y(), last.gyro_bias_b.z()}},
          {"hard_iron_change", {st.iron_b.x(), st.iron_b.y(), st.iron_b.z()}}}},
        {"settings",
         {{"input", o_.input},
          {"sensor_axes", s.axes.spec},
          {"gyro_unit", o_.gyro_unit},
          {"accelerometer_unit", acc_scale_ == 1.0 ? "m/s^2" : "g"},
          {"calibration", o_.calibration.empty() ? nlohmann::json(nullptr) : nlohmann::json(o_.calibration)},
          {"declination_source", declination_source},
          {"reference_field_norm", st.field_ref},
          {"reference_dip_deg", rad_to_deg(st.dip_ref)}}}};
    write_json(ctx_.out, j);
  }
  return bad.count() > 0 ? kExitBadInput : kExitOk;
}

}  // namespace

void register_ahrs_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<AhrsOptions>();
  CLI::App* c = app.add_subcommand(
      "ahrs", "Gyro-aided attitude and heading (error-state Kalman filter) from a CSV log, with sigma and flags");
  c->add_option("--input", o->input, "CSV log ('-': standard input)")->required();
  c->add_option("--output", o->output, "Output CSV (default: standard output)");
  c->add_option("--calibration", o->calibration, "Calibration file (maghead calibrate)");
  o->declination_opt = c->add_option("--declination-deg", o->declination_deg, "Declination, deg, positive east");
  o->lat_opt = c->add_option("--lat", o->lat_deg, "Latitude, deg (geomagnetic model)");
  o->lon_opt = c->add_option("--lon", o->lon_deg, "Longitude, deg");
  c->add_option("--height-km", o->height_km, "Height above WGS84, km");
  o->date_opt = c->add_option("--date", o->date, "Date, decimal year or YYYY-MM-DD");
  o->model_opt = c->add_option("--model,--geomag-model", o->model, "Geomagnetic model (name or coefficient file)");
  c->add_flag("--extrapolate", o->extrapolate, "Allow a date outside the model's validity");
  c->add_option("--sensor-axes", o->sensor_axes, "Sensor axes along body forward,right,down (e.g. x,-y,-z)");
  c->add_option("--columns", o->columns, "Column names: gx=..,gy=..,gz=..,ax=..,ay=..,az=..,mx=..,my=..,mz=..,t_s=..");
  c->add_option("--gyro-unit", o->gyro_unit, "rad/s (default) or deg/s");
  o->rate_opt = c->add_option("--rate-hz", o->rate_hz, "Sample rate when there is no t_s column, Hz");
  c->add_flag("--smooth", o->smooth, "Offline: forward filter and backward pass over the whole recording");
  c->add_flag("--json-summary", o->json_summary, "Print a JSON summary instead of the rows (unless --output)");
  c->add_option("--max-messages", o->max_messages, "Bad rows reported individually (default 20)");
  c->callback([o, &ctx] { ctx.exit_code = AhrsRun(*o, ctx).run(); });
}

}  // namespace maghead::cli
