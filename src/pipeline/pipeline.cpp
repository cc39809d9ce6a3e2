#include "maghead/pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "geometry.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "state.hpp"

namespace maghead {

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 arrays are read as packed triples");

namespace {

using detail::BlockArrays;
using detail::CheckLimits;
using detail::kBlock;
using detail::kCheckEpoch;
using detail::Reference;

constexpr const char* kFlagNames[kFlagCount] = {"norm", "dip", "tilt", "weak_h", "stale", "bad_row"};

// Without a gravity reference, the unit comes from the first accelerometer norm within this factor of 1 g in g
// (data in g) or in m/s^2: a norm outside both (zeros while a sensor boots, a knock) is no evidence. 0.5 to 1.5 g
// keeps the two windows apart (1.5 < 0.5 * 9.80665) and admits any attitude under up to 0.5 g of acceleration.
constexpr double kPlausibleGravityLow = 0.5, kPlausibleGravityHigh = 1.5;
constexpr double kStandardGravity_m_s2 = 9.80665;

// The unit of a plausible accelerometer norm (1 or 9.80665), or 0.
inline double gravity_unit_of(double f_norm) noexcept {
  if (f_norm >= kPlausibleGravityLow && f_norm <= kPlausibleGravityHigh) return 1.0;
  if (f_norm >= kPlausibleGravityLow * kStandardGravity_m_s2 && f_norm <= kPlausibleGravityHigh * kStandardGravity_m_s2)
    return kStandardGravity_m_s2;
  return 0.0;
}

void require_positive(double v, const char* name) {
  if (!(std::isfinite(v) && v > 0.0))
    throw InputError(std::string("pipeline setting ") + name + ": must be a finite number > 0");
}

// A step of at most s from `value` towards x; with s = 0 the value stays, whatever x is (NaN included: the
// argument order of min and max keeps the bound when a comparison is false).
inline double track(double value, double x, double s) noexcept { return std::max(value - s, std::min(value + s, x)); }

inline void write_result(const detail::Angles& o, double declination, std::uint32_t flags, SampleResult& r) noexcept {
  r.roll_rad = o.roll;
  r.pitch_rad = o.pitch;
  r.magnetic_heading_rad = o.magnetic;
  r.true_heading_rad = o.true_heading;
  r.declination_rad = declination;
  r.horizontal_field = o.horizontal;
  r.field_norm = o.norm;
  r.dip_rad = o.dip;
  r.flags = flags;
}

// The checks of settled references (given, or past the warm-up) within one check epoch: their check values are
// constant, so the samples are independent and this loop vectorises. Writes the flags and the tracking steps of
// the two references (the largest steps f_max, d_max; 0 for a failed check or a held value: a held value would
// weigh one measurement many times). `previous`: the raw triple before sample `begin`, or nullptr.
MAGHEAD_KERNEL_CLONES
void settled_checks(const CheckLimits& k, double f_max, double d_max, const BlockArrays& b, const double* m,
                    const double* previous, std::size_t begin, std::size_t end, std::uint32_t* flags, double* f_step,
                    double* d_step) noexcept {
  for (std::size_t i = begin; i < end; ++i) {
    const bool n_ok = detail::norm_ok(k, b.norm[i]), d_ok = detail::dip_ok(k, b.dip[i]);
    flags[i] = detail::flags_of(n_ok, d_ok, detail::tilted(k, b.f_norm[i]), detail::weak_h(k, b.horizontal[i]));
    f_step[i] = n_ok ? f_max : 0.0;
    d_step[i] = d_ok ? d_max : 0.0;
  }
  const auto mark = [&](std::size_t i, bool stale) {
    flags[i] |= stale ? kFlagStale : 0u;
    f_step[i] = stale ? 0.0 : f_step[i];
    d_step[i] = stale ? 0.0 : d_step[i];
  };
  if (begin < end) mark(begin, previous != nullptr && detail::held(m + 3 * begin, previous));
  for (std::size_t i = begin + 1; i < end; ++i) mark(i, detail::held(m + 3 * i, m + 3 * (i - 1)));
}

}  // namespace

const char* flag_name(int index) noexcept { return index >= 0 && index < kFlagCount ? kFlagNames[index] : ""; }

std::size_t format_flags(std::uint32_t flags, char* out) noexcept {
  std::size_t n = 0;
  for (int i = 0; i < kFlagCount; ++i) {
    if (!(flags & (1u << i))) continue;
    if (n > 0) out[n++] = '|';
    const std::size_t len = std::strlen(kFlagNames[i]);
    std::memcpy(out + n, kFlagNames[i], len);
    n += len;
  }
  return n;
}

namespace detail {

inline void Reference::refresh(double x, bool usable, bool epoch_start, std::size_t warmup) noexcept {
  if (fixed) return;
  if (count == 0) {
    // No usable sample yet: the checks compare with NaN and fail (a zero field is flagged, not the reference).
    value = usable ? x : 0.0;
    check = usable ? x : kNaN;
    return;
  }
  if (count < warmup || epoch_start) check = value;
}

inline void Reference::update(double x, bool passed, bool held, bool usable, std::size_t warmup, double step) noexcept {
  if (fixed) return;
  if (count < warmup) {
    if (held || !usable) return;  // a held value would weigh one measurement many times
    ++count;
    value += (x - value) / static_cast<double>(count);
    return;
  }
  // Arithmetic instead of branches: whether a sample passes is data, not a pattern a branch predictor learns.
  value = track(value, x, step * static_cast<double>(passed && !held));
}

void PipelineState::init_gravity(double f_norm) noexcept {
  if (gravity_known) return;
  const double unit = gravity_unit_of(f_norm);
  if (unit == 0.0) return;
  gravity = unit;
  gravity_known = true;
}

std::uint32_t PipelineState::check_sample(double norm, double dip, double horizontal, double f_norm, bool accelerometer,
                                          const Vec3& m_s) noexcept {
  const bool stale = has_previous && held(m_s.data(), previous_m_s.data());
  previous_m_s = m_s;
  has_previous = true;
  const bool epoch_start = samples % kCheckEpoch == 0;
  ++samples;
  // Only finite samples (and a non-zero field) start or feed a running reference.
  const bool norm_usable = std::isfinite(norm) && norm > 0.0, dip_usable = std::isfinite(dip);
  field_ref.refresh(norm, norm_usable, epoch_start, warmup);
  dip_ref.refresh(dip, dip_usable, epoch_start, warmup);
  const double f_ref = field_ref.check;
  const CheckLimits k(thresholds, f_ref, dip_ref.check, gravity, accelerometer);
  const bool n_ok = norm_ok(k, norm), d_ok = dip_ok(k, dip);
  field_ref.update(norm, n_ok, stale, norm_usable, warmup, tracking_rate * f_ref);
  dip_ref.update(dip, d_ok, stale, dip_usable, warmup, tracking_rate);
  return flags_of(n_ok, d_ok, tilted(k, f_norm), weak_h(k, horizontal)) | (stale ? kFlagStale : 0u);
}

void PipelineState::process_block(const Vec3* m_s, const Vec3* f_s, const double* roll_rad, const double* pitch_rad,
                                  std::size_t n, SampleResult* out) noexcept {
  BlockArrays b;
  if (f_s) {
    block_accelerometer(kernel, m_s->data(), f_s->data(), n, b);
    fix_range(kernel, m_s->data(), f_s->data(), nullptr, nullptr, n, b);
    if (!gravity_known) {
      // The samples before the first plausible norm are checked against an unknown gravity (tilt), the rest
      // against the unit it gives.
      std::size_t first = 0;
      while (first < n && gravity_unit_of(b.f_norm[first]) == 0.0) ++first;
      if (first > 0) finish_block(b, m_s, true, 0, first, out);
      if (first < n) {
        init_gravity(b.f_norm[first]);
        finish_block(b, m_s, true, first, n, out);
      }
      return;
    }
  } else {
    bool in_range = true;  // |angle| < kSinCosReducedLimit, as the vectorised loop needs
    for (std::size_t i = 0; i < n; ++i)
      in_range &= (std::abs(roll_rad[i]) < kSinCosReducedLimit) & (std::abs(pitch_rad[i]) < kSinCosReducedLimit);
    if (in_range) {
      block_attitude(kernel, m_s->data(), roll_rad, pitch_rad, n, b);
    } else {  // rare: reduce first, with libm
      double roll[kBlock] = {}, pitch[kBlock] = {};
      for (std::size_t i = 0; i < n; ++i) {
        roll[i] = reduce_angle(roll_rad[i]);
        pitch[i] = reduce_angle(pitch_rad[i]);
      }
      block_attitude(kernel, m_s->data(), roll, pitch, n, b);
    }
    for (std::size_t i = 0; i < n; ++i) {  // the angles as given, not reduced
      b.roll[i] = roll_rad[i];
      b.pitch[i] = pitch_rad[i];
    }
    fix_range(kernel, m_s->data(), nullptr, roll_rad, pitch_rad, n, b);
  }
  finish_block(b, m_s, f_s != nullptr, 0, n, out);
}

void PipelineState::finish_block(const BlockArrays& b, const Vec3* m_s, bool accelerometer, std::size_t begin,
                                 std::size_t n, SampleResult* out) noexcept {
  const double declination = kernel.declination;
  const auto warming = [this](const Reference& r) { return !r.fixed && r.count < warmup; };
  std::size_t i = begin;
  // Warm-up: sample by sample (the checks use the running mean, which changes with every sample).
  for (; i < n && (warming(field_ref) || warming(dip_ref)); ++i)
    write_result(load(b, i), declination,
                 check_sample(b.norm[i], b.dip[i], b.horizontal[i], b.f_norm[i], accelerometer, m_s[i]), out[i]);
  if (i == n) return;

  // Settled: epoch by epoch, the checks in one vectorised pass, then the tracking in sample order. The state is
  // kept in locals: stores to `out` could otherwise alias the members and force reloads.
  const double rate = tracking_rate;
  Reference f_ref = field_ref, d_ref = dip_ref;
  bool has_prev = has_previous;
  Vec3 previous = previous_m_s;
  std::size_t index = samples;
  std::uint32_t flags[kBlock];
  double f_step[kBlock], d_step[kBlock];
  while (i < n) {
    if (index % kCheckEpoch == 0) {
      f_ref.check = f_ref.value;  // a given reference has check == value
      d_ref.check = d_ref.value;
    }
    const std::size_t end = std::min(n, i + (kCheckEpoch - index % kCheckEpoch));
    settled_checks(CheckLimits(thresholds, f_ref.check, d_ref.check, gravity, accelerometer),
                   f_ref.fixed ? 0.0 : rate * f_ref.check, d_ref.fixed ? 0.0 : rate, b, m_s->data(),
                   has_prev ? previous.data() : nullptr, i, end, flags, f_step, d_step);
    has_prev = true;
    previous = m_s[end - 1];
    double f_value = f_ref.value, d_value = d_ref.value;
    index += end - i;
    for (; i < end; ++i) {
      f_value = track(f_value, b.norm[i], f_step[i]);
      d_value = track(d_value, b.dip[i], d_step[i]);
      write_result(load(b, i), declination, flags[i], out[i]);
    }
    f_ref.value = f_value;
    d_ref.value = d_value;
  }
  samples = index;
  field_ref = f_ref;
  dip_ref = d_ref;
  has_previous = has_prev;
  previous_m_s = previous;
}

}  // namespace detail

HeadingPipeline::HeadingPipeline(const PipelineSettings& settings)
    : settings_(settings), state_(std::make_unique<detail::PipelineState>()) {
  const auto& th = settings.thresholds;
  require_positive(th.norm_tol, "norm threshold");
  require_positive(th.dip_tol_rad, "dip threshold");
  require_positive(th.tilt_tol, "tilt threshold");
  require_positive(th.weak_h, "weak_h threshold");
  if (!std::isfinite(settings.declination_rad)) throw InputError("pipeline setting declination: must be finite");
  const auto& ref = settings.reference;
  if (ref.warmup_samples < 1) throw InputError("pipeline setting warmup samples: must be >= 1");
  if (!(std::isfinite(ref.tracking_rate) && ref.tracking_rate >= 0.0))
    throw InputError("pipeline setting tracking rate: must be a finite number >= 0");
  detail::PipelineState& st = *state_;
  st.thresholds = th;
  st.warmup = ref.warmup_samples;
  st.tracking_rate = ref.tracking_rate;
  if (ref.field_norm) {
    require_positive(*ref.field_norm, "reference field norm");
    st.field_ref = Reference::given(*ref.field_norm);
  }
  if (ref.dip_rad) {
    if (!(std::abs(*ref.dip_rad) <= kPi / 2))
      throw InputError("pipeline setting reference dip: must be in [-90, 90] deg");
    st.dip_ref = Reference::given(*ref.dip_rad);
  }
  if (ref.gravity) {
    require_positive(*ref.gravity, "reference gravity");
    st.gravity = *ref.gravity;
    st.gravity_known = true;
  }
  const Mat3& W = settings.calibration.W;
  if (!W.allFinite() || !settings.calibration.hard_iron_s.allFinite() || std::abs(W.determinant()) < 1e-12)
    throw InputError("pipeline setting calibration: W must be finite and invertible");
  if (!is_axis_mapping(settings.mag_axes.C_s_m))
    throw InputError("pipeline setting mag_axes: C_s_m must be a signed permutation");
  const Mat3 C_b_s = settings.axes.C_b_s;
  const Mat3 A = C_b_s * settings.mag_axes.C_s_m * W.inverse();
  detail::PipelineKernel& k = st.kernel;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      k.a[3 * r + c] = A(r, c);
      k.c[3 * r + c] = C_b_s(r, c);
    }
  for (int j = 0; j < 3; ++j) k.b[j] = settings.calibration.hard_iron_s[j];
  k.declination = wrap_difference_rad(settings.declination_rad);
}

