// Monte Carlo against the linearised prediction (small sigmas), reproducibility, and the sample statistics.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {
namespace {

// One tenth of the sigmas of the example block: the heading is then linear in the errors to about 1e-3
// of the spread, below the Monte Carlo error.
BudgetSigma small_sigmas() {
  BudgetSigma sd;
  sd.roll_rad = deg_to_rad(0.01);
  sd.pitch_rad = deg_to_rad(0.01);
  sd.declination_rad = deg_to_rad(0.03);
  sd.anomaly_uT = 0.1;
  sd.hard_iron_uT = 0.05;
  sd.soft_iron = 0.001;
  sd.noise_uT = 0.01;
  return sd;
}

constexpr std::size_t kTrials = 200'000;
// Monte Carlo error of a Gaussian sample of n: the standard deviation has a relative standard error of
// 1/sqrt(2 (n - 1)) (0.16 % for n = 200 000), the mean an error of std/sqrt(n). Agreement is required within
// 4 of these standard errors (a false alarm about once in 16 000 runs, for a fixed seed: never).
constexpr double kSigmas = 4.0;

TEST(BudgetMonteCarlo, StdAgreesWithTheLinearisedPredictionForSmallSigmas) {
  const Scenario s = Scenario::example_6_1();
  const BudgetSigma sd = small_sigmas();
  const LinearisedStd lin = linearised_std(s, sd);
  const MonteCarloResult mc = run_monte_carlo(s, sd, {kTrials, 7, 0, true});
  const double rel_se = 1.0 / std::sqrt(2.0 * (kTrials - 1));
  EXPECT_NEAR(mc.overall.std_rad, lin.total_rad, kSigmas * rel_se * lin.total_rad);
  for (std::size_t k = 0; k < kErrorSourceCount; ++k) {
    EXPECT_NEAR(mc.per_source[k].std_rad, lin.per_source_rad[k], kSigmas * rel_se * lin.per_source_rad[k])
        << error_source_name(error_source(k));
  }
  // The mean is the deterministic error (the scenario's errors are the means of the random errors).
  const Breakdown b = error_breakdown(s);
  const double mean_se = lin.total_rad / std::sqrt(static_cast<double>(kTrials));
  // Curvature adds a bias of order J'' sigma^2 ~ 1e-7 rad here, small against the 4 standard errors (1.7e-5 rad).
  EXPECT_NEAR(mc.overall.mean_rad, b.total_rad, kSigmas * mean_se);
  for (std::size_t k = 0; k < kBiasSourceCount; ++k) {
    EXPECT_NEAR(mc.per_source[k].mean_rad, b.contribution_rad[k],
                kSigmas * lin.per_source_rad[k] / std::sqrt(kTrials) + 1e-7)
        << error_source_name(error_source(k));
  }
  // RMS^2 = mean^2 + std^2 (n-1)/n.
  const double n = kTrials;
  EXPECT_NEAR(mc.overall.rms_rad * mc.overall.rms_rad,
              mc.overall.mean_rad * mc.overall.mean_rad + mc.overall.std_rad * mc.overall.std_rad * (n - 1) / n, 1e-12);
}

TEST(BudgetMonteCarlo, ZeroSigmaGivesTheDeterministicError) {
  const Scenario s = Scenario::example_6_1();
  const MonteCarloResult mc = run_monte_carlo(s, BudgetSigma{}, {10, 1, 0, true});
  EXPECT_NEAR(rad_to_deg(mc.overall.mean_rad), 4.644700992, 0.5e-9);
  EXPECT_EQ(mc.overall.std_rad, 0.0);
  EXPECT_NEAR(mc.overall.p95_abs_rad, mc.overall.mean_rad, 1e-15);
  const Breakdown b = error_breakdown(s);
  for (std::size_t k = 0; k < kBiasSourceCount; ++k)
    EXPECT_NEAR(mc.per_source[k].mean_rad, b.contribution_rad[k], 1e-15);
}

TEST(BudgetMonteCarlo, ReproducibleForASeedWhateverTheThreadCount) {
  const Scenario s = Scenario::example_6_1();
  const BudgetSigma sd = small_sigmas();
  const std::size_t n = 3 * kMonteCarloChunk + 123;  // a partial last chunk
  const MonteCarloResult a = run_monte_carlo(s, sd, {n, 99, 1, true});
  for (const unsigned threads : {2u, 3u, 8u}) {
    const MonteCarloResult b = run_monte_carlo(s, sd, {n, 99, threads, true});
    EXPECT_EQ(a.overall.mean_rad, b.overall.mean_rad) << threads;
    EXPECT_EQ(a.overall.std_rad, b.overall.std_rad) << threads;
    EXPECT_EQ(a.overall.p95_abs_rad, b.overall.p95_abs_rad) << threads;
    for (std::size_t k = 0; k < kErrorSourceCount; ++k) EXPECT_EQ(a.per_source[k].std_rad, b.per_source[k].std_rad);
  }
  const MonteCarloResult c = run_monte_carlo(s, sd, {n, 100, 2, true});
  EXPECT_NE(a.overall.mean_rad, c.overall.mean_rad);
}

TEST(BudgetMonteCarlo, TrialCountOutOfRangeThrows) {
  const Scenario s = Scenario::example_6_1();
  EXPECT_THROW(run_monte_carlo(s, small_sigmas(), {0, 1, 0, true}), InputError);
  EXPECT_THROW(run_monte_carlo(s, small_sigmas(), {kMaxMonteCarloTrials + 1, 1, 0, true}), InputError);
}

TEST(BudgetStatistics, KnownSample) {
  std::vector<double> x;
  for (int k = 1; k <= 20; ++k) x.push_back(k % 2 ? -k : k);  // -1, 2, -3, ..., 20
  const ErrorStatistics st = error_statistics(x);
  // mean = (2 + 4 + ... + 20 - 1 - 3 - ... - 19) / 20 = 10 / 20; sum of squares = 2870.
  EXPECT_DOUBLE_EQ(st.mean_rad, 0.5);
  EXPECT_DOUBLE_EQ(st.rms_rad, std::sqrt(2870.0 / 20.0));
  EXPECT_DOUBLE_EQ(st.std_rad, std::sqrt((2870.0 - 20.0 * 0.25) / 19.0));
  EXPECT_EQ(st.p95_abs_rad, 19.0);  // nearest rank: ceil(0.95 * 20) = 19th smallest |x|
  const ErrorStatistics one = error_statistics(std::vector<double>{-0.25});
  EXPECT_TRUE(std::isnan(one.std_rad));  // one trial: no spread to estimate (issue 14 item 10)
  EXPECT_EQ(one.p95_abs_rad, 0.25);
}

}  // namespace
}  // namespace maghead
