#!/usr/bin/env python3
"""Generates kAtanPoly in fast_trig.hpp: atan(t)/t ~ P(t^2) on |t| <= tan(pi/8), a near-minimax fit (Chebyshev
interpolation, mpmath.chebyfit) of g(s) = atan(sqrt(s))/sqrt(s) on s in [0, tan(pi/8)^2]. Run: python3 gen_atan_coeffs.py"""
import mpmath as mp

mp.mp.dps = 40
DEGREE = 6  # 7 coefficients
s_max = mp.tan(mp.pi / 8) ** 2


def g(s):
    return mp.mpf(1) if s == 0 else mp.atan(mp.sqrt(s)) / mp.sqrt(s)


poly, err = mp.chebyfit(g, [0, s_max], DEGREE + 1, error=True)
coeffs = list(reversed(poly))  # constant term first
# Error of atan itself: |t| * |g - P| <= tan(pi/8) * err.
print(f"// max |atan(t) - t P(t^2)| on |t| <= tan(pi/8): {mp.nstr(err * mp.tan(mp.pi / 8), 3)} rad")
print("inline constexpr double kAtanPoly[] = {")
for c in coeffs:
    print(f"    {mp.nstr(c, 17, min_fixed=0, max_fixed=0)},")
print("};")
