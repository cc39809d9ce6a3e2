// Bench helper: maghead coefficients -> GeographicLib .wmm / .wmm.cof (see the header).
#include "geographiclib_model.hpp"

#include <fmt/format.h>

#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace maghead::bench {

namespace {

constexpr const char* kId = "MAGHEAD1";  // GeographicLib requires an 8-character ID

void write_int(std::ofstream& out, std::int32_t v) { out.write(reinterpret_cast<const char*>(&v), sizeof v); }
void write_doubles(std::ofstream& out, const std::vector<double>& v) {
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(double)));
}

// One coefficient set: `rate` selects (gdot, hdot) instead of (g, h).
void write_set(std::ofstream& out, const geomag::ModelData& d, bool rate) {
  const int N = d.degree;
  std::vector<double> C, S;
  for (int m = 0; m <= N; ++m) {
    for (int n = m; n <= N; ++n) {
      double c = 0, s = 0;
      for (const auto& t : d.epoch_terms.back()) {
        if (t.n == n && t.m == m) {
          c = rate ? t.gdot : t.g;
          s = rate ? t.hdot : t.h;
        }
      }
      C.push_back(c);
      if (m > 0) S.push_back(s);
    }
  }
  write_int(out, N);
  write_int(out, N);
  write_doubles(out, C);
  write_doubles(out, S);
}

}  // namespace

void write_geographiclib_model(const geomag::ModelData& d, const std::string& dir, const std::string& name) {
  if (d.epochs_yr.size() != 1) throw std::runtime_error("write_geographiclib_model: single-epoch models only");
  const std::string base = dir + "/" + name + ".wmm";
  std::ofstream meta(base);
  meta << fmt::format(
      "WMMF-1\nName {}\nDescription {} converted by maghead's bench helper\nRadius 6371200\nType Linear\n"
      "Epoch {}\nDeltaEpoch 5\nNumModels 1\nMinTime {}\nMaxTime {}\nMinHeight -10000\nMaxHeight 1000000\n"
      "Normalization Schmidt\nByteOrder Little\nID {}\n",
      name, d.name, d.epochs_yr[0], d.valid_from_yr, d.valid_to_yr, kId);
  std::ofstream cof(base + ".cof", std::ios::binary);
  cof.write(kId, 8);
  write_set(cof, d, false);
  write_set(cof, d, true);
  if (!meta || !cof) throw std::runtime_error("write_geographiclib_model: cannot write " + base);
}

}  // namespace maghead::bench
