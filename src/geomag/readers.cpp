// NOAA .COF and IAGA igrfNNcoeffs.txt readers.
#include "maghead/geomag/readers.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <string_view>
#include <utility>
#include <vector>

#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"

namespace maghead::geomag {

namespace {

constexpr double kCofValidity_yr = 5.0;  // WMM and IGRF: a model is valid for 5 years after its last epoch
// Largest magnitudes accepted for a Gauss coefficient and its secular variation. The Earth's largest, g(1,0), is
// about -29 400 nT (-31 500 nT in 1900) and its rate below 100 nT/yr; 1e6 nT (a field 30 times the Earth's, and
// Jupiter's dipole of 4e5 nT) and 1e4 nT/yr leave room for any planetary model, while values such as 1e300 (a
// corrupted file) would overflow the summation and print inf or NaN.
constexpr double kMaxCoefficient_nT = 1e6;
constexpr double kMaxSecularVariation_nT_yr = 1e4;

std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const std::size_t b = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

// Reads lines and numbers, formatting every message as "source:line: reason".
class LineSource {
 public:
  LineSource(std::istream& in, std::string source) : in_(in), source_(std::move(source)) {}

  bool next() {
    if (!std::getline(in_, line_)) {
      if (in_.bad()) throw InputError("cannot read " + source_ + ": " + std::strerror(errno));
      return false;
    }
    if (!line_.empty() && line_.back() == '\r') line_.pop_back();
    ++line_no_;
    fields_ = split_ws(line_);
    return true;
  }
  const std::vector<std::string_view>& fields() const { return fields_; }
  [[noreturn]] void fail(const std::string& reason) const {
    throw InputError(source_ + ":" + std::to_string(line_no_) + ": " + reason);
  }
  double number(std::size_t i, const char* what) const {
    double v = 0;
    const NumberStatus st = parse_number(fields_[i], v);
    if (st != NumberStatus::ok) fail(std::string(what) + " '" + excerpt(fields_[i]) + "': " + describe(st));
    return v;
  }
  // A number with |v| <= limit (a magnitude no real model exceeds).
  double bounded(std::size_t i, const char* what, double limit, const char* unit) const {
    const double v = number(i, what);
    if (!(std::abs(v) <= limit))
      fail(std::string(what) + " " + excerpt(fields_[i]) + " " + unit + ": beyond the magnitude of any real model (" +
           fmt::format("{:g}", limit) + " " + unit + "); a corrupted file?");
    return v;
  }
  double epoch(std::size_t i) const {
    const double v = number(i, "epoch");
    if (!(v >= kMinDecimalYear && v <= kMaxDecimalYear))
      fail("epoch " + excerpt(fields_[i]) + " outside the supported dates (" +
           fmt::format("{:g} to {:g}", kMinDecimalYear, kMaxDecimalYear) + ")");
    return v;
  }
  int integer(std::size_t i, const char* what) const {
    const double v = number(i, what);
    if (v != std::floor(v) || std::abs(v) > 1e6)
      fail(std::string(what) + " '" + excerpt(fields_[i]) + "' is not an integer");
    return static_cast<int>(v);
  }
  const std::string& source() const { return source_; }
  std::size_t line_no() const { return line_no_; }

 private:
  std::istream& in_;
  std::string source_;
  std::string line_;
  std::vector<std::string_view> fields_;
  std::size_t line_no_ = 0;
};

// The (n, m) sequence n = 1.., m = 0..n, with duplicate and order diagnostics.
class DegreeOrder {
 public:
  void accept(const LineSource& src, int n, int m, std::string_view kind = "") {
    const std::string label = std::string(kind) + "(n, m) = (" + std::to_string(n) + ", " + std::to_string(m) + ")";
    if (n < 1 || m < 0 || m > n) src.fail("invalid " + label + ": need n >= 1 and 0 <= m <= n");
    if (!seen_.insert({n, m}).second) src.fail("duplicated " + label);
    if (n != next_n_ || m != next_m_)
      src.fail("wrong degree order: expected (n, m) = (" + std::to_string(next_n_) + ", " + std::to_string(next_m_) +
               "), got " + label);
    if (m < n) {
      ++next_m_;
    } else {
      ++next_n_;
      next_m_ = 0;
    }
  }
  /// The completed degree (0 if no term), or fails when the last degree is partial.
  int finish(const LineSource& src, const std::string& where) const {
    if (seen_.empty()) src.fail(where + "no coefficients");
    if (next_m_ != 0) src.fail(where + "degree " + std::to_string(next_n_) + " is incomplete (truncated file?)");
    return next_n_ - 1;
  }

