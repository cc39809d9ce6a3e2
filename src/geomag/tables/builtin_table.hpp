#pragma once
// Internal: the layout of the generated coefficient tables (src/geomag/tables/*.cpp, written by
// tools/geomag_tables from the published files; see data/README.md).
#include <cstddef>

#include "maghead/geomag/model.hpp"

namespace maghead::geomag::tables {

/// Coefficients of a built-in model. Terms are in the order n = 1..degree, m = 0..n.
struct BuiltinTable {
  const char* name;        ///< built-in name, e.g. "wmm2025"
  const char* source;      ///< the published file the table was generated from
  int degree;
  std::size_t n_epochs;
  const double* epochs_yr;  ///< n_epochs decimal years
  const double* gh_nT;      ///< n_epochs * n_terms pairs (g, h)
  const double* sv_nT_per_yr;  ///< n_terms pairs (gdot, hdot) after the last epoch
  double valid_from_yr, valid_to_yr;
};

inline std::size_t term_count(int degree) { return static_cast<std::size_t>(degree * (degree + 3) / 2); }

extern const BuiltinTable kWmm2025;
extern const BuiltinTable kWmmhr2025;
extern const BuiltinTable kIgrf14;

/// The table as model data (without error model).
ModelData to_model_data(const BuiltinTable& t);

}  // namespace maghead::geomag::tables
