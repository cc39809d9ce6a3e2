// Eq. (6.1) and its inverse.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "maghead/conventions.hpp"
#include "maghead/field.hpp"

namespace maghead {
namespace {

TEST(Field, InverseOfEquation61) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> F(1.0, 70.0), D(-kPi + 1e-6, kPi), I(-kPi / 2 + 1e-6, kPi / 2 - 1e-6);
  for (int i = 0; i < 5000; ++i) {
    const double f = F(rng), d = D(rng), dip = I(rng);
    const FieldElements e = field_elements(field_ned(f, d, dip));
    EXPECT_NEAR(e.F, f, 1e-12 * f);
    EXPECT_NEAR(e.H, f * std::cos(dip), 1e-12 * f);
    EXPECT_NEAR(wrap_difference_rad(e.declination_rad - d), 0.0, 1e-9);
    EXPECT_NEAR(e.dip_rad, dip, 1e-12);
  }
}

TEST(Field, DegenerateVectors) {
  const FieldElements zero = field_elements(Vec3::Zero());
  EXPECT_EQ(zero.F, 0.0);
  EXPECT_EQ(zero.declination_rad, 0.0);
  EXPECT_EQ(zero.dip_rad, 0.0);
  const FieldElements vertical = field_elements(Vec3(0, 0, -30));
  EXPECT_EQ(vertical.H, 0.0);
  EXPECT_EQ(vertical.declination_rad, 0.0);
  EXPECT_NEAR(vertical.dip_rad, -kPi / 2, 1e-15);
}

}  // namespace
}  // namespace maghead
