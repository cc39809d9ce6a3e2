// maghead._maghead.Ahrs / ahrs_samples: the AHRS (maghead/ahrs.hpp) over numpy arrays. Gyro rad/s, specific force
// m/s^2, magnetometer any unit (a row of three NaN = no magnetometer sample), all in sensor axes; dt per sample.
// The Python package (maghead/__init__.py) converts times, units and declinations and checks the arguments; this
// file checks shapes and values again (it is reachable directly) and runs the filter with the GIL released.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common.hpp"
#include "maghead/ahrs.hpp"
#include "maghead/axes.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/orientation_error.hpp"
#include "maghead/plausibility.hpp"
#include "maghead/reference_policy.hpp"
#include "maghead/sensor_check.hpp"
#include "per_sample.hpp"

namespace maghead::python {

namespace {

// Largest magnitude accepted for a sensor value (as the CLIs).
constexpr double kMaxSensorValue = 1e150;

py::dict default_params() {
  const AhrsParams p;
  py::dict d;
  for (const AhrsParamField& f : ahrs_param_fields()) d[py::str(f.name)] = p.*f.member;
  d["acc_lowpass_order"] = double(p.acc_lowpass_order);  // 1 or 2 (an integer parameter)
  return d;
}

AhrsSettings make_settings(const F64Array& hard_iron, const F64Array& W, const std::string& sensor_axes,
                           const std::string& mag_axes, double declination_rad, std::optional<double> field_norm,
                           std::optional<double> dip_rad, const py::dict& params) {
  if (hard_iron.ndim() != 1 || hard_iron.shape(0) != 3) throw InputError("calibration: hard_iron must have shape (3,)");
  if (W.ndim() != 2 || W.shape(0) != 3 || W.shape(1) != 3)
    throw InputError("calibration: soft_iron must have shape (3, 3)");
  AhrsSettings s;
  for (int i = 0; i < 3; ++i) {
    s.calibration.hard_iron_s(i) = hard_iron.data()[i];
    for (int k = 0; k < 3; ++k) s.calibration.W(i, k) = W.data()[3 * i + k];
  }
  if (!s.calibration.hard_iron_s.allFinite()) throw InputError("calibration: hard_iron is not finite");
  if (!s.calibration.W.allFinite()) throw InputError("calibration: soft_iron is not finite");
  s.axes = parse_sensor_axes(sensor_axes);
  s.mag_axes = parse_mag_axes(mag_axes);
  if (!std::isfinite(declination_rad)) throw InputError("declination_deg: must be finite");
  s.declination_rad = declination_rad;
  if (field_norm && !(std::isfinite(*field_norm) && *field_norm > 0.0))
    throw InputError("field_norm: must be a finite number > 0");
  if (dip_rad && !std::isfinite(*dip_rad)) throw InputError("dip_deg: must be finite");
  s.reference.field_norm = field_norm;
  s.reference.dip_rad = dip_rad;
  for (const auto& item : params) set_ahrs_param(s.params, item.first.cast<std::string>(), item.second.cast<double>());
  return s;  // AhrsFilter's constructor validates the values (InputError naming the parameter)
}

// The rows of one batch call, read in place (no copy): gyr, acc (N, 3), mag (N, 3) or None, dt (N,), and the unit
// factors (gyro to rad/s, accelerometer to m/s^2) applied as the samples are staged.
struct Inputs {
  const Vec3* g = nullptr;
  const Vec3* a = nullptr;
  const Vec3* m = nullptr;
  const double* dt = nullptr;
  std::size_t n = 0;
  double gyro_scale = 1.0, acc_scale = 1.0;

