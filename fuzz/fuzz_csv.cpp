// Fuzz target: the streaming CSV reader and the number parser. Header errors are InputErrors; every row must
// split without reading out of bounds; parsed numbers are finite when reported ok.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "maghead/csv.hpp"
#include "maghead/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    maghead::CsvReader csv(in, "fuzz.csv");
    (void)csv.find("mx");
    while (csv.next()) {
      for (const auto f : csv.fields()) {
        double x = 0.0;
        if (maghead::parse_number(f, x) == maghead::NumberStatus::ok && !std::isfinite(x)) std::abort();
      }
    }
  } catch (const maghead::InputError&) {
  }
  return 0;
}
