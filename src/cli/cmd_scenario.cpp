// `maghead example` and `maghead scenario FILE`: one pass through the Example 6.1 chain.
#include <fmt/format.h>

#include <memory>
#include <ostream>

#include "commands.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/scenario.hpp"
#include "maghead/scenario_io.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

void print_matrix(std::ostream& out, const char* title, const Mat3& m, int decimals) {
  out << title << '\n';
  for (int i = 0; i < 3; ++i) {
    out << "    ";
    for (int k = 0; k < 3; ++k) out << fmt::format("{:>16}", fixed(m(i, k), decimals));
    out << '\n';
  }
}

void print_vector(std::ostream& out, const char* title, const Vec3& v, int decimals, const char* unit) {
  out << fmt::format("{:<44}[{:>14}, {:>14}, {:>14}] {}\n", title, fixed(v.x(), decimals), fixed(v.y(), decimals),
                     fixed(v.z(), decimals), unit);
}

void print_angle(std::ostream& out, const char* title, double rad, int deg_decimals = 9) {
  out << fmt::format("{:<44}{:>16} deg {:>14} rad\n", title, fixed(rad_to_deg(rad), deg_decimals), fixed(rad, 9));
}

void print_table(std::ostream& out, const Scenario& s, const ScenarioResult& r, const std::string& title) {
  out << title << "\n\nINPUTS\n";
  print_angle(out, "  roll phi_nb", s.attitude.roll_rad);
  print_angle(out, "  pitch theta_nb", s.attitude.pitch_rad);
  print_angle(out, "  yaw psi_nb", s.attitude.yaw_rad);
  print_angle(out, "  roll measurement error", s.roll_error_rad);
  print_angle(out, "  pitch measurement error", s.pitch_error_rad);
  if (s.field_model) {
    out << fmt::format("  Earth field from model {} at lat {} deg, lon {} deg, height {} km, date {}\n",
                       s.field_model->model, round_trip(s.field_model->lat_deg), round_trip(s.field_model->lon_deg),
                       round_trip(s.field_model->height_km), s.field_model->date);
  }
  out << fmt::format("{:<44}{:>16} uT\n", "  Earth field magnitude B_E", fixed(s.field_magnitude_uT, 9));
  print_angle(out, "  true declination alpha_nE", s.declination_rad);
  print_angle(out, "  true dip gamma_nE", s.dip_rad);
  print_angle(out, "  database declination error", s.declination_error_rad);
  print_vector(out, "  local anomaly m_A^n (N, E, D)", s.anomaly_n_uT, 8, "uT");
  print_vector(out, "  hard iron b_m (body)", s.hard_iron_b_uT, 8, "uT");
  print_matrix(out, "  soft iron M_m (body)", s.soft_iron_M, 9);

  out << "\nMAGNETOMETER MEASUREMENT\n";
  print_matrix(out, "  C_n^b, eq. (2.22)  [code: C_b_n, v_b = C_b_n v_n]", r.C_b_n, 9);
  print_vector(out, "  m_E^n, eq. (6.1)", r.earth_field_n, 8, "uT");
  print_vector(out, "  m_E^n + m_A^n", r.total_field_n, 8, "uT");
  print_vector(out, "  C_n^b (m_E^n + m_A^n)", r.total_field_b, 8, "uT");
  print_matrix(out, "  I_3 + M_m", r.soft_iron_factor, 9);
  print_vector(out, "  m_m^b, eq. (6.9)", r.magnetometer_b, 8, "uT");

  out << "\nMAGNETIC HEADING\n";
  print_angle(out, "  measured roll", r.roll_measured_rad);
  print_angle(out, "  measured pitch", r.pitch_measured_rad);
  out << fmt::format("{:<44}{:>16} uT\n", "  -m_y cos(phi) + m_z sin(phi)", fixed(r.heading_y, 8));
  out << fmt::format("{:<44}{:>16} uT\n", "  m_x cos(th) + m_y sin(phi) sin(th) + ...", fixed(r.heading_x, 8));
  print_angle(out, "  magnetic heading psi_mb, eq. (6.6)", r.magnetic_heading_rad);

  out << "\nTRUE HEADING\n";
  print_angle(out, "  database declination", r.declination_used_rad);
  print_angle(out, "  true heading psi_nb, eq. (6.7)", r.true_heading_rad);
  print_angle(out, "  heading error (measured - true)", r.heading_error_rad);
}

// Prints the result; returns the exit code.
int report(Context& ctx, const Scenario& s, bool json, const std::string& title) {
  const ScenarioResult r = run_scenario(s);
  if (!r.heading_defined) {
    ctx.err << "maghead: " << r.undefined_reason << '\n';
    return kExitUndetermined;
  }
  if (json) {
    write_json(ctx.out, scenario_result_json(r));
  } else {
    print_table(ctx.out, s, r, title);
  }
  return kExitOk;
}

}  // namespace

void register_scenario_commands(CLI::App& app, Context& ctx) {
  auto ex_json = std::make_shared<bool>(false);
  CLI::App* ex = app.add_subcommand("example", "Print Groves Example 6.1 (magnetic heading) step by step");
  ex->add_flag("--json", *ex_json, "Print one JSON object instead of the table");
  ex->callback([&ctx, ex_json] {
    ctx.exit_code = report(ctx, Scenario::example_6_1(), *ex_json,
                           "Groves Example 6.1: Magnetic Heading (angles in deg and rad, fields in uT)");
  });

  struct Opts {
    std::string file;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sc = app.add_subcommand("scenario", "Run the Example 6.1 chain on the inputs of a JSON scenario file");
  sc->add_option("file", o->file, "Scenario JSON file (schema: docs/scenario.md)")->required();
  sc->add_flag("--json", o->json, "Print one JSON object instead of the table");
  sc->callback([&ctx, o] {
    const Scenario s = load_scenario_file(o->file);
    ctx.exit_code = report(ctx, s, o->json, "Scenario " + o->file + " (angles in deg and rad, fields in uT)");
  });
}

}  // namespace maghead::cli
