// The per-sample geometry of the heading pipeline over a block (geometry.hpp): the vectorised loops and the
// careful recomputation of the samples they cannot take.
#include "geometry.hpp"

#include <algorithm>
#include <cmath>

namespace maghead::detail {

namespace {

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

}  // namespace

Angles careful_sample(const PipelineKernel& k, const double* m_s, const double* f_s, double roll,
                      double pitch) noexcept {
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

MAGHEAD_KERNEL_CLONES
void block_accelerometer(const PipelineKernel& k, const double* m, const double* f, std::size_t n,
                         BlockArrays& b) noexcept {
  for (std::size_t i = 0; i < n; ++i) store(accelerometer_sample(k, m + 3 * i, f + 3 * i), i, b);
}

MAGHEAD_KERNEL_CLONES
void block_attitude(const PipelineKernel& k, const double* m, const double* roll, const double* pitch, std::size_t n,
                    BlockArrays& b) noexcept {
  for (std::size_t i = 0; i < n; ++i) store(attitude_sample(k, m + 3 * i, roll[i], pitch[i]), i, b);
}

void fix_range(const PipelineKernel& k, const double* m, const double* f, const double* roll, const double* pitch,
               std::size_t n, BlockArrays& b) noexcept {
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) any |= needs_care(load(b, i), f != nullptr);
  if (!any) [[likely]]
    return;
  for (std::size_t i = 0; i < n; ++i)
    if (needs_care(load(b, i), f != nullptr))
      store(careful_sample(k, m + 3 * i, f ? f + 3 * i : nullptr, f ? 0.0 : roll[i], f ? 0.0 : pitch[i]), i, b);
}

}  // namespace maghead::detail
