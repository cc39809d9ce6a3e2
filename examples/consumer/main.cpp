// Minimal consumer of the installed library: Example 6.1 through the public API.
#include <cmath>
#include <cstdio>

#include "maghead/maghead.hpp"

int main() {
  const maghead::ScenarioResult r = maghead::run_scenario(maghead::Scenario::example_6_1());
  const double error_deg = maghead::rad_to_deg(r.heading_error_rad);
  std::printf("Example 6.1 heading error: %.9f deg\n", error_deg);
  // The seed's figure is 4.644700992 deg.
  return std::abs(error_deg - 4.644700992) < 1e-9 ? 0 : 1;
}
