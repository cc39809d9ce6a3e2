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
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/pipeline.hpp"

namespace maghead::python {

namespace {

// Largest magnitude accepted for a sensor value (as the heading CLI): its square, summed over three axes and
// scaled by W^-1, must stay finite.
constexpr double kMaxSensorValue = 1e150;
// Samples per span call: a scratch buffer of SampleResult (72 bytes each) that stays in the L2 cache.
constexpr std::size_t kChunk = 2048;

// The first row of an (n, 3) array with a non-finite or too large value, or n.
std::size_t first_bad_row(const double* v, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    const double a = std::abs(v[3 * i]), b = std::abs(v[3 * i + 1]), c = std::abs(v[3 * i + 2]);
    // Written so that NaN fails the comparison.
    if (!(a <= kMaxSensorValue && b <= kMaxSensorValue && c <= kMaxSensorValue)) return i;
  }
  return n;
}

std::size_t first_non_finite(const double* v, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return i;
  return n;
}

void check_rows(const F64Array& a, std::size_t n, const char* name) {
  const std::size_t i = first_bad_row(a.data(), n);
  if (i == n) return;
  const double* r = a.data() + 3 * i;
  throw InputError(fmt::format("{}: row {}: ({}, {}, {}) is not finite or beyond 1e150 (the field norm would overflow)",
                               name, i, r[0], r[1], r[2]));
}

// A per-sample parameter: one value for all samples (size 1) or one per sample (size n).
struct PerSample {
  const double* v = nullptr;
  std::size_t size = 0;
  double at(std::size_t i) const noexcept { return size == 1 ? v[0] : v[i]; }
  bool varies() const noexcept { return size > 1; }
};

PerSample per_sample(const std::optional<F64Array>& a, std::size_t n, const char* name) {
  if (!a) return {};
  const std::size_t len = length_of_n(*a, name);
  if (len != 1 && len != n)
    throw InputError(fmt::format("{}: expected one value or {} (one per sample), got {}", name, n, len));
  const std::size_t bad = first_non_finite(a->data(), len);
  if (bad != len) throw InputError(fmt::format("{}: value {} is not finite", name, bad));
  return {a->data(), len};
}

constexpr std::array<const char*, 9> kColumns = {"roll_deg",         "pitch_deg",       "magnetic_heading_deg",
                                                 "true_heading_deg", "declination_deg", "horizontal_field",
                                                 "field_norm",       "dip_deg",         "flags"};

py::tuple heading_samples(const F64Array& mag, const std::optional<F64Array>& acc,
                          const std::optional<F64Array>& roll_rad, const std::optional<F64Array>& pitch_rad,
                          const F64Array& hard_iron, const F64Array& W, const std::string& sensor_axes,
                          const std::optional<F64Array>& declination_rad, const std::optional<F64Array>& dip_ref_rad,
                          const std::optional<F64Array>& field_norm_ref, std::optional<double> gravity,
                          double norm_rel, double dip_tol_rad, double tilt_rel, double weak_h_rel) {
  const std::size_t n = rows_of_n3(mag, "mag");
  const bool accelerometer = acc.has_value();
  if (accelerometer == (roll_rad.has_value() || pitch_rad.has_value()))
    throw InputError("heading: give acc (N, 3) or roll_deg and pitch_deg (N,), not both");
  if (accelerometer) {
    if (rows_of_n3(*acc, "acc") != n)
      throw InputError(fmt::format("acc: {} rows, mag has {}", acc->shape(0), n));
  } else {
    if (!roll_rad || !pitch_rad) throw InputError("heading: roll_deg and pitch_deg must be given together");
    for (const auto* a : {&*roll_rad, &*pitch_rad})
      if (length_of_n(*a, a == &*roll_rad ? "roll_deg" : "pitch_deg") != n)
        throw InputError(fmt::format("{}: {} values, mag has {} rows", a == &*roll_rad ? "roll_deg" : "pitch_deg",
                                     a->shape(0), n));
  }
  if (hard_iron.ndim() != 1 || hard_iron.shape(0) != 3) throw InputError("calibration: hard_iron must have shape (3,)");
  if (W.ndim() != 2 || W.shape(0) != 3 || W.shape(1) != 3)
    throw InputError("calibration: soft_iron must have shape (3, 3)");
  const PerSample decl = per_sample(declination_rad, n, "declination_deg");
  const PerSample dip = per_sample(dip_ref_rad, n, "dip_deg");
  const PerSample norm = per_sample(field_norm_ref, n, "field_norm");

  PipelineSettings s;
  for (int i = 0; i < 3; ++i) {
    s.calibration.hard_iron_b(i) = hard_iron.data()[i];
    for (int k = 0; k < 3; ++k) s.calibration.W(i, k) = W.data()[3 * i + k];
  }
  if (!s.calibration.hard_iron_b.allFinite()) throw InputError("calibration: hard_iron is not finite");
  s.axes = parse_sensor_axes(sensor_axes);
  s.thresholds = {norm_rel, dip_tol_rad, tilt_rel, weak_h_rel};
  if (decl.size) s.declination_rad = decl.at(0);
  if (dip.size) s.reference.dip_rad = dip.at(0);
  if (norm.size) s.reference.field_norm = norm.at(0);
  s.reference.gravity = gravity;
  HeadingPipeline pipeline(s);  // validates the settings (InputError "pipeline setting ...")

  std::array<py::array_t<double>, 8> cols;
  for (auto& c : cols) c = new_f64(n);
  py::array_t<std::uint32_t> flags(static_cast<py::ssize_t>(n));
  std::array<double*, 8> out{};
  for (std::size_t k = 0; k < cols.size(); ++k) out[k] = cols[k].mutable_data();
  std::uint32_t* flags_out = flags.mutable_data();
  std::size_t overflow_row = n;
  {
    py::gil_scoped_release release;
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
    const bool varies = decl.varies() || dip.varies() || norm.varies();
    std::size_t i = 0;
    while (i < n) {
      // The run of samples with the same per-sample parameters (the pipeline's state changes only between runs).
      std::size_t end = std::min(n, i + kChunk);
      if (varies) {
        if (i > 0) {
          if (decl.varies()) pipeline.set_declination_rad(decl.at(i));
          if (dip.varies()) pipeline.set_reference_dip_rad(dip.at(i));
          if (norm.varies()) pipeline.set_reference_field_norm(norm.at(i));
        }
        for (std::size_t j = i + 1; j < end; ++j) {
          if ((decl.varies() && decl.v[j] != decl.v[i]) || (dip.varies() && dip.v[j] != dip.v[i]) ||
              (norm.varies() && norm.v[j] != norm.v[i])) {
            end = j;
            break;
          }
        }
      }
      const std::size_t len = end - i;
      std::span<SampleResult> res(buf.data(), len);
      if (accelerometer) {
        pipeline.process(std::span<const Vec3>(m_s + i, len), std::span<const Vec3>(f_s + i, len), res);
      } else {
        pipeline.process_with_attitude(std::span<const Vec3>(m_s + i, len),
                                       std::span<const double>(roll_rad->data() + i, len),
                                       std::span<const double>(pitch_rad->data() + i, len), res);
      }
      for (std::size_t k = 0; k < len; ++k) {
        const SampleResult& r = res[k];
        const std::size_t j = i + k;
        out[0][j] = rad_to_deg(r.roll_rad);
        out[1][j] = rad_to_deg(r.pitch_rad);
        out[2][j] = rad_to_deg(r.magnetic_heading_rad);
        out[3][j] = rad_to_deg(r.true_heading_rad);
        out[4][j] = rad_to_deg(r.declination_rad);
        out[5][j] = r.horizontal_field;
        out[6][j] = r.field_norm;
        out[7][j] = rad_to_deg(r.dip_rad);
        flags_out[j] = r.flags;
      }
      if (overflow_row == n) {
        for (std::size_t k = 0; k < len; ++k) {
          if (!(std::isfinite(res[k].field_norm) && std::isfinite(res[k].horizontal_field))) {
            overflow_row = i + k;
            break;
          }
        }
      }
      i = end;
    }
  }
  if (overflow_row != n)
    throw InputError(
        fmt::format("mag: row {}: values too large (the calibrated field norm overflows)", overflow_row));
  py::dict d;
  for (std::size_t k = 0; k < cols.size(); ++k) d[kColumns[k]] = cols[k];
  d[kColumns[8]] = flags;
  py::dict refs;
  refs["field_norm"] = pipeline.reference_field_norm();
  refs["dip_deg"] = rad_to_deg(pipeline.reference_dip_rad());
  refs["gravity"] = pipeline.reference_gravity();
  return py::make_tuple(d, refs);
}

}  // namespace

void bind_heading(py::module_& m) {
  m.def("heading_samples", &heading_samples, py::arg("mag"), py::arg("acc"), py::arg("roll_rad"), py::arg("pitch_rad"),
        py::arg("hard_iron"), py::arg("soft_iron"), py::arg("sensor_axes"), py::arg("declination_rad"),
        py::arg("dip_ref_rad"), py::arg("field_norm_ref"), py::arg("gravity"), py::arg("norm_tol"),
        py::arg("dip_tol_rad"), py::arg("tilt_tol"), py::arg("weak_h"));
  m.def(
      "parse_sensor_axes", [](const std::string& spec) { return parse_sensor_axes(spec).spec; }, py::arg("spec"));
  const FlagThresholds t;
  m.attr("DEFAULT_THRESHOLDS") = py::dict(py::arg("norm_tol") = t.norm_rel, py::arg("dip_tol_deg") = rad_to_deg(t.dip_rad),
                                          py::arg("tilt_tol") = t.tilt_rel, py::arg("weak_h") = t.weak_h_rel);
}

}  // namespace maghead::python