HeadingPipeline::HeadingPipeline(const HeadingPipeline& other)
    : settings_(other.settings_), state_(std::make_unique<detail::PipelineState>(*other.state_)) {}

HeadingPipeline& HeadingPipeline::operator=(const HeadingPipeline& other) {
  if (this != &other) *this = HeadingPipeline(other);
  return *this;
}

HeadingPipeline::HeadingPipeline(HeadingPipeline&&) noexcept = default;
HeadingPipeline& HeadingPipeline::operator=(HeadingPipeline&&) noexcept = default;
HeadingPipeline::~HeadingPipeline() = default;

void HeadingPipeline::set_declination_rad(double declination_rad) noexcept {
  state_->kernel.declination = wrap_difference_rad(declination_rad);
}

void HeadingPipeline::set_reference_dip_rad(double dip_rad) noexcept { state_->dip_ref = Reference::given(dip_rad); }

void HeadingPipeline::set_reference_field_norm(double field_norm) noexcept {
  state_->field_ref = Reference::given(field_norm);
}

void HeadingPipeline::forget_previous() noexcept { state_->has_previous = false; }

double HeadingPipeline::reference_field_norm() const noexcept { return state_->field_ref.value; }
double HeadingPipeline::reference_dip_rad() const noexcept { return state_->dip_ref.value; }
double HeadingPipeline::reference_gravity() const noexcept { return state_->gravity_known ? state_->gravity : 0.0; }

