// Sweeps of the heading error over yaw, dip or latitude, and the compass deviation curve fit.
#include <cmath>

#include "budget_model.hpp"
#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {

const char* sweep_variable_name(SweepVariable v) noexcept {
  switch (v) {
    case SweepVariable::yaw:
      return "yaw";
    case SweepVariable::dip:
      return "dip";
    case SweepVariable::latitude:
      return "latitude";
  }
  return "unknown";
}

std::vector<double> sweep_values_deg(SweepVariable v) {
  std::vector<double> out;
  if (v == SweepVariable::yaw) {
    for (int d = 0; d < 360; d += 5) out.push_back(d);
  } else {
    for (int d = -85; d <= 85; d += 5) out.push_back(d);
  }
  return out;
}

namespace {

// The input with the swept variable set to value_deg.
BudgetInput input_at(const BudgetInput& in, SweepVariable v, double value_deg, const std::string& where) {
  BudgetInput out = in;
  switch (v) {
    case SweepVariable::yaw:
      out.scenario.attitude.yaw_rad = deg_to_rad(value_deg);
      break;
    case SweepVariable::dip:
      out.scenario.dip_rad = deg_to_rad(value_deg);
      break;
    case SweepVariable::latitude:
      out.scenario = scenario_at_latitude(in.scenario, value_deg, where);
      if (out.sigma && out.sigma->declination_from_model) {
        out.sigma->declination_rad = model_declination_sigma_rad(*out.scenario.field_model, where);
      }
      break;
  }
  return out;
}

}  // namespace

std::vector<SweepPoint> run_sweep(const BudgetInput& in, SweepVariable v, const std::string& where) {
  if (v == SweepVariable::latitude && !in.scenario.field_model) {
    throw InputError(where + ": a latitude sweep needs an earth_field taken from a geomagnetic model");
  }
  std::vector<SweepPoint> points;
  for (const double value_deg : sweep_values_deg(v)) {
    const BudgetInput at = input_at(in, v, value_deg, where);
    const ScenarioResult r = run_scenario(at.scenario);
    SweepPoint p;
    p.value_rad = deg_to_rad(value_deg);
    p.defined = r.heading_defined;
    if (p.defined) {
      p.error_rad = r.heading_error_rad;
      if (at.sigma) p.sigma_rad = linearised_std(at.scenario, *at.sigma).total_rad;
    }
    points.push_back(p);
  }
  return points;
}

}  // namespace maghead
