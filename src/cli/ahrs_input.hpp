#pragma once
// Internal: the reading side of `maghead ahrs` (cmd_ahrs.cpp): the input's columns, and the reader stage of the
// staged reader (staged_reader.hpp) -- split, parse, units, time checks, the gyro-unit consistency check and the
// per-row model positions -- filling batches of rows that the computing stage runs through the filter in order.
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "log_input.hpp"
#include "maghead/ahrs.hpp"
#include "maghead/calibration.hpp"
#include "maghead/reference_policy.hpp"
#include "maghead/sensor_check.hpp"

namespace maghead::cli {

inline constexpr std::array<std::string_view, 14> kAhrsRoles = {
    "t_s", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz", "lat_deg", "lon_deg", "height_km", "date"};

struct AhrsLayout {
  std::optional<std::size_t> t;
  std::array<std::size_t, 3> g{}, a{};
  std::optional<std::array<std::size_t, 3>> m;
  std::optional<std::size_t> lat, lon, height, date;  // per-row position and date (all of lat, lon, date)
  Passthrough pass;
};

/// The columns; `outputs`: the output's own column names (pass-through columns clashing with them are renamed).
AhrsLayout find_ahrs_layout(const LogInput& in, std::span<const std::string_view> outputs);

/// One row as read: the sample, or why it is bad; its text before the results (t_s and the passed-through
/// fields, each followed by a comma) is [text_begin, text_end) of AhrsBatch::text.
struct AhrsRow {
  AhrsSample sample;
  bool good = false;
  bool new_point = false;  // a new model position starts at this row
  ModelPoint point;
  std::size_t line = 0, reason = 0;  // reason: index into AhrsBatch::reasons (bad rows)
  std::size_t text_begin = 0, text_end = 0;
};

struct AhrsBatch {
  std::vector<AhrsRow> rows;
  std::string text;
  std::vector<std::string> reasons;
  bool unit_pending = false;  // the gyro-unit / magnetometer-axes check had no verdicts yet after this batch
  void clear() {
    rows.clear();
    text.clear();
    reasons.clear();
  }
};

class AhrsReader {
 public:
  struct Config {
    bool gyro_deg_s = false;              // --gyro-unit deg/s
    std::optional<double> rate_hz;        // without a t_s column
    double height_km = 0.0;               // without a height_km column
    std::optional<double> calibration_F;  // the calibration's field_magnitude (its fit is checked)
    MagCalibration calibration;
    Mat3 C_s_m = Mat3::Identity();  // --mag-axes: the magnetometer into sensor axes (the checks see it mapped)
    bool text = true;               // keep the rows' text (the output is written)
    bool unit_check = true;
    std::size_t batch_rows = 1024;  // rows per batch (1 for a live input)
  };
  AhrsReader(LogInput& in, const AhrsLayout& layout, Config config, ReferencePolicy& refs);

  /// The reader stage: refills b; false at the end of the input (b empty). Throws InputError for a gyro in the
  /// wrong unit or a calibration that does not fit (the rows of b before it are kept).
  bool fill(AhrsBatch& b);
  /// The accelerometer unit detected from the first good row: "m/s^2" or "g" ("" before).
  const char* acc_unit() const;
  SensorCheck::Verdict unit_verdict() const { return check_.verdict(); }

 private:
  bool read_row(AhrsRow& r);
  void checks(const AhrsRow& r);

  LogInput& in_;
  const AhrsLayout& L_;
  Config c_;
  ReferencePolicy& refs_;
  SensorCheck check_;
  std::string reason_;
  double gyro_scale_ = 1.0, acc_scale_ = 0.0;  // acc_scale_ 0: not yet detected
  std::optional<double> t_prev_;
  std::size_t index_ = 0;
  bool calibration_checked_ = false;
};

}  // namespace maghead::cli
