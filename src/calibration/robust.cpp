#include "robust.hpp"

#include <algorithm>
#include <cmath>

namespace maghead::calib {

namespace {
// Consistency factor of the median absolute deviation for Gaussian data: 1 / Phi^-1(3/4).
constexpr double kMadToSigma = 1.4826;
// Tuning constants with 95 % asymptotic efficiency for Gaussian residuals (Holland & Welsch 1977).
constexpr double kHuberK = 1.345;
constexpr double kCauchyC = 2.385;
}  // namespace

double median_of(std::vector<double>& v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double robust_sigma(std::vector<double>& abs_r, double floor) {
  return std::max(kMadToSigma * median_of(abs_r), floor);
}

double robust_weight(RobustLoss loss, double r, double sigma) noexcept {
  switch (loss) {
    case RobustLoss::squared:
      return 1.0;
    case RobustLoss::huber: {
      const double k = kHuberK * sigma, a = std::abs(r);
      return a <= k ? 1.0 : k / a;
    }
    case RobustLoss::cauchy: {
      const double u = r / (kCauchyC * sigma);
      return 1.0 / (1.0 + u * u);
    }
  }
  return 1.0;
}

double robust_cost(RobustLoss loss, double r, double sigma) noexcept {
  switch (loss) {
    case RobustLoss::squared:
      return 0.5 * r * r;
    case RobustLoss::huber: {
      const double k = kHuberK * sigma, a = std::abs(r);
      return a <= k ? 0.5 * r * r : k * (a - 0.5 * k);
    }
    case RobustLoss::cauchy: {
      const double c = kCauchyC * sigma, u = r / c;
      return 0.5 * c * c * std::log1p(u * u);
    }
  }
  return 0.5 * r * r;
}

ResidualSummary summarize_residuals(std::span<const double> r, double sigma) {
  ResidualSummary s;
  const double limit = kOutlierSigmas * sigma;
  double sum2 = 0.0;
  std::size_t n = 0;
  for (const double x : r) {
    if (std::abs(x) > limit) {
      ++s.outliers;
    } else {
      sum2 += x * x;
      ++n;
    }
  }
  s.rms = n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0;
  return s;
}

}  // namespace maghead::calib
