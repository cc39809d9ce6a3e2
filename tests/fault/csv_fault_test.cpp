// CsvReader under the fault shim: a failed read(2) is an error naming the file and the OS reason, never the end
// of the input (issue 15 item 2). The file's layout is known, so the rows before the failure are counted from it.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <string>

#include "test_support.hpp"

namespace {

struct ProbeRun {
  int code = -1;
  std::string out;
};

ProbeRun run_probe(const std::string& env, const std::string& mode, const std::string& file) {
  // verify_asan_link_order=0: in sanitized builds the shim comes before the ASan runtime.
  const std::string cmd = "env ASAN_OPTIONS=verify_asan_link_order=0 LD_PRELOAD=" + std::string(MAGHEAD_FAULT_SHIM) +
                          " " + env + " " + MAGHEAD_CSV_PROBE + " " + mode + " " + file + " 2>&1";
  ProbeRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// "n,v" then rows "000000,1" ... : 4 header bytes, 9 bytes per row.
constexpr std::size_t kHeaderBytes = 4, kRowBytes = 9;
std::string rows_file(std::size_t rows) {
  std::string s = "n,v\n";
  char line[16];
  for (std::size_t i = 0; i < rows; ++i) {
    std::snprintf(line, sizeof line, "%06zu,1\n", i);
    s += line;
  }
  return s;
}

TEST(CsvFault, ShimIsTransparentWithoutAnOffset) {
  const maghead::test::TempFile f(rows_file(1000), "log.csv");
  for (const char* mode : {"fd", "stream"}) {
    const ProbeRun r = run_probe("", mode, f.path());
    EXPECT_EQ(r.code, 0) << mode << ": " << r.out;
    EXPECT_EQ(r.out, "rows 1000 last 000999\n") << mode;
  }
}

TEST(CsvFault, DescriptorReaderKeepsEveryRowBeforeTheFailureAndReportsIt) {
  constexpr std::size_t kRows = 20000;  // 180 kB: the failure comes after the first chunks (64 KiB, growing)
  const maghead::test::TempFile f(rows_file(kRows), "log.csv");
  for (std::size_t complete : {std::size_t{0}, std::size_t{7}, std::size_t{12345}}) {
    // Fail in the middle of row `complete` (0-based): exactly `complete` rows were read whole.
    const std::size_t at = kHeaderBytes + complete * kRowBytes + 5;
    const ProbeRun r = run_probe("FAULT_READ_AT=" + std::to_string(at), "fd", f.path());
    EXPECT_EQ(r.code, 2) << r.out;
    char expected[512];
    std::snprintf(
        expected, sizeof expected, "rows %zu last %s\nerror: cannot read %s: Input/output error (after line %zu)\n",
        complete,
        complete ? (std::string(6 - std::to_string(complete - 1).size(), '0') + std::to_string(complete - 1)).c_str()
                 : "",
        f.path().c_str(), complete + 1);
    EXPECT_EQ(r.out, expected);
  }
}

TEST(CsvFault, StreamReaderReportsTheFailureWithTheOsReason) {
  const maghead::test::TempFile f(rows_file(20000), "log.csv");
  const std::size_t at = kHeaderBytes + 15000 * kRowBytes;
  for (const char* err : {"EIO", "ENOSPC"}) {
    const ProbeRun r = run_probe("FAULT_READ_AT=" + std::to_string(at) + " FAULT_ERRNO=" + err, "stream", f.path());
    EXPECT_EQ(r.code, 2) << r.out;
    const std::string reason = std::string(err) == "EIO" ? "Input/output error" : "No space left on device";
    EXPECT_NE(r.out.find("error: cannot read " + f.path() + ": " + reason), std::string::npos) << r.out;
  }
}

TEST(CsvFault, AFailureBeforeTheHeaderIsAnErrorNotAnEmptyFile) {
  const maghead::test::TempFile f(rows_file(10), "log.csv");
  for (const char* mode : {"fd", "stream"}) {
    const ProbeRun r = run_probe("FAULT_READ_AT=0", mode, f.path());
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("error: cannot read " + f.path() + ": Input/output error"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("empty file"), std::string::npos) << r.out;
  }
}

TEST(FaultShim, WritesStopAtTheOffsetWithTheChosenError) {
  const std::string cmd = "env ASAN_OPTIONS=verify_asan_link_order=0 LD_PRELOAD=" + std::string(MAGHEAD_FAULT_SHIM) +
                          " FAULT_WRITE_AT=2500 FAULT_ERRNO=ENOSPC " + MAGHEAD_CSV_PROBE +
                          " write 10000 2>&1 >/dev/null";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[512] = {};
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, p);
  const int status = ::pclose(p);
  EXPECT_EQ(std::string(buf, n), "wrote 2500 then error: No space left on device\n");  // 1000 + 1000 + 500 (short)
  EXPECT_EQ(WEXITSTATUS(status), 2);
}

}  // namespace
