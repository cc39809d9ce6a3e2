#pragma once
/// @file model.hpp
/// A geomagnetic model: Gauss coefficients at one or more epochs, time handling, validity and error model.
///
/// Time: between epochs e_k <= t < e_(k+1) the coefficients are linear in time (IGRF); from the last epoch on they
/// follow the published secular variation (WMM, IGRF after its last epoch). Before the first epoch the first
/// interval is extended (only reached with extrapolation).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "maghead/geomag/engine.hpp"

namespace maghead::geomag {

/// The published 1-sigma error model of the WMM family (nT, deg). sigma_D = sqrt(D0^2 + (D_H / H)^2) deg.
struct ErrorModel {
  double X_nT = 0, Y_nT = 0, Z_nT = 0, H_nT = 0, F_nT = 0, I_deg = 0;
  double D0_deg = 0;      ///< constant part of the declination sigma
  double D_H_nT_deg = 0;  ///< H-dependent part: (D_H / H) deg with H in nT
};

/// Everything a model file holds.
struct ModelData {
  std::string name;               ///< e.g. "wmm2025", "WMM-2020"
  int degree = 0;                 ///< maximum degree N
  std::vector<double> epochs_yr;  ///< ascending decimal years
  /// Per epoch: every (n, m) with g, h (nT). gdot, hdot (nT/yr) are read from the LAST epoch only: the secular
  /// variation after it.
  std::vector<std::vector<GaussTerm>> epoch_terms;
  double valid_from_yr = 0, valid_to_yr = 0;
  std::optional<ErrorModel> error_model;
};

/// The field of one latitude circle (same latitude, height and date): O(N) per longitude.
class LatitudeCircle {
 public:
  NedFieldRate at(double lon_rad) const noexcept;

 private:
  friend class Model;
  CircleSums sums_;
  double dt_yr_ = 0;
};

class Model {
 public:
  /// Checks the data (epochs ascending, one term list per epoch, degree >= 1, valid_from <= valid_to) and builds
  /// one engine per time interval. Throws InputError naming `data.name`.
  explicit Model(ModelData data);

  const std::string& name() const { return data_.name; }
  int degree() const { return data_.degree; }
  double valid_from_yr() const { return data_.valid_from_yr; }
  double valid_to_yr() const { return data_.valid_to_yr; }
  const std::vector<double>& epochs_yr() const { return data_.epochs_yr; }
  const std::optional<ErrorModel>& error_model() const { return data_.error_model; }
  const ModelData& data() const { return data_; }

  /// Field and rates in geodetic NED at WGS84 latitude/longitude (rad), height (km) and a decimal year.
  NedFieldRate field(double lat_rad, double lon_rad, double height_km, double decimal_year) const;

  /// The fast path for many longitudes on one latitude circle.
  LatitudeCircle circle(double lat_rad, double height_km, double decimal_year) const;

 private:
  struct Interval {
    double epoch_yr;
    Engine engine;
  };
  const Interval& interval(double decimal_year) const;

  ModelData data_;
  std::vector<Interval> intervals_;  // one per epoch: [e_k, e_(k+1)), the last one open-ended
};

}  // namespace maghead::geomag
