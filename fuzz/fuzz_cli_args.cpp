// Fuzz target: the command line. Each input line is one argument of `maghead`, run in-process in an empty
// temporary directory that holds a few small valid inputs (scenario.json, cal.json, log.csv, points.csv).
// Every run must return one of the documented exit codes without crashing, and print no NaN or infinity.
//
// To keep one run short and free of side effects outside the directory, inputs are skipped when an argument
// names a path elsewhere ('/'), standard input ('-'), or holds a number of 5 or more digits or an exponent
// (a Monte Carlo of 10^9 trials or a grid with a 1e-9 deg step is not a bug, just slow); `grid` and `simulate`
// are left out for the same reason (a grid's range, or a simulation's 9999 s at 9999 Hz: 1e8 rows, 19 GB of
// text; their parsers are covered by the tests).
#include <unistd.h>

#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "fuzz_support.hpp"

namespace {

bool acceptable(const std::string& a) {
  if (a == "-" || a.find('/') != std::string::npos || a.find("=-") != std::string::npos) return false;
  if (a == "grid" || a == "simulate") return false;
  int run = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool digit = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    run = digit ? run + 1 : 0;
    if (run >= 5) return false;
    if ((a[i] == 'e' || a[i] == 'E') && i > 0 && std::isdigit(static_cast<unsigned char>(a[i - 1]))) return false;
  }
  return true;
}

void write(const char* name, const char* text) { std::ofstream(name) << text; }

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const auto dir = std::filesystem::temp_directory_path() / ("maghead_fuzz_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::filesystem::current_path(dir);
  write("scenario.json",
        R"({"attitude_deg": {"roll": 4, "pitch": -6, "yaw": 30}, "earth_field": {"magnitude_uT": 45,
            "declination_deg": 10, "dip_deg": 40}, "hard_iron_body_uT": [-1, -0.5, 1],
            "sigma": {"roll_deg": 0.1, "noise_uT": 0.1}})");
  write("plain.json",
        R"({"attitude_deg": {"yaw": 30}, "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40}})");
  write("cal.json", R"({"hard_iron": [1, 2, 3], "soft_iron": [[1.01, 0, 0], [0, 0.99, 0], [0, 0, 1]]})");
  write("log.csv", "t_s,mx,my,mz,ax,ay,az\n0,20,1,40,0,0,-1\n0.1,20,1,40,0,0,-1\n0.2,19,2,41,0.1,0,-1\nx,1,2\n");
  write("points.csv", "date,lat_deg,lon_deg,height_km\n2025.5,80,0,0\n2026-01-01,-45,170,1\n");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args;
  std::string cur;
  for (std::size_t i = 0; i < size; ++i) {
    const char c = static_cast<char>(data[i]);
    if (c == '\n') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) args.push_back(cur);
  if (args.size() > 16) return 0;
  for (const auto& a : args)
    if (!acceptable(a)) return 0;
  std::ostringstream out, err;
  const int code = maghead::cli::run(args, out, err);
  if (code < 0 || code > 3) std::abort();
  bool help = false;  // help texts are prose, not results
  for (const auto& a : args) help = help || a == "-h" || a.rfind("--help", 0) == 0;
  if (!help && maghead::fuzz::prints_non_finite(out.str(), args))
    std::abort();  // a NaN or infinity printed as a result
  return 0;
}
