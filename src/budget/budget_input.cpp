// The budget schema: a scenario file with an optional `sigma` block.
#include <fmt/format.h>

#include "maghead/budget.hpp"
#include "maghead/budget_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/json_input.hpp"
#include "maghead/scenario_io.hpp"

namespace maghead {

namespace {

// Largest standard deviations accepted. An angle error beyond 180 deg (1 sigma) says nothing about a heading; a
// field error of 1e6 uT (20 000 times the Earth's field, far past any magnetometer's range) or a soft-iron element
// of 1e3 is no sensor. The limits also keep the propagation finite: squares of sigmas near 1e155 overflow, which
// printed inf and then failed formatting it (issue 15).
constexpr double kMaxAngleSigma_deg = 180.0;
constexpr double kMaxFieldSigma_uT = 1e6;
constexpr double kMaxSoftIronSigma = 1e3;

double sigma_number(JsonObject& o, const std::string& key, double limit) {
  const double v = o.number_or(key, 0.0);
  if (v < 0.0) o.fail(key, "a standard deviation must not be negative");
  if (v > limit)
    o.fail(key, "a standard deviation of " + fmt::format("{:g}", v) + " is beyond " + fmt::format("{:g}", limit) +
                    " (no meaningful error budget)");
  return v;
}

BudgetSigma sigma_from_object(JsonObject& o, const Scenario& s) {
  BudgetSigma sd;
  sd.roll_rad = deg_to_rad(sigma_number(o, "roll_deg", kMaxAngleSigma_deg));
  sd.pitch_rad = deg_to_rad(sigma_number(o, "pitch_deg", kMaxAngleSigma_deg));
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
    sd.declination_rad = deg_to_rad(sigma_number(o, "declination_deg", kMaxAngleSigma_deg));
  }
  sd.anomaly_uT = sigma_number(o, "anomaly_uT", kMaxFieldSigma_uT);
  sd.hard_iron_uT = sigma_number(o, "hard_iron_uT", kMaxFieldSigma_uT);
  sd.soft_iron = sigma_number(o, "soft_iron", kMaxSoftIronSigma);
  sd.noise_uT = sigma_number(o, "noise_uT", kMaxFieldSigma_uT);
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
