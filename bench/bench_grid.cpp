// `maghead grid` (issue 15 item 5): the streaming tiles of the CLI against its previous implementation, blocks of
// 64 whole latitude rows held as strings (main at 54c4fbf, rebuilt here from the public geomag API and the same
// number formatting), in the same run, on the same grid, both writing to a stream that discards the bytes (and
// counts them: they differ only by the float noise of the peer's coordinates, -163.04000000000002 for -163.04).
//
// Run:  build/bench/bench_grid --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
// Points per second are items_per_second. MAGHEAD_BENCH_GRID_LON sets the longitudes per row (default 9001, i.e.
// a 0.04 deg step over 360 deg; 64 rows). Memory is not measured here: see docs/geomag.md for the RSS figures of
// the CLI at 64 x 90 001 points (/usr/bin/time).
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <ostream>
#include <streambuf>
#include <string>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "maghead/conventions.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/elements.hpp"
#include "maghead/geomag/model.hpp"
#include "output.hpp"

namespace {

constexpr std::size_t kRows = 64;
constexpr double kDate = 2026.5;

std::size_t lon_count() {
  const char* env = std::getenv("MAGHEAD_BENCH_GRID_LON");
  return env ? std::max<std::size_t>(2, std::strtoull(env, nullptr, 10)) : 9001;
}

// Counts and discards what is written.
class CountingBuf : public std::streambuf {
 public:
  std::size_t bytes = 0;

 protected:
  std::streamsize xsputn(const char*, std::streamsize n) override {
    bytes += static_cast<std::size_t>(n);
    return n;
  }
  int_type overflow(int_type c) override {
    if (c != traits_type::eof()) ++bytes;
    return c;
  }
};

std::string lon_range(std::size_t n) { return fmt::format("-180:180:{}", 360.0 / static_cast<double>(n - 1)); }

void BM_GridCliStreaming(benchmark::State& state) {
  const std::size_t n_lon = lon_count();
  const std::string lon = lon_range(n_lon);
  std::size_t bytes = 0;
  for (auto _ : state) {
    CountingBuf buf;
    std::ostream out(&buf);
    std::ostream err(nullptr);
    const int code =
        maghead::cli::run({"grid", "--lat-range", "0:63:1", "--lon-range", lon, "--date", "2026.5"}, out, err);
    if (code != 0) state.SkipWithError("grid failed");
    bytes = buf.bytes;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kRows * n_lon));
  state.counters["bytes"] = static_cast<double>(bytes);
}

// The previous implementation: 64 latitude rows at a time, each row a string, rows shared among the cores, then
// written in order (the memory of 64 whole rows).
void BM_GridRowBlocksPeer(benchmark::State& state) {
  using namespace maghead;
  const std::size_t n_lon = lon_count();
  const double step = 360.0 / static_cast<double>(n_lon - 1);
  const auto model = geomag::resolve_model("wmm2025");
  const unsigned n_threads = std::max(1u, std::thread::hardware_concurrency());
  std::size_t bytes = 0;
  for (auto _ : state) {
    CountingBuf buf;
    std::ostream out(&buf);
    out << "lat_deg,lon_deg,X_nT,Y_nT,Z_nT,H_nT,F_nT,I_deg,D_deg,GV_deg,Xdot_nT_per_yr,Ydot_nT_per_yr,Zdot_nT_per_yr,"
           "Hdot_nT_per_yr,Fdot_nT_per_yr,Idot_deg_per_yr,Ddot_deg_per_yr,zone\n";
    std::vector<std::string> rows(kRows);
    std::atomic<std::size_t> next{0};
    auto work = [&] {
      for (std::size_t i; (i = next++) < kRows;) {
        const double lat_deg = static_cast<double>(i);
        const geomag::LatitudeCircle circle = model->circle(deg_to_rad(lat_deg), 0.0, kDate);
        std::string& s = rows[i];
        for (std::size_t k = 0; k < n_lon; ++k) {
          const double lon_deg = -180.0 + static_cast<double>(k) * step;
          const geomag::FieldPoint p =
              geomag::to_elements(circle.at(deg_to_rad(lon_deg)), lat_deg, lon_deg, model->error_model());
          s += cli::round_trip(lat_deg) + "," + cli::round_trip(lon_deg);
          for (double v : {p.X_nT, p.Y_nT, p.Z_nT, p.H_nT, p.F_nT, p.I_deg, p.D_deg}) s += "," + cli::round_trip(v);
          s += "," + (p.GV_deg ? cli::round_trip(*p.GV_deg) : std::string());
          for (double v : {p.Xdot_nT_per_yr, p.Ydot_nT_per_yr, p.Zdot_nT_per_yr, p.Hdot_nT_per_yr, p.Fdot_nT_per_yr,
                           p.Idot_deg_per_yr, p.Ddot_deg_per_yr})
            s += "," + cli::round_trip(v);
          s += "," + std::string(geomag::zone_name(p.zone));
          s += '\n';
        }
      }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < std::min<std::size_t>(n_threads, kRows); ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    for (const auto& r : rows) out << r;
    bytes = buf.bytes;
    benchmark::DoNotOptimize(bytes);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kRows * n_lon));
  state.counters["bytes"] = static_cast<double>(bytes);
}

BENCHMARK(BM_GridCliStreaming)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_GridRowBlocksPeer)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
