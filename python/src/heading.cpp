// maghead._maghead.heading_samples: the heading pipeline (maghead/pipeline.hpp) over numpy arrays, through the
// span API (vectorised blocks), with the GIL released.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "maghead/axes.hpp"
#include "maghead/column_names.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/pipeline.hpp"
#include "maghead/plausibility.hpp"
#include "maghead/reference_policy.hpp"
#include "output_arrays.hpp"
#include "per_sample.hpp"

namespace maghead::python {

namespace {

// Largest magnitude accepted for a sensor value (as the heading CLI): its square, summed over three axes and
// scaled by W^-1, must stay finite.
constexpr double kMaxSensorValue = 1e150;
// Samples per span call: a scratch buffer of SampleResult (72 bytes each) that stays in the L2 cache.
constexpr std::size_t kChunk = 2048;

// The output columns and the conversion of SampleResult chunks into them (degrees at the edge).
struct Columns {
  std::array<double*, 8> col{};
  std::uint32_t* flags = nullptr;
  std::size_t overflow_row = 0;  // first row whose field norm overflowed; n when none

  void convert(const SampleResult* res, std::size_t begin, std::size_t len) noexcept {
    for (std::size_t k = 0; k < len; ++k) {
      const SampleResult& r = res[k];
      const std::size_t j = begin + k;
      col[0][j] = rad_to_deg(r.roll_rad);
      col[1][j] = rad_to_deg(r.pitch_rad);
      col[2][j] = rad_to_deg(r.magnetic_heading_rad);
      col[3][j] = rad_to_deg(r.true_heading_rad);
      col[4][j] = rad_to_deg(r.declination_rad);
      col[5][j] = r.horizontal_field;
      col[6][j] = r.field_norm;
      col[7][j] = rad_to_deg(r.dip_rad);
      flags[j] = r.flags;
    }
    for (std::size_t k = 0; k < len && overflow_row > begin + k; ++k) {
      // A calibration that amplifies (W^-1 beyond ~1e4) can still overflow the norm: never return inf.
      if (!(std::isfinite(res[k].field_norm) && std::isfinite(res[k].horizontal_field))) overflow_row = begin + k;
    }
  }
};

// The first row of an (n, 3) array with a non-finite or too large value, or n.
std::size_t first_bad_row(const double* v, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    const double a = std::abs(v[3 * i]), b = std::abs(v[3 * i + 1]), c = std::abs(v[3 * i + 2]);
    // Written so that NaN fails the comparison.
    if (!(a <= kMaxSensorValue && b <= kMaxSensorValue && c <= kMaxSensorValue)) return i;
  }
  return n;
}

void check_rows(const F64Array& a, std::size_t n, const char* name) {
  const std::size_t i = first_bad_row(a.data(), n);
  if (i == n) return;
  const double* r = a.data() + 3 * i;
  throw InputError(fmt::format("{}: row {}: ({}, {}, {}) is not finite or beyond 1e150 (the field norm would overflow)",
                               name, i, r[0], r[1], r[2]));
}

constexpr std::array<const char*, 9> kColumns = {"roll_deg",         "pitch_deg",       "magnetic_heading_deg",
                                                 "true_heading_deg", "declination_deg", "horizontal_field",
                                                 "field_norm",       "dip_deg",         "flags"};

// The column names as Python strings, made once (interned) and kept for the life of the interpreter.
const py::str& column_key(std::size_t k) {
  static const auto* keys = [] {
    auto* v = new std::array<py::str, kColumns.size()>();  // never freed: Python objects must outlive the module
    for (std::size_t i = 0; i < kColumns.size(); ++i)
      (*v)[i] = py::reinterpret_steal<py::str>(PyUnicode_InternFromString(kColumns[i]));
    return v;
  }();
  return (*keys)[k];
}

// Below this many samples the GIL is kept.
constexpr std::size_t kReleaseGilSamples = 4096;

// The number of samples of the inputs, checked: mag (N, 3) with acc (N, 3), or roll and pitch (N,).
std::size_t check_shapes(const F64Array& mag, const std::optional<F64Array>& acc,
                         const std::optional<F64Array>& roll_rad, const std::optional<F64Array>& pitch_rad) {
  const std::size_t n = rows_of_n3(mag, "mag");
  if (acc.has_value() == (roll_rad.has_value() || pitch_rad.has_value()))
    throw InputError("heading: give acc (N, 3) or roll_deg and pitch_deg (N,), not both");
  if (acc) {
    if (rows_of_n3(*acc, "acc") != n) throw InputError(fmt::format("acc: {} rows, mag has {}", acc->shape(0), n));
    return n;
  }
  if (!roll_rad || !pitch_rad) throw InputError("heading: roll_deg and pitch_deg must be given together");
  for (const auto* a : {&*roll_rad, &*pitch_rad}) {
    const char* name = a == &*roll_rad ? "roll_deg" : "pitch_deg";
    if (length_of_n(*a, name) != n)
      throw InputError(fmt::format("{}: {} values, mag has {} rows", name, a->shape(0), n));
  }
  return n;
}

// The pipeline settings from the calibration (b_m, W), axes, first per-sample values and thresholds.
PipelineSettings make_settings(const F64Array& hard_iron, const F64Array& W, const std::string& sensor_axes,
                               const std::string& mag_axes, std::optional<double> declination_rad,
                               std::optional<double> dip_ref_rad, std::optional<double> field_norm_ref,
                               std::optional<double> gravity, double norm_tol, double dip_tol_rad, double tilt_tol,
                               double weak_h) {
  if (hard_iron.ndim() != 1 || hard_iron.shape(0) != 3) throw InputError("calibration: hard_iron must have shape (3,)");
  if (W.ndim() != 2 || W.shape(0) != 3 || W.shape(1) != 3)
    throw InputError("calibration: soft_iron must have shape (3, 3)");
  PipelineSettings s;
  for (int i = 0; i < 3; ++i) {
    s.calibration.hard_iron_s(i) = hard_iron.data()[i];
    for (int k = 0; k < 3; ++k) s.calibration.W(i, k) = W.data()[3 * i + k];
  }
  if (!s.calibration.hard_iron_s.allFinite()) throw InputError("calibration: hard_iron is not finite");
  s.axes = parse_sensor_axes(sensor_axes);
  s.mag_axes = parse_mag_axes(mag_axes);
  s.thresholds = {norm_tol, dip_tol_rad, tilt_tol, weak_h};
  if (declination_rad) s.declination_rad = *declination_rad;
  s.reference.dip_rad = dip_ref_rad;
  s.reference.field_norm = field_norm_ref;
  s.reference.gravity = gravity;
  return s;
}

// The plausibility hints' context for Python's heading (the batch and the stream): a given field_norm, else the
// calibration's field_magnitude (as the pipeline holds it, in the data's unit), is the fixed norm reference;
// site_dip: the model's inclination is the reference dip (no dip_deg given).
PlausibilityContext heading_hint_context(std::optional<double> field_norm, bool calibration_norm,
                                         const HeadingPipeline& pipeline, bool site_dip, const std::string& axes) {
  PlausibilityContext c;
  c.style = OptionStyle::python;
  if (field_norm) {
    c.reference_norm = field_norm;
    c.reference_norm_source = "field_norm";
  } else if (calibration_norm) {
    c.reference_norm = pipeline.reference_field_norm();
    c.reference_norm_source = "the calibration's field_magnitude";
  }
  if (site_dip) c.site_dip_rad = pipeline.reference_dip_rad();
  c.sensor_axes = axes;
  return c;
}

// The first `count` rows of heading()'s output columns (out_dict) as plausibility evidence.
void add_column_evidence(PlausibilityEvidence& evidence, const py::dict& out_dict, std::size_t count) {
  const F64Array roll = out_dict["roll_deg"].cast<F64Array>(), norm = out_dict["field_norm"].cast<F64Array>(),
                 dip = out_dict["dip_deg"].cast<F64Array>();
  std::optional<py::gil_scoped_release> release;
  if (count >= kReleaseGilSamples) release.emplace();
  for (std::size_t i = 0; i < count; ++i)
    evidence.add(deg_to_rad(roll.data()[i]), norm.data()[i], deg_to_rad(dip.data()[i]));
}

// Model positions and dates (decimal years), one each or one per sample.
// Runs the samples through `pipeline` (continuing its state), fills out_dict with the columns (the keys of the
// heading CLI) and returns the references after the last sample (field norm, dip in deg, gravity).
// With per-sample model points, `policy` (the library's reference policy, maghead/reference_policy.hpp) gives
// the declination and references of each new point.
py::tuple run_samples(HeadingPipeline& pipeline, const py::dict& out_dict, const F64Array& mag,
                      const std::optional<F64Array>& acc, const std::optional<F64Array>& roll_rad,
                      const std::optional<F64Array>& pitch_rad, const PerSample& decl, ReferencePolicy* policy,
                      const Points& points) {
  const std::size_t n = check_shapes(mag, acc, roll_rad, pitch_rad);
  const bool accelerometer = acc.has_value();
  std::array<py::array_t<double>, 8> arrays;
  for (auto& c : arrays) c = output_array<double>(n);
  py::array_t<std::uint32_t> flags = output_array<std::uint32_t>(n);
  Columns cols;
  for (std::size_t k = 0; k < arrays.size(); ++k) cols.col[k] = arrays[k].mutable_data();
  cols.flags = flags.mutable_data();
  cols.overflow_row = n;
  {
    // Small inputs keep the GIL: releasing and taking it back costs more than the computation.
    std::optional<py::gil_scoped_release> release;
    if (n >= kReleaseGilSamples) release.emplace();
    check_rows(mag, n, "mag");
    if (accelerometer) check_rows(*acc, n, "acc");
    if (!accelerometer) {
      for (const auto* a : {&*roll_rad, &*pitch_rad}) {
        const std::size_t bad = first_non_finite(a->data(), n);
        if (bad != n)
          throw InputError(fmt::format("{}: value {} is not finite", a == &*roll_rad ? "roll_deg" : "pitch_deg", bad));
      }
    }
    const Vec3* m_s = as_vec3(mag);
    const Vec3* f_s = accelerometer ? as_vec3(*acc) : nullptr;
    std::vector<SampleResult> buf(std::min(n, kChunk));
    const bool per_point = policy != nullptr && points.varies();
    const bool varies = decl.varies() || per_point;
    std::size_t i = 0;
    while (i < n) {
      // The run of samples with the same per-sample parameters (the pipeline's state changes only between runs).
      std::size_t end = std::min(n, i + kChunk);
      if (varies) {
        if (i > 0 && decl.varies()) pipeline.set_declination_rad(decl.at(i));
        if (per_point) {
          // The model at this run's point: a new point changes the declination and references (the policy
          // evaluates the model only when the point differs from the previous one).
          if (auto m = policy->at(points.lat.at(i), points.lon.at(i), points.height.at(i), date_text(points.year.at(i)),
                                  fmt::format("lat_deg/lon_deg/height_km/date (sample {})", i)))
            policy->apply(*m, pipeline);
        }
        for (std::size_t j = i + 1; j < end; ++j) {
          if ((decl.varies() && decl.v[j] != decl.v[i]) || (per_point && !points.same(i, j))) {
            end = j;
            break;
          }
        }
      }
      const std::size_t len = end - i;
      const std::span<SampleResult> res(buf.data(), len);
      if (accelerometer) {
        pipeline.process(std::span<const Vec3>(m_s + i, len), std::span<const Vec3>(f_s + i, len), res);
      } else {
        pipeline.process_with_attitude(std::span<const Vec3>(m_s + i, len),
                                       std::span<const double>(roll_rad->data() + i, len),
                                       std::span<const double>(pitch_rad->data() + i, len), res);
      }
      cols.convert(buf.data(), i, len);
      i = end;
    }
  }
  if (cols.overflow_row != n)
    throw InputError(
        fmt::format("mag: row {}: values too large (the calibrated field norm overflows)", cols.overflow_row));
  for (std::size_t k = 0; k < arrays.size(); ++k) out_dict[column_key(k)] = arrays[k];
  out_dict[column_key(8)] = flags;
  return py::make_tuple(pipeline.reference_field_norm(), rad_to_deg(pipeline.reference_dip_rad()),
                        pipeline.reference_gravity());
}
// maghead.heading: a new pipeline over the samples, its references from the library's policy
// (maghead/reference_policy.hpp): given, the calibration's field_magnitude, the model at one point or along
// per-sample points. Returns (references after the last sample, where each came from, the plausibility hints).
py::tuple heading_samples(const py::dict& out_dict, const F64Array& mag, const std::optional<F64Array>& acc,
                          const std::optional<F64Array>& roll_rad, const std::optional<F64Array>& pitch_rad,
                          const F64Array& hard_iron, const F64Array& W, const std::string& sensor_axes,
                          const std::string& mag_axes, const std::optional<F64Array>& declination_rad,
                          std::optional<double> field_norm, std::optional<double> dip_rad,
                          std::optional<double> calibration_field_magnitude, const std::optional<F64Array>& lat_deg,
                          const std::optional<F64Array>& lon_deg, const std::optional<F64Array>& height_km,
                          const std::optional<F64Array>& decimal_year, const std::string& model, bool extrapolate,
                          std::optional<double> gravity, double norm_tol, double dip_tol_rad, double tilt_tol,
                          double weak_h) {
  const std::size_t n = check_shapes(mag, acc, roll_rad, pitch_rad);
  const PerSample decl = per_sample(declination_rad, n, "declination_deg");
  const Points points = points_of(lat_deg, lon_deg, height_km, decimal_year, n);
  const ReferenceOptions o =
      reference_options(decl, field_norm, dip_rad, calibration_field_magnitude, model, extrapolate, points);
  ReferencePolicy policy(o, "lat_deg/lon_deg/height_km/date");
  PipelineSettings s = make_settings(hard_iron, W, sensor_axes, mag_axes, std::nullopt, std::nullopt, std::nullopt,
                                     gravity, norm_tol, dip_tol_rad, tilt_tol, weak_h);
  policy.configure(s);
  HeadingPipeline pipeline(s);  // validates the settings (InputError "pipeline setting ...")
  policy.start(pipeline);
  py::tuple refs = run_samples(pipeline, out_dict, mag, acc, roll_rad, pitch_rad, decl, &policy, points);
  const ReferencePolicy::Description d =
      policy.describe({"declination_deg", "field_norm", "dip_deg", "lat_deg/lon_deg/date"});
  py::dict sources;
  sources["declination"] = d.declination;
  sources["field_norm"] = d.field_norm;
  sources["dip"] = d.dip;
  // The plausibility hints (maghead/plausibility.hpp) over the columns, as the CLI's heading gives them.
  PlausibilityEvidence evidence;
  add_column_evidence(evidence, out_dict, n);
  PlausibilityContext c = heading_hint_context(field_norm, calibration_field_magnitude.has_value(), pipeline,
                                               policy.uses_model() && !dip_rad, s.axes.spec);
  c.accelerometer = acc.has_value();
  return py::make_tuple(refs, sources, hint_list(evidence.hints(c)));
}

// maghead.HeadingPipeline: the stateful pipeline, one sample (or a batch) at a time.
class Streaming {
 public:
  // The references as maghead.heading takes them, with one model point at most (lat, lon, height, year).
  Streaming(const F64Array& hard_iron, const F64Array& W, const std::string& sensor_axes, const std::string& mag_axes,
            std::optional<double> declination_rad, std::optional<double> field_norm, std::optional<double> dip_rad,
            std::optional<double> calibration_field_magnitude, std::optional<std::array<double, 4>> point,
            const std::string& model, bool extrapolate, std::optional<double> gravity, double norm_tol,
            double dip_tol_rad, double tilt_tol, double weak_h)
      : pipeline_(make(hard_iron, W, sensor_axes, mag_axes, declination_rad, field_norm, dip_rad,
                       calibration_field_magnitude, point, model, extrapolate, gravity, norm_tol, dip_tol_rad, tilt_tol,
                       weak_h, sources_, hint_context_)) {}