  AhrsSample sample(std::size_t i) const noexcept {
    AhrsSample s;
    s.gyr_s = g[i] * gyro_scale;
    s.acc_s = a[i] * acc_scale;
    s.dt_s = dt[i];
    s.has_mag = m != nullptr && !m[i].array().isNaN().all();
    if (s.has_mag) s.mag_s = m[i];
    return s;
  }
};

// Rates beyond 2000 deg/s (the largest full scale of MEMS gyros) are not readings of a real motion (as the CLI).
constexpr double kMaxPlausibleRate_rad_s = 2000.0 * kRadPerDeg;

bool sensor_ok(const Vec3& v) noexcept { return v.allFinite() && v.cwiseAbs().maxCoeff() <= kMaxSensorValue; }

std::string implausible_rate(double rate_rad_s, double gyro_scale) {
  return fmt::format(
      "gyro rate {:.17g} rad/s is implausible (above 2000 deg/s = 34.9 rad/s): {}", rate_rad_s,
      gyro_scale == 1.0 ? "is the gyro in deg/s? use gyro_unit='deg/s'" : "check the gyro columns and unit");
}

// Checks shapes and values (the GIL released for the pass over the rows); throws InputError naming the argument and
// row. Rows of mag that are all NaN have no magnetometer sample (the CLI's empty cells); a partly NaN row, a
// non-finite gyro/accelerometer value, an implausible rate or a time that does not increase are errors.
Inputs check_inputs(const F64Array& gyr, const F64Array& acc, const std::optional<F64Array>& mag, const F64Array& dt,
                    bool first_dt_used, double gyro_scale, double acc_scale) {
  Inputs in;
  in.n = rows_of_n3(gyr, "gyr");
  const std::size_t n = in.n;
  if (rows_of_n3(acc, "acc") != n) throw InputError(fmt::format("acc: {} rows, gyr has {}", acc.shape(0), n));
  if (mag && rows_of_n3(*mag, "mag") != n) throw InputError(fmt::format("mag: {} rows, gyr has {}", mag->shape(0), n));
  if (length_of_n(dt, "dt_s") != n) throw InputError(fmt::format("t_s: {} values, gyr has {} rows", dt.shape(0), n));
  if (!(std::isfinite(gyro_scale) && gyro_scale > 0.0 && std::isfinite(acc_scale) && acc_scale > 0.0))
    throw InputError("gyro_scale and acc_scale must be finite numbers > 0");
  in.g = as_vec3(gyr);
  in.a = as_vec3(acc);
  in.m = mag ? as_vec3(*mag) : nullptr;
  in.dt = dt.data();
  in.gyro_scale = gyro_scale;
  in.acc_scale = acc_scale;
  std::string problem;
  {
    const py::gil_scoped_release release;
    for (std::size_t i = 0; i < n && problem.empty(); ++i) {
      if (!sensor_ok(in.g[i])) {
        problem = fmt::format("gyr: row {}: not a finite number (or too large)", i);
      } else if (const double rate = in.g[i].cwiseAbs().maxCoeff() * gyro_scale; rate > kMaxPlausibleRate_rad_s) {
        problem = fmt::format("gyr: row {}: {}", i, implausible_rate(rate, gyro_scale));
      } else if (!sensor_ok(in.a[i])) {
        problem = fmt::format("acc: row {}: not a finite number (or too large)", i);
      } else if ((i > 0 || first_dt_used) && !(std::isfinite(in.dt[i]) && in.dt[i] > 0.0)) {
        problem = fmt::format("t_s: row {}: the time does not increase (dt = {})", i, in.dt[i]);
      } else if (in.m != nullptr && !in.m[i].array().isNaN().all() && !sensor_ok(in.m[i])) {
        problem = fmt::format("mag: row {}: not a finite number (or too large; all three NaN = no sample)", i);
      }
    }
  }
  if (!problem.empty()) throw InputError(problem);
  return in;
}

// The output columns (the CLI's, degrees at the edge; q as (N, 4)), filled chunk by chunk with the GIL released.
struct OutputColumns {
  static constexpr std::array<const char*, 7> kDeg = {
      "roll_deg",        "pitch_deg",         "magnetic_heading_deg", "true_heading_deg",
      "declination_deg", "heading_sigma_deg", "inclination_sigma_deg"};
  std::array<py::array_t<double>, 7> deg;
  py::array_t<double> q;
  std::array<py::array_t<double>, 3> bias;
  py::array_t<std::uint32_t> flags;
  std::array<double*, 7> dp{};
  std::array<double*, 3> bp{};
  double* qp = nullptr;
  std::uint32_t* fp = nullptr;

