// The heading error budget's Monte Carlo: 1 million trials of Example 6.1 with the sigma block of issue 6.
//  (1) run_monte_carlo, all sources only (the issue's target: under 1 s on this 2-core machine);
//  (2) run_monte_carlo with each source alone as well (8 chain evaluations per trial);
//  (3) peer: the straightforward single-threaded loop, perturbing a Scenario and calling run_scenario per trial.
//
// Run:  build/bench/bench_budget --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Compare the medians (real time; the Monte Carlo uses every core).
#include <benchmark/benchmark.h>

#include <random>

#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"

namespace {

constexpr std::size_t kTrials = 1'000'000;

maghead::BudgetSigma issue_sigmas() {
  maghead::BudgetSigma sd;
  sd.roll_rad = maghead::deg_to_rad(0.1);
  sd.pitch_rad = maghead::deg_to_rad(0.1);
  sd.declination_rad = maghead::deg_to_rad(0.3);
  sd.anomaly_uT = 1.0;
  sd.hard_iron_uT = 0.5;
  sd.soft_iron = 0.01;
  sd.noise_uT = 0.1;
  return sd;
}

void run_library(benchmark::State& state, bool per_source) {
  const maghead::Scenario s = maghead::Scenario::example_6_1();
  const maghead::BudgetSigma sd = issue_sigmas();
  for (auto _ : state) {
    const auto r = maghead::run_monte_carlo(s, sd, {kTrials, 42, 0, per_source});
    benchmark::DoNotOptimize(r.overall.std_rad);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kTrials));
}

void BM_MonteCarlo(benchmark::State& state) { run_library(state, false); }
void BM_MonteCarloPerSource(benchmark::State& state) { run_library(state, true); }

// The peer: one Scenario copy and one run_scenario per trial, one thread; the same random model.
void BM_NaiveLoopPeer(benchmark::State& state) {
  const maghead::Scenario s0 = maghead::Scenario::example_6_1();
  const maghead::BudgetSigma sd = issue_sigmas();
  for (auto _ : state) {
    std::mt19937_64 rng(42);
    std::normal_distribution<double> n(0.0, 1.0);
    std::vector<double> err(kTrials);
    for (std::size_t t = 0; t < kTrials; ++t) {
      maghead::Scenario s = s0;
      s.roll_error_rad += sd.roll_rad * n(rng);
      s.pitch_error_rad += sd.pitch_rad * n(rng);
      s.declination_error_rad += sd.declination_rad * n(rng);
      for (int k = 0; k < 3; ++k) s.anomaly_n_uT(k) += sd.anomaly_uT * n(rng);
      for (int k = 0; k < 3; ++k) s.hard_iron_b_uT(k) += sd.hard_iron_uT * n(rng);
      for (int k = 0; k < 9; ++k) s.soft_iron_M(k / 3, k % 3) += sd.soft_iron * n(rng);
      for (int k = 0; k < 3; ++k) s.hard_iron_b_uT(k) += sd.noise_uT * n(rng);  // white noise adds like b_m
      err[t] = maghead::run_scenario(s).heading_error_rad;
    }
    const auto st = maghead::error_statistics(err);
    benchmark::DoNotOptimize(st.std_rad);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kTrials));
}

}  // namespace

BENCHMARK(BM_MonteCarlo)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MonteCarloPerSource)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NaiveLoopPeer)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
