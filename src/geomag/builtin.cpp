// The built-in models: generated tables plus the published error models.
#include "builtin.hpp"

#include <map>
#include <mutex>

#include "tables/builtin_table.hpp"

namespace maghead::geomag {

namespace tables {

ModelData to_model_data(const BuiltinTable& t) {
  ModelData d;
  d.name = t.name;
  d.degree = t.degree;
  d.epochs_yr.assign(t.epochs_yr, t.epochs_yr + t.n_epochs);
  const std::size_t n_terms = term_count(t.degree);
  for (std::size_t k = 0; k < t.n_epochs; ++k) {
    std::vector<GaussTerm> terms;
    terms.reserve(n_terms);
    const double* gh = t.gh_nT + 2 * k * n_terms;
    std::size_t i = 0;
    for (int n = 1; n <= t.degree; ++n) {
      for (int m = 0; m <= n; ++m, ++i) {
        GaussTerm g{n, m, gh[2 * i], gh[2 * i + 1], 0, 0};
        if (k + 1 == t.n_epochs) {
          g.gdot = t.sv_nT_per_yr[2 * i];
          g.hdot = t.sv_nT_per_yr[2 * i + 1];
        }
        terms.push_back(g);
      }
    }
    d.epoch_terms.push_back(std::move(terms));
  }
  d.valid_from_yr = t.valid_from_yr;
  d.valid_to_yr = t.valid_to_yr;
  return d;
}

}  // namespace tables

namespace {

// 1-sigma error models published with the models (WMM2025 and WMMHR2025 technical reports, table of
// uncertainties): X, Y, Z, H, F in nT, I in deg; D sigma = sqrt(D0^2 + (D_H / H)^2) deg.
constexpr ErrorModel kWmm2025Error{137, 89, 141, 133, 138, 0.20, 0.26, 5417};
constexpr ErrorModel kWmmhr2025Error{135, 85, 134, 130, 134, 0.19, 0.25, 5205};

struct Entry {
  const tables::BuiltinTable* table;
  std::optional<ErrorModel> error;
};

const std::map<std::string, Entry, std::less<>>& entries() {
  static const std::map<std::string, Entry, std::less<>> e{
      {"wmm2025", {&tables::kWmm2025, kWmm2025Error}},
      {"wmmhr2025", {&tables::kWmmhr2025, kWmmhr2025Error}},
      {"igrf14", {&tables::kIgrf14, std::nullopt}},
  };
  return e;
}

}  // namespace

std::vector<std::string> builtin_names() {
  std::vector<std::string> out;
  for (const auto& [name, entry] : entries()) out.push_back(name);
  return out;
}

std::shared_ptr<const Model> builtin_model(std::string_view name) {
  const auto it = entries().find(name);
  if (it == entries().end()) return nullptr;
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const Model>, std::less<>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[it->first];
  if (!slot) {
    ModelData d = tables::to_model_data(*it->second.table);
    d.error_model = it->second.error;
    slot = std::make_shared<const Model>(std::move(d));
  }
  return slot;
}

}  // namespace maghead::geomag
