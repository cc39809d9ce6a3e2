// Calibration benchmarks: the full ellipsoid fit (Li-Griffiths + robust Levenberg-Marquardt) at several N, with
// its complexity, and the peer for the algebraic step: the 10x10 scatter matrix accumulated in one pass (maghead)
// against building the N x 10 design matrix and forming D^T D (the textbook / NumPy form of Li & Griffiths).
#include <benchmark/benchmark.h>

#include <map>
#include <random>
#include <vector>

#include "algebraic_fit.hpp"
#include "maghead/attitude.hpp"
#include "maghead/calibration.hpp"
#include "maghead/conventions.hpp"
#include "maghead/field.hpp"

namespace {

using namespace maghead;

struct Data {
  std::vector<Vec3> m;
  std::vector<Mat3> C;
  Vec3 m_n;
};

// Uniform random attitudes, Example 6.1-like field, symmetric soft iron, hard iron, 0.2 uT noise; 2 % spikes.
const Data& data(std::size_t n) {
  static std::map<std::size_t, Data> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Data d;
  d.m_n = field_ned(45.0, deg_to_rad(10.0), deg_to_rad(40.0));
  Mat3 W;
  W << 1.05, 0.02, -0.01, 0.02, 0.97, 0.015, -0.01, 0.015, 1.02;
  const Vec3 b(12.0, -7.0, 25.0);
  std::mt19937_64 rng(n);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 0.2);
  for (std::size_t i = 0; i < n; ++i) {
    const Mat3 C = dcm_body_from_nav({kPi * u(rng), std::asin(u(rng)), kPi * u(rng)});
    Vec3 m = b + W * (C * d.m_n) + Vec3(g(rng), g(rng), g(rng));
    if (i % 50 == 0) m += Vec3(20.0, -15.0, 10.0);
    d.m.push_back(m);
    d.C.push_back(C);
  }
  return cache.emplace(n, std::move(d)).first->second;
}

void BM_EllipsoidFit(benchmark::State& state) {
  const Data& d = data(static_cast<std::size_t>(state.range(0)));
  CalibrationOptions o;
  o.field_magnitude = 45.0;
  for (auto _ : state) {
    CalibrationResult r = calibrate_magnetometer(d.m, o);
    benchmark::DoNotOptimize(r);
    if (r.status != CalibrationStatus::ok) state.SkipWithError(r.message.c_str());
    state.counters["iterations"] = r.iterations;
  }
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_EllipsoidFit)
    ->RangeMultiplier(10)
    ->Range(1000, 100000)
    ->Arg(300000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

void BM_SphereFit(benchmark::State& state) {
  const Data& d = data(static_cast<std::size_t>(state.range(0)));
  CalibrationOptions o;
  o.model = CalibrationModel::sphere;
  for (auto _ : state) benchmark::DoNotOptimize(calibrate_magnetometer(d.m, o));
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_SphereFit)
    ->RangeMultiplier(10)
    ->Range(1000, 100000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

void BM_AttitudeAided(benchmark::State& state) {
  const Data& d = data(static_cast<std::size_t>(state.range(0)));
  CalibrationOptions o;
  o.model = CalibrationModel::attitude_aided;
  for (auto _ : state) benchmark::DoNotOptimize(calibrate_with_attitude(d.m, d.C, d.m_n, o));
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_AttitudeAided)->Arg(100000)->Unit(benchmark::kMillisecond);

// ---- the algebraic step: one-pass scatter vs dense design matrix (peer) ----

void BM_Scatter_OnePass(benchmark::State& state) {
  const Data& d = data(static_cast<std::size_t>(state.range(0)));
  const calib::Normalisation nrm = calib::normalisation(d.m);
  for (auto _ : state) {
    const calib::Scatter10 S = calib::ellipsoid_scatter(d.m, nrm);
    benchmark::DoNotOptimize(calib::fit_ellipsoid_li_griffiths(S, nrm));
  }
}
BENCHMARK(BM_Scatter_OnePass)->Arg(100000)->Unit(benchmark::kMillisecond);

void BM_Scatter_DenseDesign_Peer(benchmark::State& state) {
  const Data& d = data(static_cast<std::size_t>(state.range(0)));
  const calib::Normalisation nrm = calib::normalisation(d.m);
  const double inv = 1.0 / nrm.scale;
  for (auto _ : state) {
    Eigen::MatrixXd D(static_cast<Eigen::Index>(d.m.size()), 10);
    for (std::size_t i = 0; i < d.m.size(); ++i)
      D.row(static_cast<Eigen::Index>(i)) = calib::ellipsoid_design_row((d.m[i] - nrm.centre) * inv).transpose();
    const calib::Scatter10 S = D.transpose() * D;
    benchmark::DoNotOptimize(calib::fit_ellipsoid_li_griffiths(S, nrm));
  }
}
BENCHMARK(BM_Scatter_DenseDesign_Peer)->Arg(100000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
