// `maghead heading`: a CSV recording (magnetometer + accelerometer or roll/pitch) to true heading with flags,
// streaming in constant memory. The per-sample computation is maghead::HeadingPipeline (pipeline.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <deque>
#include <exception>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include "../pipeline/fast_trig.hpp"
#include "columns.hpp"
#include "commands.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/pipeline.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

struct HeadingOptions {
  std::string input, output, calibration, columns, model{geomag::kDefaultModel}, date;
  std::string sensor_axes = "x,y,z", attitude = "auto";
  double declination_deg = 0.0, lat_deg = 0.0, lon_deg = 0.0, height_km = 0.0;
  bool json_summary = false, extrapolate = false;
  FlagThresholds thresholds;
  double dip_tol_deg = rad_to_deg(FlagThresholds{}.dip_rad);
  double field_norm = 0.0, dip_deg = 0.0, gravity = 0.0;
  int decimals = 6;
  int threads = 2;
  std::size_t max_messages = 20;
  CLI::Option *declination_opt = nullptr, *lat_opt = nullptr, *lon_opt = nullptr, *date_opt = nullptr,
              *model_opt = nullptr, *height_opt = nullptr, *field_norm_opt = nullptr, *dip_opt = nullptr,
              *gravity_opt = nullptr;
};

constexpr std::array<const char*, 9> kOutputColumns = {"roll_deg",         "pitch_deg",       "magnetic_heading_deg",
                                                       "true_heading_deg", "declination_deg", "horizontal_field",
                                                       "field_norm",       "dip_deg",         "flags"};

// ---- output formatting (fast: the CLI writes millions of rows) ----

