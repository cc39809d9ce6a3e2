#pragma once
/// @file calibration_io.hpp
/// The calibration file: the JSON that `maghead calibrate` writes and `maghead heading` and the library load.
///
/// Required: `hard_iron` (3-vector b_m, unit of the magnetometer data) and `soft_iron` (3x3 rows, W = I_3 + M_m)
/// or `correction` (3x3 rows, W^-1); if both are present they must agree (|W C - I| < 1e-6).
/// `field_magnitude` (optional, > 0): the field norm of the calibrated data, in the data's unit (the reference F of
/// the fit, or the fitted F); `maghead heading` uses it as the reference of its `norm` check.
/// Informative (type-checked, otherwise ignored): `method`, `residual_rms`, `fit_error_percent`,
/// `coverage`, `condition_number`, `samples_used`, `status`, `notes`, `model`, `heading_error_deg`, `unit`,
/// `raw_residual_rms`, `outliers`, `repeated_rows_removed`, `heading_error_residual_deg`,
/// `heading_error_parameters_deg`, `covariance_blocks`, `model_selection`, `reason`, `hard_iron_sigma`,
/// `soft_iron_sigma`, `consistency`, `deviation`.
/// Any other key is an error.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "maghead/sensor_model.hpp"

namespace maghead {

/// A calibration file's contents that the library uses.
struct CalibrationFile {
  MagCalibration calibration;
  std::optional<double> field_magnitude;  ///< norm of the calibrated field, data unit
  /// The magnetometer axes `calibrate` found the dip steadiest with (its hint, key mag_axes_fit), as a canonical
  /// --mag-axes spec; nullopt when the file has none. Informative: the caller's mapping is used as given.
  std::optional<std::string> mag_axes_fit;
};

/// Reads a calibration file with its field magnitude. Throws InputError naming the file and key.
CalibrationFile read_calibration_file(const std::string& path);
CalibrationFile calibration_file_from_json(const nlohmann::json& j, const std::string& source);

/// Reads a calibration from a parsed JSON document; `source` names it in messages. Throws InputError.
MagCalibration calibration_from_json(const nlohmann::json& j, const std::string& source);
/// Reads a calibration file. Throws InputError naming the file and key.
MagCalibration load_calibration_file(const std::string& path);
/// The required keys (`hard_iron`, `soft_iron`, `correction`) of a calibration as JSON.
nlohmann::json calibration_core_json(const MagCalibration& cal);

}  // namespace maghead
