#pragma once
// Internal to src/ahrs: the output of a state, shared by the filter and the smoother.
#include <cstdint>

#include "maghead/ahrs.hpp"

namespace maghead::detail {

/// Output (Euler angles, headings, sigmas) of the attitude q_n_b with attitude-error covariance P_tt (NED, rad^2).
AhrsOutput ahrs_output(const Quat& q_n_b, const Mat3& P_tt, const Vec3& bias_b, double declination_rad,
                       std::uint32_t flags) noexcept;

}  // namespace maghead::detail