// Appends a CSV field, quoted when it holds a comma or a quote.
void append_field(std::string& out, std::string_view s) {
  if (s.find_first_of(",\"") == std::string_view::npos) {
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

// ---- the columns of the input ----

struct InputLayout {
  std::optional<std::size_t> t;
  std::array<std::size_t, 3> m{};
  bool accelerometer = true;
  std::array<std::size_t, 3> a{};                     // ax, ay, az when accelerometer
  std::array<std::size_t, 2> rp{};                    // roll_deg, pitch_deg otherwise
  std::optional<std::size_t> lat, lon, height, date;  // per-row position and date (all of lat, lon, date)
  std::vector<std::size_t> passthrough;
  std::vector<std::string> passthrough_names;
};

InputLayout find_layout(const CsvReader& csv, const ColumnMap& map, const std::string& attitude) {
  InputLayout L;
  L.t = find_column(csv, map, "t_s");
  for (int i = 0; i < 3; ++i) L.m[i] = require_column(csv, map, std::array{"mx", "my", "mz"}[i]);
  const bool has_acc = find_column(csv, map, "ax") || find_column(csv, map, "ay") || find_column(csv, map, "az");
  const bool has_rp = find_column(csv, map, "roll_deg") || find_column(csv, map, "pitch_deg");
  if (attitude == "accel" || (attitude == "auto" && (has_acc || !has_rp))) {
    if (attitude == "auto" && !has_acc && !has_rp)
      throw InputError(csv.source() +
                       ": missing required columns: either ax,ay,az (accelerometer) or roll_deg,pitch_deg");
    for (int i = 0; i < 3; ++i) L.a[i] = require_column(csv, map, std::array{"ax", "ay", "az"}[i]);
  } else {
    L.accelerometer = false;
    L.rp[0] = require_column(csv, map, "roll_deg");
    L.rp[1] = require_column(csv, map, "pitch_deg");
  }
  L.lat = find_column(csv, map, "lat_deg");
  L.lon = find_column(csv, map, "lon_deg");
  L.date = find_column(csv, map, "date");
  L.height = find_column(csv, map, "height_km");
  if (L.lat || L.lon || L.date) {  // per-row positions need all three
    require_column(csv, map, "lat_deg");
    require_column(csv, map, "lon_deg");
    require_column(csv, map, "date");
  }
  std::vector<bool> used(csv.header().size(), false);
  for (const auto& i : {L.t, L.lat, L.lon, L.date, L.height})
    if (i) used[*i] = true;
  for (auto i : L.m) used[i] = true;
  if (L.accelerometer)
    for (auto i : L.a) used[i] = true;
  else
    for (auto i : L.rp) used[i] = true;
  for (std::size_t i = 0; i < used.size(); ++i) {
    if (used[i]) continue;
    std::string name = csv.header()[i];
    for (const char* out : kOutputColumns)
      if (name == out || name == "t_s") name.insert(0, "input_");  // keep the output header unique
    L.passthrough.push_back(i);
    L.passthrough_names.push_back(std::move(name));
  }
  return L;
}

// ---- geomagnetic model, evaluated only when the position or date changes ----

class ModelField {
 public:
  ModelField(const std::string& model, bool extrapolate)
      : model_(geomag::resolve_model(model)), extrapolate_(extrapolate) {}

  /// Declination and inclination (degrees) at a point; throws InputError prefixed with `where`.
  const geomag::FieldPoint& at(double lat_deg, double lon_deg, double height_km, std::string_view date,
                               const std::string& where) {
    if (cached_ && lat_deg == lat_ && lon_deg == lon_ && height_km == height_ && date == date_) return point_;
    cached_ = false;
    const double year = geomag::parse_date(date, where);
    geomag::check_query(*model_, lat_deg, lon_deg, height_km, year, extrapolate_, where);
    point_ = geomag::evaluate(*model_, lat_deg, lon_deg, height_km, year);
    lat_ = lat_deg;
    lon_ = lon_deg;
    height_ = height_km;
    date_.assign(date);
    cached_ = true;
    ++evaluations_;
    return point_;
  }
  std::string name() const { return geomag::model_name(*model_); }
  std::size_t evaluations() const { return evaluations_; }

 private:
  std::shared_ptr<const geomag::Model> model_;
  bool extrapolate_;
  bool cached_ = false;
  double lat_ = 0, lon_ = 0, height_ = 0;
  std::string date_;
  geomag::FieldPoint point_;
  std::size_t evaluations_ = 0;
};

// ---- statistics for --json-summary ----

struct Summary {
  std::size_t rows = 0, bad_rows = 0, flagged = 0;
  std::array<std::size_t, kFlagCount> per_flag{};
  double sum_sin = 0, sum_cos = 0, sum_norm = 0, sum_dip_rad = 0;
  double min_norm = 0, max_norm = 0;
  std::size_t computed = 0, headed = 0, dipped = 0;

  void add(const SampleResult& r) {
    if (computed == 0) min_norm = max_norm = r.field_norm;
    ++computed;
    double sin_h = 0, cos_h = 0;
    if (!std::isnan(r.true_heading_rad)) {  // a zero horizontal field has no heading
      detail::fast_sincos(r.true_heading_rad, sin_h, cos_h);
      ++headed;
    }
    sum_sin += sin_h;
    sum_cos += cos_h;
    sum_norm += r.field_norm;
    if (!std::isnan(r.dip_rad)) {
      sum_dip_rad += r.dip_rad;
      ++dipped;
    }
    min_norm = std::min(min_norm, r.field_norm);
    max_norm = std::max(max_norm, r.field_norm);
  }
  void count_flags(std::uint32_t flags) {
    if (flags) ++flagged;
    for (int i = 0; i < kFlagCount; ++i)
      if (flags & (1u << i)) ++per_flag[i];
  }
};

nlohmann::json summary_json(const Summary& s, const HeadingOptions& o, const HeadingPipeline& p,
                            const std::string& declination_source, const std::string& field_norm_source,
                            const ModelField* model) {
  nlohmann::json flags = nlohmann::json::object();
  for (int i = 0; i < kFlagCount; ++i) flags[flag_name(i)] = s.per_flag[i];
  nlohmann::json heading = nlohmann::json::object();
  if (s.computed > 0) {
    const double n = static_cast<double>(s.computed), n_headed = static_cast<double>(s.headed);
    if (s.headed > 0) {
      const double R = std::min(1.0, std::hypot(s.sum_sin, s.sum_cos) / n_headed);
      heading["circular_mean_true_heading_deg"] = wrap_heading_deg(rad_to_deg(std::atan2(s.sum_sin, s.sum_cos)));
      heading["circular_std_deg"] = R > 0 ? rad_to_deg(std::sqrt(-2.0 * std::log(R))) : 180.0;
    }
    heading["mean_field_norm"] = s.sum_norm / n;
    heading["min_field_norm"] = s.min_norm;
    heading["max_field_norm"] = s.max_norm;
    if (s.dipped > 0) heading["mean_dip_deg"] = rad_to_deg(s.sum_dip_rad / static_cast<double>(s.dipped));
  }
  const auto& th = p.settings().thresholds;
  nlohmann::json settings = {
      {"input", o.input},
      {"sensor_axes", p.settings().axes.spec},
      {"attitude_source", o.attitude},
      {"calibration", o.calibration.empty() ? nlohmann::json(nullptr) : nlohmann::json(o.calibration)},
      {"declination_source", declination_source},
      {"thresholds",
       {{"norm_tol", th.norm_rel},
        {"dip_tol_deg", rad_to_deg(th.dip_rad)},
        {"tilt_tol", th.tilt_rel},
        {"weak_h", th.weak_h_rel}}},
      {"references",
       {{"field_norm", p.reference_field_norm()},
        {"dip_deg", rad_to_deg(p.reference_dip_rad())},
        {"gravity", p.reference_gravity()},
        {"field_norm_source", field_norm_source},
        {"dip_source", o.dip_opt->count() ? "given" : (model ? "model" : "running estimate")}}}};
  if (model) {
    settings["model"] = model->name();
    settings["model_evaluations"] = model->evaluations();
  }
  return {{"rows", s.rows}, {"bad_rows", s.bad_rows}, {"flagged_rows", s.flagged},
          {"flags", flags}, {"heading", heading},     {"settings", settings}};
}

// ---- the run ----
//
// Two stages joined by a bounded queue of row batches, so that reading (split, parse, model positions) and
// computing (pipeline, formatting, writing) run on two cores: the reader fills RowBatch objects from a pool of
// kBatches, the writer empties them in order. Memory is constant (the pool). With --threads 1 both stages run
// in turn on one thread; the output is the same byte for byte.
//
// The writer computes good rows in blocks through the pipeline's span overloads (its vectorised path) and
// computes the block early where the pipeline's state changes between two rows (a bad row forgets the previous
// sample; a new per-row position changes the declination and references), so results do not depend on the
// block or batch size.

constexpr std::size_t kRowBlock = 256;  // rows per pipeline span call
constexpr std::size_t kBatchRows = 1024;
constexpr std::size_t kBatches = 4;

// One row as read: values, or why it is bad; its text around the results ([begin, mid) before them: t_s;
// [mid, end) after them: the passed-through columns) in RowBatch::text.
struct ReadRow {
  bool good = false;
  bool new_point = false;  // a new model position starts at this row (point below)
  Vec3 m = Vec3::Zero(), f = Vec3::Zero();
  double roll_rad = 0, pitch_rad = 0;
  double D_deg = 0, I_deg = 0, F_nT = 0;
  std::size_t line = 0, reason = 0;  // reason: index into RowBatch::reasons (bad rows)
  std::size_t text_begin = 0, text_mid = 0, text_end = 0;
};

struct RowBatch {
  std::vector<ReadRow> rows;
  std::string text;
  std::vector<std::string> reasons;
  void clear() {
    rows.clear();
    text.clear();
    reasons.clear();
  }
};

// A blocking queue of batches; close() wakes every waiter and makes pop() return null once empty.
class BatchQueue {
 public:
  void push(std::unique_ptr<RowBatch> b) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      items_.push_back(std::move(b));
    }
    ready_.notify_one();
  }
  std::unique_ptr<RowBatch> pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [this] { return !items_.empty() || closed_; });
    if (items_.empty()) return nullptr;
    auto b = std::move(items_.front());
    items_.pop_front();
    return b;
  }
  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::unique_ptr<RowBatch>> items_;
  bool closed_ = false;
};

