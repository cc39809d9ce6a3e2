// The spherical-harmonic engine against analytic identities and an independent brute-force evaluation.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "maghead/conventions.hpp"
#include "maghead/geomag.hpp"
#include "maghead/geomag/engine.hpp"
#include "maghead/geomag/model.hpp"

namespace maghead::test {
namespace {

using geomag::Engine;
using geomag::GaussTerm;
using geomag::kReferenceRadius_km;
using geomag::SphericalPosition;

SphericalPosition spherical(double r_km, double colat_rad) {
  SphericalPosition p;
  p.r_km = r_km;
  p.cos_theta = std::cos(colat_rad);
  p.sin_theta = std::sin(colat_rad);
  return p;  // psi = 0: NED of the sphere
}

// An axial dipole g10 has X = -g10 (a/r)^3 sin(theta), Y = 0, Z = -2 g10 (a/r)^3 cos(theta); its rate scales the
// same way with g10dot, and the field at epoch + dt uses g10 + dt g10dot.
TEST(Engine, AxialDipoleIsAnalytic) {
  constexpr double kTol_nT = 1e-9;  // a few ulps of 3e4 nT
  const double g10 = -29351.8, g10dot = 12.0;
  const Engine e(1, {GaussTerm{1, 0, g10, 0, g10dot, 0}});
  for (double colat : {0.0, 0.3, 1.2, kPi / 2, 2.5, kPi}) {
    const double r = 7000.0, k = std::pow(kReferenceRadius_km / r, 3), dt = 2.5;
    const auto f = e.evaluate(spherical(r, colat), 0.7, dt);
    EXPECT_NEAR(f.X_nT, -(g10 + dt * g10dot) * k * std::sin(colat), kTol_nT);
    EXPECT_NEAR(f.Y_nT, 0.0, kTol_nT);
    EXPECT_NEAR(f.Z_nT, -2.0 * (g10 + dt * g10dot) * k * std::cos(colat), kTol_nT);
    EXPECT_NEAR(f.Zdot_nT_per_yr, -2.0 * g10dot * k * std::cos(colat), kTol_nT);
  }
}

// Schmidt semi-normalised P_n^m from the standard library's associated Legendre function (no Condon-Shortley
// phase in std::assoc_legendre): P_n^m = sqrt((2 - delta_m0) (n-m)! / (n+m)!) P_nm.
double schmidt(int n, int m, double x) {
  const double k = (m == 0 ? 1.0 : 2.0) * std::exp(std::lgamma(n - m + 1.0) - std::lgamma(n + m + 1.0));
  return std::sqrt(k) * std::assoc_legendre(static_cast<unsigned>(n), static_cast<unsigned>(m), x);
}

// Potential V = a sum (a/r)^(n+1) (g cos m lon + h sin m lon) P_n^m(cos theta), nT km.
double potential(const std::vector<GaussTerm>& terms, double r, double colat, double lon) {
  double v = 0;
  for (const auto& t : terms)
    v += kReferenceRadius_km * std::pow(kReferenceRadius_km / r, t.n + 1) *
         (t.g * std::cos(t.m * lon) + t.h * std::sin(t.m * lon)) * schmidt(t.n, t.m, std::cos(colat));
  return v;
}

// B = -grad V by central differences of the brute-force potential, against the engine's recursions.
TEST(Engine, MatchesFiniteDifferencesOfThePotential) {
  // Step 1e-4 (rad, and km * 10): truncation ~ h^2 V''' / 6 and rounding ~ eps V / h are both below 1e-3 nT for
  // a degree-12 field of 6e4 nT; 5e-3 nT leaves a margin.
  constexpr double kTol_nT = 5e-3;
  const auto& d = geomag::resolve_model("wmm2025")->data();
  const std::vector<GaussTerm>& terms = d.epoch_terms[0];
  const Engine e(d.degree, terms);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> colat_d(0.01, kPi - 0.01), lon_d(-kPi, kPi), r_d(6300.0, 7300.0);
  for (int i = 0; i < 20; ++i) {
    const double th = colat_d(rng), lon = lon_d(rng), r = r_d(rng), h = 1e-4, hr = 1e-3;
    const auto f = e.evaluate(spherical(r, th), lon, 0.0);
    const double dV_dth = (potential(terms, r, th + h, lon) - potential(terms, r, th - h, lon)) / (2 * h);
    const double dV_dl = (potential(terms, r, th, lon + h) - potential(terms, r, th, lon - h)) / (2 * h);
    const double dV_dr = (potential(terms, r + hr, th, lon) - potential(terms, r - hr, th, lon)) / (2 * hr);
    EXPECT_NEAR(f.X_nT, dV_dth / r, kTol_nT) << i;
    EXPECT_NEAR(f.Y_nT, -dV_dl / (r * std::sin(th)), kTol_nT) << i;
    EXPECT_NEAR(f.Z_nT, dV_dr, kTol_nT) << i;
  }
}

// At a geographic pole the horizontal field is one vector whatever the longitude used to define "north", and the
// field is continuous towards the pole (degree 133: the recursion must not lose accuracy there).
TEST(Engine, ContinuousAtThePolesForDegree133) {
  const auto model = geomag::resolve_model("wmmhr2025");
  for (double lat : {90.0, -90.0}) {
    const double s = lat > 0 ? 1.0 : -1.0;  // at the south pole "north" points towards the meridian
    auto horizontal = [&](double lat_deg, double lon_deg) {
      const auto p = geomag::evaluate(*model, lat_deg, lon_deg, 0.0, 2026.0);
      const double l = deg_to_rad(lon_deg);
      // north and east unit vectors at the pole in Earth-fixed x, y
      return std::array<double, 3>{-s * std::cos(l) * p.X_nT - std::sin(l) * p.Y_nT,
                                   -s * std::sin(l) * p.X_nT + std::cos(l) * p.Y_nT, p.Z_nT};
    };
    const auto ref = horizontal(lat, 0.0);
    // Exactly at the pole: cos(pi/2) = 6e-17 rounds the geometry; the remaining differences are ~1e-9 nT.
    constexpr double kPoleTol_nT = 1e-6;
    for (double lon : {37.0, 123.0, -170.0}) {
      const auto v = horizontal(lat, lon);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(v[k], ref[k], kPoleTol_nT) << lat << " " << lon;
    }
    // 1e-7 deg (1 cm) from the pole: the field changes by the gradient (< 0.1 nT/m) times 1 cm.
    constexpr double kNearTol_nT = 1e-3;
    const auto near = horizontal(lat - s * 1e-7, 80.0);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(near[k], ref[k], kNearTol_nT) << lat;
  }
}

// The latitude-circle path and the point path do the same arithmetic.
TEST(Engine, CircleAndPointAgree) {
  constexpr double kTol_nT = 1e-9;
  for (const char* name : {"wmm2025", "wmmhr2025", "igrf14"}) {
    const auto model = geomag::resolve_model(name);
    const double lat = deg_to_rad(-33.3), h = 12.0, t = 2027.3;
    const auto circle = model->circle(lat, h, t);
    for (double lon_deg = -180.0; lon_deg <= 180.0; lon_deg += 17.5) {
      const auto a = circle.at(deg_to_rad(lon_deg));
      const auto b = model->field(lat, deg_to_rad(lon_deg), h, t);
      EXPECT_NEAR(a.X_nT, b.X_nT, kTol_nT);
      EXPECT_NEAR(a.Y_nT, b.Y_nT, kTol_nT);
      EXPECT_NEAR(a.Z_nT, b.Z_nT, kTol_nT);
      EXPECT_NEAR(a.Zdot_nT_per_yr, b.Zdot_nT_per_yr, kTol_nT);
    }
  }
}

}  // namespace
}  // namespace maghead::test
