// The heading pipeline: (1) the whole `maghead heading` run (parse, compute, write) on a 10-million-row synthetic
// CSV, and (2) the same computation as a plain awk script (bench/heading_peer.awk, run by mawk/gawk/awk) on the
// same file, in the same run; (3) the per-sample computation alone (no I/O): one sample per call
// (BM_PerSample*) and through the span overloads, 4096 samples per call in blocks of 64 (BM_Block*, the CLI's path).
//
// Run:  build/bench/bench_pipeline --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
// Rows per second are reported as items_per_second; compare the medians of BM_HeadingCli and BM_AwkPeer.
// MAGHEAD_BENCH_ROWS overrides the row count (default 10,000,000; about 600 MB of CSV in the temp dir).
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "maghead/attitude.hpp"
#include "maghead/field.hpp"
#include "maghead/pipeline.hpp"

namespace {

using maghead::Vec3;

std::size_t row_count() {
  const char* env = std::getenv("MAGHEAD_BENCH_ROWS");
  return env ? std::strtoull(env, nullptr, 10) : 10'000'000;
}

// The synthetic recording: random attitudes (tilt up to 30 deg), a 50 uT field of dip 62 deg, a hard iron of a few
// uT, 0.3 uT and 0.02 m/s^2 noise; values printed as a logger would (3 and 4 decimals).
struct Recording {
  std::filesystem::path dir, csv, out_cli, out_awk;
  std::size_t rows = 0;
  Recording() {
    rows = row_count();
    dir = std::filesystem::temp_directory_path() / fmt::format("maghead_bench_pipeline_{}", ::getpid());
    std::filesystem::create_directories(dir);
    csv = dir / "log.csv";
    out_cli = dir / "out_cli.csv";
    out_awk = dir / "out_awk.csv";
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> tilt(-0.5, 0.5), yaw(0.0, 6.283185307179586);
    std::normal_distribution<double> g(0.0, 1.0);
    const Vec3 m_n = maghead::field_ned(50.0, 0.05, 1.08);
    const Vec3 hard_iron(3.0, -2.0, 1.5);
    std::FILE* f = std::fopen(csv.c_str(), "wb");
    std::string buf = "t_s,mx,my,mz,ax,ay,az\n";
    for (std::size_t i = 0; i < rows; ++i) {
      const maghead::Mat3 C = maghead::dcm_body_from_nav({tilt(rng), tilt(rng), yaw(rng)});
      const Vec3 m = C * m_n + hard_iron + 0.3 * Vec3(g(rng), g(rng), g(rng));
      const Vec3 a = C * Vec3(0, 0, -9.80665) + 0.02 * Vec3(g(rng), g(rng), g(rng));
      fmt::format_to(std::back_inserter(buf), "{:.4f},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},{:.4f}\n", 0.01 * double(i),
                     m.x(), m.y(), m.z(), a.x(), a.y(), a.z());
      if (buf.size() > (1u << 20)) {
        std::fwrite(buf.data(), 1, buf.size(), f);
        buf.clear();
      }
    }
    std::fwrite(buf.data(), 1, buf.size(), f);
    std::fclose(f);
  }
  ~Recording() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

Recording& recording() {
  static Recording r;
  return r;
}

constexpr const char* kCalibration = R"({"hard_iron": [3.0, -2.0, 1.5], "soft_iron": [[1,0,0],[0,1,0],[0,0,1]]})";

void BM_HeadingCli(benchmark::State& state) {
  Recording& rec = recording();
  const std::string cal = (rec.dir / "cal.json").string();
  std::ofstream(cal) << kCalibration;
  std::ostringstream out, err;
  for (auto _ : state) {
    const int code = maghead::cli::run({"heading", "--input", rec.csv.string(), "--output", rec.out_cli.string(),
                                        "--calibration", cal, "--declination-deg", "2.9"},
                                       out, err);
    if (code != 0) state.SkipWithError(("maghead heading failed: " + err.str()).c_str());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * rec.rows));
}

std::string awk_program() {
  for (const char* a : {"mawk", "gawk", "awk"})
    if (std::system(fmt::format("command -v {} >/dev/null 2>&1", a).c_str()) == 0) return a;
  return "";
}

void BM_AwkPeer(benchmark::State& state) {
  Recording& rec = recording();
  const std::string awk = awk_program();
  if (awk.empty()) {
    state.SkipWithError("no awk found");
    return;
  }
  state.SetLabel(awk);
  // Identity soft iron and axes, hard iron as the calibration above; thresholds = the pipeline defaults.
  const std::string cmd = fmt::format(
      "{} -F, -v a11=1 -v a12=0 -v a13=0 -v a21=0 -v a22=1 -v a23=0 -v a31=0 -v a32=0 -v a33=1 "
      "-v c11=1 -v c12=0 -v c13=0 -v c21=0 -v c22=1 -v c23=0 -v c31=0 -v c32=0 -v c33=1 "
      "-v b1=3.0 -v b2=-2.0 -v b3=1.5 -v decl=2.9 -v ntol=0.06 -v dtol=0.069813170079773182 -v ttol=0.05 "
      "-v wtol=0.15 -v g=9.80665 -v warm=200 -v rate=1e-6 -f {} {} > {}",
      awk, MAGHEAD_BENCH_AWK_SCRIPT, rec.csv.string(), rec.out_awk.string());
  for (auto _ : state)
    if (std::system(cmd.c_str()) != 0) state.SkipWithError("awk failed");
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * rec.rows));
}

