#pragma once
/// @file types.hpp
/// Vector and matrix types used across the API (Eigen, fixed size, double precision).
#include <Eigen/Dense>

namespace maghead {
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
}  // namespace maghead