class HeadingRun {
 public:
  HeadingRun(const HeadingOptions& o, Context& ctx) : o_(o), ctx_(ctx) {}
  int run();

 private:
  PipelineSettings make_settings();
  void use_model_point(double D_deg, double I_deg, double F_nT, HeadingPipeline& p);
  void write_header();
  void flush(bool force);
  // Reader stage.
  bool read_batch(CsvReader& csv, RowBatch& b);  // false at the end of the input (b empty)
  bool read_value(const CsvReader& csv, std::size_t col, const char* name, double& v);
  bool read_row(const CsvReader& csv, ReadRow& r);
  void row_text(const CsvReader& csv, bool complete, RowBatch& b, ReadRow& r);
  // Writer stage.
  void write_batch(const RowBatch& b, HeadingPipeline& p);
  void bad_row(const RowBatch& b, const ReadRow& row, std::string_view reason);
  void compute_block(const RowBatch& b, HeadingPipeline& p);

  const HeadingOptions& o_;
  Context& ctx_;
  InputLayout L_;
  std::unique_ptr<ModelField> model_;  // per-row positions: used by the reader stage only
  std::string reason_;                 // reader stage
  std::ostream* out_ = nullptr;
  std::string buf_;
  Summary summary_;
  // The good rows of the current batch not yet computed (writer stage).
  std::vector<Vec3> m_, f_;
  std::vector<double> roll_, pitch_;
  std::vector<const ReadRow*> block_rows_;
  std::vector<SampleResult> results_;
  // The norm check's reference: --field-norm, else the calibration's field_magnitude (scaled by the model's F
  // relative to the first point when positions change per row), else the pipeline's running estimate.
  std::optional<double> calibration_F_;
  double first_model_F_nT_ = 0.0;
  std::string field_norm_source_ = "running estimate";
};

