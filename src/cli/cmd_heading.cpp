// `maghead heading`: a CSV recording (magnetometer + accelerometer or roll/pitch) to true heading with flags,
// streaming in constant memory. The per-sample computation is maghead::HeadingPipeline (pipeline.hpp), the
// references come from maghead::ReferencePolicy (reference_policy.hpp); reading, writing and the two stages are
// the CLI's log_input, csv_writer and staged_reader modules. This file holds the options and the wiring.
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "csv_writer.hpp"
#include "heading_options.hpp"
#include "hints.hpp"
#include "io.hpp"
#include "log_input.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/heading_stats.hpp"
#include "maghead/pipeline.hpp"
#include "maghead/reference_policy.hpp"
#include "output.hpp"
#include "reference_cli.hpp"
#include "staged_reader.hpp"

namespace maghead::cli {

namespace {

// ---- the columns of the input ----

struct InputLayout {
  std::optional<std::size_t> t;
  std::array<std::size_t, 3> m{};
  bool accelerometer = true;
  std::array<std::size_t, 3> a{};                     // ax, ay, az when accelerometer
  std::array<std::size_t, 2> rp{};                    // roll_deg, pitch_deg otherwise
  std::optional<std::size_t> lat, lon, height, date;  // per-row position and date (all of lat, lon, date)
  Passthrough pass;
};

InputLayout find_layout(const LogInput& in, const std::string& attitude) {
  InputLayout L;
  L.t = in.find("t_s");
  for (int i = 0; i < 3; ++i) L.m[i] = in.require(std::array{"mx", "my", "mz"}[i]);
  const bool has_acc = in.find("ax") || in.find("ay") || in.find("az");
  const bool has_rp = in.find("roll_deg") || in.find("pitch_deg");
  if (attitude == "accel" || (attitude == "auto" && (has_acc || !has_rp))) {
    if (attitude == "auto" && !has_acc && !has_rp)
      throw InputError(in.name() + ": missing required columns: either ax,ay,az (accelerometer) or roll_deg,pitch_deg");
    for (int i = 0; i < 3; ++i) L.a[i] = in.require(std::array{"ax", "ay", "az"}[i]);
  } else {
    L.accelerometer = false;
    L.rp[0] = in.require("roll_deg");
    L.rp[1] = in.require("pitch_deg");
  }
  const PositionColumns pos = in.positions();
  L.lat = pos.lat;
  L.lon = pos.lon;
  L.date = pos.date;
  L.height = pos.height;
  std::vector<std::size_t> used(L.m.begin(), L.m.end());
  for (const auto& i : {L.t, L.lat, L.lon, L.date, L.height})
    if (i) used.push_back(*i);
  if (L.accelerometer)
    used.insert(used.end(), L.a.begin(), L.a.end());
  else
    used.insert(used.end(), L.rp.begin(), L.rp.end());
  std::array<std::string_view, kOutputColumns.size() + 1> reserved{};  // keep the output header unique
  for (std::size_t i = 0; i < kOutputColumns.size(); ++i) reserved[i] = kOutputColumns[i];
  reserved.back() = "t_s";
  L.pass = in.passthrough(used, reserved);
  return L;
}

// ---- the run ----
//
// The staged reader (staged_reader.hpp) joins the reader stage (read_batch: split, parse, model positions) and the
// writer stage (write_batch: pipeline, formatting, writing). The writer computes good rows in blocks through the
// pipeline's span overloads (its vectorised path) and computes the block early where the pipeline's state changes
// between two rows (a bad row forgets the previous sample; a new per-row position changes the declination and
// references), so results do not depend on the block or batch size.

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
  ModelPoint point;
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

class HeadingRun {
 public:
  HeadingRun(const HeadingOptions& o, Context& ctx)
      : o_(o),
        ctx_(ctx),
        in_(o.input, o.columns, kRoles),
        bad_(ctx.err, in_.name(), o.max_messages, "row flagged bad_row") {}
  int run();

