#pragma once
// Shared helpers for the tests: running the CLI in-process, temporary files, locating data.
#include <gtest/gtest.h>

#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "maghead/axes.hpp"

namespace maghead::test {

/// The fields of one CSV line split at every comma (no quoting), a trailing comma giving an empty last field.
inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> f;
  std::istringstream in(line);
  for (std::string x; std::getline(in, x, ',');) f.push_back(x);
  if (!line.empty() && line.back() == ',') f.emplace_back();
  return f;
}

/// x with 17 significant digits (round-trips a double): numbers written into test CSV files.
inline std::string num(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

/// The CSV with its magnetometer columns (named `names`, in sensor axes) as a magnetometer chip with axes `mag_axes`
/// (the --mag-axes spec) reports them: chip = C_s_m^T m_s, a signed permutation (exact). Empty cells stay empty.
inline std::string with_mag_axes_columns(const std::string& csv, const std::string& mag_axes,
                                         const std::array<std::string, 3>& names = {"mx", "my", "mz"}) {
  const Mat3 C_m_s = parse_mag_axes(mag_axes).C_s_m.transpose();
  std::istringstream in(csv);
  std::string line, out;
  std::getline(in, line);
  const std::vector<std::string> header = split_csv_line(line);
  std::array<std::size_t, 3> col{};
  for (int k = 0; k < 3; ++k)
    col[std::size_t(k)] = std::size_t(std::find(header.begin(), header.end(), names[std::size_t(k)]) - header.begin());
  out = line + "\n";
  while (std::getline(in, line)) {
    std::vector<std::string> f = split_csv_line(line);
    if (!f[col[0]].empty()) {
      Vec3 m_s;
      for (int k = 0; k < 3; ++k) m_s(k) = std::stod(f[col[std::size_t(k)]]);
      const Vec3 chip = C_m_s * m_s;
      for (int k = 0; k < 3; ++k) f[col[std::size_t(k)]] = num(chip(k));
    }
    for (std::size_t k = 0; k < f.size(); ++k) out += (k ? "," : "") + f[k];
    out += "\n";
  }
  return out;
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

/// What a live (piped) run answered before its input ended, and how it exited.
struct LiveAnswer {
  std::string out;      ///< stdout read while stdin was still open
  int exit_status = 0;  ///< waitpid status after stdin was closed
};

/// Runs `binary args...` as a child with pipes on stdin and stdout, writes `rows` to its stdin and, with stdin
/// still open, reads stdout until `lines` lines arrived (at most 10 s); then closes stdin and waits for the exit.
/// A streaming command answers before the end of its input; a buffering one times out with fewer lines.
inline LiveAnswer run_live(const char* binary, const std::vector<std::string>& args, const std::string& rows,
                           long lines) {
  LiveAnswer a;
  int in_pipe[2], out_pipe[2];
  if (::pipe(in_pipe) != 0 || ::pipe(out_pipe) != 0) {
    ADD_FAILURE() << "pipe failed";
    return a;
  }
  std::vector<std::string> argv_s = {binary};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& x : argv_s) argv.push_back(x.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ADD_FAILURE() << "fork failed";
    return a;
  }
  if (pid == 0) {
    ::dup2(in_pipe[0], STDIN_FILENO);
    ::dup2(out_pipe[1], STDOUT_FILENO);
    for (int fd : {in_pipe[0], in_pipe[1], out_pipe[0], out_pipe[1]}) ::close(fd);
    ::execv(binary, argv.data());
    ::_exit(127);
  }
  ::close(in_pipe[0]);
  ::close(out_pipe[1]);
  EXPECT_EQ(::write(in_pipe[1], rows.data(), rows.size()), static_cast<ssize_t>(rows.size()));
  constexpr int kWaitMs = 10000;
  while (std::count(a.out.begin(), a.out.end(), '\n') < lines) {
    pollfd p{out_pipe[0], POLLIN, 0};
    if (::poll(&p, 1, kWaitMs) <= 0) break;
    char buf[4096];
    const ssize_t n = ::read(out_pipe[0], buf, sizeof buf);
    if (n <= 0) break;
    a.out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(in_pipe[1]);  // the end of the input: the command ends
  ::waitpid(pid, &a.exit_status, 0);
  ::close(out_pipe[0]);
  return a;
}

}  // namespace maghead::test
