// Fuzz target: the calibration file reader. Any input must give a usable calibration or an InputError.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "maghead/calibration_io.hpp"
#include "maghead/error.hpp"
#include "maghead/json_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const maghead::MagCalibration c =
        maghead::calibration_from_json(maghead::parse_json_text(text, "cal.json"), "cal.json");
    if (!c.W.allFinite() || !c.hard_iron_s.allFinite()) std::abort();
  } catch (const maghead::InputError&) {
  }
  return 0;
}
