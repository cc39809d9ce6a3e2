// The I/O guarantees of every command (issues 14 and 15): checked writes (stdout included), output onto input
// refused, '-' for the standard streams, --columns roles checked, one bad-row policy; and the staged reader's
// handling of a read error. The expected values are the documented messages and exit codes (docs/cli.md) and
// counts known from the inputs written here.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <streambuf>
#include <string>
#include <vector>

#include "maghead/error.hpp"
#include "staged_reader.hpp"
#include "test_support.hpp"

namespace maghead {
namespace {

using test::read_file;
using test::run_cli;
using test::TempFile;

// A small valid heading log: level, field north and down (any unit).
std::string level_log(int rows) {
  std::string s = "t_s,mx,my,mz,ax,ay,az\n";
  for (int i = 0; i < rows; ++i) s += std::to_string(i) + ",20,0,40,0,0,-9.80665\n";
  return s;
}

// A magnetometer-only recording on a sphere of radius 50 (a valid `calibrate` input).
std::string sphere_recording() {
  std::string s = "mx,my,mz\n";
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      const double th = 3.14159265358979 * (i + 0.5) / 20, ph = 2 * 3.14159265358979 * j / 20;
      s += std::to_string(50 * std::sin(th) * std::cos(ph)) + "," + std::to_string(50 * std::sin(th) * std::sin(ph)) +
           "," + std::to_string(50 * std::cos(th)) + "\n";
    }
  return s;
}

// Runs the real binary through the shell (for stdout redirections); returns the exit code, stderr in `err`.
int run_binary(const std::string& args_and_redirections, std::string& err, const std::string& dir) {
  const std::string err_path = dir + "/stderr.txt";
  const std::string cmd = std::string(MAGHEAD_BINARY) + " " + args_and_redirections + " 2>" + err_path;
  const int status = std::system(cmd.c_str());
  err = read_file(err_path);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// ---- every write checked, stdout included ----

TEST(CliIo, FailedStdoutWriteIsExit2WithTheOsReasonInEverySubcommand) {
  TempFile log(level_log(5), "log.csv");
  TempFile rec(sphere_recording(), "rec.csv");
  TempFile points("date,lat_deg,lon_deg,height_km\n2026.0,45,-75,0\n", "points.csv");
  const std::string scen = std::string(MAGHEAD_SOURCE_DIR) + "/examples/scenarios/example_6_1.json";
  const std::string budget = std::string(MAGHEAD_SOURCE_DIR) + "/examples/scenarios/budget_example_6_1.json";
  const std::vector<std::string> commands = {
      "heading --input " + log.path() + " --declination-deg 5",
      "field --lat 45 --lon -75 --date 2026",
      "field --input " + points.path(),
      "grid --lat-range 0:10:5 --lon-range 0:10:5 --date 2026",
      "calibrate --input " + rec.path() + " --json",
      "calibrate --input " + rec.path(),
      "example",
      "example --json",
      "scenario " + scen,
      "budget " + budget,
      "--help",
  };
  for (const auto& c : commands) {
    std::string err;
    EXPECT_EQ(run_binary(c + " >/dev/full", err, log.dir()), 2) << c << "\n" << err;
    EXPECT_NE(err.find("cannot write <stdout>: No space left on device"), std::string::npos) << c << "\n" << err;
    // A closed standard output: EBADF.
    EXPECT_EQ(run_binary(c + " >&-", err, log.dir()), 2) << c << "\n" << err;
    EXPECT_NE(err.find("cannot write <stdout>: Bad file descriptor"), std::string::npos) << c << "\n" << err;
  }
}

TEST(CliIo, FailedOutputFileWriteIsExit2) {
  TempFile log(level_log(5), "log.csv");
  std::string err;
  EXPECT_EQ(run_binary("heading --input " + log.path() + " --output /dev/full", err, log.dir()), 2) << err;
  EXPECT_NE(err.find("cannot write /dev/full: No space left on device"), std::string::npos) << err;
}

// In-process: a stream that fails every write, as a full disk does.
class FailingBuf : public std::streambuf {
 protected:
  int_type overflow(int_type) override { return traits_type::eof(); }
  std::streamsize xsputn(const char*, std::streamsize) override { return 0; }
};

TEST(CliIo, InProcessFailedOutputStreamIsExit2) {
  FailingBuf buf;
  std::ostream out(&buf);
  std::ostringstream err;
  EXPECT_EQ(cli::run({"example"}, out, err), 2);
  EXPECT_NE(err.str().find("cannot write <stdout>"), std::string::npos) << err.str();
}

// ---- output onto input ----

TEST(CliIo, OutputOntoInputIsRefusedBeforeAnythingIsWritten) {
  TempFile log(level_log(50), "log.csv");
  const std::string original = read_file(log.path());
  const std::string hard = log.dir() + "/hard.csv", sym = log.dir() + "/sym.csv";
  std::filesystem::create_hard_link(log.path(), hard);
  std::filesystem::create_symlink(log.path(), sym);
  for (const std::string& out : {log.path(), hard, sym}) {
    const auto r = run_cli({"heading", "--input", log.path(), "--output", out, "--declination-deg", "1"});
    EXPECT_EQ(r.code, 2) << out;
    EXPECT_NE(r.err.find("is the same file as --input"), std::string::npos) << r.err;
    EXPECT_EQ(read_file(log.path()), original) << out;
  }
  TempFile rec(sphere_recording(), "rec.csv");
  const std::string rec_original = read_file(rec.path());
  const auto c = run_cli({"calibrate", "--input", rec.path(), "--output", rec.path()});
  EXPECT_EQ(c.code, 2);
  EXPECT_NE(c.err.find("is the same file as --input"), std::string::npos) << c.err;
  EXPECT_EQ(read_file(rec.path()), rec_original);
  TempFile pts("date,lat_deg,lon_deg,height_km\n2026.0,45,-75,0\n", "pts.csv");
  const auto f = run_cli({"field", "--input", pts.path(), "--output", pts.path()});
  EXPECT_EQ(f.code, 2);
  EXPECT_NE(f.err.find("is the same file as --input"), std::string::npos) << f.err;
}

// ---- '-' for the standard streams ----

TEST(CliIo, DashIsStandardOutputForOutput) {
  TempFile log(level_log(3), "log.csv");
  const auto to_dash = run_cli({"heading", "--input", log.path(), "--output", "-", "--declination-deg", "2"});
  const auto plain = run_cli({"heading", "--input", log.path(), "--declination-deg", "2"});
  ASSERT_EQ(to_dash.code, 0) << to_dash.err;
  EXPECT_EQ(to_dash.out, plain.out);
  EXPECT_FALSE(std::filesystem::exists("-"));
  // Four lines: the header and three rows.
  EXPECT_EQ(std::count(to_dash.out.begin(), to_dash.out.end(), '\n'), 4);
}

TEST(CliIo, DashIsStandardInputForInputInEveryCommand) {
  TempFile log(level_log(3), "log.csv");
  std::string err;
  const std::string out = log.dir() + "/out.csv";
  EXPECT_EQ(run_binary("heading --input - --declination-deg 2 <" + log.path() + " >" + out, err, log.dir()), 0) << err;
  EXPECT_EQ(read_file(out), run_cli({"heading", "--input", log.path(), "--declination-deg", "2"}).out);
  TempFile rec(sphere_recording(), "rec.csv");
  EXPECT_EQ(run_binary("calibrate --input - --json <" + rec.path() + " >" + out, err, log.dir()), 0) << err;
  EXPECT_EQ(read_file(out), run_cli({"calibrate", "--input", rec.path(), "--json"}).out);
  TempFile pts("date,lat_deg,lon_deg,height_km\n2026.0,45,-75,0\n", "pts.csv");
  EXPECT_EQ(run_binary("field --input - <" + pts.path() + " >" + out, err, log.dir()), 0) << err;
  EXPECT_EQ(read_file(out), run_cli({"field", "--input", pts.path()}).out);
}

// A live input (a pipe): each result row is written as soon as its input row arrives, not when the input ends.
// The binary is fed one row and must answer it while the pipe is still open.
TEST(CliIo, LiveInputRowsAreAnsweredAsTheyArrive) {
  // The header and the first row must come while the input is still open.
  const auto live = test::run_live(MAGHEAD_BINARY, {"heading", "--input", "-", "--declination-deg", "1"},
                                   "t_s,mx,my,mz,ax,ay,az\n0,20,0,40,0,0,-9.80665\n", 2);
  EXPECT_EQ(std::count(live.out.begin(), live.out.end(), '\n'), 2) << live.out;
  EXPECT_NE(live.out.find("\n0,"), std::string::npos) << live.out;
  EXPECT_TRUE(WIFEXITED(live.exit_status) && WEXITSTATUS(live.exit_status) == 0) << live.exit_status;
}

// ---- --columns roles ----

TEST(CliIo, ColumnsRejectsUnknownRolesListingTheValidOnesAndDuplicates) {
  TempFile log("Time (s),mx,my,mz,ax,ay,az\n0,20,0,40,0,0,-9.8\n", "log.csv");
  const auto h = run_cli({"heading", "--input", log.path(), "--columns", "time=Time (s)"});
  EXPECT_EQ(h.code, 2);
  EXPECT_NE(h.err.find("unknown role 'time'"), std::string::npos) << h.err;
  EXPECT_NE(h.err.find("t_s, mx, my, mz"), std::string::npos) << h.err;
  const auto dup = run_cli({"heading", "--input", log.path(), "--columns", "mx=mx,my=mx"});
  EXPECT_EQ(dup.code, 2);
  EXPECT_NE(dup.err.find("mapped to both"), std::string::npos) << dup.err;
  const auto twice = run_cli({"heading", "--input", log.path(), "--columns", "mx=mx,mx=my"});
  EXPECT_EQ(twice.code, 2);
  TempFile rec(sphere_recording(), "rec.csv");
  const auto c = run_cli({"calibrate", "--input", rec.path(), "--columns", "yaw=heading"});
  EXPECT_EQ(c.code, 2);
  EXPECT_NE(c.err.find("unknown role 'yaw'"), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("roll_deg, pitch_deg, yaw_deg"), std::string::npos) << c.err;
  TempFile pts("when,lat_deg,lon_deg,height_km\n2026.0,45,-75,0\n", "pts.csv");
  const auto f = run_cli({"field", "--input", pts.path(), "--columns", "ts=when"});
  EXPECT_EQ(f.code, 2);
  EXPECT_NE(f.err.find("unknown role 'ts'"), std::string::npos) << f.err;
  EXPECT_EQ(run_cli({"field", "--input", pts.path(), "--columns", "date=when"}).code, 0);
}

// Columns named as loggers name them are found without --columns, by every command that reads sensor columns:
// heading (a level log: heading 0 from m_b = (20, 0, 40)) and calibrate (the radius-50 sphere) give what the roles'
// own names give, and say on stderr what they recognised.
TEST(CliIo, SensorColumnsNamedAsLoggersNameThemAreRecognised) {
  const std::string canon = level_log(3);
  TempFile a(canon, "canon.csv");
  TempFile b(
      "Time (s),Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT),acc_x [m/s^2],acc_y [m/s^2],"
      "acc_z [m/s^2]" +
          canon.substr(canon.find('\n')),
      "named.csv");
  const auto ra = run_cli({"heading", "--input", a.path()}), rb = run_cli({"heading", "--input", b.path()});
  ASSERT_EQ(ra.code, 0) << ra.err;
  ASSERT_EQ(rb.code, 0) << rb.err;
  EXPECT_EQ(rb.out, ra.out);  // heading names its time column t_s whatever the input calls it
  EXPECT_NE(rb.err.find("columns recognised by name: t_s='Time (s)', mx='Magnetometer X (uT)'"), std::string::npos)
      << rb.err;
  EXPECT_EQ(ra.err.find("recognised"), std::string::npos) << ra.err;

  const std::string sphere = sphere_recording();
  TempFile s1(sphere, "s1.csv"), s2("mag_x_uT,mag_y_uT,mag_z_uT" + sphere.substr(sphere.find('\n')), "s2.csv");
  const auto c1 = run_cli({"calibrate", "--input", s1.path(), "--json"});
  const auto c2 = run_cli({"calibrate", "--input", s2.path(), "--json"});
  ASSERT_EQ(c1.code, 0) << c1.err;
  ASSERT_EQ(c2.code, 0) << c2.err;
  EXPECT_EQ(c2.out, c1.out);
  EXPECT_NE(c2.err.find("mx='mag_x_uT'"), std::string::npos) << c2.err;
  // A time in another unit than seconds is not taken for t_s.
  TempFile ms("Time (ms),mx,my,mz,ax,ay,az" + canon.substr(canon.find('\n')), "ms.csv");
  const auto rm = run_cli({"heading", "--input", ms.path()});
  ASSERT_EQ(rm.code, 0) << rm.err;
  EXPECT_EQ(rm.err.find("recognised"), std::string::npos) << rm.err;
}

// A role mapped onto another role's own column, which that role keeps, would read one column twice: mx=mz gave a
// heading from (mz, my, mz) and exit 0. A swap maps both roles and is an ordinary mapping.
TEST(CliIo, ColumnsRefuseOneColumnReadAsTwoRolesButAcceptASwap) {
  TempFile log("t_s,mx,my,mz,ax,ay,az\n0,20,0,40,0,0,-9.8\n", "log.csv");
  for (const char* spec : {"mx=mz", "t_s=mx", "ax=az,ay=ax"}) {
    const auto r = run_cli({"heading", "--input", log.path(), "--columns", spec});
    EXPECT_EQ(r.code, 2) << spec;
    EXPECT_NE(r.err.find("is also the column of"), std::string::npos) << spec << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << spec;
  }
  const auto swap = run_cli({"heading", "--input", log.path(), "--columns", "mx=my,my=mx"});
  ASSERT_EQ(swap.code, 0) << swap.err;
  // Level, m_b = (0, 20, 40) as read after the swap: psi = atan2(-m_y, m_x) = -90 deg, printed as 270.
  std::istringstream lines(swap.out);
  std::string header, row;
  ASSERT_TRUE(std::getline(lines, header) && std::getline(lines, row));
  EXPECT_EQ(header.rfind("t_s,roll_deg,pitch_deg,magnetic_heading_deg,", 0), 0u) << header;
  EXPECT_EQ(row.rfind("0,0.000000,0.000000,270.000000,", 0), 0u) << row;
  TempFile pts("date,lat_deg,lon_deg,height_km\n2026.0,45,-75,0\n", "pts.csv");
  EXPECT_EQ(run_cli({"field", "--input", pts.path(), "--columns", "lat_deg=lon_deg"}).code, 2);
}

// ---- names ----

TEST(CliIo, GeomagModelIsAcceptedByEveryCommandTakingAModel) {
  TempFile log(level_log(3), "log.csv");
  const auto a = run_cli(
      {"heading", "--input", log.path(), "--lat", "45", "--lon", "-75", "--date", "2026", "--geomag-model", "igrf14"});
  const auto b =
      run_cli({"heading", "--input", log.path(), "--lat", "45", "--lon", "-75", "--date", "2026", "--model", "igrf14"});
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_EQ(run_cli({"field", "--lat", "45", "--lon", "-75", "--date", "2026", "--geomag-model", "igrf14"}).out,
            run_cli({"field", "--lat", "45", "--lon", "-75", "--date", "2026", "--model", "igrf14"}).out);
  EXPECT_EQ(
      run_cli({"grid", "--lat-range", "0:1:1", "--lon-range", "0:1:1", "--date", "2026", "--geomag-model", "igrf14"})
          .code,
      0);
  TempFile rec(sphere_recording(), "rec.csv");
  EXPECT_EQ(run_cli({"calibrate", "--input", rec.path(), "--field-norm", "50", "--json"}).out,
            run_cli({"calibrate", "--input", rec.path(), "--field-magnitude", "50", "--json"}).out);
}

TEST(CliIo, OutsideValidityMessageSaysWhatIsWrongAndTheCliAddsTheFlag) {
  const auto r = run_cli({"field", "--lat", "10", "--lon", "10", "--date", "2031"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("extrapolation not allowed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--extrapolate"), std::string::npos) << r.err;
}

// ---- the staged reader: a read error loses nothing read before it ----

struct Batch {
  std::vector<int> rows;
};

TEST(StagedReader, ReadErrorConsumesTheRowsReadBeforeItOnOneAndTwoThreads) {
  for (int threads : {1, 2}) {
    constexpr int kRowsBeforeError = 2500, kBatchRows = 1000;  // the error comes inside the third batch
    int next = 0;
    std::vector<int> seen;
    auto fill = [&](Batch& b) {
      b.rows.clear();
      while (b.rows.size() < kBatchRows) {
        if (next == kRowsBeforeError) throw InputError("cannot read log.csv: Input/output error");
        b.rows.push_back(next++);
      }
      return true;
    };
    auto consume = [&](const Batch& b) { seen.insert(seen.end(), b.rows.begin(), b.rows.end()); };
    EXPECT_THROW((cli::run_staged<Batch>(threads, 4, fill, consume)), InputError);
    ASSERT_EQ(seen.size(), std::size_t{kRowsBeforeError}) << threads;
    for (int i = 0; i < kRowsBeforeError; ++i) ASSERT_EQ(seen[static_cast<std::size_t>(i)], i);
  }
}

}  // namespace
}  // namespace maghead