PipelineSettings HeadingRun::make_settings() {
  PipelineSettings s;
  if (!o_.calibration.empty()) {
    const CalibrationFile file = read_calibration_file(o_.calibration);
    s.calibration = file.calibration;
    if (!o_.field_norm_opt->count() && file.field_magnitude) {
      calibration_F_ = file.field_magnitude;
      s.reference.field_norm = *file.field_magnitude;
      field_norm_source_ = "calibration field_magnitude";
    }
  }
  if (o_.field_norm_opt->count()) field_norm_source_ = "--field-norm";
  s.axes = parse_sensor_axes(o_.sensor_axes);
  s.thresholds = o_.thresholds;
  s.thresholds.dip_rad = deg_to_rad(o_.dip_tol_deg);
  if (o_.declination_opt->count()) s.declination_rad = deg_to_rad(o_.declination_deg);
  if (o_.field_norm_opt->count()) s.reference.field_norm = o_.field_norm;
  if (o_.dip_opt->count()) s.reference.dip_rad = deg_to_rad(o_.dip_deg);
  if (o_.gravity_opt->count()) s.reference.gravity = o_.gravity;
  return s;
}

void HeadingRun::flush(bool force) {
  if (!out_ || (!force && buf_.size() < (1u << 16))) return;
  out_->write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
  buf_.clear();
}

void HeadingRun::write_header() {
  if (!out_) return;
  if (L_.t) buf_ += "t_s,";
  for (std::size_t i = 0; i < kOutputColumns.size(); ++i) buf_ += std::string(i ? "," : "") + kOutputColumns[i];
  for (const auto& n : L_.passthrough_names) {
    buf_ += ',';
    append_field(buf_, n);
  }
  buf_ += '\n';
}

// A new model point: declination, the model's dip as the dip reference, and the calibration's F scaled by the
// model's F relative to the first point (the calibration holds F in the data's unit at the first point).
void HeadingRun::use_model_point(double D_deg, double I_deg, double F_nT, HeadingPipeline& p) {
  p.set_declination_rad(deg_to_rad(D_deg));
  if (!o_.dip_opt->count()) p.set_reference_dip_rad(deg_to_rad(I_deg));
  if (calibration_F_) {
    if (first_model_F_nT_ == 0.0) first_model_F_nT_ = F_nT;
    p.set_reference_field_norm(*calibration_F_ * F_nT / first_model_F_nT_);
  }
}

