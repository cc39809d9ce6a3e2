#pragma once
// Shared helpers for the tests: running the CLI in-process, temporary files, locating data.
#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"

namespace maghead::test {

/// The fields of one CSV line split at every comma (no quoting), a trailing comma giving an empty last field.
inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> f;
  std::istringstream in(line);
  for (std::string x; std::getline(in, x, ',');) f.push_back(x);
  if (!line.empty() && line.back() == ',') f.emplace_back();
  return f;
}

struct CliResult {
  int code = -1;
  std::string out;
  std::string err;
};

/// Runs `maghead args...` in-process.
inline CliResult run_cli(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  CliResult r;
  r.code = maghead::cli::run(args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

/// A file in a fresh temporary directory, removed with the object.
class TempFile {
 public:
  explicit TempFile(const std::string& content, const std::string& name = "input.txt") {
    static std::atomic<int> counter{0};
    dir_ = std::filesystem::temp_directory_path() /
           ("maghead_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / name).string();
    std::ofstream(path_, std::ios::binary) << content;
  }
  ~TempFile() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return path_; }
  std::string dir() const { return dir_.string(); }

 private:
  std::filesystem::path dir_;
  std::string path_;
};

/// Path of a file in the project's own test data (tests/data).
inline std::string test_data(const std::string& name) { return std::string(MAGHEAD_TEST_DATA_DIR) + "/" + name; }

/// Path in ../shared, or "" when ../shared (or the file) is absent: tests then GTEST_SKIP().
inline std::string shared_file(const std::string& rel) {
  const std::string p = std::string(MAGHEAD_SHARED_DIR) + "/" + rel;
  return std::filesystem::exists(p) ? p : std::string();
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace maghead::test
