#pragma once
/// @file heading_stats.hpp
/// Statistics over the results of a recording (the `--json-summary` of `maghead heading`): row and flag counts,
/// the circular mean and standard deviation of the true heading, and the mean, min and max of the field norm and
/// the mean dip. Constant memory; add() is noexcept and unchecked (a NaN heading or dip, undefined for a zero
/// field, is left out of the heading or dip statistics; other values must be finite: the CLI tests first).
#include <array>
#include <cstddef>
#include <cstdint>

#include "maghead/pipeline.hpp"

namespace maghead {

class HeadingStatistics {
 public:
  /// Accumulates one computed sample (its heading, field norm and dip); does not count its flags.
  void add(const SampleResult& r) noexcept;
  /// Counts the flags of one row (computed or not: a bad row counts kFlagBadRow); see flagged().
  void count_flags(std::uint32_t flags) noexcept;

  std::size_t computed() const noexcept { return computed_; }  ///< samples passed to add()
  std::size_t headed() const noexcept { return headed_; }      ///< of them, with a heading (not NaN)
  std::size_t dipped() const noexcept { return dipped_; }      ///< of them, with a dip (not NaN)
  /// Rows with a flag other than `stale` (norm, dip, tilt, weak_h or bad_row): a held magnetometer value is a
  /// property of the sensor's output rate, not a disturbance or an unreadable row, so it alone does not count.
  std::size_t flagged() const noexcept { return flagged_; }
  std::size_t flag_count(int index) const noexcept { return per_flag_[static_cast<std::size_t>(index)]; }
  /// Circular mean of the true heading, deg in [0, 360) (headed() > 0).
  double circular_mean_heading_deg() const noexcept;
  /// Circular standard deviation sqrt(-2 ln R), deg; 180 when R = 0 (headed() > 0).
  double circular_std_deg() const noexcept;
  double mean_field_norm() const noexcept;
  double min_field_norm() const noexcept { return min_norm_; }
  double max_field_norm() const noexcept { return max_norm_; }
  double mean_dip_deg() const noexcept;  ///< (dipped() > 0)

 private:
  std::size_t computed_ = 0, headed_ = 0, dipped_ = 0, flagged_ = 0;
  std::array<std::size_t, kFlagCount> per_flag_{};
  double sum_sin_ = 0, sum_cos_ = 0, sum_norm_ = 0, sum_dip_rad_ = 0;
  double min_norm_ = 0, max_norm_ = 0;
};

}  // namespace maghead