// ---- reader stage ----

bool HeadingRun::read_value(const CsvReader& csv, std::size_t col, const char* name, double& v) {
  const NumberStatus st = parse_number(csv.field(col), v);
  if (st == NumberStatus::ok) return true;
  reason_ = fmt::format("column '{}': {} ('{}')", name, describe(st), excerpt(csv.field(col)));
  return false;
}

// Largest magnitude accepted for a sensor value: its square, summed over three axes and scaled by W^-1, must stay
// finite (1.8e308). Beyond, the row is bad ("values too large"), before it reaches the pipeline.
constexpr double kMaxSensorValue = 1e150;

// The values of one row; false (and reason_) when the row is bad.
bool HeadingRun::read_row(const CsvReader& csv, ReadRow& r) {
  if (!csv.row_error().empty()) {
    reason_ = csv.row_error();
    return false;
  }
  if (csv.size() != csv.header().size()) {
    reason_ = fmt::format("expected {} fields, got {}", csv.header().size(), csv.size());
    return false;
  }
  static constexpr const char* kM[] = {"mx", "my", "mz"};
  for (int i = 0; i < 3; ++i)
    if (!read_value(csv, L_.m[i], kM[i], r.m[i])) return false;
  if (L_.accelerometer) {
    static constexpr const char* kA[] = {"ax", "ay", "az"};
    for (int i = 0; i < 3; ++i)
      if (!read_value(csv, L_.a[i], kA[i], r.f[i])) return false;
  } else {
    double roll = 0, pitch = 0;
    if (!read_value(csv, L_.rp[0], "roll_deg", roll) || !read_value(csv, L_.rp[1], "pitch_deg", pitch)) return false;
    r.roll_rad = deg_to_rad(roll);
    r.pitch_rad = deg_to_rad(pitch);
  }
  if (!(r.m.cwiseAbs().maxCoeff() <= kMaxSensorValue && r.f.cwiseAbs().maxCoeff() <= kMaxSensorValue)) {
    reason_ = "values too large (beyond 1e150, the field norm would overflow)";
    return false;
  }
  if (model_ && L_.lat) {
    double lat = 0, lon = 0, h = o_.height_km;
    if (!read_value(csv, *L_.lat, "lat_deg", lat) || !read_value(csv, *L_.lon, "lon_deg", lon) ||
        (L_.height && !read_value(csv, *L_.height, "height_km", h)))
      return false;
    try {
      const std::size_t before = model_->evaluations();
      const geomag::FieldPoint& fp = model_->at(lat, lon, h, csv.field(*L_.date), "lat_deg/lon_deg/height_km/date");
      if (model_->evaluations() != before) {
        r.new_point = true;
        r.D_deg = fp.D_deg;
        r.I_deg = fp.I_deg;
        r.F_nT = fp.F_nT;
      }
    } catch (const InputError& e) {
      reason_ = e.what();
      return false;
    }
  }
  return true;
}

// The row's text around the results: t_s (as read) before, the passed-through columns after; empty fields for a
// bad row that does not have all its fields.
void HeadingRun::row_text(const CsvReader& csv, bool complete, RowBatch& b, ReadRow& r) {
  if (!out_) return;
  r.text_begin = b.text.size();
  if (L_.t) {
    if (complete) append_field(b.text, csv.field(*L_.t));
    b.text += ',';
  }
  r.text_mid = b.text.size();
  for (auto i : L_.passthrough) {
    b.text += ',';
    if (complete) append_field(b.text, csv.field(i));
  }
  r.text_end = b.text.size();
}

bool HeadingRun::read_batch(CsvReader& csv, RowBatch& b) {
  b.clear();
  while (b.rows.size() < kBatchRows && csv.next()) {
    ReadRow& r = b.rows.emplace_back();
    r.line = csv.line_number();
    r.good = read_row(csv, r);
    if (!r.good) {
      r.reason = b.reasons.size();
      b.reasons.push_back(reason_);
    }
    row_text(csv, r.good || (csv.row_error().empty() && csv.size() == csv.header().size()), b, r);
  }
  return !b.rows.empty();
}

