#pragma once
// Per-sample parameters of the Python bindings (heading.cpp, ahrs.cpp): one value for all samples or one per
// sample (declinations, model positions along a route).
#include <cstddef>
#include <optional>
#include <string>

#include "common.hpp"
#include "maghead/reference_policy.hpp"

namespace maghead::python {

/// The first non-finite value of v[0..n), or n.
std::size_t first_non_finite(const double* v, std::size_t n) noexcept;

/// A per-sample parameter: one value for all samples (size 1) or one per sample (size n); none with size 0.
struct PerSample {
  const double* v = nullptr;
  std::size_t size = 0;
  double at(std::size_t i) const noexcept { return size == 1 ? v[0] : v[i]; }
  bool varies() const noexcept { return size > 1; }
};

/// `a` as a PerSample of n samples; throws InputError naming `name` for another length or a non-finite value.
PerSample per_sample(const std::optional<F64Array>& a, std::size_t n, const char* name);

/// Model positions and dates (decimal years), each one value or one per sample.
struct Points {
  PerSample lat, lon, height, year;
  bool given() const noexcept { return lat.size > 0; }
  bool varies() const noexcept { return lat.varies() || lon.varies() || height.varies() || year.varies(); }
  bool same(std::size_t i, std::size_t j) const noexcept {
    return lat.at(i) == lat.at(j) && lon.at(i) == lon.at(j) && height.at(i) == height.at(j) && year.at(i) == year.at(j);
  }
};

/// The Points of lat_deg, lon_deg, height_km and decimal_year (all or none given; InputError otherwise).
Points points_of(const std::optional<F64Array>& lat_deg, const std::optional<F64Array>& lon_deg,
                 const std::optional<F64Array>& height_km, const std::optional<F64Array>& decimal_year, std::size_t n);

/// A decimal year as the text the reference policy parses back to the same double (shortest round trip).
std::string date_text(double year);

/// The reference policy's options (maghead/reference_policy.hpp) of a Python call: the declination (its first
/// value; later ones are the caller's), the given norm and dip, the calibration's field_magnitude, the model, and
/// the points (one fixed point, or per-sample points when they vary).
ReferenceOptions reference_options(const PerSample& decl, std::optional<double> field_norm,
                                   std::optional<double> dip_rad, std::optional<double> calibration_field_magnitude,
                                   const std::string& model, bool extrapolate, const Points& points);

}  // namespace maghead::python
