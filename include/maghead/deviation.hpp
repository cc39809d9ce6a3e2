#pragma once
/// @file deviation.hpp
/// The classic compass deviation curve (Groves 6.1.1; the swing of a marine or vehicle compass):
///
///     delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi
///
/// B, C come from the horizontal hard iron, D, E from the horizontal soft iron, A from a misalignment. Used by the
/// error budget's yaw sweep (budget.hpp) and by the level-swing calibration (calibration.hpp).
#include <span>

namespace maghead {

/// Coefficients of delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi (rad).
struct DeviationCurve {
  double A_rad = 0.0, B_rad = 0.0, C_rad = 0.0, D_rad = 0.0, E_rad = 0.0;
  double rms_residual_rad = 0.0;  ///< RMS of delta - fit over the points
};

/// Least-squares fit (QR) of the deviation curve to points (psi_rad[i], delta_rad[i]). Needs at least 5 points at
/// distinct headings spanning the circle; throws InputError("deviation fit: ...") otherwise.
DeviationCurve fit_deviation_curve(std::span<const double> psi_rad, std::span<const double> delta_rad);

/// delta(psi) of the curve, rad.
double deviation_at(const DeviationCurve& d, double psi_rad) noexcept;

}  // namespace maghead
