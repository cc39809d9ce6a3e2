// The whole-tool peer of `maghead ahrs` (issue 11: the tool must be at least 2x faster than "a plain C++ program
// that reads the same CSV with strtod, runs VQF and writes quaternions"): this program. It reads a CSV with a
// header line (columns t_s, gx, gy, gz, ax, ay, az, mx, my, mz, in any order, others ignored; BROAD's names
// gyr_x_rad_s ... mag_z_uT are accepted too) with fgets + strtod, runs the VQF peer (vqf_peer.hpp) at the
// sampling time of the first two rows, and prints `t_s,q_w,q_x,q_y,q_z` (VQF's 9D quaternion, sensor to ENU with
// magnetic north) with printf("%.9g"). Empty magnetometer cells = no magnetometer sample. A row that cannot be
// read is reported with its line number on stderr and skipped; the exit code is then 2.
//
// usage: vqf_csv INPUT.csv [OUTPUT.csv]   (OUTPUT default: stdout)
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "vqf_peer.hpp"

namespace {

constexpr int kColumns = 10;  // t, g xyz, a xyz, m xyz
const char* const kNames[kColumns][2] = {
    {"t_s", "t_s"},       {"gx", "gyr_x_rad_s"}, {"gy", "gyr_y_rad_s"}, {"gz", "gyr_z_rad_s"}, {"ax", "acc_x_m_s2"},
    {"ay", "acc_y_m_s2"}, {"az", "acc_z_m_s2"},  {"mx", "mag_x_uT"},    {"my", "mag_y_uT"},    {"mz", "mag_z_uT"}};

// Splits line at commas in place into fields; returns their number.
std::size_t split(char* line, std::vector<char*>& fields) {
  fields.clear();
  char* p = line;
  for (;;) {
    fields.push_back(p);
    char* c = std::strchr(p, ',');
    if (!c) break;
    *c = '\0';
    p = c + 1;
  }
  char* last = fields.back();
  last[std::strcspn(last, "\r\n")] = '\0';
  return fields.size();
}

struct Row {
  std::array<double, kColumns> v{};
  bool has_mag = false;
};

// Parses the mapped fields; false when a required one is missing or not a finite number.
bool parse(const std::vector<char*>& f, const std::array<int, kColumns>& col, Row& r) {
  int mag_empty = 0;
  for (int i = 0; i < kColumns; ++i) {
    if (col[i] >= int(f.size())) return false;
    const char* s = f[col[i]];
    if (i >= 7 && *s == '\0') {
      ++mag_empty;
      continue;
    }
    char* end = nullptr;
    errno = 0;
    r.v[i] = std::strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(r.v[i])) return false;
  }
  if (mag_empty != 0 && mag_empty != 3) return false;
  r.has_mag = mag_empty == 0;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: vqf_csv INPUT.csv [OUTPUT.csv]\n");
    return 2;
  }
  std::FILE* in = std::fopen(argv[1], "rb");
  if (!in) {
    std::fprintf(stderr, "vqf_csv: cannot open %s: %s\n", argv[1], std::strerror(errno));
    return 2;
  }
  std::FILE* out = argc == 3 ? std::fopen(argv[2], "wb") : stdout;
  if (!out) {
    std::fprintf(stderr, "vqf_csv: cannot create %s: %s\n", argv[2], std::strerror(errno));
    return 2;
  }
  std::vector<char> buf(1 << 16);
  std::vector<char*> fields;
  if (!std::fgets(buf.data(), int(buf.size()), in)) {
    std::fprintf(stderr, "vqf_csv: %s: no header line\n", argv[1]);
    return 2;
  }
  split(buf.data(), fields);
  std::array<int, kColumns> col{};
  for (int i = 0; i < kColumns; ++i) {
    col[i] = -1;
    for (std::size_t j = 0; j < fields.size(); ++j)
      if (std::strcmp(fields[j], kNames[i][0]) == 0 || std::strcmp(fields[j], kNames[i][1]) == 0) col[i] = int(j);
    if (col[i] < 0) {
      std::fprintf(stderr, "vqf_csv: %s:1: no column %s\n", argv[1], kNames[i][0]);
      return 2;
    }
  }
  std::fprintf(out, "t_s,q_w,q_x,q_y,q_z\n");
  std::optional<vqf_peer::Vqf> vqf;
  std::optional<Row> first;  // held until the second row gives the sampling time
  const auto run = [&](const Row& r) {
    const double* mag = r.has_mag ? &r.v[7] : nullptr;
    vqf->update(&r.v[1], &r.v[4], mag);
    const auto q = vqf->quat9d();
    const double s = q[0] < 0 ? -1.0 : 1.0;
    std::fprintf(out, "%.9g,%.9g,%.9g,%.9g,%.9g\n", r.v[0], s * q[0], s * q[1], s * q[2], s * q[3]);
  };
  long line = 1, bad = 0;
  while (std::fgets(buf.data(), int(buf.size()), in)) {
    ++line;
    split(buf.data(), fields);
    Row r;
    if (!parse(fields, col, r)) {
      std::fprintf(stderr, "vqf_csv: %s:%ld: bad row, skipped\n", argv[1], line);
      ++bad;
      continue;
    }
    if (!vqf) {
      if (!first) {
        first = r;
        continue;
      }
      const double ts = r.v[0] - first->v[0];
      if (!(ts > 0)) {
        std::fprintf(stderr, "vqf_csv: %s:%ld: time does not increase\n", argv[1], line);
        return 2;
      }
      vqf.emplace(ts);
      run(*first);
    }
    run(r);
  }
  if (std::ferror(in)) {
    std::fprintf(stderr, "vqf_csv: cannot read %s\n", argv[1]);
    return 2;
  }
  if (first && !vqf) {
    std::fprintf(stderr, "vqf_csv: %s: one data row only, no sampling time\n", argv[1]);
    return 2;
  }
  if (std::fflush(out) != 0 || std::ferror(out) || (out != stdout && std::fclose(out) != 0)) {
    std::fprintf(stderr, "vqf_csv: cannot write the output\n");
    return 2;
  }
  std::fclose(in);
  return bad ? 2 : 0;
}