// ---- writer stage ----

void HeadingRun::compute_block(const RowBatch& b, HeadingPipeline& p) {
  const std::size_t n = block_rows_.size();
  if (n == 0) return;
  results_.resize(n);
  if (L_.accelerometer)
    p.process(m_, f_, results_);
  else
    p.process_with_attitude(m_, roll_, pitch_, results_);
  for (std::size_t k = 0; k < n; ++k) {
    const SampleResult& r = results_[k];
    const ReadRow& row = *block_rows_[k];
    // A calibration that amplifies (W^-1 beyond ~1e4) could still overflow the norm: never print inf.
    const bool finite = std::isfinite(r.field_norm) && std::isfinite(r.horizontal_field);
    if (!finite) {
      bad_row(b, row, "values too large (the calibrated field norm overflows)");
      continue;
    }
    summary_.add(r);
    summary_.count_flags(r.flags);
    if (!out_) continue;
    buf_.append(b.text, row.text_begin, row.text_mid - row.text_begin);
    char line[std::size_t{8} * 420 + kMaxFlagsText];  // 8 numbers of up to 420 chars (put_fixed), the flags
    char* q = line;
    for (double x : {rad_to_deg(r.roll_rad), rad_to_deg(r.pitch_rad), rad_to_deg(r.magnetic_heading_rad),
                     rad_to_deg(r.true_heading_rad), rad_to_deg(r.declination_rad), r.horizontal_field, r.field_norm,
                     rad_to_deg(r.dip_rad)}) {
      if (!std::isnan(x)) q = put_fixed(q, x, o_.decimals);  // undefined (no heading of a zero field): empty, flagged
      *q++ = ',';
    }
    q += format_flags(r.flags, q);
    buf_.append(line, q);
    buf_.append(b.text, row.text_mid, row.text_end - row.text_mid);
    buf_ += '\n';
    flush(false);
  }
  m_.clear();
  f_.clear();
  roll_.clear();
  pitch_.clear();
  block_rows_.clear();
}

// A row without results: counted, reported on stderr (the first max_messages), written with empty values and
// the flag bad_row between its t_s and passed-through fields.
void HeadingRun::bad_row(const RowBatch& b, const ReadRow& row, std::string_view reason) {
  ++summary_.bad_rows;
  summary_.count_flags(kFlagBadRow);
  if (summary_.bad_rows <= o_.max_messages)
    ctx_.err << "maghead: warning: " << o_.input << ":" << row.line << ": " << reason << " (row flagged bad_row)\n";
  if (!out_) return;
  buf_.append(b.text, row.text_begin, row.text_mid - row.text_begin);
  buf_.append(kOutputColumns.size() - 1, ',');
  char flags[kMaxFlagsText];
  buf_.append(flags, format_flags(kFlagBadRow, flags));
  buf_.append(b.text, row.text_mid, row.text_end - row.text_mid);
  buf_ += '\n';
  flush(false);
}

void HeadingRun::write_batch(const RowBatch& b, HeadingPipeline& p) {
  for (const ReadRow& row : b.rows) {
    ++summary_.rows;
    if (!row.good) {
      compute_block(b, p);  // the rows before, in order, with the state before this one
      bad_row(b, row, b.reasons[row.reason]);
      p.forget_previous();
      continue;
    }
    if (row.new_point) {  // the rows before it keep the old references
      compute_block(b, p);
      use_model_point(row.D_deg, row.I_deg, row.F_nT, p);
    }
    m_.push_back(row.m);
    if (L_.accelerometer) {
      f_.push_back(row.f);
    } else {
      roll_.push_back(row.roll_rad);
      pitch_.push_back(row.pitch_rad);
    }
    block_rows_.push_back(&row);
    if (block_rows_.size() == kRowBlock) compute_block(b, p);
  }
  compute_block(b, p);  // the batch's text is released after this
}

