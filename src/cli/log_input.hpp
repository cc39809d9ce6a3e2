#pragma once
// Internal: the one log-input module of the CLI (heading, calibrate, field --input; the coming ahrs). It opens
// --input ("-": standard input), reads the header, maps column roles to columns (--columns role=Header Name,
// checked against the command's roles), finds the pass-through columns, reads rows and values (with the
// huge-value guard), and reports bad rows in one format: "maghead: warning: FILE:LINE: REASON (ACTION)".
// No cmd_*.cpp drives CsvReader itself.
#include <cstddef>
#include <istream>
#include <memory>
#include <optional>
#include <ostream>
#include <span>
#include <streambuf>
#include <string>
#include <string_view>
#include <vector>

#include "columns.hpp"
#include "maghead/csv.hpp"
#include "maghead/types.hpp"

namespace maghead::cli {

/// Largest magnitude accepted for a sensor value: its square, summed over three axes and scaled by W^-1, must stay
/// finite (1.8e308). Beyond, the row is bad (kTooLarge), before it reaches an estimator.
inline constexpr double kMaxSensorValue = 1e150;
inline constexpr const char* kTooLarge = "values too large (beyond 1e150, the field norm would overflow)";

/// The pass-through columns of an output: input columns that play no role, renamed "input_NAME" when NAME is
/// also an output column (prefixed again while the new name is still taken, so every output name is unique).
struct Passthrough {
  std::vector<std::size_t> columns;
  std::vector<std::string> names;
};

/// Per-row position columns (lat_deg, lon_deg, date, and optionally height_km).
struct PositionColumns {
  std::optional<std::size_t> lat, lon, date, height;
};

class LogInput {
 public:
  /// Opens `path` ("-": standard input, named "<stdin>"), reads the header and checks `columns` (the --columns
  /// text) against `roles`, the roles this command reads: an unknown role (the message lists the valid ones), a
  /// role given twice, two roles mapped to one header name, or a role mapped to another role's own name while that
  /// role keeps it (mx=mz without mz=...) are InputError. Regular files are read through a
  /// 1 MiB buffer; live() is true for a pipe, FIFO or terminal. Roles the file names in a common way
  /// (recognise_columns) are mapped as if given with --columns; recognised() lists them.
  LogInput(const std::string& path, const std::string& columns, std::span<const std::string_view> roles);
  ~LogInput();
  LogInput(const LogInput&) = delete;
  LogInput& operator=(const LogInput&) = delete;

  const std::string& name() const { return name_; }
  bool live() const { return live_; }
  const std::vector<std::string>& header() const { return csv_->header(); }
  /// The roles found by their header names (in the order of the roles), none when the file uses the roles' names.
  const std::vector<RecognisedColumn>& recognised() const { return recognised_; }
  /// "maghead: note: FILE: columns recognised by name: gx='Gyroscope X (deg/s)', ... (--columns overrides)" on
  /// `err`, when any were.
  void note_recognised(std::ostream& err) const;
  std::optional<std::size_t> find(std::string_view role) const { return find_column(*csv_, map_, role); }
  /// Throws InputError naming the file and the missing column.
  std::size_t require(std::string_view role) const { return require_column(*csv_, map_, role); }
  /// The per-row position columns; any of lat_deg, lon_deg, date requires the other two (InputError naming them).
  PositionColumns positions() const {
    PositionColumns p{find("lat_deg"), find("lon_deg"), find("date"), find("height_km")};
    if (p.lat || p.lon || p.date) p = {require("lat_deg"), require("lon_deg"), require("date"), p.height};
    return p;
  }
  /// The columns not in `used`, renamed where they clash with `outputs` (the output's own columns).
  Passthrough passthrough(std::span<const std::size_t> used, std::span<const std::string_view> outputs) const;

  /// The next row (blank lines skipped); false at the end. A read error is InputError (the rows before it were
  /// returned).
  bool next() {
    if (live_) file_->clear();  // a short read (a live input's line) is not the end
    return csv_->next();
  }
  std::size_t line() const { return csv_->line_number(); }
  /// True when the row split and has as many fields as the header; else problem() says why.
  bool complete() const { return csv_->row_error().empty() && csv_->size() == csv_->header().size(); }
  std::string problem() const;
  std::string_view field(std::size_t i) const { return csv_->field(i); }
  std::size_t size() const { return csv_->size(); }
  /// The number in column `col` (role name `role` for the message); false and `reason` when it is not one.
  bool number(std::size_t col, std::string_view role, double& v, std::string& reason) const;

 private:
  std::string name_;
  bool live_ = false;
  std::vector<char> buffer_;
  std::unique_ptr<std::streambuf> live_buf_;
  std::unique_ptr<std::istream> file_;
  std::unique_ptr<CsvReader> csv_;
  ColumnMap map_;
  std::vector<RecognisedColumn> recognised_;
};

/// True when every component is within kMaxSensorValue (NaN is not).
inline bool within_sensor_range(const Vec3& v) { return v.cwiseAbs().maxCoeff() <= kMaxSensorValue; }

/// The bad-row policy: every bad row counted, the first `max_messages` reported on stderr as
/// "maghead: warning: FILE:LINE: REASON (ACTION)", the rest counted in finish(); the command exits 2 at the end
/// when count() > 0, with the results of the good rows kept.
class BadRows {
 public:
  /// `action`: what happens to a bad row ("row flagged bad_row", "row skipped", "empty result row").
  BadRows(std::ostream& err, std::string source, std::size_t max_messages, std::string action);
  void add(std::size_t line, std::string_view reason);
  std::size_t count() const { return count_; }
  /// The lines after the last row: how many were not listed, and "FILE: N of ROWS rows could not be read (...)".
  void finish(std::size_t rows, std::string_view outcome);

 private:
  std::ostream& err_;
  std::string source_, action_;
  std::size_t max_messages_, count_ = 0;
};

}  // namespace maghead::cli
