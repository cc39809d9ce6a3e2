#include "csv_writer.hpp"

#include <cmath>

#include "io.hpp"

namespace maghead::cli {

namespace {
constexpr std::size_t kWriteBytes = std::size_t{1} << 16;  // rows are written in chunks of this size
constexpr std::size_t kMaxFixedChars = 420;                // put_fixed writes at most 400 chars
}  // namespace

void append_csv_field(std::string& out, std::string_view s) {
  // A plain loop, not find_first_of (which calls memchr on the 4-char set for every character: the pass-through
  // fields of millions of rows).
  bool plain = true;
  for (const char c : s)
    if (c == ',' || c == '"' || c == '\r' || c == '\n') {
      plain = false;
      break;
    }
  if (plain) {
    out.append(s);
    return;
  }
  out.push_back('"');
  for (const char c : s) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
}

CsvWriter::CsvWriter(std::ostream* out, std::string name, bool live) : out_(out), name_(std::move(name)), live_(live) {
  if (out_) buf_.reserve(2 * kWriteBytes);
}

void CsvWriter::header(const std::vector<std::string>& names) {
  if (!out_) return;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) buf_ += ',';
    append_csv_field(buf_, names[i]);
  }
  end_row();
}

void CsvWriter::fixed(double x, int decimals) {
  if (std::isnan(x)) return;
  char tmp[kMaxFixedChars];
  buf_.append(tmp, put_fixed(tmp, x, decimals));
}

void CsvWriter::end_row() {
  if (!out_) return;
  buf_ += '\n';
  if (live_) {
    flush();
  } else if (buf_.size() >= kWriteBytes) {
    write_out();
  }
}

void CsvWriter::write_out() {
  out_->write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
  buf_.clear();
  if (!*out_) check_written(*out_, name_, false);
}

void CsvWriter::flush() {
  if (!out_) return;
  write_out();
  check_written(*out_, name_);
}

}  // namespace maghead::cli
