#include "log_input.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <iostream>

#include "io.hpp"
#include "maghead/error.hpp"

namespace maghead::cli {

namespace {

constexpr std::size_t kFileBuffer = std::size_t{1} << 20;  // larger reads than the default: logs may be gigabytes

void check_roles(const ColumnMap& map, std::span<const std::string_view> roles) {
  std::string valid;
  for (const auto r : roles) valid += (valid.empty() ? "" : ", ") + std::string(r);
  for (const auto& [role, header] : map)
    if (std::find(roles.begin(), roles.end(), role) == roles.end())
      throw InputError("--columns: unknown role '" + role + "' (this command reads: " + valid + ")");
  for (auto a = map.begin(); a != map.end(); ++a)
    for (auto b = std::next(a); b != map.end(); ++b)
      if (a->second == b->second)
        throw InputError("--columns: '" + a->second + "' is mapped to both '" + a->first + "' and '" + b->first + "'");
}

}  // namespace

LogInput::LogInput(const std::string& path, const std::string& columns, std::span<const std::string_view> roles)
    : name_(path == "-" ? kStdinName : path), live_(is_live_input(path)), map_(parse_column_map(columns)) {
  check_roles(map_, roles);
  if (path == "-") {
    csv_ = std::make_unique<CsvReader>(std::cin, name_);
    return;
  }
  buffer_.resize(kFileBuffer);
  auto f = std::make_unique<std::ifstream>();
  f->rdbuf()->pubsetbuf(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  f->open(path, std::ios::binary);
  if (!*f) throw InputError(path + ": cannot open");
  file_ = std::move(f);
  csv_ = std::make_unique<CsvReader>(*file_, name_);
}

LogInput::~LogInput() = default;

Passthrough LogInput::passthrough(std::span<const std::size_t> used, std::span<const std::string_view> outputs) const {
  Passthrough p;
  const auto& h = header();
  for (std::size_t i = 0; i < h.size(); ++i) {
    if (std::find(used.begin(), used.end(), i) != used.end()) continue;
    std::string name = h[i];
    if (std::find(outputs.begin(), outputs.end(), name) != outputs.end()) name.insert(0, "input_");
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
  reason = fmt::format("column '{}': {} ('{}')", role, describe(st), csv_->field(col));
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
