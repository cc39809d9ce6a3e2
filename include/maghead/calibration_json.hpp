#pragma once
/// @file calibration_json.hpp
/// A calibration result as the calibration file / `maghead calibrate --json` object (read back by
/// maghead/calibration_io.hpp).
#include <nlohmann/json.hpp>

#include "maghead/calibration.hpp"

namespace maghead {

/// The calibration file / `--json` object: the required keys of calibration_io.hpp when status is ok, and the
/// informative keys (method, status, quality figures, notes; reason and suggested_model when refused).
nlohmann::json calibration_result_json(const CalibrationResult& r);

/// A consistency check as the calibration file's `consistency` object.
nlohmann::json consistency_json(const ConsistencyCheck& k);

}  // namespace maghead
