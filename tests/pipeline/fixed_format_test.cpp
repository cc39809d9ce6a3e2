// The CLI's fast fixed-point number output against std::to_chars (exact decimal expansion of the double).
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <random>
#include <string>

#include "output.hpp"

namespace maghead::cli {
namespace {

std::string fast(double x, int d) {
  char buf[420];
  return {buf, put_fixed(buf, x, d)};
}

std::string exact(double x, int d) {
  char buf[420];
  return {buf, std::to_chars(buf, buf + sizeof buf, x, std::chars_format::fixed, d).ptr};
}

// to_chars rounds the exact binary value to nearest, ties to even; put_fixed rounds x * 10^d (one more rounding)
// half away from zero. They agree except where x * 10^d lies within a few ulp of a half: those are skipped (their
// last digit is decided by the 1e-16 representation error of x anyway).
bool near_tie(double x, int d) {
  const double y = std::abs(x) * std::pow(10.0, d);
  const double frac = y - std::floor(y);
  return std::abs(frac - 0.5) < 8 * std::numeric_limits<double>::epsilon() * std::max(1.0, y);
}

TEST(FixedFormat, MatchesToCharsForEveryDecimalCount) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> mant(-1.0, 1.0), expo(-8.0, 9.0);
  int checked = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = mant(rng) * std::pow(10.0, expo(rng));
    const int d = i % 10;
    if (near_tie(x, d)) continue;
    std::string want = exact(x, d);
    if (want.find_first_not_of("-0.") == std::string::npos && want[0] == '-') want.erase(0, 1);  // no "-0.00"
    ASSERT_EQ(fast(x, d), want) << x << " " << d;
    ++checked;
  }
  EXPECT_GT(checked, 190000);
}

TEST(FixedFormat, EdgesAndTheLibraryPath) {
  EXPECT_EQ(fast(0.0, 6), "0.000000");
  EXPECT_EQ(fast(-0.0, 3), "0.000");
  EXPECT_EQ(fast(-0.0004, 3), "0.000");   // rounds to zero: no sign
  EXPECT_EQ(fast(-0.0005, 3), "-0.001");  // half away from zero
  EXPECT_EQ(fast(359.9999996, 6), "360.000000");
  EXPECT_EQ(fast(99.5, 0), "100");
  EXPECT_EQ(fast(123456789.25, 1), "123456789.3");
  EXPECT_EQ(fast(2e9, 2), "2000000000.00");    // beyond 1e9: to_chars
  EXPECT_EQ(fast(1.5, 12), "1.500000000000");  // beyond 9 decimals: to_chars
}

}  // namespace
}  // namespace maghead::cli
