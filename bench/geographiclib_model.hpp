#pragma once
// Bench helper: writes a maghead model (one epoch + secular variation) in GeographicLib's magnetic-model format,
// NAME.wmm (text metadata, "WMMF-1") and NAME.wmm.cof (8-byte ID, then for the main field and its rate:
// int32 N, int32 M, cosine coefficients column-major (m = 0: n = 0..N; m = 1: n = 1..N; ...), sine
// coefficients for m >= 1; little-endian doubles). GeographicLib's sum is B = -a grad sum (a/r)^(n+1) (C cos +
// S sin) P_n^m with Schmidt normalisation, so C = g and S = h.
#include <string>

#include "maghead/geomag/model.hpp"

namespace maghead::bench {

/// Writes `dir`/`name`.wmm and .wmm.cof. Throws std::runtime_error for a model with more than one epoch.
void write_geographiclib_model(const geomag::ModelData& d, const std::string& dir, const std::string& name);

}  // namespace maghead::bench
