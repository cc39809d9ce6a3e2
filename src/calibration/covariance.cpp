#include "covariance.hpp"

#include <algorithm>
#include <cmath>

namespace maghead::calib {

namespace {
// The tuning constants of robust.cpp (95 % efficiency for Gaussian residuals).
constexpr double kHuberK = 1.345;
constexpr double kCauchyC = 2.385;
}  // namespace

int covariance_block_count(std::size_t n) noexcept {
  return static_cast<int>(std::clamp<std::size_t>(n / kMinBlockSamples, 1, kMaxCovarianceBlocks));
}

double robust_psi_derivative(RobustLoss loss, double r, double sigma) noexcept {
  switch (loss) {
    case RobustLoss::squared:
      return 1.0;
    case RobustLoss::huber:
      return std::abs(r) <= kHuberK * sigma ? 1.0 : 0.0;
    case RobustLoss::cauchy: {
      const double u = r / (kCauchyC * sigma), d = 1.0 + u * u;
      return (1.0 - u * u) / (d * d);
    }
  }
  return 1.0;
}

}  // namespace maghead::calib
