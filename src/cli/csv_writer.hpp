#pragma once
// Internal: the one CSV writer of the CLI (heading, field --input; the coming ahrs): header, fields with CSV
// escaping, fixed-point numbers, buffered rows, and every write checked (WriteError "cannot write NAME: REASON").
// Rows go out in 64 KiB writes, or each row as soon as it ends when the writer is live (input from a pipe).
#include <cstddef>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "output.hpp"

namespace maghead::cli {

/// Appends a CSV field to `out`, quoted when it holds a comma, a quote or a line end.
void append_csv_field(std::string& out, std::string_view s);

class CsvWriter {
 public:
  /// Writes to `out` (null: no output, every call is a no-op); `name` for messages ("<stdout>" or the file).
  CsvWriter(std::ostream* out, std::string name, bool live);

  bool enabled() const { return out_ != nullptr; }
  /// The header line from names (escaped).
  void header(const std::vector<std::string>& names);
  /// The row buffer, for callers that append prepared text; end every row with end_row().
  std::string& text() { return buf_; }
  void field(std::string_view s) { append_csv_field(buf_, s); }
  /// x with `decimals` digits after the point (put_fixed); NaN (an undefined value) as an empty field.
  void fixed(double x, int decimals);
  void comma() { buf_ += ','; }
  /// Ends a row: '\n', then written out when the buffer is full or the writer is live.
  void end_row();
  /// Writes what is buffered and flushes the stream; throws WriteError on failure.
  void flush();

 private:
  void write_out();
  std::ostream* out_;
  std::string name_;
  bool live_;
  std::string buf_;
};

}  // namespace maghead::cli