SampleResult HeadingPipeline::process(const Vec3& m_s, const Vec3& f_s) noexcept {
  detail::PipelineState& st = *state_;
  detail::Angles o = detail::accelerometer_sample(st.kernel, m_s.data(), f_s.data());
  if (detail::needs_care(o, true)) [[unlikely]]
    o = detail::careful_sample(st.kernel, m_s.data(), f_s.data(), 0.0, 0.0);
  st.init_gravity(o.f_norm);
  SampleResult r;
  write_result(o, st.kernel.declination, st.check_sample(o.norm, o.dip, o.horizontal, o.f_norm, true, m_s), r);
  return r;
}

SampleResult HeadingPipeline::process_with_attitude(const Vec3& m_s, double roll_rad, double pitch_rad) noexcept {
  detail::PipelineState& st = *state_;
  detail::Angles o =
      detail::attitude_sample(st.kernel, m_s.data(), detail::reduce_angle(roll_rad), detail::reduce_angle(pitch_rad));
  o.roll = roll_rad;
  o.pitch = pitch_rad;
  if (detail::needs_care(o, false)) [[unlikely]]
    o = detail::careful_sample(st.kernel, m_s.data(), nullptr, roll_rad, pitch_rad);
  SampleResult r;
  write_result(o, st.kernel.declination, st.check_sample(o.norm, o.dip, o.horizontal, 0.0, false, m_s), r);
  return r;
}

std::size_t HeadingPipeline::process(std::span<const Vec3> m_s, std::span<const Vec3> f_s,
                                     std::span<SampleResult> out) noexcept {
  const std::size_t n = std::min({m_s.size(), f_s.size(), out.size()});
  for (std::size_t i = 0; i < n; i += kBlock)
    state_->process_block(m_s.data() + i, f_s.data() + i, nullptr, nullptr, std::min(kBlock, n - i), out.data() + i);
  return n;
}

std::size_t HeadingPipeline::process_with_attitude(std::span<const Vec3> m_s, std::span<const double> roll_rad,
                                                   std::span<const double> pitch_rad,
                                                   std::span<SampleResult> out) noexcept {
  const std::size_t n = std::min({m_s.size(), roll_rad.size(), pitch_rad.size(), out.size()});
  for (std::size_t i = 0; i < n; i += kBlock)
    state_->process_block(m_s.data() + i, nullptr, roll_rad.data() + i, pitch_rad.data() + i, std::min(kBlock, n - i),
                          out.data() + i);
  return n;
}

}  // namespace maghead
