// `maghead ahrs`: a CSV log of gyro, accelerometer and (optional per row) magnetometer samples to attitude and
// heading with 1-sigma and flags, through maghead::AhrsFilter (causal, row by row) or maghead::smooth_ahrs
// (--smooth, the whole recording). Options and wiring only; the estimator is the library's (ahrs.hpp).
//
// Reading uses the CLI's shared pieces (CsvReader, the --columns map of columns.hpp, put_fixed of output.hpp);
// bad rows are reported "maghead: warning: FILE:LINE: REASON (row skipped)", skipped, and make the exit code 2.
#include <fmt/format.h>
#include <sys/stat.h>

#include <array>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "columns.hpp"
#include "commands.hpp"
#include "maghead/ahrs.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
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
// Values beyond this are rejected before they reach the filter (their squares would overflow).
constexpr double kMaxValue = 1e150;
constexpr double kStandardGravity = 9.80665;

void append_field(std::string& out, std::string_view s) {
  if (s.find_first_of(",\"\r\n") == std::string_view::npos) {
    out.append(s);
    return;
  }
  out.push_back('"');
  for (const char c : s) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
}

struct Layout {
  std::optional<std::size_t> t;
  std::array<std::size_t, 3> g{}, a{};
  std::optional<std::array<std::size_t, 3>> m;
  std::vector<std::size_t> pass;  // passed-through columns
  std::vector<std::string> pass_names;
};

Layout find_layout(const CsvReader& csv, const ColumnMap& map) {
  Layout L;
  L.t = find_column(csv, map, "t_s");
  const char* g[] = {"gx", "gy", "gz"};
  const char* a[] = {"ax", "ay", "az"};
  for (int i = 0; i < 3; ++i) {
    L.g[i] = require_column(csv, map, g[i]);
    L.a[i] = require_column(csv, map, a[i]);
  }
  const auto mx = find_column(csv, map, "mx"), my = find_column(csv, map, "my"), mz = find_column(csv, map, "mz");
  if (mx || my || mz)
    L.m = std::array<std::size_t, 3>{require_column(csv, map, "mx"), require_column(csv, map, "my"),
                                     require_column(csv, map, "mz")};
  std::vector<bool> used(csv.header().size(), false);
  if (L.t) used[*L.t] = true;
  for (int i = 0; i < 3; ++i) {
    used[L.g[i]] = used[L.a[i]] = true;
    if (L.m) used[(*L.m)[i]] = true;
  }
  for (std::size_t i = 0; i < used.size(); ++i)
    if (!used[i]) {
      L.pass.push_back(i);
      std::string name = csv.header()[i];
      for (const char* o : kOutputColumns)
        if (name == o) name = "input_" + name;
      L.pass_names.push_back(name);
    }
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
  Row read_row(const CsvReader& csv, const Layout& L);
  void write_row(const std::vector<std::string_view>& fields, const Layout& L, const std::string& t_text,
                 const AhrsOutput& r);
  void flush(bool force);
  void bad_row(const std::string& where, const std::string& reason);

  const AhrsOptions& o_;
  Context& ctx_;
  std::ostream* out_ = nullptr;
  bool live_ = false;
  std::string buf_;
  std::size_t rows_ = 0, bad_rows_ = 0;
  std::array<std::size_t, kAhrsFlagCount> per_flag_{};
  double gyro_scale_ = 1.0, acc_scale_ = 0.0;  // acc_scale_ 0: not yet detected
  std::optional<double> t_prev_;
  std::size_t index_ = 0;
  std::optional<double> calibration_F_;
  MagCalibration calibration_;
  bool calibration_checked_ = false;
};

void AhrsRun::bad_row(const std::string& where, const std::string& reason) {
  ++bad_rows_;
  if (bad_rows_ <= o_.max_messages) ctx_.err << "maghead: warning: " << where << reason << " (row skipped)\n";
}

Row AhrsRun::read_row(const CsvReader& csv, const Layout& L) {
  Row r;
  if (!csv.row_error().empty()) {
    r.reason = csv.row_error();
    return r;
  }
  if (csv.size() != csv.header().size()) {
    r.reason = fmt::format("{} fields, the header has {}", csv.size(), csv.header().size());
    return r;
  }
  const auto number = [&](std::size_t col, const char* role, double& v) {
    const NumberStatus st = parse_number(csv.field(col), v);
    if (st != NumberStatus::ok) {
      r.reason = fmt::format("{} ('{}'): {}", role, csv.header()[col], describe(st));
      return false;
    }
    if (std::abs(v) > kMaxValue) {
      r.reason = fmt::format("{} ('{}'): value too large", role, csv.header()[col]);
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
    for (int i = 0; i < 3; ++i) empty += csv.field((*L.m)[i]).find_first_not_of(" \t") == std::string_view::npos;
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
        "{}gyro rate {} rad/s is implausible (above 2000 deg/s = 34.9 rad/s): {}", csv.where(), round_trip(rate),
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
                      csv.where(), fixed(n, 3), fixed(*calibration_F_, 3)));
  }
  r.sample.dt_s = t_prev_ ? r.t_s - *t_prev_ : 0.0;
  t_prev_ = r.t_s;
  return r;
}

