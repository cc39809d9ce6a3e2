// Minimal consumer of the installed library: Example 6.1 and the built-in WMM2025 through the public API.
#include <cmath>
#include <cstdio>

#include "maghead/maghead.hpp"

int main() {
  const maghead::ScenarioResult r = maghead::run_scenario(maghead::Scenario::example_6_1());
  const double error_deg = maghead::rad_to_deg(r.heading_error_rad);
  std::printf("Example 6.1 heading error: %.9f deg\n", error_deg);

  // The embedded model needs no data files: WMM2025 report test point (2025.0, 80 N, 0 E, 0 km): D = 1.28 deg.
  const auto wmm = maghead::geomag::resolve_model("wmm2025");
  const maghead::geomag::FieldPoint p = maghead::geomag::evaluate(*wmm, 80.0, 0.0, 0.0, 2025.0);
  std::printf("WMM2025 at 80N 0E, 2025.0: D = %.2f deg, F = %.1f nT\n", p.D_deg, p.F_nT);

  // The seed's figure is 4.644700992 deg; the report's D is printed to 0.01 deg and F to 0.1 nT (55178.5).
  const bool ok =
      std::abs(error_deg - 4.644700992) < 1e-9 && std::abs(p.D_deg - 1.28) < 0.005 && std::abs(p.F_nT - 55178.5) < 0.05;
  return ok ? 0 : 1;
}
