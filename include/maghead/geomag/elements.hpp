#pragma once
/// @file elements.hpp
/// From the NED field vector and its rate to the magnetic elements, their rates, uncertainty and zone.
///
///   H = sqrt(X^2 + Y^2), F = sqrt(H^2 + Z^2), I = atan2(Z, H), D = atan2(Y, X),
///   Hdot = (X Xdot + Y Ydot) / H, Fdot = (X Xdot + Y Ydot + Z Zdot) / F,
///   Ddot = (X Ydot - Y Xdot) / H^2, Idot = (H Zdot - Z Hdot) / F^2 (rad/yr, reported in deg/yr),
///   GV = D - lon for lat >= 55 deg, D + lon for lat <= -55 deg (polar stereographic grid, WMM report), wrapped to
///   (-180, 180]; undefined elsewhere.
#include <optional>

#include "maghead/geomag.hpp"
#include "maghead/geomag/engine.hpp"
#include "maghead/geomag/model.hpp"

namespace maghead::geomag {

inline constexpr double kBlackoutH_nT = 2000.0;  ///< blackout where H <= this
inline constexpr double kCautionH_nT = 6000.0;   ///< caution where H <= this (and above the blackout)
inline constexpr double kGridVariationLat_deg = 55.0;

Zone zone_of(double H_nT) noexcept;

/// 1-sigma uncertainties at horizontal intensity H (nT).
Uncertainty uncertainty_of(const ErrorModel& e, double H_nT) noexcept;

/// The elements at geodetic latitude/longitude (deg, used for GV only).
FieldPoint to_elements(const NedFieldRate& f, double lat_deg, double lon_deg,
                       const std::optional<ErrorModel>& error_model) noexcept;

}  // namespace maghead::geomag
