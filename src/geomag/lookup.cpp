// The one model lookup (maghead/geomag.hpp): resolve, parse the date, check, evaluate.
#include <memory>
#include <string>
#include <utility>

#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/scenario.hpp"

namespace maghead::geomag {

Lookup lookup(std::shared_ptr<const Model> model, double lat_deg, double lon_deg, double height_km,
              std::string_view date, bool extrapolate, const std::string& where) {
  Lookup r;
  r.decimal_year = parse_date(date, where);
  check_query(*model, lat_deg, lon_deg, height_km, r.decimal_year, extrapolate, where);
  r.point = evaluate(*model, lat_deg, lon_deg, height_km, r.decimal_year);
  r.model = std::move(model);
  return r;
}

Lookup lookup(const std::string& model, double lat_deg, double lon_deg, double height_km, std::string_view date,
              bool extrapolate, const std::string& where) {
  std::shared_ptr<const Model> m;
  try {
    m = resolve_model(model);
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  return lookup(std::move(m), lat_deg, lon_deg, height_km, date, extrapolate, where);
}

}  // namespace maghead::geomag

namespace maghead {

ModelElements evaluate_scenario_model(const ModelFieldQuery& q, const std::string& where) {
  geomag::FieldPoint p;
  try {
    p = geomag::lookup(q.model, q.lat_deg, q.lon_deg, q.height_km, q.date, q.extrapolate, where).point;
  } catch (const geomag::OutsideValidity& e) {  // in a file, the key that changes it
    throw InputError(std::string(e.what()) + " (\"extrapolate\": true evaluates it anyway)");
  }
  ModelElements v;
  v.F_uT = nT_to_uT(p.F_nT);
  v.declination_rad = deg_to_rad(p.D_deg);
  v.dip_rad = deg_to_rad(p.I_deg);
  return v;
}

}  // namespace maghead
