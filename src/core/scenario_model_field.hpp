#pragma once
// Internal: evaluation of a geomagnetic model for a scenario's `earth_field: {"model": ...}` block.
#include <string>

#include "maghead/scenario.hpp"

namespace maghead {

struct ModelFieldValues {
  double F_uT = 0.0;
  double declination_rad = 0.0;
  double dip_rad = 0.0;
};

/// Evaluates the model named by q at its position and date. `where` prefixes error messages ("file: key 'x'").
/// Throws InputError for an unknown model, a bad date or a date outside the model's validity (without extrapolate).
ModelFieldValues evaluate_model_field(const ModelFieldQuery& q, const std::string& where);

}  // namespace maghead
