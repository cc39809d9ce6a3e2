#pragma once
/// @file axes.hpp
/// Mapping of a sensor's axes to the body frame (forward-right-down, see conventions.hpp).
///
/// A spec names, for each body axis in the order forward, right, down, the sensor axis that points that way, with a
/// sign: `x,-y,-z` means  b_x = s_x, b_y = -s_y, b_z = -s_z.  The result is the matrix C_b_s (v_b = C_b_s v_s), a
/// signed permutation; only proper rotations are accepted (each sensor axis used once, det(C_b_s) = +1), because a
/// reflection would mirror the heading (clockwise becomes anticlockwise).
///
/// Common cases (the sensor frame is what the datasheet or the board silkscreen shows):
/// | sensor axes (x, y, z)                     | name        | spec      |
/// |-------------------------------------------|-------------|-----------|
/// | forward, right, down                      | FRD (= body)| `x,y,z`   |
/// | forward, left, up (ROS base_link, NWU)    | FLU         | `x,-y,-z` |
/// | right, forward, up (z-up board, y ahead)  | RFU ("ENU") | `y,x,-z`  |
/// | backward, left, down (board turned 180 deg)| BLD        | `-x,-y,z` |
/// "ENU sensor" means a board whose axes are x right, y forward, z up when it lies flat with y pointing ahead (the
/// axes are east-north-up when the board faces north): spec `y,x,-z`. For x forward it is FLU: `x,-y,-z`.
/// A z-up board lying flat has its accelerometer reading +g on z at rest (specific force points up); after the
/// mapping the body z axis points down and f_b = C_b_n (0, 0, -g) as levelling expects (heading.hpp).
/// Whichever sensor axis is mapped to body x is the axis whose heading is reported.
#include <array>
#include <string>
#include <string_view>

#include "maghead/types.hpp"

namespace maghead {

/// A parsed, validated axis mapping.
struct SensorAxes {
  Mat3 C_b_s = Mat3::Identity();  ///< sensor-to-body rotation: v_b = C_b_s v_s (entries 0 and +/-1)
  std::string spec = "x,y,z";     ///< the canonical spec ("x,-y,-z"), for messages and summaries
};

/// Parses a spec of three comma-separated items `[+|-]x|y|z` (spaces allowed, case-insensitive). Throws InputError
/// "sensor axes 'SPEC': reason" when an item is malformed, a sensor axis is used twice, or the mapping is a
/// reflection (det = -1).
SensorAxes parse_sensor_axes(std::string_view spec);

/// A magnetometer whose axes are not those of the gyro and accelerometer (a separate chip in the package or on the
/// board: the AK8963 in the MPU-9250, the AK09916 in the ICM-20948). A spec names, for each sensor axis in the
/// order x, y, z (the gyro's and accelerometer's), the magnetometer axis that points that way, with a sign:
/// `y,x,-z` means  s_x = m_y, s_y = m_x, s_z = -m_z  (the MPU-9250's datasheet axes); `x,-y,-z` the ICM-20948's.
/// v_s = C_s_m v_m. Reflections are accepted: the mapping describes how a chip reports its readings, and a
/// magnetometer that reports one axis reversed is a reflection of the IMU's frame.
/// A calibration (hard and soft iron) stays in the magnetometer's own axes, the axes of its columns: a fit of the
/// raw readings holds whatever the mapping.
struct MagAxes {
  Mat3 C_s_m = Mat3::Identity();  ///< magnetometer-to-sensor mapping: v_s = C_s_m v_m (entries 0 and +/-1)
  std::string spec = "x,y,z";     ///< the canonical spec, for messages and summaries
};

/// Parses a magnetometer-axes spec (the same item syntax as parse_sensor_axes). Throws InputError
/// "magnetometer axes 'SPEC': reason" when an item is malformed or a magnetometer axis is used twice.
MagAxes parse_mag_axes(std::string_view spec);

/// The spec of a signed permutation C ("x,-y,-z": for each row, the column's axis with its sign).
std::string axis_mapping_spec(const Mat3& C);

/// The 24 rotations among the signed permutations (the rotation group of the cube), the identity first: the
/// mappings between axes that keep a frame right-handed. The other 24 signed permutations are their negatives.
const std::array<Mat3, 24>& axis_rotations() noexcept;

/// True when C is a signed permutation (each row and column one entry +/-1, the others 0): what the parsers make.
bool is_axis_mapping(const Mat3& C) noexcept;

}  // namespace maghead
