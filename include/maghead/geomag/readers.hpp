#pragma once
/// @file readers.hpp
/// Readers of published coefficient files. Every malformed file throws InputError "file:line: reason".
///
/// NOAA .COF (WMM, WMMHR, any degree): a header "epoch name [release-date]" split on white space, then rows
///   "n m g h gdot hdot" in the order n = 1..N, m = 0..n, then a terminator line of 9s. Validity: epoch to epoch+5.
/// IAGA igrfNNcoeffs.txt: '#' comments, a "c/s deg ord ..." line, a "g/h n m <epochs...> <SV column>" line, then
///   rows "g|h n m values...", g before h, n = 1..N, m = 0..n. Validity: first epoch to last epoch + 5.
#include <istream>
#include <string>

#include "maghead/geomag/model.hpp"

namespace maghead::geomag {

ModelData read_cof(std::istream& in, const std::string& source);
ModelData read_igrf_table(std::istream& in, const std::string& source);

/// Reads a file in either format (an IAGA table starts with '#' or "c/s"). Throws InputError if unreadable.
ModelData read_model_file(const std::string& path);

}  // namespace maghead::geomag
