#pragma once
// Internal: robust scale, weights and residual summaries shared by the calibration fits.
#include <algorithm>
#include <span>
#include <vector>

#include "maghead/calibration.hpp"

namespace maghead::calib {

/// The median of v (the upper one for an even size; 0 for none). Reorders v.
double median_of(std::vector<double>& v);

/// 1.4826 * median(|r|): the standard deviation of Gaussian residuals, insensitive to outliers. Reorders `abs_r`
/// (which must hold |r|). Never below `floor`.
double robust_sigma(std::vector<double>& abs_r, double floor);

/// IRLS weight of a residual r for the loss, with robust scale sigma > 0.
double robust_weight(RobustLoss loss, double r, double sigma) noexcept;
/// The loss itself, rho(r), with rho(r) ~ r^2 / 2 for small r.
double robust_cost(RobustLoss loss, double r, double sigma) noexcept;

/// Long recordings are first fitted on about this many samples, then finished on all of them.
inline constexpr std::size_t kWarmStartSamples = 4096;

/// Every k-th element, k = max(1, size / target): about `target` samples spread evenly over the recording.
template <class T>
std::vector<T> strided_subsample(std::span<const T> v, std::size_t target) {
  const std::size_t stride = std::max<std::size_t>(1, v.size() / target);
  std::vector<T> out;
  out.reserve(v.size() / stride + 1);
  for (std::size_t i = 0; i < v.size(); i += stride) out.push_back(v[i]);
  return out;
}

/// Summary of final residuals: RMS over the inliers, and the count of outliers (|r| > kOutlierSigmas sigma).
struct ResidualSummary {
  double rms = 0.0;
  std::size_t outliers = 0;
};
/// r: the residuals; sigma: their robust scale. Outliers are excluded from the RMS.
ResidualSummary summarize_residuals(std::span<const double> r, double sigma);

}  // namespace maghead::calib
