#pragma once
// Internal to the pipeline layer: the state of a HeadingPipeline (maghead/pipeline.hpp) and its checks, each
// written once and used both by the samples taken one at a time and by the vectorised loop over a block.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "geometry.hpp"
#include "maghead/pipeline.hpp"

namespace maghead::detail {

/// A check reference given or estimated from the data (see the file comment of pipeline.hpp).
struct Reference {
  double value = 0.0;  ///< the estimate (or the given value)
  double check = 0.0;  ///< the value the checks use (see refresh)
  bool fixed = false;
  std::size_t count = 0;
  static Reference given(double v) noexcept { return {v, v, true, 0}; }
  /// Before the checks of a sample: the first sample starts the estimate; during the warm-up the checks use the
  /// mean so far, afterwards the estimate as it was at the start of the current epoch of kCheckEpoch samples.
  /// Samples that are not `usable` (non-finite, a zero field) neither start nor feed the estimate.
  void refresh(double x, bool usable, bool epoch_start, std::size_t warmup) noexcept;
  /// After the checks: warm-up mean of the samples that are not held values, then a step of at most `step`
  /// towards x for samples that passed.
  void update(double x, bool passed, bool held, bool usable, std::size_t warmup, double step) noexcept;
};

/// The checks of a tracked reference use its value refreshed every kCheckEpoch samples: the decision to track
/// then does not wait for the previous sample's update, so consecutive samples do not form one long chain of
/// dependent operations. The check value lags the estimate by at most kCheckEpoch * tracking_rate.
inline constexpr std::size_t kCheckEpoch = 64;

/// The limits of the checks against fixed references (F_ref, dip_ref, g_ref), in the units of the data.
struct CheckLimits {
  double f_ref, dip_ref, norm_tol, dip_tol, weak_h_min, gravity, tilt_tol;
  bool accelerometer;
  CheckLimits(const FlagThresholds& th, double f_ref_, double dip_ref_, double gravity_, bool accelerometer_) noexcept
      : f_ref(f_ref_),
        dip_ref(dip_ref_),
        norm_tol(th.norm_tol * f_ref_),
        dip_tol(th.dip_tol_rad),
        weak_h_min(th.weak_h * f_ref_),
        gravity(gravity_),
        tilt_tol(th.tilt_tol * gravity_),
        accelerometer(accelerometer_) {}
};

/// The checks of one sample against fixed references (the table of pipeline.hpp), one function each. Written so
/// that NaN (a reference without a usable sample yet, an undefined dip, gravity not yet known) fails the check.
[[gnu::always_inline]] inline bool norm_ok(const CheckLimits& k, double norm) noexcept {
  return std::abs(norm - k.f_ref) <= k.norm_tol;
}
[[gnu::always_inline]] inline bool dip_ok(const CheckLimits& k, double dip) noexcept {
  return std::abs(dip - k.dip_ref) <= k.dip_tol;
}
[[gnu::always_inline]] inline bool weak_h(const CheckLimits& k, double horizontal) noexcept {
  return !(horizontal >= k.weak_h_min);
}
[[gnu::always_inline]] inline bool tilted(const CheckLimits& k, double f_norm) noexcept {
  return k.accelerometer & !(std::abs(f_norm - k.gravity) <= k.tilt_tol);  // &: no branch
}
/// The flags `norm`, `dip`, `tilt` and `weak_h` from the outcomes of the checks.
[[gnu::always_inline]] inline std::uint32_t flags_of(bool norm_pass, bool dip_pass, bool tilt, bool weak) noexcept {
  return (norm_pass ? 0u : kFlagNorm) | (dip_pass ? 0u : kFlagDip) | (tilt ? kFlagTilt : 0u) | (weak ? kFlagWeakH : 0u);
}

/// The `stale` check: the raw magnetometer triple m equals the previous one (a held value).
[[gnu::always_inline]] inline bool held(const double* m, const double* previous) noexcept {
  return (m[0] == previous[0]) & (m[1] == previous[1]) & (m[2] == previous[2]);
}

/// Everything a HeadingPipeline changes or computes with, apart from its settings.
struct PipelineState {
  PipelineKernel kernel{};
  FlagThresholds thresholds;
  std::size_t warmup = 1;
  double tracking_rate = 0.0;
  double gravity = kNaN;  // NaN until known: every tilt check fails
  bool gravity_known = false;
  Reference field_ref, dip_ref;
  Vec3 previous_m_s = Vec3::Zero();
  bool has_previous = false;
  std::size_t samples = 0;  // processed so far (epochs of the check references)

  /// Takes the unit of f_norm as g_ref when it is the first plausible accelerometer norm.
  void init_gravity(double f_norm) noexcept;
  /// One sample's checks and reference updates, in order (the single-sample calls and the warm-up).
  std::uint32_t check_sample(double norm, double dip, double horizontal, double f_norm, bool accelerometer,
                             const Vec3& m_s) noexcept;
  /// One block of n <= kBlock samples: f_s == nullptr means roll/pitch given.
  void process_block(const Vec3* m_s, const Vec3* f_s, const double* roll_rad, const double* pitch_rad, std::size_t n,
                     SampleResult* out) noexcept;
  /// The ordered stage: flags and running references of samples [begin, n) of a block.
  void finish_block(const BlockArrays& b, const Vec3* m_s, bool accelerometer, std::size_t begin, std::size_t n,
                    SampleResult* out) noexcept;
};

}  // namespace maghead::detail
