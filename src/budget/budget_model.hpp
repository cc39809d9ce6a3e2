#pragma once
// Internal: the parts of the budget that evaluate the geomagnetic model (maghead/geomag.hpp).
#include <string>

#include "maghead/scenario.hpp"

namespace maghead {

/// The scenario moved to latitude lat_deg (same longitude, height and date): the Earth field is re-evaluated with
/// its model. Requires s.field_model. Throws InputError prefixed with `where`.
Scenario scenario_at_latitude(const Scenario& s, double lat_deg, const std::string& where);

}  // namespace maghead
