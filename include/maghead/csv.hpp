#pragma once
/// @file csv.hpp
/// A streaming reader for the comma-separated files that maghead reads (sensor logs, batch positions):
/// constant memory, columns found by header name, line numbers for every message.
///
/// Accepted: a header line; a UTF-8 byte-order mark before it; LF or CRLF line ends; blank lines (skipped);
/// fields in double quotes ("a,b", "" for a quote). Rejected: an empty file, duplicated header names, a quoted
/// field that does not close on its line.
/// A failed read is an error, not the end of the input: InputError "cannot read SOURCE: <OS reason>", thrown by
/// next() (the rows before it were returned).
#include <cstddef>
#include <istream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace maghead {

/// Outcome of reading a number from a field.
enum class NumberStatus {
  ok,          ///< a finite number, the whole field (surrounding spaces allowed)
  empty,       ///< the field is empty
  not_finite,  ///< nan, inf, or a literal that overflows a double
  invalid,     ///< anything else
};

/// Parses a decimal number (as strtod, without locale) from the whole of `text`.
NumberStatus parse_number(std::string_view text, double& out) noexcept;
/// Human-readable reason for a status ("not a number", ...).
const char* describe(NumberStatus s) noexcept;

class CsvReader {
 public:
  /// Reads the header line from a stream. Throws InputError naming `source` for an empty file, a bad header or a
  /// read error. A stream that fails (badbit: libstdc++ file buffers turn a failed read(2) into badbit) is reported
  /// with errno's reason; the bytes of the failing chunk that the stream had already read are lost with it.
  CsvReader(std::istream& in, std::string source);
  /// Reads from an open file descriptor with read(2) (not closed by the reader): the exact OS reason of a failed
  /// read, every byte before it kept, and a pipe's data taken as it arrives (one read per refill, no waiting for a
  /// full chunk).
  CsvReader(int fd, std::string source);

  const std::vector<std::string>& header() const { return header_; }
  const std::string& source() const { return source_; }
  /// Index of a column by exact name (after trimming spaces), or nullopt.
  std::optional<std::size_t> find(std::string_view name) const;
  /// Index of a required column; throws InputError "source: missing required column 'name' (has: ...)".
  std::size_t require(std::string_view name) const;

  /// Advances to the next non-blank line. Returns false at the end of the input.
  /// A row whose quoting is broken still counts as a row; row_error() then says why.
  bool next();
  /// 1-based line number of the current row in the file.
  std::size_t line_number() const { return line_no_; }
  /// The current row's fields (views into an internal buffer, valid until the next call of next()).
  const std::vector<std::string_view>& fields() const { return fields_; }
  std::size_t size() const { return fields_.size(); }
  std::string_view field(std::size_t i) const { return fields_[i]; }
  /// The raw text of the current line, without its line end.
  std::string_view line() const { return line_; }
  /// Non-empty when the current row cannot be split (unterminated quote).
  const std::string& row_error() const { return row_error_; }
  /// Non-empty when the current row is unusable as a record of the header: row_error(), or a number of fields
  /// different from the header's ("expected 4 fields, got 3"). Readers that take columns by index use this so
  /// that a shifted or truncated row is not read as data.
  std::string row_problem() const;

  /// "source:line: " prefix for messages about the current row.
  std::string where() const;

 private:
  void read_header();
  bool read_line();
  std::size_t fill(char* to, std::size_t requested);  // bytes read; 0 at the end; throws on a read error
  [[noreturn]] void read_failed(int errnum) const;

  std::istream* in_ = nullptr;
  int fd_ = -1;
  std::string source_;
  std::vector<std::string> header_;
  // Input read in chunks (no per-line copy); line_ views the current line inside buffer_.
  std::vector<char> buffer_;
  std::size_t begin_ = 0, end_ = 0;  // unread bytes: [begin_, end_)
  bool eof_ = false;
  std::string_view line_;
  std::string unquoted_;  // storage for fields that needed unquoting
  std::vector<std::string_view> fields_;
  std::string row_error_;
  std::size_t line_no_ = 0;
};

/// Splits one CSV line into fields (quotes as above); `storage` keeps unquoted text alive. Returns false on an
/// unterminated quote.
bool split_csv_line(std::string_view line, std::vector<std::string_view>& fields, std::string& storage);

}  // namespace maghead
