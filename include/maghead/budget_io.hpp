#pragma once
/// @file budget_io.hpp
/// The budget file (docs/budget.md): a scenario with an optional `sigma` block, as JSON.
#include <nlohmann/json.hpp>
#include <string>

#include "maghead/budget.hpp"

namespace maghead {

/// Parses the budget schema: the scenario keys plus `sigma` {roll_deg, pitch_deg, declination_deg (number or
/// "model"), anomaly_uT, hard_iron_uT, soft_iron, noise_uT}, all optional, each >= 0. Throws InputError naming
/// `source` and the key (unknown key, negative sigma, "model" without a model-based earth_field).
BudgetInput budget_input_from_json(const nlohmann::json& j, const std::string& source);

}  // namespace maghead
