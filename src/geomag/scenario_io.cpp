// The scenario file (docs/scenario.md): JSON to Scenario, with a model-based `earth_field` evaluated by the
// geomagnetic models (this is why scenario I/O lives in the geomag layer), and the result as JSON.
#include "maghead/scenario_io.hpp"

#include <cmath>

#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/json_input.hpp"

namespace maghead {

Scenario scenario_from_object(JsonObject& o) {
  Scenario s;
  {
    JsonObject a = o.object("attitude_deg");
    s.attitude.roll_rad = deg_to_rad(a.number_or("roll", 0.0));
    s.attitude.pitch_rad = deg_to_rad(a.number_or("pitch", 0.0));
    s.attitude.yaw_rad = deg_to_rad(a.number_or("yaw", 0.0));
    a.finish();
  }
  if (auto e = o.optional_object("attitude_error_deg")) {
    s.roll_error_rad = deg_to_rad(e->number_or("roll", 0.0));
    s.pitch_error_rad = deg_to_rad(e->number_or("pitch", 0.0));
    e->finish();
  }
  {
    JsonObject f = o.object("earth_field");
    if (f.has("model")) {
      ModelFieldQuery q;
      q.model = f.string("model");
      q.lat_deg = f.number("lat_deg");
      q.lon_deg = f.number("lon_deg");
      q.height_km = f.number_or("height_km", 0.0);
      const auto& d = f.raw("date");
      if (d.is_string()) {
        q.date = d.get<std::string>();
      } else if (d.is_number()) {
        q.date = nlohmann::json(d.get<double>()).dump();
      } else {
        f.fail("date", "expected a decimal year or a \"YYYY-MM-DD\" string");
      }
      if (f.has("extrapolate")) {
        const auto& x = f.raw("extrapolate");
        if (!x.is_boolean()) f.fail("extrapolate", "expected true or false");
        q.extrapolate = x.get<bool>();
      }
      f.finish();
      const ModelElements v = evaluate_scenario_model(q, f.where("model"));
      s.field_magnitude_uT = v.F_uT;
      s.declination_rad = v.declination_rad;
      s.dip_rad = v.dip_rad;
      s.field_model = q;
    } else {
      s.field_magnitude_uT = f.number("magnitude_uT");
      if (s.field_magnitude_uT < 0.0) f.fail("magnitude_uT", "must not be negative");
      s.declination_rad = deg_to_rad(f.number("declination_deg"));
      const double dip_deg = f.number("dip_deg");
      if (std::abs(dip_deg) > 90.0) f.fail("dip_deg", "must be within [-90, 90]");
      s.dip_rad = deg_to_rad(dip_deg);
      f.finish();
    }
  }
  s.declination_error_rad = deg_to_rad(o.number_or("declination_error_deg", 0.0));
  s.anomaly_n_uT = o.vec3_or("anomaly_ned_uT", Vec3::Zero());
  s.hard_iron_b_uT = o.vec3_or("hard_iron_body_uT", Vec3::Zero());
  s.soft_iron_M = o.mat3_or("soft_iron_body", Mat3::Zero());
  return s;
}

Scenario scenario_from_json(const nlohmann::json& j, const std::string& source) {
  JsonObject o(j, source);
  Scenario s = scenario_from_object(o);
  o.finish();
  return s;
}

Scenario load_scenario_file(const std::string& path) { return scenario_from_json(load_json_file(path), path); }

namespace {
nlohmann::json vec_json(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json mat_json(const Mat3& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2)});
  return rows;
}
}  // namespace

nlohmann::json scenario_result_json(const ScenarioResult& r) {
  nlohmann::json j;
  j["dcm_nav_to_body"] = mat_json(r.C_b_n);
  j["earth_field_ned_uT"] = vec_json(r.earth_field_n);
  j["total_field_ned_uT"] = vec_json(r.total_field_n);
  j["total_field_body_uT"] = vec_json(r.total_field_b);
  j["soft_iron_factor"] = mat_json(r.soft_iron_factor);
  j["magnetometer_body_uT"] = vec_json(r.magnetometer_b);
  j["roll_measured_rad"] = r.roll_measured_rad;
  j["pitch_measured_rad"] = r.pitch_measured_rad;
  j["heading_y_uT"] = r.heading_y;
  j["heading_x_uT"] = r.heading_x;
  j["horizontal_field_uT"] = r.horizontal;
  j["magnetic_heading_deg"] = wrap_heading_deg(rad_to_deg(r.magnetic_heading_rad));
  j["magnetic_heading_rad"] = r.magnetic_heading_rad;
  j["declination_used_deg"] = rad_to_deg(r.declination_used_rad);
  j["true_heading_deg"] = wrap_heading_deg(rad_to_deg(r.true_heading_rad));
  j["true_heading_rad"] = r.true_heading_rad;
  j["heading_error_deg"] = rad_to_deg(r.heading_error_rad);
  j["heading_error_rad"] = r.heading_error_rad;
  return j;
}

}  // namespace maghead