int HeadingRun::run() {
  // Everything that can fail for the whole file is checked before the first output byte.
  const PipelineSettings settings = make_settings();
  std::vector<char> in_buffer(1u << 20);  // larger reads than the default: the input may be gigabytes
  std::ifstream in;
  in.rdbuf()->pubsetbuf(in_buffer.data(), static_cast<std::streamsize>(in_buffer.size()));
  in.open(o_.input, std::ios::binary);
  if (!in) throw InputError(o_.input + ": cannot open");
  CsvReader csv(in, o_.input);
  const ColumnMap map = parse_column_map(o_.columns);
  L_ = find_layout(csv, map, o_.attitude);
  HeadingPipeline pipeline(settings);

  std::string declination_source = "none (declination 0: true heading = magnetic heading)";
  const bool fixed_point = o_.lat_opt->count() || o_.lon_opt->count() || o_.date_opt->count();
  if (o_.declination_opt->count()) {
    if (fixed_point) throw InputError("--declination-deg cannot be combined with --lat/--lon/--date");
    declination_source = "--declination-deg";
  } else if (fixed_point) {
    if (!o_.lat_opt->count() || !o_.lon_opt->count() || !o_.date_opt->count())
      throw InputError("the geomagnetic model needs all of --lat, --lon and --date");
    if (L_.lat) throw InputError(o_.input + ": has lat_deg/lon_deg/date columns: drop --lat/--lon/--date to use them");
    model_ = std::make_unique<ModelField>(o_.model, o_.extrapolate);
    const geomag::FieldPoint& fp =
        model_->at(o_.lat_deg, o_.lon_deg, o_.height_km, o_.date, "--lat/--lon/--height-km/--date");
    use_model_point(fp.D_deg, fp.I_deg, fp.F_nT, pipeline);
    declination_source = "model at --lat/--lon/--date";
  } else if (L_.lat) {
    model_ = std::make_unique<ModelField>(o_.model, o_.extrapolate);
    declination_source = "model per row (lat_deg, lon_deg, height_km, date columns)";
    if (calibration_F_) field_norm_source_ = "calibration field_magnitude, scaled by the model's F along the positions";
  } else if (o_.model_opt->count()) {
    throw InputError("--model needs --lat, --lon and --date, or lat_deg/lon_deg/date columns in the input");
  }
  if (!model_ && !o_.declination_opt->count())
    ctx_.err << "maghead: note: no declination given (--declination-deg or --lat/--lon/--date): "
                "true_heading_deg equals magnetic_heading_deg\n";

  std::ofstream file;
  if (!o_.output.empty()) {
    file.open(o_.output, std::ios::binary);
    if (!file) throw InputError(o_.output + ": cannot write");
    out_ = &file;
  } else if (!o_.json_summary) {
    out_ = &ctx_.out;
  }
  buf_.reserve(1u << 17);
  write_header();

  for (auto* v : {&m_, &f_}) v->reserve(kRowBlock);
  for (auto* v : {&roll_, &pitch_}) v->reserve(kRowBlock);
  if (o_.threads <= 1) {
    RowBatch batch;
    while (read_batch(csv, batch)) write_batch(batch, pipeline);
  } else {
    BatchQueue free, full;
    for (std::size_t i = 0; i < kBatches; ++i) free.push(std::make_unique<RowBatch>());
    std::exception_ptr reader_error;
    std::thread reader([&] {
      try {
        while (auto b = free.pop()) {
          if (!read_batch(csv, *b)) break;
          full.push(std::move(b));
        }
      } catch (...) {
        reader_error = std::current_exception();
      }
      full.close();
    });
    try {
      while (auto b = full.pop()) {
        write_batch(*b, pipeline);
        free.push(std::move(b));
      }
    } catch (...) {
      free.close();  // the reader stops at its next batch
      reader.join();
      throw;
    }
    reader.join();
    if (reader_error) std::rethrow_exception(reader_error);
  }
  flush(true);
  if (file.is_open()) {
    file.close();
    if (!file) throw InputError(o_.output + ": write failed");
  }
  if (summary_.bad_rows > o_.max_messages)
    ctx_.err << "maghead: warning: " << summary_.bad_rows - o_.max_messages << " more bad rows not listed\n";
  if (summary_.bad_rows > 0)
    ctx_.err << "maghead: warning: " << o_.input << ": " << summary_.bad_rows << " of " << summary_.rows
             << " rows could not be read (flagged bad_row)\n";
  if (o_.json_summary)
    write_json(ctx_.out, summary_json(summary_, o_, pipeline, declination_source, field_norm_source_, model_.get()));
  return summary_.bad_rows > 0 ? kExitBadInput : kExitOk;
}

}  // namespace