  // The stream's first `samples` samples (mag as given, acc, and the plausibility evidence of their results) are
  // handed once to on_window(hints [(kind, text)], mag (n, 3), acc (n, 3) or None where roll and pitch were given,
  // callers), from the update that completes them; callers: the Python frames between on_window and the user's
  // call (for the warnings' stacklevel). A stream has no end to wait for, as a recording has.
  void set_on_window(py::object on_window, std::size_t samples) {
    if (samples == 0) throw InputError("set_on_window: samples must be positive");
    on_window_ = std::move(on_window);
    window_samples_ = samples;
    window_mag_.reserve(samples);
    window_acc_.reserve(samples);
  }

  // One sample: mag (3,), and acc (3,) or roll/pitch in deg. A dict of floats (flags an int), the columns' keys.
  py::dict update(const F64Array& mag, const std::optional<F64Array>& acc, std::optional<double> roll_deg,
                  std::optional<double> pitch_deg) {
    const Vec3 m = vec3_of(mag, "mag");
    if (acc && (roll_deg || pitch_deg)) throw InputError("update: give acc or roll_deg and pitch_deg, not both");
    const std::optional<Vec3> f = acc ? std::optional<Vec3>(vec3_of(*acc, "acc")) : std::nullopt;
    SampleResult r;
    if (f) {
      r = pipeline_.process(m, *f);
    } else {
      if (!roll_deg || !pitch_deg) throw InputError("update: give acc (3,), or roll_deg and pitch_deg");
      if (!std::isfinite(*roll_deg) || !std::isfinite(*pitch_deg))
        throw InputError("update: roll_deg and pitch_deg must be finite");
      r = pipeline_.process_with_attitude(m, deg_to_rad(*roll_deg), deg_to_rad(*pitch_deg));
    }
    if (!(std::isfinite(r.field_norm) && std::isfinite(r.horizontal_field)))
      throw InputError("mag: values too large (the calibrated field norm overflows)");
    if (window_open()) {
      evidence_.add(r.roll_rad, r.field_norm, r.dip_rad);
      window_mag_.push_back(m);
      if (f)
        window_acc_.push_back(*f);
      else
        attitude_given_ = true;
      close_window_when_full(1);
    }
    py::dict d;
    const double v[8] = {rad_to_deg(r.roll_rad),
                         rad_to_deg(r.pitch_rad),
                         rad_to_deg(r.magnetic_heading_rad),
                         rad_to_deg(r.true_heading_rad),
                         rad_to_deg(r.declination_rad),
                         r.horizontal_field,
                         r.field_norm,
                         rad_to_deg(r.dip_rad)};
    for (std::size_t k = 0; k < 8; ++k) d[column_key(k)] = py::float_(v[k]);
    d[column_key(8)] = py::int_(r.flags);
    return d;
  }

