#include "maghead/conventions.hpp"

#include <cmath>

namespace maghead {
namespace {
// Wraps x into [0, period). fmod keeps the sign of x; adding the period once fixes negatives. If the sum rounds to
// the period itself (x a tiny negative number), the result is 0, the wrapped value of the period.
double wrap_positive(double x, double period) noexcept {
  double r = std::fmod(x, period);
  if (r < 0.0) r += period;
  if (r >= period) r = 0.0;
  return r + 0.0;  // turns -0 into +0
}
// Wraps x into (-half, half].
double wrap_symmetric(double x, double half) noexcept {
  double r = wrap_positive(x, 2.0 * half);  // [0, 2 half)
  if (r > half) r -= 2.0 * half;
  return r;
}
}  // namespace

double wrap_heading_rad(double angle_rad) noexcept { return wrap_positive(angle_rad, kTwoPi); }
double wrap_heading_deg(double angle_deg) noexcept { return wrap_positive(angle_deg, 360.0); }
double wrap_difference_rad(double angle_rad) noexcept { return wrap_symmetric(angle_rad, kPi); }
double wrap_difference_deg(double angle_deg) noexcept { return wrap_symmetric(angle_deg, 180.0); }

}  // namespace maghead
