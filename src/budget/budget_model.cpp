// The budget's use of the geomagnetic model: declination uncertainty, and the field along a latitude sweep.
#include "budget_model.hpp"

#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"

namespace maghead {

double model_declination_sigma_rad(const ModelFieldQuery& q, const std::string& where) {
  geomag::Lookup l;
  try {
    l = geomag::lookup(q.model, q.lat_deg, q.lon_deg, q.height_km, q.date, q.extrapolate, where);
  } catch (const geomag::OutsideValidity& e) {  // in a file, the key that changes it
    throw InputError(std::string(e.what()) + " (\"extrapolate\": true evaluates it anyway)");
  }
  const geomag::FieldPoint& p = l.point;
  if (!p.uncertainty.available) {
    throw InputError(where + ": the model " + geomag::model_name(*l.model) +
                     " has no error model; give declination_deg as a number");
  }
  return deg_to_rad(p.uncertainty.D_deg);
}

Scenario scenario_at_latitude(const Scenario& s, double lat_deg, const std::string& where) {
  Scenario out = s;
  out.field_model->lat_deg = lat_deg;
  const ModelElements v = evaluate_scenario_model(*out.field_model, where);
  out.field_magnitude_uT = v.F_uT;
  out.declination_rad = v.declination_rad;
  out.dip_rad = v.dip_rad;
  return out;
}

}  // namespace maghead
