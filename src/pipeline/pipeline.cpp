#include "maghead/pipeline.hpp"

#include <cmath>
#include <cstring>

#include "fast_trig.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {

namespace {

constexpr const char* kFlagNames[kFlagCount] = {"norm", "dip", "tilt", "weak_h", "stale", "bad_row"};

// Accelerometer norms above this are taken as m/s^2, below as g, when no gravity reference is given.
constexpr double kGravityUnitSplit = 3.0;
constexpr double kStandardGravity_m_s2 = 9.80665;

void require_positive(double v, const char* name) {
  if (!(std::isfinite(v) && v > 0.0))
    throw InputError(std::string("pipeline setting ") + name + ": must be a finite number > 0");
}

// Wraps an angle in [-2 pi, 4 pi) (an atan2 result, or a heading plus a declination in (-pi, pi]) into [0, 2 pi).
double to_heading_range(double a) noexcept {
  if (a < 0.0)
    a += kTwoPi;
  else if (a >= kTwoPi)
    a -= kTwoPi;
  if (a >= kTwoPi) a = 0.0;  // a tiny negative angle plus 2 pi rounds to 2 pi
  return a + 0.0;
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

void HeadingPipeline::Reference::update(double x, bool passed, std::size_t warmup, double step) noexcept {
  if (fixed) return;
  if (count < warmup) {
    ++count;
    value += (x - value) / static_cast<double>(count);
  } else if (passed) {
    value += x > value ? step : (x < value ? -step : 0.0);
  }
}

HeadingPipeline::HeadingPipeline(const PipelineSettings& settings)
    : settings_(settings), declination_rad_(wrap_difference_rad(settings.declination_rad)) {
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
    field_ref_ = {*ref.field_norm, true, 0};
  }
  if (ref.dip_rad) {
    if (!(std::abs(*ref.dip_rad) <= kPi / 2))
      throw InputError("pipeline setting reference dip: must be in [-90, 90] deg");
    dip_ref_ = {*ref.dip_rad, true, 0};
  }
  if (ref.gravity) {
    require_positive(*ref.gravity, "reference gravity");
    gravity_ = *ref.gravity;
    gravity_known_ = true;
  }
  const Mat3& W = settings.calibration.W;
  if (!W.allFinite() || !settings.calibration.hard_iron_b.allFinite() || std::abs(W.determinant()) < 1e-12)
    throw InputError("pipeline setting calibration: W must be finite and invertible");
  C_b_s_ = settings.axes.C_b_s;
  A_ = C_b_s_ * W.inverse();
  hard_iron_ = settings.calibration.hard_iron_b;
}

void HeadingPipeline::set_declination_rad(double declination_rad) noexcept {
  declination_rad_ = wrap_difference_rad(declination_rad);
}

void HeadingPipeline::set_reference_dip_rad(double dip_rad) noexcept { dip_ref_ = {dip_rad, true, 0}; }

SampleResult HeadingPipeline::process(const Vec3& m_s, const Vec3& f_s) noexcept {
  const Vec3 f = C_b_s_ * f_s;
  const double r_yz = std::sqrt(f.y() * f.y() + f.z() * f.z());
  const double f_norm = std::sqrt(r_yz * r_yz + f.x() * f.x());
  Tilt t{0.0, 1.0, 0.0, 1.0};
  if (r_yz > 0.0) {  // roll = atan2(-f_y, -f_z), Groves eq. 5.101
    const double inv = 1.0 / r_yz;
    t.sin_roll = -f.y() * inv;
    t.cos_roll = -f.z() * inv;
  }
  if (f_norm > 0.0) {  // pitch = atan2(f_x, sqrt(f_y^2 + f_z^2))
    const double inv = 1.0 / f_norm;
    t.sin_pitch = f.x() * inv;
    t.cos_pitch = r_yz * inv;
  }
  SampleResult r = finish(m_s, t);
  double roll = r_yz > 0.0 ? detail::fast_atan2(-f.y(), -f.z()) : 0.0;
  if (roll == -kPi) roll = kPi;
  r.roll_rad = roll;
  r.pitch_rad = detail::fast_atan2(f.x(), r_yz);
  if (!gravity_known_) {
    gravity_ = f_norm > kGravityUnitSplit ? kStandardGravity_m_s2 : 1.0;
    gravity_known_ = true;
  }
  if (std::abs(f_norm - gravity_) > settings_.thresholds.tilt_rel * gravity_) r.flags |= kFlagTilt;
  return r;
}

SampleResult HeadingPipeline::process_with_attitude(const Vec3& m_s, double roll_rad, double pitch_rad) noexcept {
  Tilt t;
  detail::fast_sincos(roll_rad, t.sin_roll, t.cos_roll);
  detail::fast_sincos(pitch_rad, t.sin_pitch, t.cos_pitch);
  SampleResult r = finish(m_s, t);
  r.roll_rad = roll_rad;
  r.pitch_rad = pitch_rad;
  return r;
}

SampleResult HeadingPipeline::finish(const Vec3& m_s, const Tilt& t) noexcept {
  const Vec3 m = A_ * (m_s - hard_iron_);
  // Eq. (6.6) arguments and the vertical (down) component in the levelled frame.
  const double y = -m.y() * t.cos_roll + m.z() * t.sin_roll;
  const double x = m.x() * t.cos_pitch + (m.y() * t.sin_roll + m.z() * t.cos_roll) * t.sin_pitch;
  const double v = -m.x() * t.sin_pitch + (m.y() * t.sin_roll + m.z() * t.cos_roll) * t.cos_pitch;
  SampleResult r;
  r.horizontal_field = std::sqrt(x * x + y * y);
  r.field_norm = std::sqrt(m.squaredNorm());
  r.magnetic_heading_rad = to_heading_range(detail::fast_atan2(y, x));
  r.declination_rad = declination_rad_;
  r.true_heading_rad = to_heading_range(r.magnetic_heading_rad + declination_rad_);
  r.dip_rad = detail::fast_atan2(v, r.horizontal_field);

  const auto& th = settings_.thresholds;
  const auto& ref = settings_.reference;
  if (has_previous_ && m_s == previous_m_s_) r.flags |= kFlagStale;
  previous_m_s_ = m_s;
  has_previous_ = true;
  if (field_ref_.count == 0 && !field_ref_.fixed) field_ref_.value = r.field_norm;
  if (dip_ref_.count == 0 && !dip_ref_.fixed) dip_ref_.value = r.dip_rad;
  const bool norm_ok = std::abs(r.field_norm - field_ref_.value) <= th.norm_rel * field_ref_.value;
  const bool dip_ok = std::abs(r.dip_rad - dip_ref_.value) <= th.dip_rad;
  if (!norm_ok) r.flags |= kFlagNorm;
  if (!dip_ok) r.flags |= kFlagDip;
  if (r.horizontal_field < th.weak_h_rel * field_ref_.value) r.flags |= kFlagWeakH;
  if (!(r.flags & kFlagStale)) {  // a held value would weigh one measurement many times
    field_ref_.update(r.field_norm, norm_ok, ref.warmup_samples, ref.tracking_rate * field_ref_.value);
    dip_ref_.update(r.dip_rad, dip_ok, ref.warmup_samples, ref.tracking_rate);
  }
  return r;
}

}  // namespace maghead
