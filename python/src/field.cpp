// maghead._maghead.field_points and parse_date: the geomagnetic models (maghead/geomag.hpp) on arrays of points.
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "common.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/model.hpp"

namespace maghead::python {

namespace {

using geomag::FieldPoint;

struct Element {
  const char* key;
  double FieldPoint::*member;
};
// The keys of `maghead field --json`, in its order.
constexpr std::array<Element, 14> kElements = {{{"X_nT", &FieldPoint::X_nT},
                                                {"Y_nT", &FieldPoint::Y_nT},
                                                {"Z_nT", &FieldPoint::Z_nT},
                                                {"H_nT", &FieldPoint::H_nT},
                                                {"F_nT", &FieldPoint::F_nT},
                                                {"I_deg", &FieldPoint::I_deg},
                                                {"D_deg", &FieldPoint::D_deg},
                                                {"Xdot_nT_per_yr", &FieldPoint::Xdot_nT_per_yr},
                                                {"Ydot_nT_per_yr", &FieldPoint::Ydot_nT_per_yr},
                                                {"Zdot_nT_per_yr", &FieldPoint::Zdot_nT_per_yr},
                                                {"Hdot_nT_per_yr", &FieldPoint::Hdot_nT_per_yr},
                                                {"Fdot_nT_per_yr", &FieldPoint::Fdot_nT_per_yr},
                                                {"Idot_deg_per_yr", &FieldPoint::Idot_deg_per_yr},
                                                {"Ddot_deg_per_yr", &FieldPoint::Ddot_deg_per_yr}}};

struct UncertaintyElement {
  const char* key;
  double geomag::Uncertainty::*member;
};
constexpr std::array<UncertaintyElement, 7> kUncertainty = {{{"X_nT", &geomag::Uncertainty::X_nT},
                                                             {"Y_nT", &geomag::Uncertainty::Y_nT},
                                                             {"Z_nT", &geomag::Uncertainty::Z_nT},
                                                             {"H_nT", &geomag::Uncertainty::H_nT},
                                                             {"F_nT", &geomag::Uncertainty::F_nT},
                                                             {"I_deg", &geomag::Uncertainty::I_deg},
                                                             {"D_deg", &geomag::Uncertainty::D_deg}}};

// Evaluates the model at n points (flat arrays of the same length, already broadcast by the caller). Every point
// is checked first (InputError "field: ..." for one point, "field: point i: ..." for arrays, as the CLI words it).
py::dict field_points(const F64Array& lat, const F64Array& lon, const F64Array& height, const F64Array& year,
                      const std::string& model_name, bool extrapolate) {
  const std::size_t n = length_of_n(lat, "lat_deg");
  if (length_of_n(lon, "lon_deg") != n || length_of_n(height, "height_km") != n || length_of_n(year, "date") != n)
    throw InputError("field: lat_deg, lon_deg, height_km and date must have the same length");
  const auto model = geomag::resolve_model(model_name);

  std::array<py::array_t<double>, kElements.size()> el;
  for (auto& a : el) a = new_f64(n);
  py::array_t<double> gv = new_f64(n);
  std::array<py::array_t<double>, kUncertainty.size()> unc;
  for (auto& a : unc) a = new_f64(n);
  py::array_t<std::uint8_t> zone(static_cast<py::ssize_t>(n));

  std::array<double*, kElements.size()> el_out{};
  for (std::size_t k = 0; k < el.size(); ++k) el_out[k] = el[k].mutable_data();
  std::array<double*, kUncertainty.size()> unc_out{};
  for (std::size_t k = 0; k < unc.size(); ++k) unc_out[k] = unc[k].mutable_data();
  double* gv_out = gv.mutable_data();
  std::uint8_t* zone_out = zone.mutable_data();
  const double *la = lat.data(), *lo = lon.data(), *h = height.data(), *y = year.data();
  const bool uncertainty = model->error_model().has_value();
  {
    py::gil_scoped_release release;
    // Checked without a message first (building "field: point i" for every point would cost more than the check);
    // a point that fails is checked again with its name, which throws the message.
    const std::string unnamed;
    for (std::size_t i = 0; i < n; ++i) {
      try {
        geomag::check_query(*model, la[i], lo[i], h[i], y[i], extrapolate, unnamed);
      } catch (const InputError&) {
        geomag::check_query(*model, la[i], lo[i], h[i], y[i], extrapolate,
                            n == 1 ? std::string("field") : fmt::format("field: point {}", i));
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      const FieldPoint p = geomag::evaluate(*model, la[i], lo[i], h[i], y[i]);
      for (std::size_t k = 0; k < kElements.size(); ++k) el_out[k][i] = p.*kElements[k].member;
      gv_out[i] = p.GV_deg ? *p.GV_deg : std::numeric_limits<double>::quiet_NaN();
      for (std::size_t k = 0; k < kUncertainty.size(); ++k) unc_out[k][i] = p.uncertainty.*kUncertainty[k].member;
      zone_out[i] = static_cast<std::uint8_t>(p.zone);
    }
  }
  py::dict d;
  d["model"] = geomag::model_name(*model);
  for (std::size_t k = 0; k < kElements.size(); ++k) d[kElements[k].key] = el[k];
  d["GV_deg"] = gv;
  if (uncertainty) {
    py::dict u;
    for (std::size_t k = 0; k < kUncertainty.size(); ++k) u[kUncertainty[k].key] = unc[k];
    d["uncertainty"] = u;
  } else {
    d["uncertainty"] = py::none();
  }
  d["zone_code"] = zone;
  return d;
}

}  // namespace

void bind_field(py::module_& m) {
  m.def("field_points", &field_points, py::arg("lat_deg"), py::arg("lon_deg"), py::arg("height_km"),
        py::arg("decimal_year"), py::arg("model"), py::arg("extrapolate"));
  m.def(
      "parse_date", [](const std::string& text, const std::string& where) { return geomag::parse_date(text, where); },
      py::arg("text"), py::arg("where"));
  m.def(
      "model_info",
      [](const std::string& name) {
        const auto model = geomag::resolve_model(name);
        return py::make_tuple(geomag::model_name(*model), geomag::valid_from(*model), geomag::valid_to(*model));
      },
      py::arg("model"));
  py::list zones;
  for (auto z : {geomag::Zone::ok, geomag::Zone::caution, geomag::Zone::blackout}) zones.append(geomag::zone_name(z));
  m.attr("ZONE_NAMES") = zones;
}

}  // namespace maghead::python
