// TEMPORARY until the geomag area lands (issue 3): replaced by src/geomag/scenario_model_field.cpp.
#include "scenario_model_field.hpp"

#include "maghead/error.hpp"

namespace maghead {
ModelFieldValues evaluate_model_field(const ModelFieldQuery&, const std::string& where) {
  throw InputError(where + ": geomagnetic models are not built in yet");
}
}  // namespace maghead
