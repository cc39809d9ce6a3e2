#include "log_input.hpp"

#include <fmt/format.h>

#include <fcntl.h>
#include <unistd.h>
#include <algorithm>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <streambuf>

#include "io.hpp"
#include "maghead/error.hpp"

namespace maghead::cli {

namespace {

constexpr std::size_t kFileBuffer = std::size_t{1} << 20;  // larger reads than the default: logs may be gigabytes

void check_roles(const ColumnMap& map, std::span<const std::string_view> roles) {
  std::string valid;
  for (const auto r : roles) {
    if (!valid.empty()) valid += ", ";
    valid += r;
  }
  for (const auto& [role, header] : map)
    if (std::find(roles.begin(), roles.end(), role) == roles.end())
      throw InputError(fmt::format("--columns: unknown role '{}' (this command reads: {})", role, valid));
  for (auto a = map.begin(); a != map.end(); ++a)
    for (auto b = std::next(a); b != map.end(); ++b)
      if (a->second == b->second)
        throw InputError(fmt::format("--columns: '{}' is mapped to both '{}' and '{}'", a->second, a->first, b->first));
  // A role mapped onto another role's own name, that role not mapped elsewhere: one column would be read as both
  // (--columns mx=mz reads mz as mx and as mz). A swap (mx=my,my=mx) maps both and is fine.
  for (const auto& [role, header] : map)
    if (header != role && map.count(header) == 0 && std::find(roles.begin(), roles.end(), header) != roles.end())
      throw InputError(
          fmt::format("--columns: '{}' is mapped to '{}' but is also the column of '{}' (map '{}' to "
                      "its own column too, e.g. {}=other)",
                      header, role, header, header, header));
}

// A live input (pipe, FIFO, terminal) read as data arrives: a read returns as soon as it holds a whole line (or
// the input ended), one read(2) at a time, so that each row is processed when it arrives rather than when 64 KiB
// have. CsvReader takes a short read for the end of its current chunk and the stream's failbit with it;
// LogInput::next() clears the state before each row, so the next read waits for the next line.
class LiveInBuf : public std::streambuf {
 public:
  explicit LiveInBuf(int fd) : fd_(fd) {}
  ~LiveInBuf() override {
    if (fd_ > STDERR_FILENO) ::close(fd_);
  }
  LiveInBuf(const LiveInBuf&) = delete;
  LiveInBuf& operator=(const LiveInBuf&) = delete;

 protected:
  std::streamsize xsgetn(char* s, std::streamsize n) override {
    std::streamsize got = 0;
    while (got < n) {
      const ssize_t r = ::read(fd_, s + got, static_cast<std::size_t>(n - got));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) throw std::ios_base::failure(std::strerror(errno));  // badbit: a read error, not the end
      if (r == 0) break;
      const bool line_end = std::memchr(s + got, '\n', static_cast<std::size_t>(r)) != nullptr;
      got += r;
      if (line_end) break;
    }
    return got;
  }
  int_type underflow() override {
    const ssize_t r = ::read(fd_, &one_, 1);
    if (r <= 0) return traits_type::eof();
    setg(&one_, &one_, &one_ + 1);
    return traits_type::to_int_type(one_);
  }

 private:
  int fd_;
  char one_ = 0;
};

}  // namespace

LogInput::LogInput(const std::string& path, const std::string& columns, std::span<const std::string_view> roles)
    : name_(path == "-" ? kStdinName : path), live_(is_live_input(path)), map_(parse_column_map(columns)) {
  check_roles(map_, roles);
  if (path != "-") refuse_directory(path);
  if (live_) {
    const int fd = path == "-" ? STDIN_FILENO : ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw cannot_open(path);
    live_buf_ = std::make_unique<LiveInBuf>(fd);
    file_ = std::make_unique<std::istream>(live_buf_.get());
    csv_ = std::make_unique<CsvReader>(*file_, name_);
  } else if (path == "-") {
    csv_ = std::make_unique<CsvReader>(std::cin, name_);
  } else {
    buffer_.resize(kFileBuffer);
    auto f = std::make_unique<std::ifstream>();
    f->rdbuf()->pubsetbuf(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    errno = 0;
    f->open(path, std::ios::binary);
    if (!*f) throw cannot_open(path);
    file_ = std::move(f);
    csv_ = std::make_unique<CsvReader>(*file_, name_);
  }
  recognised_ = recognise_columns(csv_->header(), map_, roles);
  for (const auto& r : recognised_) map_.emplace(r.role, r.header);
}

void LogInput::note_recognised(std::ostream& err) const {
  if (recognised_.empty()) return;
  err << "maghead: note: " << name_ << ": columns recognised by name:";
  for (std::size_t i = 0; i < recognised_.size(); ++i)
    err << (i ? ", " : " ") << recognised_[i].role << "='" << recognised_[i].header << "'";
  err << " (--columns overrides)\n";
}

LogInput::~LogInput() = default;

Passthrough LogInput::passthrough(std::span<const std::size_t> used, std::span<const std::string_view> outputs) const {
  Passthrough p;
  const auto& h = header();
  // A renamed column must not clash either: with another output column, another input column or an earlier
  // renamed one ("flags" and "input_flags" in one input give "input_input_flags" and "input_flags").
  auto taken = [&](const std::string& name, std::size_t self) {
    if (std::find(outputs.begin(), outputs.end(), name) != outputs.end()) return true;
    if (std::find(p.names.begin(), p.names.end(), name) != p.names.end()) return true;
    for (std::size_t j = 0; j < h.size(); ++j)
      if (j != self && h[j] == name && std::find(used.begin(), used.end(), j) == used.end()) return true;
    return false;
  };
  for (std::size_t i = 0; i < h.size(); ++i) {
    if (std::find(used.begin(), used.end(), i) != used.end()) continue;
    std::string name = h[i];
    if (std::find(outputs.begin(), outputs.end(), name) != outputs.end()) {
      name.insert(0, "input_");
      while (taken(name, i)) name.insert(0, "input_");
    }
    p.columns.push_back(i);
    p.names.push_back(std::move(name));
  }
  return p;
}

std::string LogInput::problem() const {
  if (!csv_->row_error().empty()) return csv_->row_error();
  return fmt::format("expected {} fields, got {}", csv_->header().size(), csv_->size());
}

bool LogInput::number(std::size_t col, std::string_view role, double& v, std::string& reason) const {
  const NumberStatus st = parse_number(csv_->field(col), v);
  if (st == NumberStatus::ok) return true;
  reason = fmt::format("column '{}': {} ('{}')", role, describe(st), excerpt(csv_->field(col)));
  return false;
}

BadRows::BadRows(std::ostream& err, std::string source, std::size_t max_messages, std::string action)
    : err_(err), source_(std::move(source)), action_(std::move(action)), max_messages_(max_messages) {}

void BadRows::add(std::size_t line, std::string_view reason) {
  if (++count_ <= max_messages_)
    err_ << "maghead: warning: " << source_ << ":" << line << ": " << reason << " (" << action_ << ")\n";
}

void BadRows::finish(std::size_t rows, std::string_view outcome) {
  if (count_ > max_messages_) err_ << "maghead: warning: " << count_ - max_messages_ << " more bad rows not listed\n";
  if (count_ > 0)
    err_ << "maghead: warning: " << source_ << ": " << count_ << " of " << rows << " rows could not be read ("
         << outcome << ")\n";
}

}  // namespace maghead::cli