 private:
  std::set<std::pair<int, int>> seen_;
  int next_n_ = 1, next_m_ = 0;
};

bool is_terminator(std::string_view f0) { return f0.size() >= 4 && f0.substr(0, 4) == "9999"; }

}  // namespace

ModelData read_cof(std::istream& in, const std::string& source) {
  LineSource src(in, source);
  ModelData d;
  bool header = false, terminated = false;
  std::vector<GaussTerm> terms;
  DegreeOrder order;
  while (src.next()) {
    const auto& f = src.fields();
    if (f.empty()) continue;
    if (!header) {
      if (f.size() < 2) src.fail("header must be 'epoch model-name [release-date]'");
      d.epochs_yr.push_back(src.epoch(0));
      d.name = std::string(f[1]);
      header = true;
      continue;
    }
    if (is_terminator(f[0])) {
      terminated = true;
      d.degree = order.finish(src, "at the terminator: ");
      break;
    }
    if (f.size() != 6) src.fail("expected 6 fields 'n m g h gdot hdot', got " + std::to_string(f.size()));
    GaussTerm t;
    t.n = src.integer(0, "degree n");
    t.m = src.integer(1, "order m");
    t.g = src.bounded(2, "g", kMaxCoefficient_nT, "nT");
    t.h = src.bounded(3, "h", kMaxCoefficient_nT, "nT");
    t.gdot = src.bounded(4, "gdot", kMaxSecularVariation_nT_yr, "nT/yr");
    t.hdot = src.bounded(5, "hdot", kMaxSecularVariation_nT_yr, "nT/yr");
    order.accept(src, t.n, t.m);
    terms.push_back(t);
  }
  if (!header) src.fail("empty file: no header line");
  if (!terminated) src.fail("missing terminator line of 9s after the last coefficient (truncated file?)");
  d.epoch_terms.push_back(std::move(terms));
  d.valid_from_yr = d.epochs_yr.front();
  d.valid_to_yr = d.epochs_yr.front() + kCofValidity_yr;
  return d;
}

ModelData read_igrf_table(std::istream& in, const std::string& source) {
  LineSource src(in, source);
  ModelData d;
  d.name = std::filesystem::path(source).stem().string();
  std::size_t columns_line = 0;  // line of the 'g/h n m ...' column line, 0 before it
  std::size_t n_epochs = 0;
  DegreeOrder order;
  int pending_h = -1;  // m of the g row whose h row must follow (m >= 1), else -1
  int pending_n = 0;
  while (src.next()) {
    const auto& f = src.fields();
    if (f.empty() || f[0].front() == '#') continue;
    if (f[0] == "c/s") continue;
    if (f[0] == "g/h") {
      // One table per file: a second column line would restart the epochs under rows already read.
      if (columns_line != 0) src.fail("second column line; the first is line " + std::to_string(columns_line));
      if (f.size() < 5 || f[1] != "n" || f[2] != "m") src.fail("column line must be 'g/h n m <epochs...> <SV>'");
      n_epochs = f.size() - 4;
      for (std::size_t k = 0; k < n_epochs; ++k) {
        d.epochs_yr.push_back(src.epoch(3 + k));
        if (k > 0 && !(d.epochs_yr[k] > d.epochs_yr[k - 1])) src.fail("epochs must increase");
      }
      if (f.back().find('-') == std::string_view::npos) src.fail("last column must be the SV interval, e.g. 2025-30");
      d.epoch_terms.assign(n_epochs, {});
      columns_line = src.line_no();
      continue;
    }
    if (columns_line == 0) src.fail("coefficient row before the 'g/h n m ...' column line");
    if (f.size() != n_epochs + 4)
      src.fail("expected " + std::to_string(n_epochs + 4) + " fields, got " + std::to_string(f.size()));
    const bool is_h = f[0] == "h";
    if (!is_h && f[0] != "g") src.fail("first field must be 'g' or 'h', got '" + excerpt(f[0]) + "'");
    const int n = src.integer(1, "degree n"), m = src.integer(2, "order m");
    if (is_h) {
      if (pending_h < 0 || n != pending_n || m != pending_h)
        src.fail("h(n, m) = (" + std::to_string(n) + ", " + std::to_string(m) + ") without the g row just before it" +
                 (n >= 1 && m == 0 ? " (h is not defined for m = 0)" : ""));
      pending_h = -1;
    } else {
      if (pending_h >= 0)
        src.fail("missing h row for (n, m) = (" + std::to_string(pending_n) + ", " + std::to_string(pending_h) + ")");
      order.accept(src, n, m, "g");
      pending_h = m >= 1 ? m : -1;
      pending_n = n;
    }
    for (std::size_t k = 0; k <= n_epochs; ++k) {
      const double v = k == n_epochs ? src.bounded(3 + k, "secular variation", kMaxSecularVariation_nT_yr, "nT/yr")
                                     : src.bounded(3 + k, "coefficient", kMaxCoefficient_nT, "nT");
      if (k == n_epochs) {  // SV after the last epoch
        GaussTerm& t = d.epoch_terms.back().back();
        (is_h ? t.hdot : t.gdot) = v;
        continue;
      }
      auto& list = d.epoch_terms[k];
      if (is_h) {
        list.back().h = v;
      } else {
        list.push_back(GaussTerm{n, m, v, 0, 0, 0});
      }
    }
  }
  if (columns_line == 0) src.fail("no 'g/h n m ...' column line");
  if (pending_h >= 0)
    src.fail("file ends before the h row of (n, m) = (" + std::to_string(pending_n) + ", " + std::to_string(pending_h) +
             ")");
  d.degree = order.finish(src, "at the end of the file: ");
  d.valid_from_yr = d.epochs_yr.front();
  d.valid_to_yr = d.epochs_yr.back() + kCofValidity_yr;
  return d;
}

ModelData read_model_file(const std::string& path) {
  refuse_directory(path);
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw cannot_open(path);
  std::string first;
  while (std::getline(in, first) && split_ws(first).empty()) {
  }
  in.clear();
  in.seekg(0);
  const auto f = split_ws(first);
  const bool iaga = !f.empty() && (f[0].front() == '#' || f[0] == "c/s" || f[0] == "g/h");
  return iaga ? read_igrf_table(in, path) : read_cof(in, path);
}

}  // namespace maghead::geomag
