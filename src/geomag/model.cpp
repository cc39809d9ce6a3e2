// Model: epochs, intervals and time handling.
#include "maghead/geomag/model.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "maghead/error.hpp"

namespace maghead::geomag {

namespace {

void fail(const ModelData& d, const std::string& reason) { throw InputError(d.name + ": " + reason); }

void check(const ModelData& d) {
  if (d.degree < 1) fail(d, "degree must be at least 1");
  if (d.epochs_yr.empty()) fail(d, "no epochs");
  if (d.epoch_terms.size() != d.epochs_yr.size()) fail(d, "one coefficient set per epoch expected");
  for (std::size_t k = 0; k < d.epochs_yr.size(); ++k) {
    if (!std::isfinite(d.epochs_yr[k]) || (k > 0 && !(d.epochs_yr[k] > d.epochs_yr[k - 1])))
      fail(d, "epochs must be finite and increasing");
    for (const GaussTerm& t : d.epoch_terms[k])
      if (t.n < 1 || t.n > d.degree || t.m < 0 || t.m > t.n) fail(d, "term (n, m) outside the degree");
  }
  if (!(d.valid_from_yr <= d.valid_to_yr)) fail(d, "validity range is empty");
}

// Terms of the interval that starts at epoch k: main field at e_k and the rate to e_(k+1) (or the published SV).
std::vector<GaussTerm> interval_terms(const ModelData& d, std::size_t k) {
  std::vector<GaussTerm> out = d.epoch_terms[k];
  if (k + 1 == d.epochs_yr.size()) return out;
  const double span = d.epochs_yr[k + 1] - d.epochs_yr[k];
  for (GaussTerm& t : out) t.gdot = t.hdot = 0.0;
  for (const GaussTerm& next : d.epoch_terms[k + 1]) {
    auto it = std::find_if(out.begin(), out.end(), [&](const GaussTerm& t) { return t.n == next.n && t.m == next.m; });
    if (it == out.end()) it = out.insert(out.end(), GaussTerm{next.n, next.m, 0, 0, 0, 0});
    it->gdot = (next.g - it->g) / span;
    it->hdot = (next.h - it->h) / span;
  }
  for (GaussTerm& t : out) {  // terms present at e_k but absent at e_(k+1) decay to zero
    const bool in_next = std::any_of(d.epoch_terms[k + 1].begin(), d.epoch_terms[k + 1].end(),
                                     [&](const GaussTerm& x) { return x.n == t.n && x.m == t.m; });
    if (!in_next) {
      t.gdot = -t.g / span;
      t.hdot = -t.h / span;
    }
  }
  return out;
}

}  // namespace

Model::Model(ModelData data) : data_(std::move(data)) {
  check(data_);
  intervals_.reserve(data_.epochs_yr.size());
  for (std::size_t k = 0; k < data_.epochs_yr.size(); ++k)
    intervals_.push_back(Interval{data_.epochs_yr[k], Engine(data_.degree, interval_terms(data_, k))});
}

const Model::Interval& Model::interval(double decimal_year) const {
  const auto& e = data_.epochs_yr;
  const auto after = std::upper_bound(e.begin(), e.end(), decimal_year);  // first epoch > t
  const std::size_t k = after == e.begin() ? 0 : static_cast<std::size_t>(after - e.begin()) - 1;
  return intervals_[k];
}

NedFieldRate Model::field(double lat_rad, double lon_rad, double height_km, double decimal_year) const {
  const Interval& iv = interval(decimal_year);
  return iv.engine.evaluate(to_spherical(lat_rad, height_km), lon_rad, decimal_year - iv.epoch_yr);
}

LatitudeCircle Model::circle(double lat_rad, double height_km, double decimal_year) const {
  const Interval& iv = interval(decimal_year);
  LatitudeCircle c;
  iv.engine.column_sums(to_spherical(lat_rad, height_km), c.sums_);
  c.dt_yr_ = decimal_year - iv.epoch_yr;
  return c;
}

NedFieldRate LatitudeCircle::at(double lon_rad) const noexcept {
  return Engine::combine(sums_, std::cos(lon_rad), std::sin(lon_rad), dt_yr_);
}

}  // namespace maghead::geomag