  explicit OutputColumns(std::size_t n)
      : q({static_cast<py::ssize_t>(n), py::ssize_t{4}}),
        bias{new_f64(n), new_f64(n), new_f64(n)},
        flags(static_cast<py::ssize_t>(n)) {
    for (std::size_t k = 0; k < deg.size(); ++k) {
      deg[k] = new_f64(n);
      dp[k] = deg[k].mutable_data();
    }
    for (std::size_t k = 0; k < 3; ++k) bp[k] = bias[k].mutable_data();
    qp = q.mutable_data();
    fp = flags.mutable_data();
  }

  void put(std::size_t i, const AhrsOutput& r) noexcept {
    dp[0][i] = rad_to_deg(r.roll_rad);
    dp[1][i] = rad_to_deg(r.pitch_rad);
    dp[2][i] = rad_to_deg(r.magnetic_heading_rad);
    dp[3][i] = rad_to_deg(r.true_heading_rad);
    dp[4][i] = rad_to_deg(r.declination_rad);
    dp[5][i] = rad_to_deg(r.heading_sigma_rad);
    dp[6][i] = rad_to_deg(r.inclination_sigma_rad);
    qp[4 * i + 0] = r.q_n_b.w();
    qp[4 * i + 1] = r.q_n_b.x();
    qp[4 * i + 2] = r.q_n_b.y();
    qp[4 * i + 3] = r.q_n_b.z();
    for (int k = 0; k < 3; ++k) bp[k][i] = r.gyro_bias_b(k);
    fp[i] = r.flags;
  }

  void store(const py::dict& out_dict) const {
    for (std::size_t k = 0; k < deg.size(); ++k) out_dict[kDeg[k]] = deg[k];
    out_dict["q"] = q;
    out_dict["gyro_bias_x_rad_s"] = bias[0];
    out_dict["gyro_bias_y_rad_s"] = bias[1];
    out_dict["gyro_bias_z_rad_s"] = bias[2];
    out_dict["flags"] = flags;
  }
};

// Samples staged per span call: AhrsSample and AhrsOutput chunks that stay in the L2 cache.
constexpr std::size_t kChunk = 1024;

py::dict output_dict(const AhrsOutput& r) {
  py::dict d;
  d["roll_deg"] = rad_to_deg(r.roll_rad);
  d["pitch_deg"] = rad_to_deg(r.pitch_rad);
  d["magnetic_heading_deg"] = rad_to_deg(r.magnetic_heading_rad);
  d["true_heading_deg"] = rad_to_deg(r.true_heading_rad);
  d["declination_deg"] = rad_to_deg(r.declination_rad);
  d["heading_sigma_deg"] = rad_to_deg(r.heading_sigma_rad);
  d["inclination_sigma_deg"] = rad_to_deg(r.inclination_sigma_rad);
  py::array_t<double> q(4);
  double* qp = q.mutable_data();
  qp[0] = r.q_n_b.w();
  qp[1] = r.q_n_b.x();
  qp[2] = r.q_n_b.y();
  qp[3] = r.q_n_b.z();
  d["q"] = q;
  d["gyro_bias_x_rad_s"] = r.gyro_bias_b.x();
  d["gyro_bias_y_rad_s"] = r.gyro_bias_b.y();
  d["gyro_bias_z_rad_s"] = r.gyro_bias_b.z();
  d["flags"] = r.flags;
  return d;
}

// The sensor checks (maghead/sensor_check.hpp) over samples in order: each goes through SensorCheck while it is
// pending, and a verdict against the gyro's unit or the magnetometer's axes is kept as (kind, message), once.
// maghead.ahrs raises it as an InputError; maghead.Ahrs, which cannot hold its samples until the verdict as the
// CLI and maghead.ahrs do, hands it to the Python side to warn with.
class StreamCheck {
 public:
  /// without_magnetometer: the input has none (a recording without mag): the axes question is not asked.
  StreamCheck(bool enabled, const Mat3& C_s_m, bool without_magnetometer = false)
      : enabled_(enabled), without_mag_(without_magnetometer), C_s_m_(C_s_m) {}
  void add(AhrsSample s, double gyro_scale) {
    if (!enabled_) return;
    if (!check_) {
      check_.emplace(gyro_scale != 1.0);  // the unit is declared with the first sample
      if (without_mag_) check_->without_magnetometer();
      s.dt_s = 0.0;  // the first sample's dt is not a step
    }
    if (!check_->pending()) {
      enabled_ = false;  // decided: nothing more to look at
      return;
    }
    say(check_->check(s, C_s_m_, OptionStyle::python));
  }
  /// The input ended (a whole recording): a wrong-axes verdict as far as its samples tell.
  void finish() {
    if (enabled_ && check_) say(check_->check_end(C_s_m_, OptionStyle::python));
  }
  const std::optional<SensorCheckFinding>& finding() const noexcept { return finding_; }
  // The finding, once: (kind "gyro_unit" or "mag_axes", message), else None.
  py::object take() {
    if (!finding_ || taken_) return py::none();
    taken_ = true;
    return py::make_tuple(finding_->setting == SensorCheckFinding::Setting::gyro_unit ? "gyro_unit" : "mag_axes",
                          finding_->message);
  }

