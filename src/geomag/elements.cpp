// Magnetic elements, rates, uncertainty and zone from the NED vector.
#include "maghead/geomag/elements.hpp"

#include <cmath>

#include "maghead/conventions.hpp"

namespace maghead::geomag {

Zone zone_of(double H_nT) noexcept {
  if (H_nT <= kBlackoutH_nT) return Zone::blackout;
  if (H_nT <= kCautionH_nT) return Zone::caution;
  return Zone::ok;
}

Uncertainty uncertainty_of(const ErrorModel& e, double H_nT) noexcept {
  Uncertainty u;
  u.available = true;
  u.X_nT = e.X_nT;
  u.Y_nT = e.Y_nT;
  u.Z_nT = e.Z_nT;
  u.H_nT = e.H_nT;
  u.F_nT = e.F_nT;
  u.I_deg = e.I_deg;
  const double h = e.D_H_nT_deg / H_nT;  // H > 0 except exactly at a magnetic pole (then +inf, capped below)
  u.D_deg = std::isfinite(h) ? std::sqrt(e.D0_deg * e.D0_deg + h * h) : 180.0;
  if (u.D_deg > 180.0) u.D_deg = 180.0;
  return u;
}

FieldPoint to_elements(const NedFieldRate& f, double lat_deg, double lon_deg,
                       const std::optional<ErrorModel>& error_model) noexcept {
  FieldPoint p;
  p.X_nT = f.X_nT;
  p.Y_nT = f.Y_nT;
  p.Z_nT = f.Z_nT;
  const double H2 = f.X_nT * f.X_nT + f.Y_nT * f.Y_nT;
  p.H_nT = std::sqrt(H2);
  const double F2 = H2 + f.Z_nT * f.Z_nT;
  p.F_nT = std::sqrt(F2);
  p.I_deg = rad_to_deg(std::atan2(f.Z_nT, p.H_nT));
  p.D_deg = rad_to_deg(std::atan2(f.Y_nT, f.X_nT));
  p.Xdot_nT_per_yr = f.Xdot_nT_per_yr;
  p.Ydot_nT_per_yr = f.Ydot_nT_per_yr;
  p.Zdot_nT_per_yr = f.Zdot_nT_per_yr;
  const double xy_dot = f.X_nT * f.Xdot_nT_per_yr + f.Y_nT * f.Ydot_nT_per_yr;
  if (p.H_nT > 0.0) {
    p.Hdot_nT_per_yr = xy_dot / p.H_nT;
    p.Ddot_deg_per_yr = rad_to_deg((f.X_nT * f.Ydot_nT_per_yr - f.Y_nT * f.Xdot_nT_per_yr) / H2);
  }
  if (p.F_nT > 0.0) {
    p.Fdot_nT_per_yr = (xy_dot + f.Z_nT * f.Zdot_nT_per_yr) / p.F_nT;
    p.Idot_deg_per_yr = rad_to_deg((p.H_nT * f.Zdot_nT_per_yr - f.Z_nT * p.Hdot_nT_per_yr) / F2);
  }
  if (lat_deg >= kGridVariationLat_deg) {
    p.GV_deg = wrap_difference_deg(p.D_deg - lon_deg);
  } else if (lat_deg <= -kGridVariationLat_deg) {
    p.GV_deg = wrap_difference_deg(p.D_deg + lon_deg);
  }
  if (error_model) p.uncertainty = uncertainty_of(*error_model, p.H_nT);
  p.zone = zone_of(p.H_nT);
  return p;
}

}  // namespace maghead::geomag
