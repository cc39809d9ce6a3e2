// Fuzz target: the commands that read a CSV file (ahrs, heading, field --input, calibrate) on arbitrary content,
// run in-process in an empty temporary directory. The first byte picks the command (its two low bits) and its
// options (the other six); the rest is the file. Every run must return a documented exit code (0, 2 or 3) without
// crashing or hanging, and what it prints must be well formed: a table whose every row is as wide as its header
// and whose every computed column holds a finite number or nothing (the input's own columns are passed through as
// the user's text and may hold anything), or JSON and text without a NaN or an infinity.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "fuzz_support.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"

namespace {

// The header names of the input, when it has a readable header (else the command must have refused it).
std::set<std::string> input_columns(const std::string& text, bool& readable) {
  std::istringstream in(text);
  try {
    maghead::CsvReader csv(in, "log.csv");
    readable = true;
    return {csv.header().begin(), csv.header().end()};
  } catch (const maghead::InputError&) {
    readable = false;
    return {};
  }
}

// Every row as wide as the header; every column not copied from the input (under its name or as input_NAME) and
// not text (flags, zone) is a finite number or empty.
void check_table(const std::string& text, const std::set<std::string>& passed_through) {
  std::istringstream in(text);
  try {
    maghead::CsvReader csv(in, "out.csv");
    std::vector<std::size_t> numeric;
    for (std::size_t i = 0; i < csv.header().size(); ++i) {
      std::string name = csv.header()[i];
      const bool copied = passed_through.count(name) > 0;
      while (name.rfind("input_", 0) == 0) name.erase(0, 6);  // an input column renamed for a clash
      if (!copied && passed_through.count(name) == 0 && name != "flags" && name != "zone") numeric.push_back(i);
    }
    while (csv.next()) {
      if (!csv.row_problem().empty()) std::abort();  // a row narrower or wider than the header
      for (const std::size_t i : numeric) {
        if (csv.field(i).empty()) continue;
        double v = 0.0;
        if (maghead::parse_number(csv.field(i), v) != maghead::NumberStatus::ok || !std::isfinite(v)) std::abort();
      }
    }
  } catch (const maghead::InputError&) {
    std::abort();  // the program's own output must read back
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const auto dir = std::filesystem::temp_directory_path() / ("maghead_fuzz_logs_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::filesystem::current_path(dir);
  std::ofstream("cal.json") << R"({"hard_iron": [1, 2, 3], "soft_iron": [[1.01, 0, 0], [0, 0.99, 0], [0, 0, 1]]})";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const unsigned pick = data[0];
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  {
    std::ofstream log("log.csv", std::ios::binary | std::ios::trunc);
    log << text;
  }
  auto bit = [pick](int i) { return (pick >> i & 1u) != 0; };
  const std::vector<std::string> model{"--lat", "52.5", "--lon", "13.3", "--date", "2026.5"};
  std::vector<std::string> args;
  bool table = true;
  switch (pick & 3u) {
    case 0:  // ahrs
      args = {"ahrs", "--input", "log.csv"};
      if (bit(2)) args.insert(args.end(), {"--threads", "1"});
      if (bit(3)) args.emplace_back("--smooth");
      if (bit(4)) args.insert(args.end(), {"--rate-hz", "100"});
      if (bit(5)) args.insert(args.end(), {"--gyro-unit", "deg/s"});
      if (bit(6)) args.insert(args.end(), {"--calibration", "cal.json", "--sensor-axes", "x,-y,-z"});
      if (bit(7)) args.insert(args.end(), model.begin(), model.end());
      if (bit(3) && bit(4) && bit(5)) args.emplace_back("--json-summary"), table = false;
      break;
    case 1:  // heading
      args = {"heading", "--input", "log.csv"};
      if (bit(2)) args.insert(args.end(), {"--threads", "1"});
      if (bit(3)) args.insert(args.end(), {"--calibration", "cal.json"});
      if (bit(4)) args.insert(args.end(), {"--sensor-axes", "x,-y,-z"});
      if (bit(5)) args.insert(args.end(), model.begin(), model.end());
      if (bit(6)) args.insert(args.end(), {"--declination-deg", "3"});
      if (bit(7)) args.emplace_back("--json-summary"), table = false;
      break;
    case 2:  // field --input: dates and positions per row
      args = {"field", "--input", "log.csv"};
      if (bit(2)) args.insert(args.end(), {"--model", "igrf14"});
      if (bit(3)) args.emplace_back("--extrapolate");
      break;
    default:  // calibrate
      args = {"calibrate", "--input", "log.csv"};
      if (bit(2)) args.insert(args.end(), {"--model", bit(3) ? "ellipsoid" : "sphere"});
      if (bit(4)) args.insert(args.end(), {"--robust", "none"});
      if (bit(5)) args.emplace_back("--accept-poor");
      if (bit(6)) args.insert(args.end(), {"--field-norm", "50"});
      args.emplace_back("--json");
      table = false;
      break;
  }
  std::ostringstream out, err;
  const int code = maghead::cli::run(args, out, err);
  if (code != 0 && code != 2 && code != 3) std::abort();  // 1 is an internal error
  bool readable = false;
  const std::set<std::string> passed_through = input_columns(text, readable);
  if (!readable && (code != 2 || !out.str().empty())) std::abort();  // an unreadable header is refused, silently
  if (out.str().empty()) return 0;
  if (table)
    check_table(out.str(), passed_through);
  else if (maghead::fuzz::prints_non_finite(out.str(), args))
    std::abort();
  return 0;
}