 private:
  void say(std::optional<SensorCheckFinding> f) {
    if (!f) return;
    finding_ = std::move(f);
    enabled_ = false;  // once
  }
  bool enabled_, without_mag_;
  Mat3 C_s_m_;
  std::optional<SensorCheck> check_;
  std::optional<SensorCheckFinding> finding_;
  bool taken_ = false;
};

// The plausibility hints' context for Python's AHRS (the batch and the stream).
PlausibilityContext stream_hint_context(std::optional<double> norm, const std::string& norm_source,
                                        std::optional<double> site_dip_rad, const std::string& sensor_axes) {
  PlausibilityContext c;
  c.style = OptionStyle::python;
  c.reference_norm = norm;
  c.reference_norm_source = norm_source;
  c.ahrs = true;
  c.site_dip_rad = site_dip_rad;
  c.sensor_axes = sensor_axes;
  return c;
}

// maghead.Ahrs: the causal filter, one sample or a batch at a time, its state kept between calls.
class Streaming {
 public:
  // hint_norm / hint_norm_source: a fixed norm reference the plausibility hints compare the field with (a given
  // field_norm, the calibration's field_magnitude) and its name; site_dip_rad: the model's inclination (not a
  // given dip_deg).
  Streaming(const F64Array& hard_iron, const F64Array& W, const std::string& sensor_axes, const std::string& mag_axes,
            double declination_rad, std::optional<double> field_norm, std::optional<double> dip_rad,
            const py::dict& params, bool sensor_checks, std::optional<double> hint_norm,
            const std::string& hint_norm_source, std::optional<double> site_dip_rad)
      : filter_(make_settings(hard_iron, W, sensor_axes, mag_axes, declination_rad, field_norm, dip_rad, params)),
        check_(sensor_checks, parse_mag_axes(mag_axes).C_s_m) {
    hint_context_ = stream_hint_context(hint_norm, hint_norm_source, site_dip_rad, filter_.settings().axes.spec);
  }

  // The whole batch is checked before the filter moves: an InputError leaves the state as it was.
  void update_batch(const py::dict& out_dict, const F64Array& gyr, const F64Array& acc,
                    const std::optional<F64Array>& mag, const F64Array& dt, double gyro_scale, double acc_scale) {
    const Inputs in = check_inputs(gyr, acc, mag, dt, filter_.get_state().initialized, gyro_scale, acc_scale);
    OutputColumns out(in.n);
    {
      const py::gil_scoped_release release;
      std::array<AhrsSample, kChunk> s;
      std::array<AhrsOutput, kChunk> r;
      for (std::size_t i = 0; i < in.n; i += kChunk) {
        const std::size_t len = std::min(kChunk, in.n - i);
        for (std::size_t k = 0; k < len; ++k) {
          s[k] = in.sample(i + k);
          check_.add(s[k], gyro_scale);
        }
        filter_.update(std::span<const AhrsSample>(s.data(), len), std::span<AhrsOutput>(r.data(), len));
        for (std::size_t k = 0; k < len; ++k) {
          out.put(i + k, r[k]);
          add_evidence(s[k], r[k]);
        }
      }
    }
    out.store(out_dict);
  }