 private:
  PipelineSettings make_settings(std::optional<double>& calibration_F);
  // Reader stage.
  bool read_batch(RowBatch& b);  // false at the end of the input (b empty)
  bool read_row(ReadRow& r);
  void row_text(bool complete, RowBatch& b, ReadRow& r) const;
  // Writer stage.
  void write_batch(const RowBatch& b);
  void bad_row(const RowBatch& b, const ReadRow& row, std::string_view reason);
  void compute_block(const RowBatch& b);
  PlausibilityContext hint_context(std::optional<double> calibration_F) const;

  const HeadingOptions& o_;
  Context& ctx_;
  LogInput in_;
  BadRows bad_;
  InputLayout L_;
  std::unique_ptr<ReferencePolicy> refs_;
  std::unique_ptr<HeadingPipeline> pipeline_;
  std::unique_ptr<CsvWriter> out_;
  std::string reason_;  // reader stage
  Summary summary_;
  PlausibilityEvidence evidence_;
  DipEvidence dip_evidence_;            // with the accelerometer: the magnetometer's axes from the dip's steadiness
  bool calibration_axes_hint_ = false;  // the calibration file named the axes already
  // The good rows of the current batch not yet computed (writer stage).
  std::vector<Vec3> m_, f_;
  std::vector<double> roll_, pitch_;
  std::vector<const ReadRow*> block_rows_;
  std::vector<SampleResult> results_;
};

PipelineSettings HeadingRun::make_settings(std::optional<double>& calibration_F) {
  PipelineSettings s;
  s.axes = parse_sensor_axes(o_.sensor_axes);
  s.mag_axes = parse_mag_axes(o_.mag_axes);
  if (!o_.calibration.empty()) {
    const CalibrationFile file = read_calibration_file(o_.calibration);
    if (const auto h = calibration_axes_hint(o_.calibration, file, s.mag_axes)) {
      write_hints(ctx_.err, {*h});
      calibration_axes_hint_ = true;
    }
    s.calibration = file.calibration;
    calibration_F = file.field_magnitude;
  }
  s.thresholds = o_.thresholds;
  s.thresholds.dip_tol_rad = deg_to_rad(o_.dip_tol_deg);
  if (o_.gravity_opt->count()) s.reference.gravity = o_.gravity;
  return s;
}

// ---- reader stage ----

// The values of one row; false (and reason_) when the row is bad.
bool HeadingRun::read_row(ReadRow& r) {
  if (!in_.complete()) {
    reason_ = in_.problem();
    return false;
  }
  static constexpr const char* kM[] = {"mx", "my", "mz"};
  for (int i = 0; i < 3; ++i)
    if (!in_.number(L_.m[i], kM[i], r.m[i], reason_)) return false;
  if (L_.accelerometer) {
    static constexpr const char* kA[] = {"ax", "ay", "az"};
    for (int i = 0; i < 3; ++i)
      if (!in_.number(L_.a[i], kA[i], r.f[i], reason_)) return false;
  } else {
    double roll = 0, pitch = 0;
    if (!in_.number(L_.rp[0], "roll_deg", roll, reason_) || !in_.number(L_.rp[1], "pitch_deg", pitch, reason_))
      return false;
    r.roll_rad = deg_to_rad(roll);
    r.pitch_rad = deg_to_rad(pitch);
  }
  if (!(within_sensor_range(r.m) && within_sensor_range(r.f))) {
    reason_ = kTooLarge;
    return false;
  }
  if (refs_->uses_model() && L_.lat) {
    double lat = 0, lon = 0, h = o_.height_km;
    if (!in_.number(*L_.lat, "lat_deg", lat, reason_) || !in_.number(*L_.lon, "lon_deg", lon, reason_) ||
        (L_.height && !in_.number(*L_.height, "height_km", h, reason_)))
      return false;
    try {
      if (auto p = refs_->at(lat, lon, h, in_.field(*L_.date), "lat_deg/lon_deg/height_km/date")) {
        r.new_point = true;
        r.point = *p;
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
void HeadingRun::row_text(bool complete, RowBatch& b, ReadRow& r) const {
  if (!out_->enabled()) return;
  r.text_begin = b.text.size();
  if (L_.t) {
    if (complete) append_csv_field(b.text, in_.field(*L_.t));
    b.text += ',';
  }
  r.text_mid = b.text.size();
  for (auto i : L_.pass.columns) {
    b.text += ',';
    if (complete) append_csv_field(b.text, in_.field(i));
  }
  r.text_end = b.text.size();
}

bool HeadingRun::read_batch(RowBatch& b) {
  b.clear();
  const std::size_t rows = in_.live() ? 1 : kBatchRows;  // a live input: each row on its way as it arrives
  while (b.rows.size() < rows && in_.next()) {
    ReadRow& r = b.rows.emplace_back();
    r.line = in_.line();
    r.good = read_row(r);
    if (!r.good) {
      r.reason = b.reasons.size();
      b.reasons.push_back(reason_);
    }
    row_text(r.good || in_.complete(), b, r);
  }
  return !b.rows.empty();
}

// ---- writer stage ----

void HeadingRun::compute_block(const RowBatch& b) {
  const std::size_t n = block_rows_.size();
  if (n == 0) return;
  results_.resize(n);
  if (L_.accelerometer)
    pipeline_->process(m_, f_, results_);
  else
    pipeline_->process_with_attitude(m_, roll_, pitch_, results_);
  std::string& buf = out_->text();
  for (std::size_t k = 0; k < n; ++k) {
    const SampleResult& r = results_[k];
    const ReadRow& row = *block_rows_[k];
    // A calibration that amplifies (W^-1 beyond ~1e4) could still overflow the norm: never print inf.
    const bool finite = std::isfinite(r.field_norm) && std::isfinite(r.horizontal_field);
    if (!finite) {
      bad_row(b, row, "values too large (the calibrated field norm overflows)");
      continue;
    }
    summary_.stats.add(r);
    summary_.stats.count_flags(r.flags);
    evidence_.add(r.roll_rad, r.field_norm, r.dip_rad);
    if (L_.accelerometer) dip_evidence_.add(m_[k], f_[k]);
    if (!out_->enabled()) continue;
    buf.append(b.text, row.text_begin, row.text_mid - row.text_begin);
    char line[std::size_t{8} * 420 + kMaxFlagsText];  // 8 numbers of up to 420 chars (put_fixed), the flags
    char* q = line;
    for (double x : {rad_to_deg(r.roll_rad), rad_to_deg(r.pitch_rad), rad_to_deg(r.magnetic_heading_rad),
                     rad_to_deg(r.true_heading_rad), rad_to_deg(r.declination_rad), r.horizontal_field, r.field_norm,
                     rad_to_deg(r.dip_rad)}) {
      if (!std::isnan(x)) q = put_fixed(q, x, o_.decimals);  // undefined (no heading of a zero field): empty
      *q++ = ',';
    }
    q += format_flags(r.flags, q);
    buf.append(line, q);
    buf.append(b.text, row.text_mid, row.text_end - row.text_mid);
    out_->end_row();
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
  bad_.add(row.line, reason);
  summary_.stats.count_flags(kFlagBadRow);
  if (!out_->enabled()) return;
  std::string& buf = out_->text();
  buf.append(b.text, row.text_begin, row.text_mid - row.text_begin);
  buf.append(kOutputColumns.size() - 1, ',');
  char flags[kMaxFlagsText];
  buf.append(flags, format_flags(kFlagBadRow, flags));
  buf.append(b.text, row.text_mid, row.text_end - row.text_mid);
  out_->end_row();
}

void HeadingRun::write_batch(const RowBatch& b) {
  for (const ReadRow& row : b.rows) {
    ++summary_.rows;
    if (!row.good) {
      compute_block(b);  // the rows before, in order, with the state before this one
      bad_row(b, row, b.reasons[row.reason]);
      pipeline_->forget_previous();
      continue;
    }
    if (row.new_point) {  // the rows before it keep the old references
      compute_block(b);
      refs_->apply(row.point, *pipeline_);
    }
    m_.push_back(row.m);
    if (L_.accelerometer) {
      f_.push_back(row.f);
    } else {
      roll_.push_back(row.roll_rad);
      pitch_.push_back(row.pitch_rad);
    }
    block_rows_.push_back(&row);
    if (block_rows_.size() == kRowBlock) compute_block(b);
  }
  compute_block(b);  // the batch's text is released after this
}

// What the plausibility hints compare the samples with: the fixed norm reference (given, or the calibration's,
// scaled to the last model point) and the model's inclination (unless --dip-deg replaced it).
PlausibilityContext HeadingRun::hint_context(std::optional<double> calibration_F) const {
  PlausibilityContext c;
  if (o_.field_norm_opt->count()) {
    c.reference_norm = o_.field_norm;
    c.reference_norm_source = "--field-norm";
  } else if (calibration_F) {
    c.reference_norm = pipeline_->reference_field_norm();
    c.reference_norm_source = "the calibration's field_magnitude";
  }
  if (refs_->uses_model() && !o_.dip_opt->count()) c.site_dip_rad = pipeline_->reference_dip_rad();
  c.accelerometer = L_.accelerometer;
  c.sensor_axes = pipeline_->settings().axes.spec;
  return c;
}

int HeadingRun::run() {
  // Everything that can fail for the whole file is checked before the first output byte.
  check_heading_options(o_);
  refuse_same_file(o_.input, o_.output);
  std::optional<double> calibration_F;
  PipelineSettings settings = make_settings(calibration_F);
  L_ = find_layout(in_, o_.attitude);
  in_.note_recognised(ctx_.err);
  refs_ = make_reference_policy(o_, calibration_F, in_.name(), L_.lat.has_value());
  refs_->configure(settings);
  pipeline_ = std::make_unique<HeadingPipeline>(settings);
  refs_->start(*pipeline_);
  if (!refs_->uses_model() && !o_.declination_opt->count())
    ctx_.err << "maghead: note: no declination given (--declination-deg or --lat/--lon/--date): "
                "true_heading_deg equals magnetic_heading_deg\n";

  Output output(o_.output, ctx_.out, !o_.json_summary);
  out_ = std::make_unique<CsvWriter>(output.stream(), output.name(), in_.live());
  std::vector<std::string> header;
  if (L_.t) header.emplace_back("t_s");
  header.insert(header.end(), kOutputColumns.begin(), kOutputColumns.end());
  header.insert(header.end(), L_.pass.names.begin(), L_.pass.names.end());
  out_->header(header);

  for (auto* v : {&m_, &f_}) v->reserve(kRowBlock);
  for (auto* v : {&roll_, &pitch_}) v->reserve(kRowBlock);
  try {
    run_staged<RowBatch>(
        o_.threads, kBatches, [this](RowBatch& b) { return read_batch(b); },
        [this](const RowBatch& b) { write_batch(b); });
  } catch (const WriteError&) {
    throw;
  } catch (const InputError& e) {  // a read error: the rows before it are written
    out_->flush();
    output.finish();
    throw InputError(std::string(e.what()) + " (after " + std::to_string(summary_.rows) +
                     " rows, whose results were written)");
  }
  out_->flush();
  output.finish();
  bad_.finish(summary_.rows, "flagged bad_row");
  std::vector<std::string> hints;
  for (PlausibilityHint& h : evidence_.hints(hint_context(calibration_F))) hints.push_back(std::move(h.text));
  if (L_.accelerometer && !calibration_axes_hint_)
    if (auto h = dip_evidence_.hint(pipeline_->settings().calibration, pipeline_->settings().mag_axes))
      hints.push_back(std::move(*h));
  write_hints(ctx_.err, hints);
  if (o_.json_summary) write_json(ctx_.out, summary_json(summary_, bad_.count(), o_, o_.input, *pipeline_, *refs_));
  return bad_.count() > 0 ? kExitBadInput : kExitOk;
}

}  // namespace

void register_heading_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<HeadingOptions>();
  CLI::App* c = add_heading_options(app, *o);
  c->callback([&ctx, o] { ctx.exit_code = HeadingRun(*o, ctx).run(); });
}

}  // namespace maghead::cli
