#pragma once
/// @file engine.hpp
/// Spherical-harmonic engine: pure sums of a Schmidt semi-normalised Gauss expansion and its secular variation.
///
/// The potential is V = a sum_n (a/r)^(n+1) sum_m (g_nm cos m lon + h_nm sin m lon) P_n^m(cos theta), a = 6371.2 km,
/// theta the geocentric colatitude. The engine sums the main coefficients (g, h) and their rates (gdot, hdot) in
/// one pass: the field at time t is B(g) + dt B(gdot) because B is linear in the coefficients.
///
/// Legendre functions (stable at the poles, any degree): with u = sin theta, t = cos theta, column m = 0 carries
/// P_n^0 and dP_n^0/dtheta by the differentiated three-term recursion; columns m >= 1 carry Q_n^m = P_n^m / u
/// (finite at the poles), from which P_n^m = u Q_n^m, dP_n^m/dtheta = n t Q_n^m - sqrt(n^2 - m^2) Q_(n-1)^m and
/// the east component's P_n^m / sin theta = Q_n^m follow without division.
///
/// Layering: `column_sums` does the O(N^2) work that depends on (r, theta) only; `combine` does the O(N) work that
/// depends on the longitude. A point is column_sums + combine; points on a latitude circle share column_sums.
#include <vector>

namespace maghead::geomag {

inline constexpr double kReferenceRadius_km = 6371.2;   ///< a, the geomagnetic reference radius
inline constexpr double kWgs84A_km = 6378.137;          ///< WGS84 semi-major axis
inline constexpr double kWgs84F = 1.0 / 298.257223563;  ///< WGS84 flattening

/// One Gauss term (n, m) in nT and nT/yr.
struct GaussTerm {
  int n = 0, m = 0;
  double g = 0, h = 0, gdot = 0, hdot = 0;
};

/// A point of the WGS84 ellipsoid expressed in geocentric spherical coordinates, with the rotation back.
struct SphericalPosition {
  double r_km = 0;       ///< geocentric radius
  double cos_theta = 0;  ///< cos(geocentric colatitude) = sin(geocentric latitude)
  double sin_theta = 0;  ///< sin(geocentric colatitude) >= 0
  double cos_psi = 1;    ///< psi = geocentric minus geodetic latitude
  double sin_psi = 0;
};

/// WGS84 geodetic latitude (rad) and height above the ellipsoid (km) to geocentric spherical.
SphericalPosition to_spherical(double lat_rad, double height_km) noexcept;

/// A vector in geodetic NED (X north, Y east, Z down) and its annual rate (nT, nT/yr) at time epoch + dt.
struct NedFieldRate {
  double X_nT = 0, Y_nT = 0, Z_nT = 0;
  double Xdot_nT_per_yr = 0, Ydot_nT_per_yr = 0, Zdot_nT_per_yr = 0;
};

/// Column sums of one order m over all degrees n (weights of g, h, gdot, hdot in that order).
struct ColumnSum {
  double north[4];  ///< sum (a/r)^(n+2) dP_n^m/dtheta * {g, h, gdot, hdot}
  double east[4];   ///< sum (a/r)^(n+2) P_n^m/sin(theta) * {...}  (times m at combine)
  double down[4];   ///< sum (n+1) (a/r)^(n+2) P_n^m * {...}
};

/// The O(N^2) part of an evaluation at one (r, theta): one ColumnSum per order m = 0..N, plus the rotation.
struct CircleSums {
  SphericalPosition pos;
  std::vector<ColumnSum> columns;
};

/// The expansion of one time interval, with per-term recursion constants stored beside the coefficients.
class Engine {
 public:
  /// `terms` must hold every (n, m), 1 <= n <= degree, 0 <= m <= n, in any order; missing terms are zero.
  Engine(int degree, const std::vector<GaussTerm>& terms);

  int degree() const { return degree_; }

  /// Fills `out` (resized to degree + 1) for the position.
  void column_sums(const SphericalPosition& pos, CircleSums& out) const;

  /// Field and rate at longitude `lon_rad`, `dt_yr` years after the coefficients' epoch, from the column sums.
  static NedFieldRate combine(const CircleSums& sums, double cos_lon, double sin_lon, double dt_yr) noexcept;

  /// One point: the same column sums and combination, without storing the columns.
  NedFieldRate evaluate(const SphericalPosition& pos, double lon_rad, double dt_yr) const;

 private:
  // Calls sink(m, ColumnSum) for m = 0..N in order.
  template <class Sink>
  void sum_columns(const SphericalPosition& pos, Sink&& sink) const;

  // Per term, m-major (m = 0..N, n = max(m,1)..N), one cache line each.
  struct Term {
    double coef[4];  // g, h, gdot, hdot
    double alpha;    // (2n-1) / sqrt(n^2 - m^2)
    double beta;     // sqrt((n-1)^2 - m^2) / sqrt(n^2 - m^2)
    double gamma;    // sqrt(n^2 - m^2)
    double n;
  };
  int degree_;
  std::vector<Term> terms_;
  std::vector<double> sectoral_;  // sqrt((2m-1)/(2m)), m >= 2 (index m)
};

}  // namespace maghead::geomag
