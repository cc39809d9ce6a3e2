#pragma once
/// @file column_names.hpp
/// The roles of a log's columns (gx, gy, gz, ax, ay, az, mx, my, mz, t_s) found by the names loggers give them
/// ("Gyroscope X (deg/s)", "acc_z [m/s^2]", "mag_y_uT", "Time (s)"): the CLI's log input and the Python package's
/// plot input read such files without a --columns mapping.
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace maghead {

/// canonical name -> header name in the file.
using ColumnMap = std::map<std::string, std::string, std::less<>>;

/// Parses "mx=Magnetometer X (uT),my=Magnetometer Y (uT)" (the --columns option). Throws InputError ("--columns:
/// ...") for an entry without '=', an empty side, or a canonical name given twice.
ColumnMap parse_column_map(std::string_view spec);

/// A column role found by its header name (recognise_columns).
struct RecognisedColumn {
  std::string role, header;
};

/// The roles among `roles` that neither `map` nor the role's own name finds in `header`, found by the common ways
/// loggers name their columns: SENSOR, an optional separator (space, _, ., -), the axis x, y or z, and an optional
/// unit, in brackets ("Gyroscope X (deg/s)", "acc_z [m/s^2]") or as a suffix of unit words ("gyr_x_rad_s",
/// "mag_y_uT"), case ignored. SENSOR: gyr, gyro, gyroscope (gx, gy, gz); acc, accel, accelerometer, acceleration
/// (ax, ay, az); mag, magn, magnetometer (mx, my, mz). t_s: t, time or timestamp in seconds ("time_s", "Time (s)";
/// a time in another unit or without one is not taken). A role is taken only when exactly one header name fits it
/// and no other role reads that column.
std::vector<RecognisedColumn> recognise_columns(const std::vector<std::string>& header, const ColumnMap& map,
                                                std::span<const std::string_view> roles);

/// The angular-rate unit a header name states: "deg/s" (deg/s, deg_s, dps), "rad/s" (rad/s, rad_s), or none.
std::optional<std::string> rate_unit_in_name(std::string_view header);

}  // namespace maghead
