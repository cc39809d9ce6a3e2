// `maghead ahrs`: a CSV log of gyro, accelerometer and (optional per row) magnetometer samples to attitude and
// heading with 1-sigma and flags, through maghead::AhrsFilter (causal, row by row) or maghead::smooth_ahrs
// (--smooth, the whole recording). Options and wiring only: the estimator is the library's (ahrs.hpp), the
// references come from maghead::ReferencePolicy (reference_policy.hpp, as in `heading`), reading is the CLI's
// LogInput and ahrs_input (the reader stage, on its own thread through run_staged), writing its CsvWriter.
//
// Causality and live input: rows are computed in input order by one filter; a live input (a pipe) is read one
// row per batch and each result row written as soon as it is computed. For a file, the rows are held back while
// the gyro-unit check (sensor_check.hpp) has no verdict, so that a gyro in the wrong unit writes nothing.
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "ahrs_input.hpp"
#include "commands.hpp"
#include "csv_writer.hpp"
#include "hints.hpp"
#include "io.hpp"
#include "log_input.hpp"
#include "maghead/ahrs.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/plausibility.hpp"
#include "maghead/reference_policy.hpp"
#include "output.hpp"
#include "reference_cli.hpp"
#include "staged_reader.hpp"

namespace maghead::cli {

namespace {

struct AhrsOptions {
  std::string input, output, calibration, columns, model{geomag::kDefaultModel}, date;
  std::string sensor_axes = "x,y,z", mag_axes = "x,y,z", gyro_unit = "rad/s";
  std::vector<std::string> params;  // --param NAME=VALUE
  double declination_deg = 0.0, lat_deg = 0.0, lon_deg = 0.0, height_km = 0.0, rate_hz = 0.0;
  double field_norm = 0.0, dip_deg = 0.0;
  bool smooth = false, json_summary = false, extrapolate = false, no_sensor_checks = false;
  int threads = 2;
  std::size_t max_messages = 20;
  CLI::Option *declination_opt = nullptr, *lat_opt = nullptr, *lon_opt = nullptr, *date_opt = nullptr,
              *model_opt = nullptr, *rate_opt = nullptr, *field_norm_opt = nullptr, *dip_opt = nullptr,
              *gyro_unit_opt = nullptr;
};

constexpr std::array<std::string_view, 15> kOutputColumns = {"roll_deg",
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

constexpr std::size_t kBatchRows = 1024;
constexpr std::size_t kBatches = 4;

// The gyro's unit: --gyro-unit when given, else the one the three gyro columns' names state alike ("Gyroscope X
// (deg/s)", "gyr_x_rad_s"), else rad/s. A --gyro-unit that contradicts the names is used, with a warning.
std::string gyro_unit(const AhrsOptions& o, const LogInput& in, const AhrsLayout& L, std::ostream& err) {
  std::optional<std::string> named = rate_unit_in_name(in.header()[L.g[0]]);
  for (int i = 1; i < 3; ++i)
    if (rate_unit_in_name(in.header()[L.g[i]]) != named) named.reset();
  if (!named) return o.gyro_unit;
  if (o.gyro_unit_opt->count()) {
    if (*named != o.gyro_unit)
      err << "maghead: warning: " << in.name() << ": --gyro-unit " << o.gyro_unit
          << ", but the gyro columns' names say " << *named << " (the option is used)\n";
    return o.gyro_unit;
  }
  if (*named != "rad/s")
    err << "maghead: note: " << in.name() << ": gyro in " << *named
        << ", as its columns' names say (--gyro-unit overrides)\n";
  return *named;
}

void check_options(const AhrsOptions& o) {
  if (o.gyro_unit != "rad/s" && o.gyro_unit != "deg/s")
    throw InputError("--gyro-unit '" + o.gyro_unit + "': use rad/s or deg/s");
  if (o.rate_opt->count() && !(o.rate_hz > 0.0 && std::isfinite(o.rate_hz)))
    throw InputError("--rate-hz: must be a positive number");
  if (o.declination_opt->count() && !std::isfinite(o.declination_deg))
    throw InputError("--declination-deg must be finite (got " + round_trip(o.declination_deg) + ")");
  if (o.field_norm_opt->count() && !(std::isfinite(o.field_norm) && o.field_norm > 0.0))
    throw InputError("--field-norm must be a finite number > 0 (got " + round_trip(o.field_norm) + ")");
  if (o.dip_opt->count() && !(std::abs(o.dip_deg) <= 90.0))
    throw InputError("--dip-deg must be in [-90, 90] (got " + round_trip(o.dip_deg) + ")");
  if (o.threads < 1 || o.threads > 2) throw InputError("--threads: use 1 or 2");
}

// The padding before rows_ (alignas(64), below) is what keeps the two threads' members on separate cache lines.
// NOLINTNEXTLINE(clang-analyzer-optin.performance.Padding)
class AhrsRun {
 public:
  AhrsRun(const AhrsOptions& o, Context& ctx)
      : o_(o),
        ctx_(ctx),
        in_(o.input, o.columns, kAhrsRoles),
        bad_(ctx.err, in_.name(), o.max_messages, "row skipped") {}
  int run();

 private:
  AhrsSettings make_settings(std::optional<double>& calibration_F, MagCalibration& calibration);
  void consume(const AhrsBatch& b);
  void new_point(const ModelPoint& p);
  void write_row(std::string_view prefix, const AhrsOutput& r);
  void add_evidence(const AhrsSample& s, const AhrsOutput& r);
  PlausibilityContext hint_context() const;
  void release_held();
  nlohmann::json summary(const AhrsOutput& last, const char* acc_unit) const;

  const AhrsOptions& o_;
  Context& ctx_;
  LogInput in_;
  BadRows bad_;
  AhrsLayout L_;
  AhrsSettings settings_;
  std::unique_ptr<ReferencePolicy> refs_;
  std::unique_ptr<AhrsFilter> filter_;
  std::unique_ptr<CsvWriter> out_;
  // From here on, members the computing thread writes for every row. The reading thread reads the ones above (in_,
  // L_) for every row: on a cache line of their own, the two threads do not invalidate each other's lines. When
  // LogInput grew by one vector, they came to share one: 1.23x the CPU time and 1.22x the wall time with two threads
  // (farm-bench, 21 pairs, 1 M rows; with --threads 1 equal).
  alignas(64) std::size_t rows_ = 0;
  std::array<std::size_t, kAhrsFlagCount> per_flag_{};
  PlausibilityEvidence evidence_;  // the plausibility hints' sums
  // Rows held back (file input) until the gyro-unit check has a verdict.
  bool holding_ = false;
  std::string held_;
  // --smooth: the good rows (sample, and the text before the results) until the end.
  std::vector<AhrsSample> samples_;
  std::vector<AhrsReferenceChange> changes_;  // the model points along a route, from which sample on
  std::string kept_text_;
  std::vector<std::size_t> kept_end_;
  std::string gyro_unit_;               // --gyro-unit, or the unit the gyro columns' names state
  std::optional<double> site_dip_rad_;  // the model's inclination at the last point (unless --dip-deg replaces it)
};

AhrsSettings AhrsRun::make_settings(std::optional<double>& calibration_F, MagCalibration& calibration) {
  AhrsSettings s;
  for (const std::string& kv : o_.params) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw InputError("--param '" + kv + "': use NAME=VALUE");
    const std::string name = kv.substr(0, eq);
    double v = 0.0;
    const NumberStatus st = parse_number(std::string_view(kv).substr(eq + 1), v);
    if (st != NumberStatus::ok) throw InputError("--param " + name + ": " + describe(st));
    try {
      set_ahrs_param(s.params, name, v);
    } catch (const InputError& e) {
      throw InputError(std::string("--param: ") + e.what());
    }
  }
  s.axes = parse_sensor_axes(o_.sensor_axes);
  s.mag_axes = parse_mag_axes(o_.mag_axes);
  if (!o_.calibration.empty()) {
    const CalibrationFile file = read_calibration_file(o_.calibration);
    if (const auto h = calibration_axes_hint(o_.calibration, file, s.mag_axes)) write_hints(ctx_.err, {*h});
    s.calibration = file.calibration;
    calibration = file.calibration;
    calibration_F = file.field_magnitude;
  }
  return s;
}

// A new model point: its declination at once; its norm and dip references (AhrsFilter::set_references: a
// learned other one first, given or over the filter's first seconds). --smooth: from this sample on.
void AhrsRun::new_point(const ModelPoint& p) {
  const PointReferences r = refs_->resolve(p);
  if (!o_.dip_opt->count()) site_dip_rad_ = r.dip_rad;
  if (o_.smooth) {
    changes_.push_back({samples_.size(), r.declination_rad, r.field_norm, r.dip_rad});
    return;
  }
  filter_->set_declination_rad(r.declination_rad);
  filter_->set_references(r.field_norm, r.dip_rad);
}

void AhrsRun::write_row(std::string_view prefix, const AhrsOutput& r) {
  for (int b = 0; b < kAhrsFlagCount; ++b) per_flag_[b] += (r.flags >> b) & 1u;
  if (!out_->enabled()) return;
  std::string& buf = holding_ ? held_ : out_->text();
  buf.append(prefix);                                    // t_s and the passed-through fields, escaped
  char line[std::size_t{14} * 420 + kMaxAhrsFlagsText];  // 14 numbers of up to 420 chars (put_fixed), the flags
  char* q = line;
  const auto put = [&](double x, int decimals) {
    q = put_fixed(q, x, decimals);
    *q++ = ',';
  };
  for (double x : {r.roll_rad, r.pitch_rad, r.magnetic_heading_rad, r.true_heading_rad, r.declination_rad,
                   r.heading_sigma_rad, r.inclination_sigma_rad})
    put(rad_to_deg(x), 6);
  for (double x :
       {r.q_n_b.w(), r.q_n_b.x(), r.q_n_b.y(), r.q_n_b.z(), r.gyro_bias_b.x(), r.gyro_bias_b.y(), r.gyro_bias_b.z()})
    put(x, 9);
  q += format_ahrs_flags(r.flags, q);
  buf.append(line, q);
  if (holding_)
    held_ += '\n';
  else
    out_->end_row();
}

// The computing stage: the filter over the batch's good rows, in order.
void AhrsRun::consume(const AhrsBatch& b) {
  for (const AhrsRow& row : b.rows) {
    ++rows_;
    if (!row.good) {
      bad_.add(row.line, b.reasons[row.reason]);
      continue;
    }
    const std::string_view prefix(b.text.data() + row.text_begin, row.text_end - row.text_begin);
    if (row.new_point) new_point(row.point);
    if (o_.smooth) {
      samples_.push_back(row.sample);
      kept_text_.append(prefix);
      kept_end_.push_back(kept_text_.size());
      continue;
    }
    const AhrsOutput r = filter_->update(row.sample);
    add_evidence(row.sample, r);
    write_row(prefix, r);
  }
  if (holding_ && !b.unit_pending) release_held();  // the verdict came (consistent or undecided)
}

// The plausibility hints' evidence (maghead/plausibility.hpp): the estimated roll, the calibrated field.
void AhrsRun::add_evidence(const AhrsSample& s, const AhrsOutput& r) {
  evidence_.add_estimate(r.roll_rad, r.q_n_b, s.has_mag, [&] { return filter_->magnetometer_body(s.mag_s); });
}

// What the hints compare the samples with: a --field-norm (a calibration's field_magnitude that far off the data is
// refused at its first row), the model's inclination (unless --dip-deg replaced it).
PlausibilityContext AhrsRun::hint_context() const {
  PlausibilityContext c;
  if (o_.field_norm_opt->count()) {
    c.reference_norm = o_.field_norm;
    c.reference_norm_source = "--field-norm";
  }
  c.ahrs = true;
  c.site_dip_rad = site_dip_rad_;
  c.sensor_axes = settings_.axes.spec;
  return c;
}

void AhrsRun::release_held() {
  holding_ = false;
  if (held_.empty()) return;
  held_.pop_back();  // end_row() ends the last row
  out_->text() += held_;
  out_->end_row();
  held_.clear();
  held_.shrink_to_fit();
}

nlohmann::json AhrsRun::summary(const AhrsOutput& last, const char* acc_unit) const {
  nlohmann::json flags = nlohmann::json::object();
  for (int b = 0; b < kAhrsFlagCount; ++b) flags[ahrs_flag_name(b)] = per_flag_[b];
  ReferencePolicy::Names names;  // the options that give each reference
  names.declination = "--declination-deg";
  names.field_norm = "--field-norm";
  names.dip = "--dip-deg";
  names.point = "--lat/--lon/--date";
  const ReferencePolicy::Description d = refs_->describe(names);
  const AhrsState& st = filter_->get_state();
  nlohmann::json settings = {
      {"input", o_.input},
      {"sensor_axes", settings_.axes.spec},
      {"mag_axes", settings_.mag_axes.spec},
      {"gyro_unit", gyro_unit_},
      {"accelerometer_unit", acc_unit},
      {"calibration", o_.calibration.empty() ? nlohmann::json(nullptr) : nlohmann::json(o_.calibration)},
      {"declination_source", d.declination},
      {"references",
       {{"field_norm", st.field_ref},
        {"dip_deg", rad_to_deg(st.dip_ref)},
        {"field_norm_source", d.field_norm},
        {"dip_source", d.dip}}}};
  // The filter parameters that differ from their defaults (--param), so that a summary says how it was run.
  nlohmann::json params = nlohmann::json::object();
  const AhrsParams defaults;
  for (const AhrsParamField& f : ahrs_param_fields())
    if (settings_.params.*(f.member) != defaults.*(f.member)) params[f.name] = settings_.params.*(f.member);
  if (settings_.params.acc_lowpass_order != defaults.acc_lowpass_order)
    params["acc_lowpass_order"] = settings_.params.acc_lowpass_order;
  settings["params"] = params;
  if (refs_->uses_model()) {
    settings["model"] = refs_->model_name();
    settings["model_evaluations"] = refs_->model_evaluations();
  }
  return {
      {"rows", rows_},
      {"bad_rows", bad_.count()},
      {"flags", flags},
      {"mode", o_.smooth ? "smoothed" : "real-time"},
      {"final",
       {{"true_heading_deg", rad_to_deg(last.true_heading_rad)},
        {"heading_sigma_deg", rad_to_deg(last.heading_sigma_rad)},
        {"gyro_bias_rad_s", {last.gyro_bias_b.x(), last.gyro_bias_b.y(), last.gyro_bias_b.z()}},
        {"hard_iron_change", {st.iron_b.x(), st.iron_b.y(), st.iron_b.z()}},
        {"gyro_noise_at_rest_rad_s_sqrt_hz",
         filter_->gyro_noise_at_rest() ? nlohmann::json(*filter_->gyro_noise_at_rest()) : nlohmann::json(nullptr)}}},
      {"settings", settings}};
}

int AhrsRun::run() {
  // Everything that can fail for the whole file is checked before the first output byte.
  check_options(o_);
  refuse_same_file(o_.input, o_.output);
  std::optional<double> calibration_F;
  MagCalibration calibration;
  settings_ = make_settings(calibration_F, calibration);
  L_ = find_ahrs_layout(in_, kOutputColumns);
  in_.note_recognised(ctx_.err);
  gyro_unit_ = gyro_unit(o_, in_, L_, ctx_.err);
  if (!L_.t && !o_.rate_opt->count())
    throw InputError(in_.name() + ": no t_s column: give the sample rate with --rate-hz");
  refs_ = make_reference_policy(o_, calibration_F, in_.name(), L_.lat.has_value());
  refs_->configure(settings_);
  if (const auto& p = refs_->fixed_point()) {
    const PointReferences r = refs_->resolve(*p);
    settings_.declination_rad = r.declination_rad;
    if (r.dip_rad) settings_.reference.dip_rad = r.dip_rad;
    if (r.field_norm) settings_.reference.field_norm = r.field_norm;
    if (!o_.dip_opt->count()) site_dip_rad_ = r.dip_rad;
  }
  if (!refs_->uses_model() && !o_.declination_opt->count())
    ctx_.err << "maghead: note: no declination given (--declination-deg or --lat/--lon/--date): "
                "true_heading_deg equals magnetic_heading_deg\n";
  if (!L_.m) ctx_.err << "maghead: note: " << in_.name() << ": no mx,my,mz columns: the heading is not referenced\n";
  filter_ = std::make_unique<AhrsFilter>(settings_);  // validates the settings before any output

  Output output(o_.output, ctx_.out, !o_.json_summary);
  out_ = std::make_unique<CsvWriter>(output.stream(), output.name(), in_.live());
  {
    std::vector<std::string> names;
    if (L_.t) names.push_back(in_.header()[*L_.t]);
    names.insert(names.end(), L_.pass.names.begin(), L_.pass.names.end());
    names.insert(names.end(), kOutputColumns.begin(), kOutputColumns.end());
    out_->header(names);
  }
  AhrsReader::Config rc;
  rc.gyro_deg_s = gyro_unit_ == "deg/s";
  if (o_.rate_opt->count()) rc.rate_hz = o_.rate_hz;
  rc.height_km = o_.height_km;
  rc.calibration_F = calibration_F;
  rc.calibration = calibration;
  rc.C_s_m = settings_.mag_axes.C_s_m;
  rc.unit_check = !o_.no_sensor_checks;
  rc.text = out_->enabled();
  rc.batch_rows = in_.live() ? 1 : kBatchRows;  // a live input: each row on its way as it arrives
  AhrsReader reader(in_, L_, rc, *refs_);
  holding_ = !in_.live() && !o_.smooth && out_->enabled();
  try {
    run_staged<AhrsBatch>(
        o_.threads, kBatches, [&reader](AhrsBatch& b) { return reader.fill(b); },
        [this](const AhrsBatch& b) { consume(b); });
  } catch (const WriteError&) {
    throw;
  } catch (const InputError& e) {
    if (holding_) throw;                // nothing written: the message is the whole answer
    if (!out_->enabled() || o_.smooth)  // a summary or a smoothed recording comes only at the end
      throw InputError(std::string(e.what()) + " (after " + std::to_string(rows_) + " rows; nothing written)");
    out_->flush();
    output.finish();
    throw InputError(std::string(e.what()) + " (after " + std::to_string(rows_) + " rows, whose results were written)");
  }
  if (holding_) release_held();  // the input ended before a verdict: undecided
  AhrsOutput last = filter_->output();
  if (o_.smooth && !samples_.empty()) {
    std::vector<AhrsOutput> res(samples_.size());
    smooth_ahrs(settings_, samples_, res, changes_);
    std::size_t begin = 0;
    for (std::size_t i = 0; i < res.size(); ++i) {
      add_evidence(samples_[i], res[i]);
      write_row(std::string_view(kept_text_).substr(begin, kept_end_[i] - begin), res[i]);
      begin = kept_end_[i];
    }
    last = res.back();
  }
  out_->flush();
  output.finish();
  bad_.finish(rows_, "skipped");
  write_hints(ctx_.err, evidence_.hints(hint_context()));
  if (o_.json_summary) write_json(ctx_.out, summary(last, reader.acc_unit()));
  return bad_.count() > 0 ? kExitBadInput : kExitOk;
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
  add_site_options(c, *o, "Latitude, deg (geomagnetic model)",
                   "Height above WGS84, km (also for rows without a height_km column)");
  o->field_norm_opt = c->add_option("--field-norm", o->field_norm, "Reference field norm, data unit (else learned)");
  o->dip_opt = c->add_option("--dip-deg", o->dip_deg, "Reference dip, deg (else the model's, or learned)");
  c->add_option("--sensor-axes", o->sensor_axes, "Sensor axes along body forward,right,down (e.g. x,-y,-z)");
  c->add_option("--mag-axes", o->mag_axes,
                "The magnetometer's axes along the sensor's x,y,z, for a magnetometer on its own chip (MPU-9250: "
                "y,x,-z; ICM-20948: x,-y,-z; default x,y,z)");
  c->add_option("--columns", o->columns,
                "Column names: gx=..,gy=..,gz=..,ax=..,ay=..,az=..,mx=..,my=..,mz=..,t_s=..,lat_deg=..,lon_deg=..,"
                "height_km=..,date=..");
  o->gyro_unit_opt =
      c->add_option("--gyro-unit", o->gyro_unit, "rad/s (default, unless the gyro columns' names say deg/s) or deg/s");
  o->rate_opt = c->add_option("--rate-hz", o->rate_hz, "Sample rate when there is no t_s column, Hz");
  c->add_flag("--no-sensor-checks", o->no_sensor_checks,
              "Skip the gyro-unit and magnetometer-axes checks (the units and axes as given are used as they are)");
  c->add_flag("--smooth", o->smooth, "Offline: forward filter and backward pass over the whole recording");
  c->add_flag("--json-summary", o->json_summary, "Print a JSON summary instead of the rows (unless --output)");
  c->add_option("--param", o->params,
                "NAME=VALUE, repeatable: an AHRS parameter by its name in docs/ahrs.md (e.g. gyro_delay_s=0.0023)");
  c->add_option("--max-messages", o->max_messages, "Bad rows reported individually (default 20)");
  c->add_option("--threads", o->threads, "1: read and compute in turn; 2 (default): reading on its own thread");
  c->callback([o, &ctx] { ctx.exit_code = AhrsRun(*o, ctx).run(); });
}

}  // namespace maghead::cli
