// `maghead calibrate`: hard and soft iron from a CSV recording (maghead::calibrate_magnetometer /
// calibrate_with_attitude, calibration.hpp), written as the calibration file of calibration_io.hpp.
#include <fmt/format.h>

#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "io.hpp"
#include "log_input.hpp"
#include "maghead/attitude.hpp"
#include "maghead/calibration.hpp"
#include "maghead/calibration_json.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

// Bad-row messages printed before the rest are only counted.
constexpr std::size_t kMaxRowMessages = 10;

struct CalibrateOptions {
  std::string input, output, columns, model_name = "ellipsoid", loss = "cauchy", field_ned, date;
  std::string geomag_model{geomag::kDefaultModel};
  double field_magnitude = 0.0, lat_deg = 0.0, lon_deg = 0.0, height_km = 0.0;
  bool json = false, keep_repeated = false, extrapolate = false;
  CLI::Option *model_opt = nullptr, *magnitude_opt = nullptr, *ned_opt = nullptr, *lat_opt = nullptr,
              *lon_opt = nullptr, *date_opt = nullptr;
};

// The rows read from the file.
struct Recording {
  std::vector<Vec3> m_m_b;
  std::vector<Mat3> C_b_n;  // empty unless attitudes are read
  std::size_t rows = 0, bad_rows = 0, repeated_rows = 0;
};

Vec3 parse_field_ned(const std::string& text) {
  std::vector<std::string_view> parts;
  std::string storage;
  split_csv_line(text, parts, storage);
  Vec3 v;
  if (parts.size() != 3) throw InputError("--field-ned: expected N,E,D (three numbers), got '" + text + "'");
  for (int i = 0; i < 3; ++i) {
    const NumberStatus s = parse_number(parts[static_cast<std::size_t>(i)], v(i));
    if (s != NumberStatus::ok) throw InputError("--field-ned: component " + std::to_string(i + 1) + ": " + describe(s));
  }
  if (!(v.norm() > 0.0)) throw InputError("--field-ned: the field vector is zero");
  return v;
}

RobustLoss parse_loss(const std::string& name) {
  if (name == "cauchy") return RobustLoss::cauchy;
  if (name == "huber") return RobustLoss::huber;
  if (name == "none") return RobustLoss::squared;
  throw InputError("--robust: '" + name + "' is not one of cauchy, huber, none");
}

// The columns --columns may name in this command.
constexpr std::string_view kRoles[] = {"mx", "my", "mz", "roll_deg", "pitch_deg", "yaw_deg"};

Recording read_recording(const CalibrateOptions& o, bool with_attitude, BadRows& bad, LogInput& in) {
  std::vector<const char*> names = {"mx", "my", "mz"};
  if (with_attitude) names.insert(names.end(), {"roll_deg", "pitch_deg", "yaw_deg"});
  std::vector<std::size_t> cols;
  cols.reserve(names.size());
  for (const char* n : names) cols.push_back(in.require(n));

  Recording rec;
  double v[6] = {};
  std::string reason;
  while (in.next()) {
    ++rec.rows;
    bool good = in.complete();
    if (!good) reason = in.problem();
    for (std::size_t k = 0; good && k < cols.size(); ++k) good = in.number(cols[k], names[k], v[k], reason);
    if (good && !within_sensor_range(Vec3(v[0], v[1], v[2]))) {
      good = false;
      reason = kTooLarge;
    }
    if (!good) {
      ++rec.bad_rows;
      bad.add(in.line(), reason);
      continue;
    }
    const Vec3 m(v[0], v[1], v[2]);
    // A magnetometer slower than the log repeats its last value: keep each update once.
    if (!o.keep_repeated && !rec.m_m_b.empty() && m == rec.m_m_b.back()) {
      ++rec.repeated_rows;
      continue;
    }
    rec.m_m_b.push_back(m);
    if (with_attitude) rec.C_b_n.push_back(dcm_body_from_nav({deg_to_rad(v[3]), deg_to_rad(v[4]), deg_to_rad(v[5])}));
  }
  return rec;
}

// Reference field from the options: magnitude and, when known, the NED vector (data unit).
struct Reference {
  std::optional<double> magnitude;
  std::optional<Vec3> m_n;
  std::string source;
};

