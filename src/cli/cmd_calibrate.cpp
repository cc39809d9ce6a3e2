// `maghead calibrate`: hard and soft iron from a CSV recording (maghead::calibrate_magnetometer /
// calibrate_with_attitude, calibration.hpp), written as the calibration file of calibration_io.hpp.
#include <fmt/format.h>

#include <algorithm>
#include <initializer_list>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "hints.hpp"
#include "io.hpp"
#include "log_input.hpp"
#include "maghead/attitude.hpp"
#include "maghead/axes.hpp"
#include "maghead/calibration.hpp"
#include "maghead/calibration_json.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "output.hpp"
#include "vector_option.hpp"

namespace maghead::cli {

namespace {

// Bad-row messages printed before the rest are only counted.
constexpr std::size_t kMaxRowMessages = 10;

struct CalibrateOptions {
  std::string input, output, columns, model_name, loss = "cauchy", field_ned, date, mag_axes = "x,y,z";
  std::string geomag_model{geomag::kDefaultModel};
  double field_magnitude = 0.0, lat_deg = 0.0, lon_deg = 0.0, height_km = 0.0;
  bool json = false, keep_repeated = false, extrapolate = false, accept_poor = false;
  CLI::Option *model_opt = nullptr, *magnitude_opt = nullptr, *ned_opt = nullptr, *lat_opt = nullptr,
              *lon_opt = nullptr, *date_opt = nullptr;
};

// The rows read from the file.
struct Recording {
  std::vector<Vec3> m_m_b;
  std::vector<Mat3> C_b_n;   // empty unless the file has roll_deg, pitch_deg, yaw_deg
  std::vector<Vec3> down_b;  // -f_b, empty unless the file has ax, ay, az
  std::size_t rows = 0, bad_rows = 0, repeated_rows = 0;
};

Vec3 parse_field_ned(const std::string& text) {
  Vec3 v = parse_vector_option(text, "--field-ned", "N,E,D");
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
constexpr std::string_view kRoles[] = {"mx", "my", "mz", "roll_deg", "pitch_deg", "yaw_deg", "ax", "ay", "az"};

// True when every one of the columns is in the file.
bool has_columns(const LogInput& in, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (!in.find(n)) return false;
  return true;
}

Recording read_recording(const CalibrateOptions& o, BadRows& bad, LogInput& in) {
  std::vector<const char*> names = {"mx", "my", "mz"};
  // Attitudes (attitude-aided fit, level-swing test) and the accelerometer (down direction: level-swing test,
  // horizontal fit, consistency check) when the file has them.
  const bool with_attitude = has_columns(in, {"roll_deg", "pitch_deg", "yaw_deg"});
  const bool with_accel = has_columns(in, {"ax", "ay", "az"});
  if (with_attitude) names.insert(names.end(), {"roll_deg", "pitch_deg", "yaw_deg"});
  if (with_accel) names.insert(names.end(), {"ax", "ay", "az"});
  std::vector<std::size_t> cols;
  cols.reserve(names.size());
  for (const char* n : names) cols.push_back(in.require(n));

  // --mag-axes: the fit stays in the magnetometer's own axes (a calibration is in the axes of its columns), so the
  // accelerometer's and the attitude's axes are turned into the magnetometer's, C_m_s = C_s_m^T.
  const Mat3 C_m_s = parse_mag_axes(o.mag_axes).C_s_m.transpose();
  Recording rec;
  double v[9] = {};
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
    if (with_attitude)
      rec.C_b_n.push_back(C_m_s * dcm_body_from_nav({deg_to_rad(v[3]), deg_to_rad(v[4]), deg_to_rad(v[5])}));
    const std::size_t a = with_attitude ? 6 : 3;
    if (with_accel) rec.down_b.push_back(C_m_s * -Vec3(v[a], v[a + 1], v[a + 2]));  // specific force points up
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

void print_deviation(std::ostream& out, const char* title, const DeviationCurve& d) {
  out << fmt::format("  {:<26}A {:>8}  B {:>8}  C {:>8}  D {:>8}  E {:>8} deg\n", title, fixed(rad_to_deg(d.A_rad), 3),
                     fixed(rad_to_deg(d.B_rad), 3), fixed(rad_to_deg(d.C_rad), 3), fixed(rad_to_deg(d.D_rad), 3),
                     fixed(rad_to_deg(d.E_rad), 3));
}

void print_table(std::ostream& out, const CalibrateOptions& o, const CalibrationResult& r, const Reference& ref,
                 const nlohmann::json& j) {
  out << fmt::format("Calibration of {} (model {}): {}\n", o.input, calibration_model_name(r.model),
                     calibration_status_name(r.status));
  if (!r.model_choice.empty()) out << fmt::format("  {:<26}{}\n", "model chosen", r.model_choice);
  if (r.status == CalibrationStatus::poor) out << fmt::format("  {:<26}{}\n", "POOR", r.message);
  out << fmt::format("  {:<26}{}\n", "hard iron b_m", vec_fixed(r.calibration.hard_iron_s, 4));
  out << fmt::format("  {:<26}{}{}\n", "hard iron 1-sigma", vec_fixed(r.hard_iron_sigma, 4),
                     r.vertical_hard_iron_observable ? "" : " (vertical: not observable, kept 0)");
  print_matrix(out, "soft iron W = I + M_m", r.calibration.W);
  print_matrix(out, "soft iron 1-sigma", r.soft_iron_sigma);
  print_matrix(out, "correction W^-1", r.calibration.correction());
  out << fmt::format("  {:<26}{} ({})\n", "field magnitude F", fixed(r.field_magnitude, 4),
                     r.model == CalibrationModel::horizontal ? "median norm of the calibrated data"
                     : r.field_magnitude_given               ? "reference: " + ref.source
                                                             : "fitted, det W = 1");
  out << fmt::format("  {:<26}{} (raw data: {})\n", "residual RMS", fixed(r.residual_rms, 4),
                     fixed(r.raw_residual_rms, 4));
  out << fmt::format("  {:<26}{} %\n", "fit error", fixed(r.fit_error_percent, 3));
  if (r.model == CalibrationModel::horizontal)
    out << fmt::format("  {:<26}{} % of the 36 heading sectors\n", "coverage", fixed(100.0 * r.coverage, 0));
  else
    out << fmt::format("  {:<26}{} % of the sphere of directions\n", "coverage", fixed(100.0 * r.coverage, 0));
  out << fmt::format("  {:<26}{}\n", "condition number", fixed(r.condition_number, 2));
  out << fmt::format("  {:<26}{} deg (1 sigma per sample: residual {}, parameters {}{})\n", "expected heading error",
                     fixed(r.heading_error_deg, 3), fixed(r.heading_error_residual_deg, 3),
                     fixed(r.heading_error_parameters_deg, 3),
                     r.horizontal_field_given ? "" : "; H = F assumed, divide by cos(dip)");
  out << fmt::format("  {:<26}{} ({} outliers)\n", "samples used", r.samples_used, r.outliers);
  if (r.consistency) {
    const ConsistencyCheck& k = *r.consistency;
    out << fmt::format("  {:<26}dip {} -> {} deg{}, norm {} -> {} %{} ({} samples, {} heading sectors)\n",
                       "spread before -> after", fixed(k.dip_spread_before_deg, 2), fixed(k.dip_spread_after_deg, 2),
                       k.dip_worse ? " WORSE" : "", fixed(k.norm_spread_before_percent, 2),
                       fixed(k.norm_spread_after_percent, 2), k.norm_worse ? " WORSE" : "", k.samples, k.sectors);
  }
  if (r.deviation_before && r.deviation_after) {
    out << fmt::format(
        "  deviation curve delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi, against "
        "{}\n",
        r.deviation_against_truth ? "the attitude's yaw minus declination" : "the calibrated heading");
    print_deviation(out, "  before (raw)", *r.deviation_before);
    print_deviation(out, r.deviation_against_truth ? "  after (calibrated)" : "  after (1-sigma left)",
                    *r.deviation_after);
  }
  for (const auto& note : j["notes"]) out << "  note: " << note.get<std::string>() << '\n';
}

// Plausibility hint (stderr, never changes the result): field norms far off the reference magnitude usually mean
// a unit mix-up (nT data against a model in uT, gauss, milligauss).
void unit_hint(std::ostream& err, const Reference& ref, const std::vector<Vec3>& m) {
  if (!ref.magnitude) return;
  const auto u = check_field_unit(m, *ref.magnitude);
  if (!u) return;
  err << fmt::format(
      "maghead: hint: the field norms (median {:.4g}) are {:.3g} times the reference magnitude {:.4g} "
      "({}){}\n",
      u->median_norm, u->ratio, *ref.magnitude, ref.source, u->suggestion.empty() ? "" : "; " + u->suggestion);
}

// The consistency check found the dip steadier with another mapping of the magnetometer's axes: the --mag-axes that
// gives it (composed with the one given: the fit is in the magnetometer's frame, C_s_m' = C_s_m A), the variant whose
// dip is positive (north of the magnetic equator) first. Returns that spec for the JSON.
std::string mag_axes_hint(std::ostream& err, const CalibrateOptions& o, const CalibrationResult& r) {
  const MagAxesSuggestion s = *suggested_mag_axes(*r.consistency, parse_mag_axes(o.mag_axes).C_s_m);
  const bool magnitude_only = r.model == CalibrationModel::sphere || r.model == CalibrationModel::diagonal ||
                              r.model == CalibrationModel::ellipsoid;
  err << "maghead: hint: " << dip_axes_text(r.consistency->dip_spread_after_deg, s) << " to "
      << (magnitude_only ? "" : "calibrate, ") << "heading and ahrs"
      << (magnitude_only ? " (this fit holds as it is: a fit of the field's magnitude is the same in any axes, and the "
                           "calibration is in the magnetometer's own)"
                         : " (this fit used the accelerometer or the attitudes)")
      << '\n';
  return s.spec;
}

int run_calibrate(Context& ctx, const CalibrateOptions& o) {
  const Reference ref = reference_field(o);
  const bool forced = o.model_opt->count() > 0;
  CalibrationOptions opt;
  if (forced) {
    const auto model = parse_calibration_model(o.model_name);
    if (!model)
      throw InputError("--model: '" + o.model_name +
                       "' is not one of sphere, diagonal, ellipsoid, attitude-aided, horizontal");
    if (*model == CalibrationModel::attitude_aided && !ref.m_n)
      throw InputError("--model attitude-aided needs --field-ned N,E,D or --lat/--lon/--date");
    opt.model = *model;
  }
  opt.loss = parse_loss(o.loss);
  opt.field_magnitude = ref.magnitude;
  if (ref.m_n) opt.horizontal_field = std::hypot(ref.m_n->x(), ref.m_n->y());

  refuse_same_file(o.input, o.output);
  LogInput log(o.input, o.columns, kRoles);
  log.note_recognised(ctx.err);
  BadRows bad(ctx.err, log.name(), kMaxRowMessages, "row skipped");
  const Recording rec = read_recording(o, bad, log);
  bad.finish(rec.rows, "skipped");
  ctx.err << fmt::format(
      "maghead: {}: {} rows, {} bad rows skipped, {} repeated magnetometer rows removed, {} samples\n", log.name(),
      rec.rows, rec.bad_rows, rec.repeated_rows, rec.m_m_b.size());
  unit_hint(ctx.err, ref, rec.m_m_b);
  if (forced && opt.model == CalibrationModel::attitude_aided && rec.C_b_n.empty())
    throw InputError(o.input + ": --model attitude-aided needs the columns roll_deg, pitch_deg, yaw_deg");
  if (forced && opt.model == CalibrationModel::horizontal && rec.down_b.empty() && rec.C_b_n.empty())
    throw InputError(o.input + ": --model horizontal needs the columns ax, ay, az (or roll_deg, pitch_deg, yaw_deg)");
  CalibrationInput input;
  input.m_m_b = rec.m_m_b;
  input.C_b_n = rec.C_b_n;
  input.down_b = rec.down_b;
  input.m_n = ref.m_n;
  CalibrationResult r = calibrate(input, opt, !forced);
  if (forced) r.model_choice = fmt::format("--model {} given", calibration_model_name(opt.model));
  nlohmann::json j = calibration_result_json(r);
  j["repeated_rows_removed"] = rec.repeated_rows;
  if (r.consistency && r.consistency->axes_fit) j["mag_axes_fit"] = mag_axes_hint(ctx.err, o, r);
  if (r.status == CalibrationStatus::refused) {
    if (o.json) write_json(ctx.out, j);
    ctx.err << "maghead: calibration refused: " << r.message;
    if (r.suggested_model) ctx.err << "; the data support --model " << calibration_model_name(*r.suggested_model);
    ctx.err << '\n';
    return kExitUndetermined;
  }
  const bool poor = r.status == CalibrationStatus::poor;
  if (!o.output.empty() && (!poor || o.accept_poor)) {
    Output f(o.output, ctx.out);
    write_json(*f.stream(), j);
    f.finish();
  }
  if (o.json) {
    write_json(ctx.out, j);
  } else {
    print_table(ctx.out, o, r, ref, j);
  }
  if (poor) {
    ctx.err << "maghead: calibration poor: " << r.message
            << (o.accept_poor ? " (accepted: --accept-poor)\n"
                              : (o.output.empty() ? "; --accept-poor to use it anyway\n"
                                                  : "; " + o.output + " not written (--accept-poor to write it)\n"));
    if (!o.accept_poor) return kExitUndetermined;
  }
  return rec.bad_rows > 0 ? kExitBadInput : kExitOk;  // the result is written; the bad rows make it exit 2
}

}  // namespace

void register_calibrate_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* c = app.add_subcommand("calibrate", "Estimate hard iron and soft iron from a magnetometer recording");
  c->add_option("--input", o->input,
                "CSV ('-': standard input) with columns mx,my,mz (any one unit), optionally roll_deg,pitch_deg,yaw_deg "
                "and ax,ay,az")
      ->required();
  o->model_opt = c->add_option("--model", o->model_name,
                               "sphere | diagonal | ellipsoid | attitude-aided | horizontal (default: chosen from "
                               "the input, and the output says which and why)");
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
  c->add_option("--mag-axes", o->mag_axes,
                "The magnetometer's axes along the accelerometer's (and the attitude's) x,y,z, for a magnetometer on "
                "its own chip (MPU-9250: y,x,-z); the calibration stays in the magnetometer's axes");
  c->add_option("--robust", o->loss, "Robust loss of the refinement: cauchy | huber | none")->capture_default_str();
  c->add_flag("--keep-repeated", o->keep_repeated, "Keep rows that repeat the previous magnetometer value");
  c->add_flag("--json", o->json, "Print the calibration JSON instead of the table");
  c->add_flag("--accept-poor", o->accept_poor,
              "Exit 0 and write --output for a calibration whose status is poor (it is still marked poor)");
  c->add_option("--output", o->output,
                "Write the calibration JSON file (for maghead heading --calibration; '-': standard output)");
  c->callback([&ctx, o] { ctx.exit_code = run_calibrate(ctx, *o); });
}

}  // namespace maghead::cli
