#include "maghead/csv.hpp"

#include <fast_float/fast_float.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <set>

#include <unistd.h>

#include "maghead/error.hpp"

namespace maghead {

std::string excerpt(std::string_view text, std::size_t max_chars) {
  if (text.size() <= max_chars) return std::string(text);
  std::size_t cut = max_chars;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // not inside a character
  return std::string(text.substr(0, cut)) + "... (" + std::to_string(text.size()) + " bytes)";
}

namespace {
std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}
bool is_blank(std::string_view s) { return trim(s).empty(); }
}  // namespace

NumberStatus parse_number(std::string_view text, double& out) noexcept {
  text = trim(text);
  if (text.empty()) return NumberStatus::empty;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (*first == '+') ++first;  // fast_float rejects a leading '+'
  if (first == last) return NumberStatus::invalid;
  // Fast path for what loggers write, -?d+(.d+)? with at most 15 digits: the digits as an exact integer (< 2^53)
  // divided by an exact power of ten is one correctly rounded operation, the same double as fast_float's.
  {
    static constexpr double kPow10[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                        1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
    const char* p = first;
    const bool negative = *p == '-';
    p += negative;
    std::uint64_t mantissa = 0;  // wraps for more than 19 digits, which the fallback then parses
    const char* const int_begin = p;
    for (; p < last && static_cast<unsigned>(*p - '0') < 10u; ++p)
      mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
    const auto int_digits = p - int_begin;
    std::ptrdiff_t fraction = 0;
    if (int_digits > 0 && p + 1 < last && *p == '.') {
      const char* const frac_begin = ++p;
      for (; p < last && static_cast<unsigned>(*p - '0') < 10u; ++p)
        mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
      fraction = p - frac_begin;
    }
    if (p == last && int_digits > 0 && int_digits + fraction <= 15 && (fraction > 0 || last[-1] != '.')) {
      const double v = static_cast<double>(mantissa) / kPow10[fraction];
      out = negative ? -v : v;
      return NumberStatus::ok;
    }
  }
  const auto res = fast_float::from_chars(first, last, out);
  if (res.ptr != last) return NumberStatus::invalid;
  if (res.ec == std::errc::result_out_of_range) {
    // Overflow is not finite; underflow to 0 or a subnormal is a fine number.
    if (std::isinf(out) || std::abs(out) > 1.0) return NumberStatus::not_finite;
    return NumberStatus::ok;
  }
  if (res.ec != std::errc()) return NumberStatus::invalid;
  if (!std::isfinite(out)) return NumberStatus::not_finite;
  return NumberStatus::ok;
}

const char* describe(NumberStatus s) noexcept {
  switch (s) {
    case NumberStatus::ok:
      return "ok";
    case NumberStatus::empty:
      return "empty field";
    case NumberStatus::not_finite:
      return "not a finite number";
    case NumberStatus::invalid:
      return "not a number";
  }
  return "not a number";
}

namespace {
// A line without quotes: fields between commas, found eight bytes at a time (SWAR: a byte of w ^ ',,,,,,,,' is zero
// exactly where w has a comma; the 0x7F-add form marks zero bytes without carries between bytes).
void split_unquoted(std::string_view line, std::vector<std::string_view>& fields) {
  const char* start = line.data();
  const char* p = start;
  const char* const end = start + line.size();
  if constexpr (std::endian::native == std::endian::little) {
    constexpr std::uint64_t kCommas = 0x2C2C2C2C2C2C2C2Cull, kLow7 = 0x7F7F7F7F7F7F7F7Full;
    for (; end - p >= 8; p += 8) {
      std::uint64_t w;
      std::memcpy(&w, p, 8);
      const std::uint64_t x = w ^ kCommas;
      std::uint64_t zero = ~(((x & kLow7) + kLow7) | x | kLow7);  // 0x80 in each byte that was a comma
      while (zero) {
        const char* comma = p + (std::countr_zero(zero) >> 3);
        fields.emplace_back(start, static_cast<std::size_t>(comma - start));
        start = comma + 1;
        zero &= zero - 1;
      }
    }
  }
  for (; p < end; ++p)
    if (*p == ',') {
      fields.emplace_back(start, static_cast<std::size_t>(p - start));
      start = p + 1;
    }
  fields.emplace_back(start, static_cast<std::size_t>(end - start));
}
}  // namespace

bool split_csv_line(std::string_view line, std::vector<std::string_view>& fields, std::string& storage) {
  fields.clear();
  storage.clear();
  if (line.find('"') == std::string_view::npos) {
    split_unquoted(line, fields);
    return true;
  }
  // Reserve so that views into storage stay valid while it grows.
  storage.reserve(line.size());
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (true) {
    // Leading spaces before a quote are allowed.
    std::size_t j = i;
    while (j < n && (line[j] == ' ' || line[j] == '\t')) ++j;
    if (j < n && line[j] == '"') {
      const std::size_t start = storage.size();
      std::size_t k = j + 1;
      bool closed = false;
      while (k < n) {
        if (line[k] == '"') {
          if (k + 1 < n && line[k + 1] == '"') {
            storage.push_back('"');
            k += 2;
            continue;
          }
          closed = true;
          ++k;
          break;
        }
        storage.push_back(line[k++]);
      }
      if (!closed) return false;
      fields.emplace_back(storage.data() + start, storage.size() - start);
      while (k < n && line[k] != ',') ++k;  // text after the closing quote is ignored
      if (k >= n) return true;
      i = k + 1;
    } else {
      // A byte loop: fields are short, shorter than memchr's set-up pays for.
      std::size_t comma = i;
      while (comma < n && line[comma] != ',') ++comma;
      fields.push_back(line.substr(i, comma - i));
      if (comma == n) return true;
      i = comma + 1;
    }
  }
}

CsvReader::CsvReader(std::istream& in, std::string source) : in_(&in), source_(std::move(source)) {
  if (!in) throw InputError(source_ + ": cannot read");
  read_header();
}

CsvReader::CsvReader(int fd, std::string source) : fd_(fd), source_(std::move(source)) {
  if (fd < 0) throw InputError(source_ + ": cannot read (no open file)");
  read_header();
}

void CsvReader::read_failed(int errnum) const {
  throw InputError("cannot read " + source_ + ": " + (errnum ? std::strerror(errnum) : "read error") +
                   (line_no_ ? " (after line " + std::to_string(line_no_) + ")" : std::string()));
}

std::size_t CsvReader::fill(char* to, std::size_t requested) {
  if (fd_ >= 0) {
    while (true) {
      const ssize_t got = ::read(fd_, to, requested);
      if (got >= 0) return static_cast<std::size_t>(got);
      if (errno != EINTR) read_failed(errno);
    }
  }
  errno = 0;
  in_->read(to, static_cast<std::streamsize>(requested));
  // libstdc++ reports a failed read(2) as badbit (it catches its own ios_base::failure, errno as it was);
  // failbit alone is the end of the input.
  if (in_->bad()) read_failed(errno);
  return static_cast<std::size_t>(in_->gcount());
}

void CsvReader::read_header() {
  // The header is the first non-blank line.
  do {
    if (!read_line()) throw InputError(source_ + ": empty file (expected a header line)");
  } while (is_blank(line_));
  if (line_.size() >= 3 && static_cast<unsigned char>(line_[0]) == 0xEF &&
      static_cast<unsigned char>(line_[1]) == 0xBB && static_cast<unsigned char>(line_[2]) == 0xBF) {
    line_.remove_prefix(3);
  }
  if (!split_csv_line(line_, fields_, unquoted_)) throw InputError(where() + "unterminated quote in the header");
  std::set<std::string> seen;
  for (const auto f : fields_) {
    std::string name(trim(f));
    if (name.empty()) throw InputError(where() + "empty column name in the header");
    if (!seen.insert(name).second)
      throw InputError(where() + "duplicated column '" + excerpt(name) + "' in the header");
    header_.push_back(std::move(name));
  }
  fields_.clear();
}

std::optional<std::size_t> CsvReader::find(std::string_view name) const {
  for (std::size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == name) return i;
  return std::nullopt;
}

std::size_t CsvReader::require(std::string_view name) const {
  if (auto i = find(name)) return *i;
  std::string has;
  for (const auto& h : header_) has += (has.empty() ? "" : ", ") + h;
  throw InputError(source_ + ": missing required column '" + excerpt(name) + "' (the header has: " + excerpt(has, 400) +
                   ")");
}

// Lines are found with memchr in a buffer filled by large reads; memory stays at one chunk (at most 1 MiB) plus
// the longest line.
constexpr std::size_t kReadChunk = std::size_t{1} << 20;
constexpr std::size_t kFirstChunk = std::size_t{1} << 16;

bool CsvReader::read_line() {
  std::size_t scanned = begin_;  // no newline in [begin_, scanned)
  while (true) {
    const char* data = buffer_.data();
    const void* nl = end_ > scanned ? std::memchr(data + scanned, '\n', end_ - scanned) : nullptr;
    if (nl) {
      const auto at = static_cast<std::size_t>(static_cast<const char*>(nl) - data);
      line_ = std::string_view(data + begin_, at - begin_);
      begin_ = at + 1;
      break;
    }
    if (eof_) {
      if (begin_ == end_) return false;
      line_ = std::string_view(data + begin_, end_ - begin_);  // the last line has no newline
      begin_ = end_;
      break;
    }
    scanned = end_ - begin_;
    if (begin_ > 0) {  // move the partial line to the front
      std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
      end_ -= begin_;
      begin_ = 0;
    }
    // A small first chunk (small inputs, as most tests and fuzz inputs are, stay cheap), doubled while reads fill
    // it, up to kReadChunk; doubled beyond only for a line longer than the buffer.
    if (buffer_.empty() || buffer_.size() - end_ < buffer_.size() / 2)
      buffer_.resize(std::max(kFirstChunk, 2 * buffer_.size()));
    const std::size_t requested = buffer_.size() - end_;
    const std::size_t got = fill(buffer_.data() + end_, requested);
    end_ += got;
    if (got == 0) eof_ = true;
    if (got == requested && buffer_.size() < kReadChunk) buffer_.resize(std::min(kReadChunk, 2 * buffer_.size()));
  }
  ++line_no_;
  if (!line_.empty() && line_.back() == '\r') line_.remove_suffix(1);
  return true;
}

bool CsvReader::next() {
  do {
    if (!read_line()) {
      fields_.clear();
      return false;
    }
  } while (is_blank(line_));
  row_error_.clear();
  if (!split_csv_line(line_, fields_, unquoted_)) row_error_ = "unterminated quote";
  return true;
}

std::string CsvReader::row_problem() const {
  if (!row_error_.empty()) return row_error_;
  if (fields_.size() != header_.size())
    return "expected " + std::to_string(header_.size()) + " fields (as the header), got " +
           std::to_string(fields_.size());
  return {};
}

std::string CsvReader::where() const { return source_ + ":" + std::to_string(line_no_) + ": "; }

}  // namespace maghead
