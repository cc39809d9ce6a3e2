#pragma once
/// @file calibration_io.hpp
/// The calibration file: the JSON that `maghead calibrate` writes and `maghead heading` and the library load.
///
/// Required: `hard_iron` (3-vector b_m, unit of the magnetometer data) and `soft_iron` (3x3 rows, W = I_3 + M_m)
/// or `correction` (3x3 rows, W^-1); if both are present they must agree (|W C - I| < 1e-6).
/// Informative (type-checked, otherwise ignored): `field_magnitude`, `method`, `residual_rms`, `fit_error_percent`,
/// `coverage`, `condition_number`, `samples_used`, `status`, `notes`, `model`, `heading_error_deg`, `unit`,
/// `raw_residual_rms`, `outliers`, `repeated_rows_removed`.
/// Any other key is an error.
#include <nlohmann/json.hpp>
#include <string>

#include "maghead/sensor_model.hpp"

namespace maghead {

/// Reads a calibration from a parsed JSON document; `source` names it in messages. Throws InputError.
MagCalibration calibration_from_json(const nlohmann::json& j, const std::string& source);
/// Reads a calibration file. Throws InputError naming the file and key.
MagCalibration load_calibration_file(const std::string& path);
/// The required keys (`hard_iron`, `soft_iron`, `correction`) of a calibration as JSON.
nlohmann::json calibration_core_json(const MagCalibration& cal);

}  // namespace maghead
