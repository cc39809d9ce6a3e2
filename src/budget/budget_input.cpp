// The budget schema: a scenario file with an optional `sigma` block.
#include "maghead/budget.hpp"
#include "maghead/budget_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/json_input.hpp"
#include "maghead/scenario_io.hpp"

namespace maghead {

namespace {

double sigma_number(JsonObject& o, const std::string& key) {
  const double v = o.number_or(key, 0.0);
  if (v < 0.0) o.fail(key, "a standard deviation must not be negative");
  return v;
}

BudgetSigma sigma_from_object(JsonObject& o, const Scenario& s) {
  BudgetSigma sd;
  sd.roll_rad = deg_to_rad(sigma_number(o, "roll_deg"));
  sd.pitch_rad = deg_to_rad(sigma_number(o, "pitch_deg"));
  if (o.has("declination_deg") && o.raw("declination_deg").is_string()) {
    if (o.raw("declination_deg").get<std::string>() != "model") {
      o.fail("declination_deg", "expected a number or \"model\"");
    }
    if (!s.field_model) {
      o.fail("declination_deg", "\"model\" needs an earth_field taken from a geomagnetic model");
    }
    sd.declination_rad = model_declination_sigma_rad(*s.field_model, o.where("declination_deg"));
    sd.declination_from_model = true;
  } else {
    sd.declination_rad = deg_to_rad(sigma_number(o, "declination_deg"));
  }
  sd.anomaly_uT = sigma_number(o, "anomaly_uT");
  sd.hard_iron_uT = sigma_number(o, "hard_iron_uT");
  sd.soft_iron = sigma_number(o, "soft_iron");
  sd.noise_uT = sigma_number(o, "noise_uT");
  o.finish();
  return sd;
}

}  // namespace

BudgetInput budget_input_from_json(const nlohmann::json& j, const std::string& source) {
  JsonObject o(j, source);
  BudgetInput in;
  in.scenario = scenario_from_object(o);
  if (auto sigma = o.optional_object("sigma")) in.sigma = sigma_from_object(*sigma, in.scenario);
  o.finish();
  return in;
}

BudgetInput load_budget_file(const std::string& path) { return budget_input_from_json(load_json_file(path), path); }

}  // namespace maghead