  py::tuple update_batch(const py::dict& out_dict, const F64Array& mag, const std::optional<F64Array>& acc,
                         const std::optional<F64Array>& roll_rad, const std::optional<F64Array>& pitch_rad) {
    py::tuple refs = run_samples(pipeline_, out_dict, mag, acc, roll_rad, pitch_rad, {}, nullptr, {});
    if (window_open()) {
      const std::size_t n = std::min(rows_of_n3(mag, "mag"), window_samples_ - window_mag_.size());
      add_column_evidence(evidence_, out_dict, n);
      const Vec3* m = as_vec3(mag);
      window_mag_.insert(window_mag_.end(), m, m + n);
      if (acc) {
        const Vec3* f = as_vec3(*acc);
        window_acc_.insert(window_acc_.end(), f, f + n);
      } else if (n > 0) {
        attitude_given_ = true;
      }
      close_window_when_full(2);  // called by HeadingPipeline.update_batch
    }
    return refs;
  }

  void set_declination_rad(double d) {
    if (!std::isfinite(d)) throw InputError("declination_deg: must be finite");
    pipeline_.set_declination_rad(d);
  }
  py::dict sources() const {
    py::dict d;
    d["declination"] = sources_.declination;
    d["field_norm"] = sources_.field_norm;
    d["dip"] = sources_.dip;
    return d;
  }
  py::tuple references() const {
    return py::make_tuple(pipeline_.reference_field_norm(), rad_to_deg(pipeline_.reference_dip_rad()),
                          pipeline_.reference_gravity());
  }

