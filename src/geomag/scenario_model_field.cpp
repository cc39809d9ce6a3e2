// A scenario's `earth_field: {"model": ...}` block, evaluated with the geomagnetic models.
#include "../core/scenario_model_field.hpp"

#include <memory>

#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"

namespace maghead {

ModelFieldValues evaluate_model_field(const ModelFieldQuery& q, const std::string& where) {
  std::shared_ptr<const geomag::Model> model;
  try {
    model = geomag::resolve_model(q.model);
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
  const double year = geomag::parse_date(q.date, where);
  geomag::check_query(*model, q.lat_deg, q.lon_deg, q.height_km, year, q.extrapolate, where);
  const geomag::FieldPoint p = geomag::evaluate(*model, q.lat_deg, q.lon_deg, q.height_km, year);
  ModelFieldValues v;
  v.F_uT = p.F_nT * 1e-3;
  v.declination_rad = deg_to_rad(p.D_deg);
  v.dip_rad = deg_to_rad(p.I_deg);
  return v;
}

}  // namespace maghead