Reference reference_field(const CalibrateOptions& o) {
  const bool point = o.lat_opt->count() || o.lon_opt->count() || o.date_opt->count();
  if (static_cast<int>(o.magnitude_opt->count() > 0) + static_cast<int>(o.ned_opt->count() > 0) +
          static_cast<int>(point) >
      1)
    throw InputError("give only one of --field-magnitude, --field-ned and --lat/--lon/--date");
  Reference r;
  if (o.magnitude_opt->count()) {
    if (!(o.field_magnitude > 0.0)) throw InputError("--field-magnitude: must be positive");
    r.magnitude = o.field_magnitude;
    r.source = "--field-magnitude";
  } else if (o.ned_opt->count()) {
    r.m_n = parse_field_ned(o.field_ned);
    r.magnitude = r.m_n->norm();
    r.source = "--field-ned";
  } else if (point) {
    if (!o.lat_opt->count() || !o.lon_opt->count() || !o.date_opt->count())
      throw InputError("the geomagnetic model needs all of --lat, --lon and --date");
    const geomag::Lookup l =
        geomag::lookup(o.geomag_model, o.lat_deg, o.lon_deg, o.height_km, o.date, o.extrapolate, "--lat/--lon/--date");
    const geomag::FieldPoint& fp = l.point;
    r.m_n = Vec3(nT_to_uT(fp.X_nT), nT_to_uT(fp.Y_nT), nT_to_uT(fp.Z_nT));
    r.magnitude = nT_to_uT(fp.F_nT);
    r.source = fmt::format("{} at {}, {}, {} km, {} (uT assumed)", geomag::model_name(*l.model), round_trip(o.lat_deg),
                           round_trip(o.lon_deg), round_trip(o.height_km), o.date);
  }
  return r;
}

void print_matrix(std::ostream& out, const char* title, const Mat3& m) {
  for (int i = 0; i < 3; ++i)
    out << fmt::format("  {:<26}[{:>10}, {:>10}, {:>10}]\n", i == 0 ? title : "", fixed(m(i, 0), 6), fixed(m(i, 1), 6),
                       fixed(m(i, 2), 6));
}

void print_table(std::ostream& out, const CalibrateOptions& o, const CalibrationResult& r, const Reference& ref) {
  out << fmt::format("Calibration of {} (model {}): {}\n", o.input, calibration_model_name(r.model),
                     calibration_status_name(r.status));
  out << fmt::format("  {:<26}{}\n", "hard iron b_m", vec_fixed(r.calibration.hard_iron_b, 4));
  print_matrix(out, "soft iron W = I + M_m", r.calibration.W);
  print_matrix(out, "correction W^-1", r.calibration.correction());
  out << fmt::format("  {:<26}{} ({})\n", "field magnitude F", fixed(r.field_magnitude, 4),
                     r.field_magnitude_given ? "reference: " + ref.source : "fitted, det W = 1");
  out << fmt::format("  {:<26}{} (raw data: {})\n", "residual RMS", fixed(r.residual_rms, 4),
                     fixed(r.raw_residual_rms, 4));
  out << fmt::format("  {:<26}{} %\n", "fit error", fixed(r.fit_error_percent, 3));
  out << fmt::format("  {:<26}{} % of the sphere of directions\n", "coverage", fixed(100.0 * r.coverage, 0));
  out << fmt::format("  {:<26}{}\n", "condition number", fixed(r.condition_number, 2));
  out << fmt::format("  {:<26}{} deg (1 sigma per sample{})\n", "expected heading error", fixed(r.heading_error_deg, 3),
                     r.horizontal_field_given ? "" : "; H = F assumed, divide by cos(dip)");
  out << fmt::format("  {:<26}{} ({} outliers)\n", "samples used", r.samples_used, r.outliers);
  if (!r.rotation_observable) out << "  note: W is symmetric (rotation not observable without attitudes)\n";
}