 private:
  static Vec3 vec3_of(const F64Array& a, const char* name) {
    if (a.size() != 3) throw InputError(fmt::format("{}: expected 3 values, got {}", name, a.size()));
    Vec3 v(a.data()[0], a.data()[1], a.data()[2]);
    if (!(v.cwiseAbs().maxCoeff() <= kMaxSensorValue))
      throw InputError(fmt::format("{}: ({}, {}, {}) is not finite or beyond 1e150", name, v(0), v(1), v(2)));
    return v;
  }
  static HeadingPipeline make(const F64Array& hard_iron, const F64Array& W, const std::string& sensor_axes,
                              const std::string& mag_axes, std::optional<double> declination_rad,
                              std::optional<double> field_norm, std::optional<double> dip_rad,
                              std::optional<double> calibration_field_magnitude,
                              std::optional<std::array<double, 4>> point, const std::string& model, bool extrapolate,
                              std::optional<double> gravity, double norm_tol, double dip_tol_rad, double tilt_tol,
                              double weak_h, ReferencePolicy::Description& sources, PlausibilityContext& hints) {
    ReferenceOptions o;
    o.declination_rad = declination_rad;
    o.field_norm = field_norm;
    o.dip_rad = dip_rad;
    o.calibration_field_magnitude = calibration_field_magnitude;
    o.model = model;
    o.extrapolate = extrapolate;
    if (point) o.point = ReferenceOptions::Point{(*point)[0], (*point)[1], (*point)[2], date_text((*point)[3])};
    ReferencePolicy policy(o, "lat_deg/lon_deg/height_km/date");
    PipelineSettings s = make_settings(hard_iron, W, sensor_axes, mag_axes, std::nullopt, std::nullopt, std::nullopt,
                                       gravity, norm_tol, dip_tol_rad, tilt_tol, weak_h);
    policy.configure(s);
    HeadingPipeline p(s);
    policy.start(p);
    sources = policy.describe({"declination_deg", "field_norm", "dip_deg", "lat_deg/lon_deg/date"});
    hints = heading_hint_context(field_norm, calibration_field_magnitude.has_value(), p,
                                 policy.uses_model() && !dip_rad, s.axes.spec);
    return p;
  }