void AhrsRun::write_row(const std::vector<std::string_view>& fields, const Layout& L, const std::string& t_text,
                        const AhrsOutput& r) {
  for (int b = 0; b < kAhrsFlagCount; ++b) per_flag_[b] += (r.flags >> b) & 1u;
  if (!out_) return;
  char num[420];
  const auto put = [&](double x, int decimals) {
    buf_.append(num, put_fixed(num, x, decimals));
    buf_.push_back(',');
  };
  if (L.t) {
    buf_ += t_text;
    buf_.push_back(',');
  }
  for (std::size_t i = 0; i < L.pass.size(); ++i) {
    append_field(buf_, fields[L.pass[i]]);
    buf_.push_back(',');
  }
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
  buf_.append(flags, format_ahrs_flags(r.flags, flags));
  buf_.push_back('\n');
  flush(false);
}

void AhrsRun::flush(bool force) {
  if (!out_ || (!force && !live_ && buf_.size() < (1u << 16))) return;
  out_->write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
  if (live_ || force) out_->flush();
  if (!*out_) throw InputError((o_.output.empty() ? std::string("<stdout>") : o_.output) + ": cannot write");
  buf_.clear();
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
    const auto model = geomag::resolve_model(o_.model);
    const std::string where = "--lat/--lon/--height-km/--date: ";
    const double year = geomag::parse_date(o_.date, where);
    geomag::check_query(*model, o_.lat_deg, o_.lon_deg, o_.height_km, year, o_.extrapolate, where);
    const geomag::FieldPoint fp = geomag::evaluate(*model, o_.lat_deg, o_.lon_deg, o_.height_km, year);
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

  std::ifstream file_in;
  std::istream* in = &std::cin;
  std::string name = "<stdin>";
  if (o_.input != "-") {
    file_in.open(o_.input, std::ios::binary);
    if (!file_in) throw InputError(o_.input + ": cannot open");
    in = &file_in;
    name = o_.input;
  } else {
    struct stat st {};
    live_ = fstat(0, &st) != 0 || !S_ISREG(st.st_mode);  // a pipe or terminal: rows go out as computed
  }
  CsvReader csv(*in, name);
  const Layout L = find_layout(csv, parse_column_map(o_.columns));
  if (!L.t && !o_.rate_opt->count()) throw InputError(name + ": no t_s column: give the sample rate with --rate-hz");
  if (!L.m) ctx_.err << "maghead: note: " << name << ": no mx,my,mz columns: the heading is not referenced\n";
  const AhrsFilter probe(s);  // validates the settings before any output

  std::ofstream file_out;
  if (!o_.output.empty()) {
    file_out.open(o_.output, std::ios::binary);
    if (!file_out) throw InputError(o_.output + ": cannot write");
    out_ = &file_out;
  } else if (!o_.json_summary) {
    out_ = &ctx_.out;
  }
  if (out_) {
    if (L.t) {
      append_field(buf_, csv.header()[*L.t]);
      buf_.push_back(',');
    }
    for (const auto& n : L.pass_names) {
      append_field(buf_, n);
      buf_.push_back(',');
    }
    for (std::size_t i = 0; i < kOutputColumns.size(); ++i) {
      if (i) buf_.push_back(',');
      buf_ += kOutputColumns[i];
    }
    buf_.push_back('\n');
    flush(live_);
  }

  AhrsFilter filter(s);
  // --smooth keeps the good rows (sample, time text, passed-through text) until the end.
  std::vector<AhrsSample> samples;
  std::vector<std::string> kept_text;  // t_s and pass-through fields of each kept row, already CSV-escaped
  while (csv.next()) {
    ++rows_;
    const Row r = read_row(csv, L);
    ++index_;
    if (!r.reason.empty()) {
      bad_row(csv.where(), r.reason);
      continue;
    }
    const std::string t_text = L.t ? std::string(csv.field(*L.t)) : std::string();
    if (o_.smooth) {
      samples.push_back(r.sample);
      std::string text;
      if (L.t) text += t_text + ",";
      for (const std::size_t c : L.pass) {
        append_field(text, csv.field(c));
        text.push_back(',');
      }
      kept_text.push_back(std::move(text));
      continue;
    }
    write_row(csv.fields(), L, t_text, filter.update(r.sample));
  }
  AhrsOutput last = filter.output();
  if (o_.smooth && !samples.empty()) {
    std::vector<AhrsOutput> out(samples.size());
    smooth_ahrs(s, samples, out);
    const Layout none{};  // the kept text already holds t_s and the passed-through fields
    const std::vector<std::string_view> no_fields;
    for (std::size_t i = 0; i < out.size(); ++i) {
      buf_ += kept_text[i];
      write_row(no_fields, none, std::string(), out[i]);
    }
    last = out.back();
  }
  flush(true);
  if (file_out.is_open()) {
    file_out.close();
    if (!file_out) throw InputError(o_.output + ": write failed");
  }
  if (bad_rows_ > o_.max_messages)
    ctx_.err << "maghead: warning: " << bad_rows_ - o_.max_messages << " more bad rows not listed\n";
  if (bad_rows_ > 0)
    ctx_.err << "maghead: warning: " << name << ": " << bad_rows_ << " of " << rows_
             << " rows could not be read (skipped)\n";
  if (o_.json_summary) {
    nlohmann::json flags = nlohmann::json::object();
    for (int b = 0; b < kAhrsFlagCount; ++b) flags[ahrs_flag_name(b)] = per_flag_[b];
    const AhrsState& st = filter.get_state();
    nlohmann::json j = {
        {"rows", rows_},
        {"bad_rows", bad_rows_},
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
  return bad_rows_ > 0 ? kExitBadInput : kExitOk;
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
