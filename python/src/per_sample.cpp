#include "per_sample.hpp"

#include <fmt/format.h>

#include <cmath>

#include "maghead/error.hpp"

namespace maghead::python {

std::size_t first_non_finite(const double* v, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return i;
  return n;
}

PerSample per_sample(const std::optional<F64Array>& a, std::size_t n, const char* name) {
  if (!a) return {};
  const std::size_t len = length_of_n(*a, name);
  if (len != 1 && len != n)
    throw InputError(fmt::format("{}: expected one value or {} (one per sample), got {}", name, n, len));
  const std::size_t bad = first_non_finite(a->data(), len);
  if (bad != len) throw InputError(fmt::format("{}: value {} is not finite", name, bad));
  return {a->data(), len};
}

Points points_of(const std::optional<F64Array>& lat_deg, const std::optional<F64Array>& lon_deg,
                 const std::optional<F64Array>& height_km, const std::optional<F64Array>& decimal_year, std::size_t n) {
  if (!lat_deg && !lon_deg && !decimal_year) return {};
  if (!lat_deg || !lon_deg || !height_km || !decimal_year)
    throw InputError("the geomagnetic model needs all of lat_deg, lon_deg and date");
  return {per_sample(lat_deg, n, "lat_deg"), per_sample(lon_deg, n, "lon_deg"), per_sample(height_km, n, "height_km"),
          per_sample(decimal_year, n, "date")};
}

std::string date_text(double year) { return fmt::format("{}", year); }

ReferenceOptions reference_options(const PerSample& decl, std::optional<double> field_norm,
                                   std::optional<double> dip_rad, std::optional<double> calibration_field_magnitude,
                                   const std::string& model, bool extrapolate, const Points& points) {
  ReferenceOptions o;
  if (decl.size) o.declination_rad = decl.at(0);
  o.field_norm = field_norm;
  o.dip_rad = dip_rad;
  o.calibration_field_magnitude = calibration_field_magnitude;
  o.model = model;
  o.extrapolate = extrapolate;
  if (points.given()) {
    if (points.varies())
      o.per_sample_points = true;
    else
      o.point = ReferenceOptions::Point{points.lat.at(0), points.lon.at(0), points.height.at(0),
                                        date_text(points.year.at(0))};
  }
  return o;
}

}  // namespace maghead::python