  bool window_open() const noexcept { return window_samples_ > 0 && !window_done_; }
  void close_window_when_full(int callers) {
    if (window_mag_.size() < window_samples_) return;
    window_done_ = true;
    hint_context_.accelerometer = !attitude_given_;
    const py::list hints = hint_list(evidence_.hints(hint_context_));
    const auto array = [](const std::vector<Vec3>& v) {
      py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
      std::copy_n(v.front().data(), 3 * v.size(), a.mutable_data());
      return a;
    };
    const py::object mag = array(window_mag_);
    const py::object acc = attitude_given_ ? py::object(py::none()) : py::object(array(window_acc_));
    std::vector<Vec3>().swap(window_mag_);
    std::vector<Vec3>().swap(window_acc_);
    on_window_(hints, mag, acc, callers);
  }

  ReferencePolicy::Description sources_;  // before pipeline_: make() fills these two
  PlausibilityContext hint_context_;
  HeadingPipeline pipeline_;
  py::object on_window_;
  std::size_t window_samples_ = 0;  // 0: no window (set_on_window not called)
  bool window_done_ = false, attitude_given_ = false;
  PlausibilityEvidence evidence_;
  std::vector<Vec3> window_mag_, window_acc_;
};

}  // namespace

void bind_heading(py::module_& m) {
  m.def("heading_samples", &heading_samples, py::arg("out"), py::arg("mag"), py::arg("acc"), py::arg("roll_rad"),
        py::arg("pitch_rad"), py::arg("hard_iron"), py::arg("soft_iron"), py::arg("sensor_axes"), py::arg("mag_axes"),
        py::arg("declination_rad"), py::arg("field_norm"), py::arg("dip_rad"), py::arg("calibration_field_magnitude"),
        py::arg("lat_deg"), py::arg("lon_deg"), py::arg("height_km"), py::arg("decimal_year"), py::arg("model"),
        py::arg("extrapolate"), py::arg("gravity"), py::arg("norm_tol"), py::arg("dip_tol_rad"), py::arg("tilt_tol"),
        py::arg("weak_h"));
  m.def(
      "parse_sensor_axes", [](const std::string& spec) { return parse_sensor_axes(spec).spec; }, py::arg("spec"));
  // [(role, header name)] of the roles that the header has not by name, found as loggers name them
  // (maghead/column_names.hpp; the CLI's log input).
  m.def(
      "recognise_columns",
      [](const std::vector<std::string>& header, const std::vector<std::string>& roles) {
        const std::vector<std::string_view> r(roles.begin(), roles.end());
        py::list out;
        for (const RecognisedColumn& c : recognise_columns(header, ColumnMap{}, r))
          out.append(py::make_tuple(c.role, c.header));
        return out;
      },
      py::arg("header"), py::arg("roles"));
  // The --columns option's mapping (canonical name -> header name), with the CLI's checks and messages.
  m.def(
      "parse_column_map",
      [](const std::string& spec) {
        py::dict d;
        for (const auto& [k, v] : parse_column_map(spec)) d[py::str(k)] = v;
        return d;
      },
      py::arg("spec"));
  py::class_<Streaming>(m, "Pipeline")
      .def(py::init<const F64Array&, const F64Array&, const std::string&, const std::string&, std::optional<double>,
                    std::optional<double>, std::optional<double>, std::optional<double>,
                    std::optional<std::array<double, 4>>, const std::string&, bool, std::optional<double>, double,
                    double, double, double>(),
           py::arg("hard_iron"), py::arg("soft_iron"), py::arg("sensor_axes"), py::arg("mag_axes"),
           py::arg("declination_rad"), py::arg("field_norm"), py::arg("dip_rad"),
           py::arg("calibration_field_magnitude"), py::arg("point"), py::arg("model"), py::arg("extrapolate"),
           py::arg("gravity"), py::arg("norm_tol"), py::arg("dip_tol_rad"), py::arg("tilt_tol"), py::arg("weak_h"))
      .def("sources", &Streaming::sources)
      .def("set_on_window", &Streaming::set_on_window, py::arg("on_window"), py::arg("samples"))
      .def("update", &Streaming::update, py::arg("mag"), py::arg("acc") = py::none(), py::arg("roll_deg") = py::none(),
           py::arg("pitch_deg") = py::none())
      .def("update_batch", &Streaming::update_batch, py::arg("out"), py::arg("mag"), py::arg("acc"),
           py::arg("roll_rad"), py::arg("pitch_rad"))
      .def("set_declination_rad", &Streaming::set_declination_rad, py::arg("declination_rad"))
      .def("references", &Streaming::references);
  const FlagThresholds t;
  m.attr("DEFAULT_THRESHOLDS") =
      py::dict(py::arg("norm_tol") = t.norm_tol, py::arg("dip_tol_deg") = rad_to_deg(t.dip_tol_rad),
               py::arg("tilt_tol") = t.tilt_tol, py::arg("weak_h") = t.weak_h);
}

}  // namespace maghead::python
