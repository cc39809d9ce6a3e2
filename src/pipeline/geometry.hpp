#pragma once
// Internal to the pipeline layer: the stateless per-sample geometry of HeadingPipeline (maghead/pipeline.hpp):
// angles and norms from the raw triples. Written with selects instead of branches and without library calls, so
// that the loops over a block (geometry.cpp) vectorise; the single-sample calls use the same inline code.
#include <cmath>
#include <cstddef>
#include <limits>

#include "fast_trig.hpp"
#include "maghead/conventions.hpp"

namespace maghead::detail {

/// The constants of the per-sample geometry, as row-major arrays for the vectorised loops.
struct PipelineKernel {
  double a[9];         ///< C_b_s W^-1
  double c[9];         ///< C_b_s (accelerometer)
  double b[3];         ///< hard iron b_m, sensor axes
  double declination;  ///< alpha_nE in (-pi, pi]
};

/// Samples per block of the span calls (the structure-of-arrays results below).
inline constexpr std::size_t kBlock = 64;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// One sample's geometry.
struct Angles {
  double roll, pitch, magnetic, true_heading, horizontal, norm, dip, f_norm;
};

// The vectorised loops are compiled three times on x86-64: AVX-512 (8 lanes, mask registers, fused multiply-add),
// AVX2 (4 lanes) and the baseline (SSE2, 2 lanes); the loader picks one by the CPU (GCC's target_clones, an ifunc).
// The AVX-512 version contracts a * b + c into one rounding, so its results can differ from the others' (and from
// the single-sample calls) in the last bits: < 1e-15 rad, against the 1e-11 rad of the polynomials.
// ThreadSanitizer builds get the baseline only: their runtime is not ready when the loader calls an ifunc
// resolver, and the program crashes before main (seen with GCC 12). Clang builds (the fuzzers) too: clang 14 ran
// the AVX-512 body as the default of a clone declared in this header and defined in geometry.cpp (SIGILL on a CPU
// without AVX-512, found by fuzz_cli_args).
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define MAGHEAD_THREAD_SANITIZER 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define MAGHEAD_THREAD_SANITIZER 1
#endif
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(MAGHEAD_NO_KERNEL_CLONES) && \
    !defined(MAGHEAD_THREAD_SANITIZER)
#define MAGHEAD_KERNEL_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define MAGHEAD_KERNEL_CLONES
#endif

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
[[gnu::always_inline]] inline void magnetic_part(const PipelineKernel& k, const double* m_s, double sr, double cr,
                                                 double sp, double cp, Angles& o) noexcept {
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
  fast_atan2_pair(y, x, v, o.horizontal, heading, dip);
  o.magnetic = heading_from_atan2(heading);
  o.true_heading = add_declination(o.magnetic, k.declination);
  o.dip = dip;
}

// Accelerometer levelling, Groves eq. 5.101: roll = atan2(-f_y, -f_z), pitch = atan2(f_x, sqrt(f_y^2 + f_z^2));
// level when undefined (f = 0).
[[gnu::always_inline]] inline Angles accelerometer_sample(const PipelineKernel& k, const double* m_s,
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
  fast_atan2_pair(-fy, -fz, fx, r_yz, roll, pitch);
  roll = has_roll ? roll : 0.0;
  o.roll = roll == -kPi ? kPi : roll;
  o.pitch = pitch;
  magnetic_part(k, m_s, sr, cr, sp, cp, o);
  return o;
}

// Roll and pitch given, with |angle| < kSinCosReducedLimit (see reduce_angle).
[[gnu::always_inline]] inline Angles attitude_sample(const PipelineKernel& k, const double* m_s, double roll,
                                                     double pitch) noexcept {
  double sr, cr, sp, cp;
  fast_sincos_reduced(roll, sr, cr);
  fast_sincos_reduced(pitch, sp, cp);
  Angles o;
  o.roll = roll;
  o.pitch = pitch;
  o.f_norm = 0.0;
  magnetic_part(k, m_s, sr, cr, sp, cp, o);
  return o;
}

// The vectorised geometry squares the components: it is exact for norms within [kSafeNormLow, kSafeNormHigh]
// (squares and products of two such values stay normal doubles). Samples outside, or with a non-finite result,
// are recomputed one at a time with scaling (careful_sample).
inline constexpr double kSafeNormLow = 1e-140, kSafeNormHigh = 1e140;

// One sample of any finite magnitude (1e-300 to 1e300), for the few that the vectorised loops cannot take: the
// vectors are scaled by powers of two before squaring and libm's atan2 is used. A zero horizontal field has no
// heading (NaN), a zero field no dip (NaN); a zero specific force levels (roll = pitch = 0, as the fast path).
// f_s == nullptr: roll and pitch given. Non-finite input gives NaN results.
Angles careful_sample(const PipelineKernel& k, const double* m_s, const double* f_s, double roll,
                      double pitch) noexcept;

// True when the fast geometry of a sample may have lost range (see kSafeNormLow) or gave a non-finite angle.
inline bool needs_care(const Angles& o, bool accelerometer) noexcept {
  const bool m_ok = o.norm >= kSafeNormLow && o.norm <= kSafeNormHigh && o.horizontal >= kSafeNormLow;
  const bool f_ok = !accelerometer || (o.f_norm >= kSafeNormLow && o.f_norm <= kSafeNormHigh);
  const bool finite =
      std::isfinite(o.magnetic) && std::isfinite(o.dip) && std::isfinite(o.roll) && std::isfinite(o.pitch);
  return !(m_ok && f_ok && finite);
}

// An angle for the vectorised sincos (|a| < kSinCosReducedLimit), reduced with libm beyond.
inline double reduce_angle(double a) noexcept {
  return std::abs(a) < kSinCosReducedLimit ? a : std::remainder(a, kTwoPi);
}

/// The results of a block, structure of arrays.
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

inline Angles load(const BlockArrays& b, std::size_t i) noexcept {
  return {b.roll[i], b.pitch[i], b.magnetic[i], b.true_heading[i], b.horizontal[i], b.norm[i], b.dip[i], b.f_norm[i]};
}

// The geometry of n <= kBlock samples, vectorised (geometry.cpp): m and f are packed triples (sensor axes), roll
// and pitch in radians with |angle| < kSinCosReducedLimit.
void block_accelerometer(const PipelineKernel& k, const double* m, const double* f, std::size_t n,
                         BlockArrays& b) noexcept;
void block_attitude(const PipelineKernel& k, const double* m, const double* roll, const double* pitch, std::size_t n,
                    BlockArrays& b) noexcept;
// Recomputes with careful_sample the samples of a block that need it (none, in normal data: one pass of compares).
// f == nullptr: roll and pitch given (as given, not reduced).
void fix_range(const PipelineKernel& k, const double* m, const double* f, const double* roll, const double* pitch,
               std::size_t n, BlockArrays& b) noexcept;

}  // namespace maghead::detail
