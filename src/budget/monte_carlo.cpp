// Monte Carlo of the heading error and the statistics of a sample.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>
#include <thread>

#include "maghead/attitude.hpp"
#include "maghead/budget.hpp"
#include "maghead/error.hpp"
#include "maghead/field.hpp"
#include "maghead/heading.hpp"
#include "maghead/sensor_model.hpp"

namespace maghead {

ErrorStatistics error_statistics(std::span<const double> errors_rad) {
  ErrorStatistics st;
  const std::size_t n = errors_rad.size();
  if (n == 0) return st;
  double sum = 0.0, sum_sq = 0.0;
  for (const double e : errors_rad) {
    sum += e;
    sum_sq += e * e;
  }
  st.mean_rad = sum / static_cast<double>(n);
  st.rms_rad = std::sqrt(sum_sq / static_cast<double>(n));
  double dev_sq = 0.0;  // second pass: no cancellation when the mean is large against the spread
  for (const double e : errors_rad) dev_sq += (e - st.mean_rad) * (e - st.mean_rad);
  // One trial has no spread to estimate: undefined (NaN), not 0.
  st.std_rad = n > 1 ? std::sqrt(dev_sq / static_cast<double>(n - 1)) : std::numeric_limits<double>::quiet_NaN();
  std::vector<double> abs_err(n);
  std::transform(errors_rad.begin(), errors_rad.end(), abs_err.begin(), [](double e) { return std::abs(e); });
  const std::size_t rank = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(n)));  // 1-based
  const auto nth = abs_err.begin() + static_cast<std::ptrdiff_t>(rank - 1);
  std::nth_element(abs_err.begin(), nth, abs_err.end());
  st.p95_abs_rad = *nth;
  return st;
}

