// Statistics over a recording's results (maghead/heading_stats.hpp).
#include "maghead/heading_stats.hpp"

#include <algorithm>
#include <cmath>

#include "fast_trig.hpp"
#include "maghead/conventions.hpp"

namespace maghead {

void HeadingStatistics::add(const SampleResult& r) noexcept {
  if (computed_ == 0) min_norm_ = max_norm_ = r.field_norm;
  ++computed_;
  double sin_h = 0, cos_h = 0;
  if (!std::isnan(r.true_heading_rad)) {  // a zero horizontal field has no heading
    detail::fast_sincos(r.true_heading_rad, sin_h, cos_h);
    ++headed_;
  }
  sum_sin_ += sin_h;
  sum_cos_ += cos_h;
  sum_norm_ += r.field_norm;
  if (!std::isnan(r.dip_rad)) {
    sum_dip_rad_ += r.dip_rad;
    ++dipped_;
  }
  min_norm_ = std::min(min_norm_, r.field_norm);
  max_norm_ = std::max(max_norm_, r.field_norm);
}

void HeadingStatistics::count_flags(std::uint32_t flags) noexcept {
  flagged_ += static_cast<std::size_t>((flags & ~std::uint32_t{kFlagStale}) != 0);
  for (int i = 0; i < kFlagCount; ++i)
    if (flags & (1u << i)) ++per_flag_[static_cast<std::size_t>(i)];
}

double HeadingStatistics::circular_mean_heading_deg() const noexcept {
  return wrap_heading_deg(rad_to_deg(std::atan2(sum_sin_, sum_cos_)));
}

double HeadingStatistics::circular_std_deg() const noexcept {
  const double R = std::min(1.0, std::hypot(sum_sin_, sum_cos_) / static_cast<double>(headed_));
  // 2 ln(1 / R), not -2 ln R: for R = 1 (equal headings) that is +0, where -2 ln R is -0 and printed "-0.0".
  return R > 0 ? rad_to_deg(std::sqrt(2.0 * std::log(1.0 / R))) : 180.0;
}

double HeadingStatistics::mean_field_norm() const noexcept { return sum_norm_ / static_cast<double>(computed_); }

double HeadingStatistics::mean_dip_deg() const noexcept {
  return rad_to_deg(sum_dip_rad_ / static_cast<double>(dipped_));
}

}  // namespace maghead