  py::dict update(const F64Array& gyr, const F64Array& acc, const std::optional<F64Array>& mag, double dt,
                  double gyro_scale, double acc_scale) {
    const auto three = [](const F64Array& a, const char* name) {
      if (a.size() != 3) throw InputError(fmt::format("{}: expected 3 values, got {}", name, a.size()));
      Vec3 v(a.data()[0], a.data()[1], a.data()[2]);  // not const: returned by move
      if (!sensor_ok(v)) throw InputError(fmt::format("{}: not a finite number (or too large)", name));
      return v;
    };
    AhrsSample s;
    s.gyr_s = three(gyr, "gyr") * gyro_scale;
    if (const double rate = s.gyr_s.cwiseAbs().maxCoeff(); rate > kMaxPlausibleRate_rad_s)
      throw InputError("gyr: " + implausible_rate(rate, gyro_scale));
    s.acc_s = three(acc, "acc") * acc_scale;
    s.has_mag = false;
    if (mag) {
      if (mag->size() != 3) throw InputError(fmt::format("mag: expected 3 values, got {}", mag->size()));
      const Vec3 v(mag->data()[0], mag->data()[1], mag->data()[2]);
      if (!v.array().isNaN().all()) {
        s.mag_s = three(*mag, "mag");
        s.has_mag = true;
      }
    }
    if (filter_.get_state().initialized && !(std::isfinite(dt) && dt > 0.0))
      throw InputError(fmt::format("dt_s: the time does not increase (dt = {})", dt));
    s.dt_s = dt;
    check_.add(s, gyro_scale);
    const AhrsOutput r = filter_.update(s);
    add_evidence(s, r);
    return output_dict(r);
  }

  // The plausibility hints (maghead/plausibility.hpp) over the stream's first kHintWindow_s, once, as [(kind,
  // text)] (empty before, after, and when nothing looks wrong).
  py::list take_hints() {
    py::list l = hint_list(hints_);
    hints_.clear();
    return l;
  }

  // A sensor check's verdict against the input, once: (kind "gyro_unit" or "mag_axes", message), else None.
  py::object take_sensor_message() { return check_.take(); }

  bool initialized() const { return filter_.get_state().initialized; }
  void set_declination_rad(double d) {
    if (!std::isfinite(d)) throw InputError("declination_deg: must be finite");
    filter_.set_declination_rad(d);
  }
  void reset() { filter_.reset(); }  // the sensor checks and hints keep what they saw: the sensor is the same
  py::tuple references() const {
    const AhrsState& st = filter_.get_state();
    return py::make_tuple(st.field_ref, rad_to_deg(st.dip_ref), st.iron_b.x(), st.iron_b.y(), st.iron_b.z());
  }

 private:
  // The stream's plausibility window: the sensor checks' two minutes (a recording's hints are over all of it; a
  // stream has no end to wait for).
  static constexpr double kHintWindow_s = SensorCheck::kWindow_s;
  void add_evidence(const AhrsSample& s, const AhrsOutput& r) {
    if (hinted_) return;
    evidence_.add_estimate(r.roll_rad, r.q_n_b, s.has_mag, [&] { return filter_.magnetometer_body(s.mag_s); });
    if (s.dt_s > 0.0) time_s_ += s.dt_s;
    if (time_s_ >= kHintWindow_s) {
      hinted_ = true;
      hints_ = evidence_.hints(hint_context_);
    }
  }