// Per-sample computation alone: 4096 precomputed samples, cycled.
struct Samples {
  std::vector<Vec3> m, f;
  Samples() {
    std::mt19937_64 rng(1);
    std::normal_distribution<double> g(0.0, 1.0);
    for (int i = 0; i < 4096; ++i) {
      m.emplace_back(20 + g(rng), 5 + g(rng), 40 + g(rng));
      f.emplace_back(0.5 * g(rng), 0.5 * g(rng), -9.8 + 0.1 * g(rng));
    }
  }
};

maghead::PipelineSettings bench_settings() {
  maghead::PipelineSettings s;
  s.calibration.hard_iron_s = Vec3(3.0, -2.0, 1.5);
  s.calibration.W << 1.02, 0.01, 0, 0.01, 0.98, 0.02, 0, 0.02, 1.0;
  s.axes = maghead::parse_sensor_axes("y,x,-z");
  s.declination_rad = 0.05;
  return s;
}

void BM_PerSampleAccelerometer(benchmark::State& state) {
  static const Samples s;
  maghead::HeadingPipeline p(bench_settings());
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.process(s.m[i], s.f[i]));
    i = (i + 1) & 4095;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_PerSampleGivenAttitude(benchmark::State& state) {
  static const Samples s;
  maghead::HeadingPipeline p(bench_settings());
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.process_with_attitude(s.m[i], 0.001 * s.f[i].x(), 0.001 * s.f[i].y()));
    i = (i + 1) & 4095;
  }
  state.SetItemsProcessed(state.iterations());
}

// The span overloads (the CLI's path): the same 4096 samples per call, blocks of 64 inside.
void BM_BlockAccelerometer(benchmark::State& state) {
  static const Samples s;
  maghead::HeadingPipeline p(bench_settings());
  std::vector<maghead::SampleResult> out(s.m.size());
  for (auto _ : state) {
    p.process(s.m, s.f, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * s.m.size()));
}

void BM_BlockGivenAttitude(benchmark::State& state) {
  static const Samples s;
  std::vector<double> roll, pitch;
  for (const auto& f : s.f) {
    roll.push_back(0.001 * f.x());
    pitch.push_back(0.001 * f.y());
  }
  maghead::HeadingPipeline p(bench_settings());
  std::vector<maghead::SampleResult> out(s.m.size());
  for (auto _ : state) {
    p.process_with_attitude(s.m, roll, pitch, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * s.m.size()));
}

}  // namespace

BENCHMARK(BM_PerSampleAccelerometer);
BENCHMARK(BM_PerSampleGivenAttitude);
BENCHMARK(BM_BlockAccelerometer);
BENCHMARK(BM_BlockGivenAttitude);
BENCHMARK(BM_HeadingCli)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_AwkPeer)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK_MAIN();