void register_heading_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<HeadingOptions>();
  CLI::App* c =
      app.add_subcommand("heading", "True heading, roll, pitch and disturbance flags for every row of a CSV log");
  c->add_option("--input", o->input, "Input CSV: mx,my,mz and ax,ay,az or roll_deg,pitch_deg (docs/heading.md)")
      ->required();
  c->add_option("--output", o->output, "Output CSV (default: stdout; with --json-summary and no --output, no CSV)");
  c->add_option("--calibration", o->calibration, "Calibration JSON (hard_iron, soft_iron or correction; sensor axes)");
  o->declination_opt = c->add_option("--declination-deg", o->declination_deg, "Declination, deg, positive east");
  o->lat_opt = c->add_option("--lat", o->lat_deg, "Latitude for the geomagnetic model, deg (WGS84)");
  o->lon_opt = c->add_option("--lon", o->lon_deg, "Longitude for the geomagnetic model, deg");
  o->height_opt = c->add_option("--height-km", o->height_km, "Height above the WGS84 ellipsoid, km (default 0)");
  o->date_opt = c->add_option("--date", o->date, "Date: decimal year (2025.5) or YYYY-MM-DD");
  o->model_opt =
      c->add_option("--model", o->model, "Geomagnetic model: wmm2025 (default), wmmhr2025, igrf14 or a file");
  c->add_flag("--extrapolate", o->extrapolate, "Allow dates outside the model's validity");
  c->add_option("--sensor-axes", o->sensor_axes,
                "Sensor axes along body forward,right,down, e.g. x,-y,-z (default x,y,z)");
  c->add_option("--columns", o->columns, "Column names: canonical=Header Name,... (e.g. mx=Magnetometer X (uT))");
  c->add_option("--attitude", o->attitude, "Attitude source: auto (accelerometer if present), accel, columns")
      ->check(CLI::IsMember({"auto", "accel", "columns"}));
  c->add_flag("--json-summary", o->json_summary, "Print counts per flag, heading statistics and the settings (JSON)");
  c->add_option("--norm-tol", o->thresholds.norm_rel,
                "norm flag: |field_norm - reference| / reference above this (0.06)");
  c->add_option("--dip-tol-deg", o->dip_tol_deg, "dip flag: |dip - reference dip| above this, deg (4)");
  c->add_option("--tilt-tol", o->thresholds.tilt_rel, "tilt flag: | |f| - g | / g above this (0.05)");
  c->add_option("--weak-h", o->thresholds.weak_h_rel,
                "weak_h flag: horizontal_field / reference norm below this (0.15)");
  o->field_norm_opt =
      c->add_option("--field-norm", o->field_norm,
                    "Reference field norm, data units (default: the calibration's field_magnitude, else a running "
                    "estimate)");
  o->dip_opt =
      c->add_option("--dip-deg", o->dip_deg, "Reference dip, deg (default: the model's, else running estimate)");
  o->gravity_opt =
      c->add_option("--gravity", o->gravity, "1 g in accelerometer units (default: 9.80665 or 1, from the data)");
  c->add_option("--decimals", o->decimals, "Digits after the decimal point in the output (default 6)")
      ->check(CLI::Range(0, 12));
  c->add_option("--max-messages", o->max_messages, "Bad rows listed on stderr (default 20; all are counted)");
  c->add_option("--threads", o->threads,
                "1: read and compute in turn on one thread; 2 (default): reading on a second thread")
      ->check(CLI::Range(1, 2));
  c->callback([&ctx, o] { ctx.exit_code = HeadingRun(*o, ctx).run(); });
}

}  // namespace maghead::cli
