// Fuzz target: the scenario schema reader and the chain behind it. Any input must give a Scenario or an
// InputError; a parsed scenario must run without NaN in a defined heading.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "maghead/error.hpp"
#include "maghead/json_input.hpp"
#include "maghead/scenario.hpp"
#include "maghead/scenario_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const maghead::Scenario s = maghead::scenario_from_json(maghead::parse_json_text(text, "fuzz.json"), "fuzz.json");
    const maghead::ScenarioResult r = maghead::run_scenario(s);
    // Finite inputs of bounded size give finite results; huge (but finite) inputs may overflow to inf, which the
    // heading_defined check must then catch.
    if (r.heading_defined && !std::isfinite(r.true_heading_rad)) std::abort();
  } catch (const maghead::InputError&) {
  }
  return 0;
}