  AhrsFilter filter_;
  StreamCheck check_;
  PlausibilityContext hint_context_;
  PlausibilityEvidence evidence_;
  std::vector<PlausibilityHint> hints_;
  double time_s_ = 0.0;
  bool hinted_ = false;
};

// The CLI's sensor checks over the recording's first two minutes, before the filter: throws InputError naming the
// row where the verdict came (or the recording's end) and the keyword argument that fixes it.
void check_sensors(const Inputs& in, double gyro_scale, const Mat3& C_s_m) {
  StreamCheck check(true, C_s_m, in.m == nullptr);
  std::size_t row = in.n;  // the recording's end, unless the verdict came at a row
  {
    const py::gil_scoped_release release;
    for (std::size_t i = 0; i < in.n && !check.finding(); ++i) {
      check.add(in.sample(i), gyro_scale);
      if (check.finding()) row = i;
    }
    check.finish();
  }
  const auto& f = check.finding();
  if (!f) return;
  const char* arg = f->setting == SensorCheckFinding::Setting::gyro_unit ? "gyr" : "mag";
  throw InputError(row < in.n
                       ? fmt::format("{}: row {}: {} (sensor_checks=False skips this check)", arg, row, f->message)
                       : fmt::format("{}: {} (sensor_checks=False skips this check)", arg, f->message));
}

// maghead.ahrs: the whole recording, causal (row i from rows <= i) or smoothed (forward filter and backward pass),
// its references from the library's policy as the CLI's (maghead/reference_policy.hpp): given, the calibration's
// field_magnitude, the geomagnetic model at one point or along per-sample points (a new point changes the
// declination and, through AhrsFilter::set_references, the norm and dip references from that sample on);
// declination_rad one value or one per sample.
py::list ahrs_samples(const py::dict& out_dict, const F64Array& gyr, const F64Array& acc,
                      const std::optional<F64Array>& mag, const F64Array& dt, double gyro_scale, double acc_scale,
                      const F64Array& hard_iron, const F64Array& W, const std::string& sensor_axes,
                      const std::string& mag_axes, const std::optional<F64Array>& declination_rad,
                      std::optional<double> field_norm, std::optional<double> dip_rad,
                      std::optional<double> calibration_field_magnitude, const std::optional<F64Array>& lat_deg,
                      const std::optional<F64Array>& lon_deg, const std::optional<F64Array>& height_km,
                      const std::optional<F64Array>& decimal_year, const std::string& model, bool extrapolate,
                      const py::dict& params, bool smooth, bool sensor_checks) {
  AhrsSettings s = make_settings(hard_iron, W, sensor_axes, mag_axes, 0.0, field_norm, dip_rad, params);
  const Inputs in = check_inputs(gyr, acc, mag, dt, false, gyro_scale, acc_scale);
  if (sensor_checks) check_sensors(in, gyro_scale, s.mag_axes.C_s_m);
  const std::size_t n = in.n;
  const PerSample decl = per_sample(declination_rad, n, "declination_deg");
  const Points points = points_of(lat_deg, lon_deg, height_km, decimal_year, n);
  const ReferenceOptions o =
      reference_options(decl, field_norm, dip_rad, calibration_field_magnitude, model, extrapolate, points);
  ReferencePolicy policy(o, "lat_deg/lon_deg/height_km/date");
  policy.configure(s);
  if (const auto& p = policy.fixed_point()) {
    const PointReferences r = policy.resolve(*p);
    s.declination_rad = r.declination_rad;
    if (r.dip_rad) s.reference.dip_rad = r.dip_rad;
    if (r.field_norm) s.reference.field_norm = r.field_norm;
  }
  { const AhrsFilter check(s); }  // validates the settings (InputError naming the parameter)
  // The reference changes along the recording: where the per-sample declination or model point changes (the model
  // is evaluated only there).
  std::vector<AhrsReferenceChange> changes;
  if (o.per_sample_points) {
    for (std::size_t i = 0; i < n; ++i) {
      if (i > 0 && points.same(i, i - 1)) continue;
      if (auto m = policy.at(points.lat.at(i), points.lon.at(i), points.height.at(i), date_text(points.year.at(i)),
                             fmt::format("lat_deg/lon_deg/height_km/date (sample {})", i))) {
        const PointReferences r = policy.resolve(*m);
        changes.push_back({i, r.declination_rad, r.field_norm, r.dip_rad});
      }
    }
  } else if (decl.varies()) {
    for (std::size_t i = 1; i < n; ++i)
      if (decl.v[i] != decl.v[i - 1]) changes.push_back({i, decl.v[i], std::nullopt, std::nullopt});
  }
  OutputColumns out(n);
  PlausibilityEvidence evidence;
  if (n > 0) {
    const py::gil_scoped_release release;
    AhrsFilter f(s);
    const auto add = [&](const AhrsSample& x, const AhrsOutput& r) {
      evidence.add_estimate(r.roll_rad, r.q_n_b, x.has_mag, [&] { return f.magnetometer_body(x.mag_s); });
    };
    if (smooth) {
      std::vector<AhrsSample> samples(n);
      for (std::size_t i = 0; i < n; ++i) samples[i] = in.sample(i);
      std::vector<AhrsOutput> res(n);
      smooth_ahrs(s, samples, res, changes);
      for (std::size_t i = 0; i < n; ++i) {
        out.put(i, res[i]);
        add(samples[i], res[i]);
      }
    } else {
      std::size_t next = 0;
      for (std::size_t i = 0; i < n; ++i) {
        for (; next < changes.size() && changes[next].index <= i; ++next) {
          f.set_declination_rad(changes[next].declination_rad);
          f.set_references(changes[next].field_norm, changes[next].dip_rad);
        }
        const AhrsSample x = in.sample(i);
        const AhrsOutput r = f.update(x);
        out.put(i, r);
        add(x, r);
      }
    }
  }
  out.store(out_dict);
  // The plausibility hints (maghead/plausibility.hpp), as the CLI's ahrs gives them.
  std::optional<double> norm, site_dip;
  std::string norm_source;
  if (field_norm) {
    norm = field_norm;
    norm_source = "field_norm";
  } else if (calibration_field_magnitude && s.reference.field_norm) {
    norm = s.reference.field_norm;
    norm_source = "the calibration's field_magnitude";
  }
  if (!dip_rad) {  // the model's inclination at the (last) point
    if (!changes.empty() && o.per_sample_points)
      site_dip = changes.back().dip_rad;
    else if (policy.fixed_point())
      site_dip = s.reference.dip_rad;
  }
  return hint_list(evidence.hints(stream_hint_context(norm, norm_source, site_dip, s.axes.spec)));
}

// An (N, 4) array of quaternions (w, x, y, z); throws InputError naming `name` otherwise.
std::size_t rows_of_n4(const F64Array& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 4)
    throw InputError(fmt::format("{}: expected an array of shape (N, 4) (w, x, y, z), got {} dimension(s){}", name,
                                 a.ndim(),
                                 a.ndim() == 2 ? fmt::format(" of shape ({}, {})", a.shape(0), a.shape(1)) : ""));
  return static_cast<std::size_t>(a.shape(0));
}

// Row i as a quaternion, nullopt when it is not finite or has no norm (a missing reference sample).
std::optional<Quat> quat_row(const F64Array& a, std::size_t i) {
  const double* p = a.data() + 4 * i;
  const double s = std::max({std::abs(p[0]), std::abs(p[1]), std::abs(p[2]), std::abs(p[3])});
  if (!(std::isfinite(s) && s > 0.0)) return std::nullopt;
  return Quat(p[0] / s, p[1] / s, p[2] / s, p[3] / s);  // scaled first: any finite size is normalised without overflow
}

// maghead.orientation_error: BROAD's metric (maghead/orientation_error.hpp) per sample, degrees; NaN where either
// quaternion is missing (not finite or zero).
py::dict orientation_errors(const F64Array& q_est, const F64Array& q_ref) {
  const std::size_t n = rows_of_n4(q_est, "q_est");
  if (rows_of_n4(q_ref, "q_ref") != n) throw InputError(fmt::format("q_ref: {} rows, q_est has {}", q_ref.shape(0), n));
  std::array<py::array_t<double>, 4> cols = {new_f64(n), new_f64(n), new_f64(n), new_f64(n)};
  std::array<double*, 4> c{};
  for (std::size_t k = 0; k < 4; ++k) c[k] = cols[k].mutable_data();
  {
    const py::gil_scoped_release release;
    for (std::size_t i = 0; i < n; ++i) {
      const auto a = quat_row(q_est, i), b = quat_row(q_ref, i);
      if (!a || !b) {
        for (double* col : c) col[i] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      const OrientationError e = orientation_error(*a, *b);
      c[0][i] = rad_to_deg(e.total_rad);
      c[1][i] = rad_to_deg(e.heading_rad);
      c[2][i] = rad_to_deg(e.heading_signed_rad);
      c[3][i] = rad_to_deg(e.inclination_rad);
    }
  }
  py::dict d;
  d["total_deg"] = cols[0];
  d["heading_deg"] = cols[1];
  d["heading_signed_deg"] = cols[2];
  d["inclination_deg"] = cols[3];
  return d;
}

// maghead.nav_from_enu_sensor: references that rotate the sensor frame into ENU (BROAD's, many motion-capture
// systems') as q_n_b (body FRD to NED, w >= 0) for the sensor axes; NaN rows stay NaN.
py::array_t<double> nav_from_enu_sensor(const F64Array& q_enu_s, const std::string& sensor_axes) {
  const std::size_t n = rows_of_n4(q_enu_s, "q_enu_s");
  const Mat3 C_b_s = parse_sensor_axes(sensor_axes).C_b_s;
  py::array_t<double> out({static_cast<py::ssize_t>(n), py::ssize_t{4}});
  double* o = out.mutable_data();
  const py::gil_scoped_release release;
  for (std::size_t i = 0; i < n; ++i) {
    const auto q = quat_row(q_enu_s, i);
    if (!q) {
      std::fill(o + 4 * i, o + 4 * i + 4, std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    Quat r = nav_from_body_from_enu_sensor(*q, C_b_s);
    if (r.w() < 0.0) r.coeffs() = -r.coeffs();
    o[4 * i] = r.w();
    o[4 * i + 1] = r.x();
    o[4 * i + 2] = r.y();
    o[4 * i + 3] = r.z();
  }
  return out;
}

}  // namespace

void bind_ahrs(py::module_& m) {
  m.def("orientation_error", &orientation_errors, py::arg("q_est"), py::arg("q_ref"));
  m.def("nav_from_enu_sensor", &nav_from_enu_sensor, py::arg("q_enu_s"), py::arg("sensor_axes"));
  py::dict flags;
  for (int i = 0; i < kAhrsFlagCount; ++i) flags[py::str(ahrs_flag_name(i))] = 1u << i;
  m.attr("AHRS_FLAGS") = flags;
  m.attr("AHRS_DEFAULT_PARAMS") = default_params();
  m.def("ahrs_samples", &ahrs_samples, py::arg("out"), py::arg("gyr"), py::arg("acc"), py::arg("mag"), py::arg("dt"),
        py::arg("gyro_scale"), py::arg("acc_scale"), py::arg("hard_iron"), py::arg("soft_iron"), py::arg("sensor_axes"),
        py::arg("mag_axes"), py::arg("declination_rad"), py::arg("field_norm"), py::arg("dip_rad"),
        py::arg("calibration_field_magnitude"), py::arg("lat_deg"), py::arg("lon_deg"), py::arg("height_km"),
        py::arg("decimal_year"), py::arg("model"), py::arg("extrapolate"), py::arg("params"), py::arg("smooth"),
        py::arg("sensor_checks"));
  py::class_<Streaming>(m, "Ahrs")
      .def(py::init<const F64Array&, const F64Array&, const std::string&, const std::string&, double,
                    std::optional<double>, std::optional<double>, const py::dict&, bool, std::optional<double>,
                    const std::string&, std::optional<double>>(),
           py::arg("hard_iron"), py::arg("soft_iron"), py::arg("sensor_axes"), py::arg("mag_axes"),
           py::arg("declination_rad"), py::arg("field_norm"), py::arg("dip_rad"), py::arg("params"),
           py::arg("sensor_checks"), py::arg("hint_norm"), py::arg("hint_norm_source"), py::arg("site_dip_rad"))
      .def("update", &Streaming::update, py::arg("gyr"), py::arg("acc"), py::arg("mag"), py::arg("dt"),
           py::arg("gyro_scale"), py::arg("acc_scale"))
      .def("update_batch", &Streaming::update_batch, py::arg("out"), py::arg("gyr"), py::arg("acc"), py::arg("mag"),
           py::arg("dt"), py::arg("gyro_scale"), py::arg("acc_scale"))
      .def("initialized", &Streaming::initialized)
      .def("set_declination_rad", &Streaming::set_declination_rad, py::arg("declination_rad"))
      .def("reset", &Streaming::reset)
      .def("take_sensor_message", &Streaming::take_sensor_message)
      .def("take_hints", &Streaming::take_hints)
      .def("references", &Streaming::references);
}

}  // namespace maghead::python
