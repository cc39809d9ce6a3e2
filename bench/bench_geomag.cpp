// Geomagnetic models: maghead vs GeographicLib 2.1.2 (MagneticModel, MagneticCircle) on the same points, fed the
// same coefficients (converted by geographiclib_model.cpp into GeographicLib's format in a temporary directory).
//
//   cmake -S . -B build-bench -DMAGHEAD_BUILD_BENCHMARKS=ON && cmake --build build-bench --target bench_geomag
//   build-bench/bench/bench_geomag --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Per-point time = the benchmark's time / items (items_per_second is reported). The first run of each model also
// checks that both libraries give the same field (counter max_diff_nT).
#include <benchmark/benchmark.h>
#include <unistd.h>
#include <GeographicLib/MagneticCircle.hpp>
#include <GeographicLib/MagneticModel.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "geographiclib_model.hpp"
#include "maghead/conventions.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/model.hpp"

namespace {

using maghead::deg_to_rad;

struct Point {
  double lat_deg, lon_deg, height_km, year;
};

// Points uniform on the sphere, heights 0..10 km, dates over the validity 2025..2030 (fixed seed).
const std::vector<Point>& points() {
  static const std::vector<Point> p = [] {
    std::mt19937_64 rng(2025);
    std::uniform_real_distribution<double> u(-1.0, 1.0), lon(-180.0, 180.0), h(0.0, 10.0), t(2025.0, 2030.0);
    std::vector<Point> v(4096);
    for (auto& x : v) x = {maghead::rad_to_deg(std::asin(u(rng))), lon(rng), h(rng), t(rng)};
    return v;
  }();
  return p;
}

struct Peer {
  std::shared_ptr<const maghead::geomag::Model> ours;
  std::unique_ptr<GeographicLib::MagneticModel> theirs;
};

// The model in both libraries (the GeographicLib copy written to a temporary directory, removed afterwards).
const Peer& peer(const std::string& name) {
  static std::map<std::string, Peer> cache;
  auto& p = cache[name];
  if (!p.ours) {
    p.ours = maghead::geomag::resolve_model(name);
    const auto dir = std::filesystem::temp_directory_path() / ("maghead_bench_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    maghead::bench::write_geographiclib_model(p.ours->data(), dir.string(), name);
    p.theirs = std::make_unique<GeographicLib::MagneticModel>(name, dir.string());
    std::filesystem::remove_all(dir);
  }
  return p;
}

// Largest difference between the two libraries over the points (field and rates, nT and nT/yr).
double max_difference(const Peer& p) {
  double worst = 0;
  for (const Point& q : points()) {
    const auto a = p.ours->field(deg_to_rad(q.lat_deg), deg_to_rad(q.lon_deg), q.height_km, q.year);
    double bx, by, bz, bxt, byt, bzt;  // east, north, up
    (*p.theirs)(q.year, q.lat_deg, q.lon_deg, q.height_km * 1000.0, bx, by, bz, bxt, byt, bzt);
    for (double d : {a.X_nT - by, a.Y_nT - bx, a.Z_nT + bz, a.Xdot_nT_per_yr - byt, a.Ydot_nT_per_yr - bxt,
                     a.Zdot_nT_per_yr + bzt})
      worst = std::max(worst, std::abs(d));
  }
  return worst;
}

void BM_maghead_point(benchmark::State& state, const std::string& name) {
  const Peer& p = peer(name);
  const auto& pts = points();
  for (auto _ : state) {
    for (const Point& q : pts) {
      const auto f = p.ours->field(deg_to_rad(q.lat_deg), deg_to_rad(q.lon_deg), q.height_km, q.year);
      benchmark::DoNotOptimize(f);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pts.size()));
  state.counters["max_diff_nT"] = max_difference(p);
}

void BM_geographiclib_point(benchmark::State& state, const std::string& name) {
  const Peer& p = peer(name);
  const auto& pts = points();
  for (auto _ : state) {
    for (const Point& q : pts) {
      double bx, by, bz, bxt, byt, bzt;
      (*p.theirs)(q.year, q.lat_deg, q.lon_deg, q.height_km * 1000.0, bx, by, bz, bxt, byt, bzt);
      benchmark::DoNotOptimize(bx + by + bz + bxt + byt + bzt);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pts.size()));
}

// A latitude circle of 360 points (1 deg apart), the circle set-up included.
constexpr int kCirclePoints = 360;
constexpr double kCircleLat_deg = 47.3, kCircleHeight_km = 1.2, kCircleYear = 2027.4;

void BM_maghead_circle(benchmark::State& state, const std::string& name) {
  const Peer& p = peer(name);
  for (auto _ : state) {
    const auto circle = p.ours->circle(deg_to_rad(kCircleLat_deg), kCircleHeight_km, kCircleYear);
    for (int k = 0; k < kCirclePoints; ++k) {
      const auto f = circle.at(deg_to_rad(-180.0 + k));
      benchmark::DoNotOptimize(f);
    }
  }
  state.SetItemsProcessed(state.iterations() * kCirclePoints);
}

void BM_geographiclib_circle(benchmark::State& state, const std::string& name) {
  const Peer& p = peer(name);
  for (auto _ : state) {
    const auto circle = p.theirs->Circle(kCircleYear, kCircleLat_deg, kCircleHeight_km * 1000.0);
    for (int k = 0; k < kCirclePoints; ++k) {
      double bx, by, bz, bxt, byt, bzt;
      circle(-180.0 + k, bx, by, bz, bxt, byt, bzt);
      benchmark::DoNotOptimize(bx + by + bz + bxt + byt + bzt);
    }
  }
  state.SetItemsProcessed(state.iterations() * kCirclePoints);
}

}  // namespace

BENCHMARK_CAPTURE(BM_maghead_point, wmm2025, std::string("wmm2025"));
BENCHMARK_CAPTURE(BM_geographiclib_point, wmm2025, std::string("wmm2025"));
BENCHMARK_CAPTURE(BM_maghead_point, wmmhr2025, std::string("wmmhr2025"));
BENCHMARK_CAPTURE(BM_geographiclib_point, wmmhr2025, std::string("wmmhr2025"));
BENCHMARK_CAPTURE(BM_maghead_circle, wmm2025, std::string("wmm2025"));
BENCHMARK_CAPTURE(BM_geographiclib_circle, wmm2025, std::string("wmm2025"));
BENCHMARK_CAPTURE(BM_maghead_circle, wmmhr2025, std::string("wmmhr2025"));
BENCHMARK_CAPTURE(BM_geographiclib_circle, wmmhr2025, std::string("wmmhr2025"));

BENCHMARK_MAIN();