namespace {

// The error-free part of the chain, computed once per run.
struct Chain {
  Mat3 C_b_n;
  Vec3 m_E_n;
  double roll_rad, pitch_rad, yaw_rad, declination_rad;
};

// The values of every error of one trial.
struct Errors {
  double roll_rad = 0.0, pitch_rad = 0.0, declination_rad = 0.0;
  Vec3 anomaly_n = Vec3::Zero();
  Vec3 hard_iron_b = Vec3::Zero();
  Mat3 soft_iron_M = Mat3::Zero();
  Vec3 noise_b = Vec3::Zero();
};

Chain chain_of(const Scenario& s) {
  return {dcm_body_from_nav(s.attitude),
          field_ned(s.field_magnitude_uT, s.declination_rad, s.dip_rad),
          s.attitude.roll_rad,
          s.attitude.pitch_rad,
          s.attitude.yaw_rad,
          s.declination_rad};
}

Errors errors_of(const Scenario& s) {
  Errors e;
  e.roll_rad = s.roll_error_rad;
  e.pitch_rad = s.pitch_error_rad;
  e.declination_rad = s.declination_error_rad;
  e.anomaly_n = s.anomaly_n_uT;
  e.hard_iron_b = s.hard_iron_b_uT;
  e.soft_iron_M = s.soft_iron_M;
  return e;
}

// The part of e that belongs to `source`, all other errors zero.
Errors only(const Errors& e, ErrorSource source) {
  Errors out;
  switch (source) {
    case ErrorSource::roll_error:
      out.roll_rad = e.roll_rad;
      break;
    case ErrorSource::pitch_error:
      out.pitch_rad = e.pitch_rad;
      break;
    case ErrorSource::declination_error:
      out.declination_rad = e.declination_rad;
      break;
    case ErrorSource::anomaly:
      out.anomaly_n = e.anomaly_n;
      break;
    case ErrorSource::hard_iron:
      out.hard_iron_b = e.hard_iron_b;
      break;
    case ErrorSource::soft_iron:
      out.soft_iron_M = e.soft_iron_M;
      break;
    case ErrorSource::noise:
      out.noise_b = e.noise_b;
      break;
  }
  return out;
}

// The chain of run_scenario (eq. 6.9, 6.6, 6.7) with the error-free part precomputed.
double heading_error_of(const Chain& c, const Errors& e) {
  const Vec3 m_b = magnetometer_measurement(c.C_b_n, c.m_E_n, e.anomaly_n, e.hard_iron_b, e.soft_iron_M) + e.noise_b;
  const MagneticHeading h = magnetic_heading(m_b, c.roll_rad + e.roll_rad, c.pitch_rad + e.pitch_rad);
  return heading_error_rad(true_heading_rad(h.heading_rad, c.declination_rad + e.declination_rad), c.yaw_rad);
}

// SplitMix64 finaliser: decorrelates the seeds of neighbouring chunks.
std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// xoshiro256++ (Blackman and Vigna, 2019), state filled by SplitMix64 from one 64-bit seed: a fast engine with a
// 2^256 period, so independent chunk streams never meet in practice.
class Xoshiro256pp {
 public:
  explicit Xoshiro256pp(std::uint64_t seed) {
    for (auto& w : s_) w = mix64(seed += 0x9E3779B97F4A7C15ULL);
  }
  std::uint64_t operator()() {
    const std::uint64_t r = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return r;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

// Standard normal deviates by the Marsaglia polar method (two per accepted pair), uniforms from the top 53 bits.
class StandardNormal {
 public:
  explicit StandardNormal(std::uint64_t seed) : rng_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = static_cast<double>(rng_() >> 11) * 0x1.0p-52 - 1.0;  // [-1, 1)
      v = static_cast<double>(rng_() >> 11) * 0x1.0p-52 - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

 private:
  Xoshiro256pp rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// Adds one draw of every random error to e, in a fixed order; sources with a zero sigma draw nothing.
class ErrorSampler {
 public:
  explicit ErrorSampler(const BudgetSigma& sigma) : sigma_(sigma) {}

  void add_draw(Errors& e, StandardNormal& unit) const {
    const auto draw = [&](double sd) { return sd * unit(); };
    if (sigma_.roll_rad > 0.0) e.roll_rad += draw(sigma_.roll_rad);
    if (sigma_.pitch_rad > 0.0) e.pitch_rad += draw(sigma_.pitch_rad);
    if (sigma_.declination_rad > 0.0) e.declination_rad += draw(sigma_.declination_rad);
    if (sigma_.anomaly_uT > 0.0)
      for (int k = 0; k < 3; ++k) e.anomaly_n(k) += draw(sigma_.anomaly_uT);
    if (sigma_.hard_iron_uT > 0.0)
      for (int k = 0; k < 3; ++k) e.hard_iron_b(k) += draw(sigma_.hard_iron_uT);
    if (sigma_.soft_iron > 0.0)
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) e.soft_iron_M(i, k) += draw(sigma_.soft_iron);
    if (sigma_.noise_uT > 0.0)
      for (int k = 0; k < 3; ++k) e.noise_b(k) += draw(sigma_.noise_uT);
  }

 private:
  BudgetSigma sigma_;
};

std::uint64_t chunk_seed(std::uint64_t seed, std::size_t chunk) {
  return mix64(mix64(seed) + 0x9E3779B97F4A7C15ULL * (static_cast<std::uint64_t>(chunk) + 1));
}

// Per-trial heading errors: index 0 all sources, 1 + k source k alone (empty when not sampled).
struct Samples {
  std::vector<double> overall;
  std::array<std::vector<double>, kErrorSourceCount> per_source;
};

void run_chunk(const Chain& c, const Errors& bias, const ErrorSampler& sampler, std::uint64_t seed, std::size_t chunk,
               Samples& out) {
  StandardNormal unit(chunk_seed(seed, chunk));
  const std::size_t begin = chunk * kMonteCarloChunk;
  const std::size_t end = std::min(out.overall.size(), begin + kMonteCarloChunk);
  for (std::size_t t = begin; t < end; ++t) {
    Errors e = bias;
    sampler.add_draw(e, unit);
    out.overall[t] = heading_error_of(c, e);
    for (std::size_t k = 0; k < kErrorSourceCount; ++k)
      if (!out.per_source[k].empty()) out.per_source[k][t] = heading_error_of(c, only(e, error_source(k)));
  }
}

}  // namespace

MonteCarloResult run_monte_carlo(const Scenario& s, const BudgetSigma& sigma, const MonteCarloOptions& options) {
  if (options.n < 1 || options.n > kMaxMonteCarloTrials) {
    throw InputError("monte carlo: the number of trials must be within 1 .. " + std::to_string(kMaxMonteCarloTrials) +
                     ", got " + std::to_string(options.n));
  }
  const Chain c = chain_of(s);
  const Errors bias = errors_of(s);
  const ErrorSampler sampler(sigma);
  MonteCarloResult result;
  result.n = options.n;

  Samples samples;
  samples.overall.resize(options.n);
  if (options.per_source) {
    for (std::size_t k = 0; k < kErrorSourceCount; ++k) {
      if (sigma_of(sigma, error_source(k)) > 0.0) {
        samples.per_source[k].resize(options.n);
      } else {  // no random part: the source alone gives one constant error
        const double e = heading_error_of(c, only(bias, error_source(k)));
        result.per_source[k] = {e, 0.0, std::abs(e), std::abs(e)};
      }
    }
  }

  const std::size_t chunks = (options.n + kMonteCarloChunk - 1) / kMonteCarloChunk;
  const unsigned hw = options.threads != 0 ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  const std::size_t workers = std::min<std::size_t>(hw, chunks);
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t k = next++; k < chunks; k = next++) run_chunk(c, bias, sampler, options.seed, k, samples);
  };
  std::vector<std::thread> pool;
  for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();

  result.overall = error_statistics(samples.overall);
  for (std::size_t k = 0; k < kErrorSourceCount; ++k)
    if (!samples.per_source[k].empty()) result.per_source[k] = error_statistics(samples.per_source[k]);
  return result;
}

}  // namespace maghead
