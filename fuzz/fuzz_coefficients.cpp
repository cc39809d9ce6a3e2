// Fuzz target: the NOAA .COF and IAGA igrfNNcoeffs.txt readers. The first byte picks the reader; any input must
// give a model or an InputError, and a model that was read must build and evaluate without a crash.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/model.hpp"
#include "maghead/geomag/readers.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool iaga = (data[0] & 1u) != 0;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data + 1), size - 1));
  try {
    const maghead::geomag::ModelData d =
        iaga ? maghead::geomag::read_igrf_table(in, "fuzz.txt") : maghead::geomag::read_cof(in, "fuzz.cof");
    // Building the model and evaluating it once must not crash (values from absurd coefficients may overflow).
    const maghead::geomag::Model m(d);
    (void)maghead::geomag::evaluate(m, 45.0, 10.0, 0.0, m.valid_from_yr());
  } catch (const maghead::InputError&) {
  }
  return 0;
}