int run_calibrate(Context& ctx, const CalibrateOptions& o) {
  const Reference ref = reference_field(o);
  const auto model = parse_calibration_model(o.model_name);
  if (!model)
    throw InputError("--model: '" + o.model_name + "' is not one of sphere, diagonal, ellipsoid, attitude-aided");
  const bool aided = *model == CalibrationModel::attitude_aided;
  if (aided && !ref.m_n) throw InputError("--model attitude-aided needs --field-ned N,E,D or --lat/--lon/--date");
  CalibrationOptions opt;
  opt.model = *model;
  opt.loss = parse_loss(o.loss);
  opt.field_magnitude = ref.magnitude;
  if (ref.m_n) opt.horizontal_field = std::hypot(ref.m_n->x(), ref.m_n->y());

  refuse_same_file(o.input, o.output);
  LogInput in(o.input, o.columns, kRoles);
  BadRows bad(ctx.err, in.name(), kMaxRowMessages, "row skipped");
  const Recording rec = read_recording(o, aided, bad, in);
  bad.finish(rec.rows, "skipped");
  ctx.err << fmt::format(
      "maghead: {}: {} rows, {} bad rows skipped, {} repeated magnetometer rows removed, {} samples\n", in.name(),
      rec.rows, rec.bad_rows, rec.repeated_rows, rec.m_m_b.size());
  const CalibrationResult r =
      aided ? calibrate_with_attitude(rec.m_m_b, rec.C_b_n, *ref.m_n, opt) : calibrate_magnetometer(rec.m_m_b, opt);
  nlohmann::json j = calibration_result_json(r);
  j["repeated_rows_removed"] = rec.repeated_rows;
  if (r.status != CalibrationStatus::ok) {
    if (o.json) write_json(ctx.out, j);
    ctx.err << "maghead: calibration refused: " << r.message;
    if (r.suggested_model) ctx.err << "; the data support --model " << calibration_model_name(*r.suggested_model);
    ctx.err << '\n';
    return kExitUndetermined;
  }
  if (!o.output.empty()) {
    Output f(o.output, ctx.out);
    write_json(*f.stream(), j);
    f.finish();
  }
  if (o.json) {
    write_json(ctx.out, j);
  } else {
    print_table(ctx.out, o, r, ref);
  }
  return rec.bad_rows > 0 ? kExitBadInput : kExitOk;  // the result is written; the bad rows make it exit 2
}

}  // namespace

void register_calibrate_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* c = app.add_subcommand("calibrate", "Estimate hard iron and soft iron from a magnetometer recording");
  c->add_option("--input", o->input,
                "CSV ('-': standard input) with columns mx,my,mz (any one unit), optionally roll_deg,pitch_deg,yaw_deg")
      ->required();
  o->model_opt =
      c->add_option("--model", o->model_name, "sphere | diagonal | ellipsoid | attitude-aided")->capture_default_str();
  o->magnitude_opt = c->add_option("--field-norm,--field-magnitude", o->field_magnitude,
                                   "Reference field magnitude F, in the unit of the data (else det W = 1)");
  o->ned_opt = c->add_option("--field-ned", o->field_ned, "Nav-frame field N,E,D in the unit of the data");
  o->lat_opt = c->add_option("--lat", o->lat_deg, "Latitude for the geomagnetic reference magnitude, deg (data in uT)");
  o->lon_opt = c->add_option("--lon", o->lon_deg, "Longitude, deg");
  o->date_opt = c->add_option("--date", o->date, "Date, decimal year or YYYY-MM-DD");
  c->add_option("--height-km", o->height_km, "Height above the WGS84 ellipsoid, km")->capture_default_str();
  c->add_option("--geomag-model", o->geomag_model, "Geomagnetic model name or coefficient file")->capture_default_str();
  c->add_flag("--extrapolate", o->extrapolate, "Allow dates outside the geomagnetic model's validity");
  c->add_option("--columns", o->columns, "Column mapping, e.g. 'mx=Magnetometer X (uT),my=...,mz=...'");
  c->add_option("--robust", o->loss, "Robust loss of the refinement: cauchy | huber | none")->capture_default_str();
  c->add_flag("--keep-repeated", o->keep_repeated, "Keep rows that repeat the previous magnetometer value");
  c->add_flag("--json", o->json, "Print the calibration JSON instead of the table");
  c->add_option("--output", o->output,
                "Write the calibration JSON file (for maghead heading --calibration; '-': standard output)");
  c->callback([&ctx, o] { ctx.exit_code = run_calibrate(ctx, *o); });
}

}  // namespace maghead::cli
