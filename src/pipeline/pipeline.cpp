#include "maghead/pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "fast_trig.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {

namespace {

constexpr const char* kFlagNames[kFlagCount] = {"norm", "dip", "tilt", "weak_h", "stale", "bad_row"};

// Without a gravity reference, the unit comes from the first accelerometer norm within this factor of 1 g in g
// (data in g) or in m/s^2: a norm outside both (zeros while a sensor boots, a knock) is no evidence. 0.5 to 1.5 g
// keeps the two windows apart (1.5 < 0.5 * 9.80665) and admits any attitude under up to 0.5 g of acceleration.
constexpr double kPlausibleGravityLow = 0.5, kPlausibleGravityHigh = 1.5;
constexpr double kStandardGravity_m_s2 = 9.80665;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The unit of a plausible accelerometer norm (1 or 9.80665), or 0.
inline double gravity_unit_of(double f_norm) noexcept {
  if (f_norm >= kPlausibleGravityLow && f_norm <= kPlausibleGravityHigh) return 1.0;
  if (f_norm >= kPlausibleGravityLow * kStandardGravity_m_s2 && f_norm <= kPlausibleGravityHigh * kStandardGravity_m_s2)
    return kStandardGravity_m_s2;
  return 0.0;
}

// The vectorised geometry squares the components: it is exact for norms within [kSafeNormLow, kSafeNormHigh]
// (squares and products of two such values stay normal doubles). Samples outside, or with a non-finite result,
// are recomputed one at a time with scaling (careful_sample).
constexpr double kSafeNormLow = 1e-140, kSafeNormHigh = 1e140;

void require_positive(double v, const char* name) {
  if (!(std::isfinite(v) && v > 0.0))
    throw InputError(std::string("pipeline setting ") + name + ": must be a finite number > 0");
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

namespace {

// A step of at most s from `value` towards x; with s = 0 the value stays, whatever x is (NaN included: the
// argument order of min and max keeps the bound when a comparison is false).
inline double track(double value, double x, double s) noexcept { return std::max(value - s, std::min(value + s, x)); }

}  // namespace

inline void HeadingPipeline::Reference::refresh(double x, bool usable, bool epoch_start, std::size_t warmup) noexcept {
  if (fixed) return;
  if (count == 0) {
    // No usable sample yet: the checks compare with NaN and fail (a zero field is flagged, not the reference).
    value = usable ? x : 0.0;
    check = usable ? x : kNaN;
    return;
  }
  if (count < warmup || epoch_start) check = value;
}

inline void HeadingPipeline::Reference::update(double x, bool passed, bool held, bool usable, std::size_t warmup,
                                               double step) noexcept {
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

HeadingPipeline::HeadingPipeline(const PipelineSettings& settings) : settings_(settings) {
  const auto& th = settings.thresholds;
  require_positive(th.norm_rel, "norm threshold");
  require_positive(th.dip_rad, "dip threshold");
  require_positive(th.tilt_rel, "tilt threshold");
  require_positive(th.weak_h_rel, "weak_h threshold");
  if (!std::isfinite(settings.declination_rad)) throw InputError("pipeline setting declination: must be finite");
  const auto& ref = settings.reference;
  if (ref.warmup_samples < 1) throw InputError("pipeline setting warmup samples: must be >= 1");
  if (!(std::isfinite(ref.tracking_rate) && ref.tracking_rate >= 0.0))
    throw InputError("pipeline setting tracking rate: must be a finite number >= 0");
  if (ref.field_norm) {
    require_positive(*ref.field_norm, "reference field norm");
    field_ref_ = Reference::given(*ref.field_norm);
  }
  if (ref.dip_rad) {
    if (!(std::abs(*ref.dip_rad) <= kPi / 2))
      throw InputError("pipeline setting reference dip: must be in [-90, 90] deg");
    dip_ref_ = Reference::given(*ref.dip_rad);
  }
  if (ref.gravity) {
    require_positive(*ref.gravity, "reference gravity");
    gravity_ = *ref.gravity;
    gravity_known_ = true;
  }
  const Mat3& W = settings.calibration.W;
  if (!W.allFinite() || !settings.calibration.hard_iron_b.allFinite() || std::abs(W.determinant()) < 1e-12)
    throw InputError("pipeline setting calibration: W must be finite and invertible");
  const Mat3 C_b_s = settings.axes.C_b_s;
  const Mat3 A = C_b_s * W.inverse();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      kernel_.a[3 * r + c] = A(r, c);
      kernel_.c[3 * r + c] = C_b_s(r, c);
    }
  for (int k = 0; k < 3; ++k) kernel_.b[k] = settings.calibration.hard_iron_b[k];
  kernel_.declination = wrap_difference_rad(settings.declination_rad);
}

void HeadingPipeline::set_declination_rad(double declination_rad) noexcept {
  kernel_.declination = wrap_difference_rad(declination_rad);
}

void HeadingPipeline::set_reference_dip_rad(double dip_rad) noexcept { dip_ref_ = Reference::given(dip_rad); }

void HeadingPipeline::set_reference_field_norm(double field_norm) noexcept {
  field_ref_ = Reference::given(field_norm);
}

// ---- the geometry of a sample ----
//
// Stateless: angles and norms from the raw triples. Written with selects instead of branches and without library
// calls, so that the loops over a block below vectorise; the single-sample calls use the same inline code.

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 arrays are read as packed triples");

namespace {

constexpr std::size_t kBlock = 64;
using Kernel = detail::PipelineKernel;

struct Angles {
  double roll, pitch, magnetic, true_heading, horizontal, norm, dip, f_norm;
};

// [-pi, pi] (an atan2 result) to [0, 2 pi); -0 to +0.
[[gnu::always_inline]] inline double heading_from_atan2(double a) noexcept {
  a = a < 0.0 ? a + kTwoPi : a;
  a = a >= kTwoPi ? 0.0 : a;  // a tiny negative angle plus 2 pi rounds to 2 pi
  return a + 0.0;
}
// [0, 2 pi) plus a declination in (-pi, pi] to [0, 2 pi).
[[gnu::always_inline]] inline double add_declination(double h, double d) noexcept {
  double a = h + d;
  a = a < 0.0 ? a + kTwoPi : (a >= kTwoPi ? a - kTwoPi : a);
  a = a >= kTwoPi ? 0.0 : a;
  return a + 0.0;
}

// Heading, norms and dip from the raw magnetometer triple and the tilt (sines and cosines of roll and pitch).
[[gnu::always_inline]] inline void magnetic_part(const Kernel& k, const double* m_s, double sr, double cr, double sp,
                                                 double cp, Angles& o) noexcept {
  const double u0 = m_s[0] - k.b[0], u1 = m_s[1] - k.b[1], u2 = m_s[2] - k.b[2];
  const double mx = k.a[0] * u0 + k.a[1] * u1 + k.a[2] * u2;
  const double my = k.a[3] * u0 + k.a[4] * u1 + k.a[5] * u2;
  const double mz = k.a[6] * u0 + k.a[7] * u1 + k.a[8] * u2;
  // Eq. (6.6) arguments and the vertical (down) component in the levelled frame.
  const double y = -my * cr + mz * sr;
  const double w = my * sr + mz * cr;
  const double x = mx * cp + w * sp;
  const double v = -mx * sp + w * cp;
  o.horizontal = std::sqrt(x * x + y * y);
  o.norm = std::sqrt(mx * mx + my * my + mz * mz);
  double heading, dip;
  detail::fast_atan2_pair(y, x, v, o.horizontal, heading, dip);
  o.magnetic = heading_from_atan2(heading);
  o.true_heading = add_declination(o.magnetic, k.declination);
  o.dip = dip;
}

// Accelerometer levelling, Groves eq. 5.101: roll = atan2(-f_y, -f_z), pitch = atan2(f_x, sqrt(f_y^2 + f_z^2));
// level when undefined (f = 0).
[[gnu::always_inline]] inline Angles accelerometer_sample(const Kernel& k, const double* m_s,
                                                          const double* f_s) noexcept {
  const double fx = k.c[0] * f_s[0] + k.c[1] * f_s[1] + k.c[2] * f_s[2];
  const double fy = k.c[3] * f_s[0] + k.c[4] * f_s[1] + k.c[5] * f_s[2];
  const double fz = k.c[6] * f_s[0] + k.c[7] * f_s[1] + k.c[8] * f_s[2];
  const double ryz2 = fy * fy + fz * fz;
  const double r_yz = std::sqrt(ryz2);
  Angles o;
  o.f_norm = std::sqrt(ryz2 + fx * fx);
  // 1 / r_yz and 1 / |f| from one division (both are ~g: their product is far from overflow and underflow).
  const bool has_roll = r_yz > 0.0, has_pitch = o.f_norm > 0.0;
  const double r_safe = has_roll ? r_yz : 1.0, f_safe = has_pitch ? o.f_norm : 1.0;
  const double inv_rf = 1.0 / (r_safe * f_safe);
  const double inv_r = f_safe * inv_rf, inv_f = r_safe * inv_rf;
  const double sr = has_roll ? -fy * inv_r : 0.0, cr = has_roll ? -fz * inv_r : 1.0;
  const double sp = fx * inv_f, cp = has_pitch ? r_yz * inv_f : 1.0;
  double roll, pitch;
  detail::fast_atan2_pair(-fy, -fz, fx, r_yz, roll, pitch);
  roll = has_roll ? roll : 0.0;
  o.roll = roll == -kPi ? kPi : roll;
  o.pitch = pitch;
  magnetic_part(k, m_s, sr, cr, sp, cp, o);
  return o;
}

// Roll and pitch given, with |angle| < kSinCosReducedLimit (see reduce_angle).
[[gnu::always_inline]] inline Angles attitude_sample(const Kernel& k, const double* m_s, double roll,
                                                     double pitch) noexcept {
  double sr, cr, sp, cp;
  detail::fast_sincos_reduced(roll, sr, cr);
  detail::fast_sincos_reduced(pitch, sp, cp);
  Angles o;
  o.roll = roll;
  o.pitch = pitch;
  o.f_norm = 0.0;
  magnetic_part(k, m_s, sr, cr, sp, cp, o);
  return o;
}

// Scales v (3 values) by a power of two (exact) so that its largest magnitude is in [0.5, 1); returns the
// exponent e with v_original = v * 2^e (0 for a zero vector).
inline int scale_to_unit(double* v) noexcept {
  const double big = std::max({std::abs(v[0]), std::abs(v[1]), std::abs(v[2])});
  if (!(big > 0.0)) return 0;
  int e = 0;
  (void)std::frexp(big, &e);
  for (int k = 0; k < 3; ++k) v[k] = std::ldexp(v[k], -e);
  return e;
}

// One sample of any finite magnitude (1e-300 to 1e300), for the few that the vectorised loops cannot take: the
// vectors are scaled by powers of two before squaring and libm's atan2 is used. A zero horizontal field has no
// heading (NaN), a zero field no dip (NaN); a zero specific force levels (roll = pitch = 0, as the fast path).
// f_s == nullptr: roll and pitch given. Non-finite input gives NaN results.
Angles careful_sample(const Kernel& k, const double* m_s, const double* f_s, double roll, double pitch) noexcept {
  Angles o{};
  double sr = 0.0, cr = 1.0, sp = 0.0, cp = 1.0;
  if (f_s) {
    double f[3];
    for (std::size_t r = 0; r < 3; ++r) f[r] = k.c[3 * r] * f_s[0] + k.c[3 * r + 1] * f_s[1] + k.c[3 * r + 2] * f_s[2];
    const int ef = scale_to_unit(f);
    const double r_yz = std::hypot(f[1], f[2]);
    const double f_norm = std::hypot(f[0], r_yz);
    o.f_norm = std::ldexp(f_norm, ef);
    o.roll = r_yz > 0.0 ? std::atan2(-f[1], -f[2]) : 0.0;
    o.roll = o.roll == -kPi ? kPi : o.roll;
    o.pitch = f_norm > 0.0 ? std::atan2(f[0], r_yz) : 0.0;
    if (r_yz > 0.0) {
      sr = -f[1] / r_yz;
      cr = -f[2] / r_yz;
    }
    if (f_norm > 0.0) {
      sp = f[0] / f_norm;
      cp = r_yz / f_norm;
    }
  } else {
    o.roll = roll;
    o.pitch = pitch;
    sr = std::sin(roll);
    cr = std::cos(roll);
    sp = std::sin(pitch);
    cp = std::cos(pitch);
  }
  // u = m_s - b scaled first (the difference of two values near 1e308 would overflow), then m = A u scaled again.
  double u[3] = {m_s[0], m_s[1], m_s[2]};
  const double big =
      std::max({std::abs(u[0]), std::abs(u[1]), std::abs(u[2]), std::abs(k.b[0]), std::abs(k.b[1]), std::abs(k.b[2])});
  int eu = 0;
  if (big > 0.0) (void)std::frexp(big, &eu);
  for (int j = 0; j < 3; ++j) u[j] = std::ldexp(u[j], -eu) - std::ldexp(k.b[j], -eu);
  double m[3];
  for (std::size_t r = 0; r < 3; ++r) m[r] = k.a[3 * r] * u[0] + k.a[3 * r + 1] * u[1] + k.a[3 * r + 2] * u[2];
  const int e = eu + scale_to_unit(m);
  const double y = -m[1] * cr + m[2] * sr;
  const double w = m[1] * sr + m[2] * cr;
  const double x = m[0] * cp + w * sp;
  const double v = -m[0] * sp + w * cp;
  const double horizontal = std::hypot(x, y);
  const double norm = std::hypot(m[0], m[1], m[2]);
  o.horizontal = std::ldexp(horizontal, e);
  o.norm = std::ldexp(norm, e);
  o.magnetic = horizontal > 0.0 ? heading_from_atan2(std::atan2(y, x)) : kNaN;
  o.true_heading = horizontal > 0.0 ? add_declination(o.magnetic, k.declination) : kNaN;
  o.dip = norm > 0.0 ? std::atan2(v, horizontal) : kNaN;
  return o;
}

// True when the fast geometry of a sample may have lost range (see kSafeNormLow) or gave a non-finite angle.
inline bool needs_care(const Angles& o, bool accelerometer) noexcept {
  const bool m_ok = o.norm >= kSafeNormLow && o.norm <= kSafeNormHigh && o.horizontal >= kSafeNormLow;
  const bool f_ok = !accelerometer || (o.f_norm >= kSafeNormLow && o.f_norm <= kSafeNormHigh);
  const bool finite =
      std::isfinite(o.magnetic) && std::isfinite(o.dip) && std::isfinite(o.roll) && std::isfinite(o.pitch);
  return !(m_ok && f_ok && finite);
}

inline double reduce_angle(double a) noexcept {
  return std::abs(a) < detail::kSinCosReducedLimit ? a : std::remainder(a, kTwoPi);
}

// The results of a block, structure of arrays.
struct BlockArrays {
  double roll[kBlock], pitch[kBlock], magnetic[kBlock], true_heading[kBlock];
  double horizontal[kBlock], norm[kBlock], dip[kBlock], f_norm[kBlock];
};

[[gnu::always_inline]] inline void store(const Angles& o, std::size_t i, BlockArrays& b) noexcept {
  b.roll[i] = o.roll;
  b.pitch[i] = o.pitch;
  b.magnetic[i] = o.magnetic;
  b.true_heading[i] = o.true_heading;
  b.horizontal[i] = o.horizontal;
  b.norm[i] = o.norm;
  b.dip[i] = o.dip;
  b.f_norm[i] = o.f_norm;
}

// The vectorised loops are compiled three times on x86-64: AVX-512 (8 lanes, mask registers, fused multiply-add),
// AVX2 (4 lanes) and the baseline (SSE2, 2 lanes); the loader picks one by the CPU (GCC's target_clones, an ifunc).
// The AVX-512 version contracts a * b + c into one rounding, so its results can differ from the others' (and from
// the single-sample calls) in the last bits: < 1e-15 rad, against the 1e-11 rad of the polynomials.
// ThreadSanitizer builds get the baseline only: their runtime is not ready when the loader calls an ifunc
// resolver, and the program crashes before main (seen with GCC 12).
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define MAGHEAD_THREAD_SANITIZER 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define MAGHEAD_THREAD_SANITIZER 1
#endif
#if defined(__x86_64__) && defined(__GNUC__) && !defined(MAGHEAD_NO_KERNEL_CLONES) && !defined(MAGHEAD_THREAD_SANITIZER)
#define MAGHEAD_KERNEL_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define MAGHEAD_KERNEL_CLONES
#endif

MAGHEAD_KERNEL_CLONES
void block_accelerometer(const Kernel& k, const double* m, const double* f, std::size_t n, BlockArrays& b) noexcept {
  for (std::size_t i = 0; i < n; ++i) store(accelerometer_sample(k, m + 3 * i, f + 3 * i), i, b);
}

MAGHEAD_KERNEL_CLONES
void block_attitude(const Kernel& k, const double* m, const double* roll, const double* pitch, std::size_t n,
                    BlockArrays& b) noexcept {
  for (std::size_t i = 0; i < n; ++i) store(attitude_sample(k, m + 3 * i, roll[i], pitch[i]), i, b);
}

// The checks of settled references (given, or past the warm-up) within one check epoch: their check values are
// constant, so the samples are independent and this loop vectorises. Writes the flags except `stale`, and the
// tracking steps (0 for a failed check) of the two references.
struct SettledChecks {
  double f_check, d_check;  // check values of F_ref and dip_ref
  double norm_tol, dip_tol, weak_h_min, gravity, tilt_tol;
  double f_step, d_step;  // largest tracking steps
  bool accelerometer;
};

MAGHEAD_KERNEL_CLONES
void settled_checks(const SettledChecks& k, const BlockArrays& b, const double* m, std::size_t begin, std::size_t end,
                    std::uint32_t* flags, double* f_step, double* d_step) noexcept {
  for (std::size_t i = begin; i < end; ++i) {
    const bool norm_ok = std::abs(b.norm[i] - k.f_check) <= k.norm_tol;
    const bool dip_ok = std::abs(b.dip[i] - k.d_check) <= k.dip_tol;
    const bool weak_h = !(b.horizontal[i] >= k.weak_h_min);
    const bool tilt = k.accelerometer && !(std::abs(b.f_norm[i] - k.gravity) <= k.tilt_tol);
    flags[i] =
        (norm_ok ? 0u : kFlagNorm) | (dip_ok ? 0u : kFlagDip) | (tilt ? kFlagTilt : 0u) | (weak_h ? kFlagWeakH : 0u);
    f_step[i] = norm_ok ? k.f_step : 0.0;
    d_step[i] = dip_ok ? k.d_step : 0.0;
  }
  // stale: the raw triple equals the one before (the caller does the first sample, against the previous block);
  // a held value does not move the references: it would weigh one measurement many times.
  for (std::size_t i = begin + 1; i < end; ++i) {
    const double* a = m + 3 * i;
    const bool stale = (a[0] == a[-3]) & (a[1] == a[-2]) & (a[2] == a[-1]);
    flags[i] |= stale ? kFlagStale : 0u;
    f_step[i] = stale ? 0.0 : f_step[i];
    d_step[i] = stale ? 0.0 : d_step[i];
  }
}

inline void write_result(const Angles& o, double declination, std::uint32_t flags, SampleResult& r) noexcept {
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

inline Angles load(const BlockArrays& b, std::size_t i) noexcept {
  return {b.roll[i], b.pitch[i], b.magnetic[i], b.true_heading[i], b.horizontal[i], b.norm[i], b.dip[i], b.f_norm[i]};
}

// Recomputes with careful_sample the samples of a block that need it (none, in normal data: one pass of compares).
void fix_range(const Kernel& k, const double* m, const double* f, const double* roll, const double* pitch,
               std::size_t n, BlockArrays& b) noexcept {
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) any |= needs_care(load(b, i), f != nullptr);
  if (!any) [[likely]]
    return;
  for (std::size_t i = 0; i < n; ++i)
    if (needs_care(load(b, i), f != nullptr))
      store(careful_sample(k, m + 3 * i, f ? f + 3 * i : nullptr, f ? 0.0 : roll[i], f ? 0.0 : pitch[i]), i, b);
}

}  // namespace

// ---- the checks, in sample order ----

void HeadingPipeline::init_gravity(double f_norm) noexcept {
  if (gravity_known_) return;
  const double unit = gravity_unit_of(f_norm);
  if (unit == 0.0) return;
  gravity_ = unit;
  gravity_known_ = true;
}

std::uint32_t HeadingPipeline::check_sample(double norm, double dip, double horizontal, double f_norm,
                                            bool accelerometer, const Vec3& m_s) noexcept {
  const auto& th = settings_.thresholds;
  const auto& ref = settings_.reference;
  const bool stale =
      has_previous_ & (m_s.x() == previous_m_s_.x()) & (m_s.y() == previous_m_s_.y()) & (m_s.z() == previous_m_s_.z());
  previous_m_s_ = m_s;
  has_previous_ = true;
  const bool epoch_start = samples_ % kCheckEpoch == 0;
  ++samples_;
  // Only finite samples (and a non-zero field) start or feed a running reference.
  const bool norm_usable = std::isfinite(norm) && norm > 0.0, dip_usable = std::isfinite(dip);
  field_ref_.refresh(norm, norm_usable, epoch_start, ref.warmup_samples);
  dip_ref_.refresh(dip, dip_usable, epoch_start, ref.warmup_samples);
  const double f_ref = field_ref_.check;
  // Written so that NaN (a check value without a usable sample, an undefined dip, gravity not yet known) fails.
  const bool norm_ok = std::abs(norm - f_ref) <= th.norm_rel * f_ref;
  const bool dip_ok = std::abs(dip - dip_ref_.check) <= th.dip_rad;
  const bool weak_h = !(horizontal >= th.weak_h_rel * f_ref);
  const bool tilt = accelerometer && !(std::abs(f_norm - gravity_) <= th.tilt_rel * gravity_);
  field_ref_.update(norm, norm_ok, stale, norm_usable, ref.warmup_samples, ref.tracking_rate * f_ref);
  dip_ref_.update(dip, dip_ok, stale, dip_usable, ref.warmup_samples, ref.tracking_rate);
  return (norm_ok ? 0u : kFlagNorm) | (dip_ok ? 0u : kFlagDip) | (tilt ? kFlagTilt : 0u) | (weak_h ? kFlagWeakH : 0u) |
         (stale ? kFlagStale : 0u);
}

SampleResult HeadingPipeline::process(const Vec3& m_s, const Vec3& f_s) noexcept {
  Angles o = accelerometer_sample(kernel_, m_s.data(), f_s.data());
  if (needs_care(o, true)) [[unlikely]]
    o = careful_sample(kernel_, m_s.data(), f_s.data(), 0.0, 0.0);
  init_gravity(o.f_norm);
  SampleResult r;
  write_result(o, kernel_.declination, check_sample(o.norm, o.dip, o.horizontal, o.f_norm, true, m_s), r);
  return r;
}

SampleResult HeadingPipeline::process_with_attitude(const Vec3& m_s, double roll_rad, double pitch_rad) noexcept {
  Angles o = attitude_sample(kernel_, m_s.data(), reduce_angle(roll_rad), reduce_angle(pitch_rad));
  o.roll = roll_rad;
  o.pitch = pitch_rad;
  if (needs_care(o, false)) [[unlikely]]
    o = careful_sample(kernel_, m_s.data(), nullptr, roll_rad, pitch_rad);
  SampleResult r;
  write_result(o, kernel_.declination, check_sample(o.norm, o.dip, o.horizontal, 0.0, false, m_s), r);
  return r;
}

struct HeadingPipeline::Block : BlockArrays {};

void HeadingPipeline::process_block(const Vec3* m_s, const Vec3* f_s, const double* roll_rad, const double* pitch_rad,
                                    std::size_t n, SampleResult* out) noexcept {
  Block b;
  if (f_s) {
    block_accelerometer(kernel_, m_s->data(), f_s->data(), n, b);
    fix_range(kernel_, m_s->data(), f_s->data(), nullptr, nullptr, n, b);
    if (!gravity_known_) {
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
      in_range &= (std::abs(roll_rad[i]) < detail::kSinCosReducedLimit) &
                  (std::abs(pitch_rad[i]) < detail::kSinCosReducedLimit);
    if (in_range) {
      block_attitude(kernel_, m_s->data(), roll_rad, pitch_rad, n, b);
    } else {  // rare: reduce first, with libm
      double roll[kBlock] = {}, pitch[kBlock] = {};
      for (std::size_t i = 0; i < n; ++i) {
        roll[i] = reduce_angle(roll_rad[i]);
        pitch[i] = reduce_angle(pitch_rad[i]);
      }
      block_attitude(kernel_, m_s->data(), roll, pitch, n, b);
    }
    for (std::size_t i = 0; i < n; ++i) {  // the angles as given, not reduced
      b.roll[i] = roll_rad[i];
      b.pitch[i] = pitch_rad[i];
    }
    fix_range(kernel_, m_s->data(), nullptr, roll_rad, pitch_rad, n, b);
  }
  finish_block(b, m_s, f_s != nullptr, 0, n, out);
}

void HeadingPipeline::finish_block(const Block& b, const Vec3* m_s, bool accelerometer, std::size_t begin,
                                   std::size_t n, SampleResult* out) noexcept {
  const double declination = kernel_.declination;
  const std::size_t warmup = settings_.reference.warmup_samples;
  const auto warming = [warmup](const Reference& r) { return !r.fixed && r.count < warmup; };
  std::size_t i = begin;
  // Warm-up: sample by sample (the checks use the running mean, which changes with every sample).
  for (; i < n && (warming(field_ref_) || warming(dip_ref_)); ++i)
    write_result(load(b, i), declination,
                 check_sample(b.norm[i], b.dip[i], b.horizontal[i], b.f_norm[i], accelerometer, m_s[i]), out[i]);
  if (i == n) return;

  // Settled: epoch by epoch, the checks in one vectorised pass, then the tracking in sample order. The state is
  // kept in locals: stores to `out` could otherwise alias the members and force reloads.
  const auto& th = settings_.thresholds;
  const double rate = settings_.reference.tracking_rate;
  Reference field_ref = field_ref_, dip_ref = dip_ref_;
  bool has_previous = has_previous_;
  Vec3 previous = previous_m_s_;
  std::size_t index = samples_;
  std::uint32_t flags[kBlock];
  double f_step[kBlock], d_step[kBlock];
  while (i < n) {
    if (index % kCheckEpoch == 0) {
      field_ref.check = field_ref.value;  // a given reference has check == value
      dip_ref.check = dip_ref.value;
    }
    const std::size_t end = std::min(n, i + (kCheckEpoch - index % kCheckEpoch));
    const double f_ref = field_ref.check;
    const SettledChecks k{f_ref,
                          dip_ref.check,
                          th.norm_rel * f_ref,
                          th.dip_rad,
                          th.weak_h_rel * f_ref,
                          gravity_,
                          th.tilt_rel * gravity_,
                          field_ref.fixed ? 0.0 : rate * f_ref,
                          dip_ref.fixed ? 0.0 : rate,
                          accelerometer};
    settled_checks(k, b, m_s->data(), i, end, flags, f_step, d_step);
    const Vec3& first = m_s[i];
    if (has_previous && first == previous) {
      flags[i] |= kFlagStale;
      f_step[i] = d_step[i] = 0.0;
    }
    has_previous = true;
    previous = m_s[end - 1];
    double f_value = field_ref.value, d_value = dip_ref.value;
    index += end - i;
    for (; i < end; ++i) {
      f_value = track(f_value, b.norm[i], f_step[i]);
      d_value = track(d_value, b.dip[i], d_step[i]);
      write_result(load(b, i), declination, flags[i], out[i]);
    }
    field_ref.value = f_value;
    dip_ref.value = d_value;
  }
  samples_ = index;
  field_ref_ = field_ref;
  dip_ref_ = dip_ref;
  has_previous_ = has_previous;
  previous_m_s_ = previous;
}

std::size_t HeadingPipeline::process(std::span<const Vec3> m_s, std::span<const Vec3> f_s,
                                     std::span<SampleResult> out) noexcept {
  const std::size_t n = std::min({m_s.size(), f_s.size(), out.size()});
  for (std::size_t i = 0; i < n; i += kBlock)
    process_block(m_s.data() + i, f_s.data() + i, nullptr, nullptr, std::min(kBlock, n - i), out.data() + i);
  return n;
}

std::size_t HeadingPipeline::process_with_attitude(std::span<const Vec3> m_s, std::span<const double> roll_rad,
                                                   std::span<const double> pitch_rad,
                                                   std::span<SampleResult> out) noexcept {
  const std::size_t n = std::min({m_s.size(), roll_rad.size(), pitch_rad.size(), out.size()});
  for (std::size_t i = 0; i < n; i += kBlock)
    process_block(m_s.data() + i, nullptr, roll_rad.data() + i, pitch_rad.data() + i, std::min(kBlock, n - i),
                  out.data() + i);
  return n;
}

}  // namespace maghead
