#pragma once
/// @file scenario_io.hpp
/// The scenario file (docs/scenario.md) and the result JSON of `maghead scenario --json`. In the geomag layer: a
/// model-based `earth_field` block is evaluated with the geomagnetic models when the file is read.
#include <nlohmann/json.hpp>
#include <string>

#include "maghead/scenario.hpp"

namespace maghead {

class JsonObject;  // maghead/json_input.hpp

/// Parses the scenario schema (docs/scenario.md). Throws InputError naming `source` and the key.
/// A model-based `earth_field` is evaluated with the built-in geomagnetic models.
Scenario scenario_from_json(const nlohmann::json& j, const std::string& source);
/// Reads the scenario keys of `o` without rejecting the others (for schemas that extend the scenario, such as the
/// budget's `sigma` block); the caller reads its own keys and then calls o.finish().
Scenario scenario_from_object(class JsonObject& o);
Scenario load_scenario_file(const std::string& path);

/// The result as the JSON object of `maghead scenario --json` (keys in docs/scenario.md).
nlohmann::json scenario_result_json(const ScenarioResult& r);

}  // namespace maghead
