#pragma once
// Internal: levelling of magnetometer samples with a down direction per sample (accelerometer or roll/pitch),
// shared by the horizontal (level-swing) calibration and the consistency check.
#include <span>
#include <vector>

#include "maghead/types.hpp"

namespace maghead::calib {

/// T (rows e1, e2, e3): e3 the mean down direction, e1 the body x axis projected on the plane across it (the body
/// y axis when x is nearly vertical), e2 = e3 x e1. T v is v in the levelled frame of the mean attitude, forward
/// along the body's x axis (right-handed; for a forward-right-down body level, T = I).
Mat3 mean_level_frame(std::span<const Vec3> down_b);

/// R T with R the smallest rotation taking T d / |d| to (0, 0, 1): the levelling of a sample whose down direction
/// is d (body axes).
Mat3 level_rotation(const Mat3& T, const Vec3& down_b);

/// Magnetic heading of a levelled vector l (forward, right, down): atan2(-l_y, l_x), rad.
double levelled_heading(const Vec3& l) noexcept;

/// Angles (rad) between each down_b[i] and the mean down direction.
std::vector<double> tilt_from_mean(std::span<const Vec3> down_b);

/// The p-quantile (0..1, nearest rank) of v; reorders v; 0 for none.
double quantile(std::vector<double>& v, double p);

}  // namespace maghead::calib
