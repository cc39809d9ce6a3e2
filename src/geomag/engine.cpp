// Spherical-harmonic sums (see engine.hpp for the recursions).
#include "maghead/geomag/engine.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace maghead::geomag {

SphericalPosition to_spherical(double lat_rad, double height_km) noexcept {
  constexpr double e2 = kWgs84F * (2.0 - kWgs84F);
  const double sl = std::sin(lat_rad), cl = std::cos(lat_rad);
  const double rc = kWgs84A_km / std::sqrt(1.0 - e2 * sl * sl);  // prime-vertical radius
  const double xp = (rc + height_km) * cl;
  const double zp = (rc * (1.0 - e2) + height_km) * sl;
  SphericalPosition p;
  p.r_km = std::sqrt(xp * xp + zp * zp);
  p.cos_theta = zp / p.r_km;
  p.sin_theta = xp / p.r_km;
  p.cos_psi = p.sin_theta * cl + p.cos_theta * sl;
  p.sin_psi = p.cos_theta * cl - p.sin_theta * sl;
  return p;
}

Engine::Engine(int degree, const std::vector<GaussTerm>& terms) : degree_(degree) {
  const auto N = static_cast<std::size_t>(degree);
  // Index of (n, m) in m-major order: column m starts after columns 0..m-1 (column 0 has N terms, n = 1..N).
  auto index = [N](int n, int m) {
    const auto mm = static_cast<std::size_t>(m), nn = static_cast<std::size_t>(n);
    if (mm == 0) return nn - 1;
    return N + (mm - 1) * (N + 1) - (mm - 1) * mm / 2 + (nn - mm);
  };
  terms_.assign(index(degree, degree) + 1, Term{});
  for (int m = 0; m <= degree; ++m) {
    for (int n = std::max(m, 1); n <= degree; ++n) {
      Term& t = terms_[index(n, m)];
      const double nn = n, mm = m;
      const double k = std::sqrt(nn * nn - mm * mm);
      t.gamma = k;
      t.n = nn;
      if (n > m) {
        t.alpha = (2.0 * nn - 1.0) / k;
        t.beta = std::sqrt((nn - 1.0) * (nn - 1.0) - mm * mm) / k;
      }
    }
  }
  for (const GaussTerm& g : terms) {
    Term& t = terms_[index(g.n, g.m)];
    t.coef[0] = g.g;
    t.coef[1] = g.h;
    t.coef[2] = g.gdot;
    t.coef[3] = g.hdot;
  }
  sectoral_.assign(N + 1, 1.0);
  for (std::size_t m = 2; m <= N; ++m) sectoral_[m] = std::sqrt((2.0 * double(m) - 1.0) / (2.0 * double(m)));
}

namespace {

// Two doubles in one SSE2 register (GCC/Clang vector extension): (g, h) and (gdot, hdot) are summed pairwise.
using V2 = double __attribute__((vector_size(16)));

inline V2 load2(const double* p) noexcept {
  V2 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// Running sums of one column: north, east, down weights times (g, h) [0] and (gdot, hdot) [1].
struct ColumnAcc {
  V2 north[2] = {}, east[2] = {}, down[2] = {};

  void add(const double* coef, double w_north, double w_east, double w_down) noexcept {
    const V2 c0 = load2(coef), c1 = load2(coef + 2);
    north[0] += c0 * w_north;
    north[1] += c1 * w_north;
    east[0] += c0 * w_east;
    east[1] += c1 * w_east;
    down[0] += c0 * w_down;
    down[1] += c1 * w_down;
  }
  // The column sum; `down_scale` is sin(theta) for m >= 1 (P_n^m = sin(theta) Q_n^m), 1 for m = 0.
  ColumnSum sum(double down_scale) const noexcept {
    ColumnSum c;
    for (std::size_t k = 0; k < 2; ++k) {
      c.north[2 * k] = north[k][0];
      c.north[2 * k + 1] = north[k][1];
      c.east[2 * k] = east[k][0];
      c.east[2 * k + 1] = east[k][1];
      c.down[2 * k] = down[k][0] * down_scale;
      c.down[2 * k + 1] = down[k][1] * down_scale;
    }
    return c;
  }
};

// Sums the columns m = 0..N in order, rotating each by (cos m lon, sin m lon) as it comes: the point path feeds
// it straight from the column loop, the circle path from stored column sums, with the same arithmetic.
class Combiner {
 public:
  Combiner(double cos_lon, double sin_lon) noexcept : cos_lon_(cos_lon), sin_lon_(sin_lon) {}

  void add(std::size_t m, const ColumnSum& col) noexcept {
    x_[0] += c_ * col.north[0] + s_ * col.north[1];
    x_[1] += c_ * col.north[2] + s_ * col.north[3];
    const double mm = double(m);
    y_[0] += mm * (s_ * col.east[0] - c_ * col.east[1]);
    y_[1] += mm * (s_ * col.east[2] - c_ * col.east[3]);
    z_[0] -= c_ * col.down[0] + s_ * col.down[1];
    z_[1] -= c_ * col.down[2] + s_ * col.down[3];
    const double cn = c_ * cos_lon_ - s_ * sin_lon_;  // cos, sin of (m + 1) lon by angle addition
    s_ = s_ * cos_lon_ + c_ * sin_lon_;
    c_ = cn;
  }

  // Main field at epoch + dt and its rate, rotated from the geocentric to the geodetic NED axes.
  NedFieldRate result(const SphericalPosition& pos, double dt_yr) const noexcept {
    const double xs = x_[0] + dt_yr * x_[1], ys = y_[0] + dt_yr * y_[1], zs = z_[0] + dt_yr * z_[1];
    const double cp = pos.cos_psi, sp = pos.sin_psi;
    NedFieldRate f;
    f.X_nT = xs * cp - zs * sp;
    f.Y_nT = ys;
    f.Z_nT = xs * sp + zs * cp;
    f.Xdot_nT_per_yr = x_[1] * cp - z_[1] * sp;
    f.Ydot_nT_per_yr = y_[1];
    f.Zdot_nT_per_yr = x_[1] * sp + z_[1] * cp;
    return f;
  }

 private:
  double cos_lon_, sin_lon_;
  double c_ = 1.0, s_ = 0.0;
  // Spherical-frame north, east, down: [0] main field at the epoch, [1] its rate.
  double x_[2] = {0, 0}, y_[2] = {0, 0}, z_[2] = {0, 0};
};

constexpr std::size_t kStackDegree = 255;  // radial factors on the stack up to this degree

}  // namespace

template <class Sink>
void Engine::sum_columns(const SphericalPosition& pos, Sink&& sink) const {
  const auto N = static_cast<std::size_t>(degree_);
  // (a/r)^(n+2) and (n+1) (a/r)^(n+2), n = 0..N
  double stack[2 * (kStackDegree + 1)];
  std::vector<double> heap;
  if (N > kStackDegree) heap.resize(2 * (N + 1));
  double* rho = N > kStackDegree ? heap.data() : stack;
  double* rho1 = rho + N + 1;
  const double ar = kReferenceRadius_km / pos.r_km;
  double p = ar * ar;
  for (std::size_t n = 0; n <= N; ++n) {
    rho[n] = p;
    rho1[n] = double(n + 1) * p;
    p *= ar;
  }
  const double t = pos.cos_theta, u = pos.sin_theta;
  const Term* term = terms_.data();

  {  // m = 0: P_n^0 and dP_n^0/dtheta, n = 1..N
    ColumnAcc c;
    double P = 1.0, P_prev = 0.0, dP = 0.0, dP_prev = 0.0;
    for (std::size_t n = 1; n <= N; ++n, ++term) {
      const double Pn = term->alpha * t * P - term->beta * P_prev;
      const double dPn = term->alpha * (t * dP - u * P) - term->beta * dP_prev;
      P_prev = P;
      P = Pn;
      dP_prev = dP;
      dP = dPn;
      c.add(term->coef, rho[n] * dP, 0.0, rho1[n] * P);
    }
    sink(0, c.sum(1.0));
  }
  // Columns m >= 1, two at a time (m and m + 1 in lockstep over n, two independent recursions in flight).
  // One term of column m at degree n, with Q = Q_n^m and Q_prev = Q_(n-1)^m.
  auto add_term = [&](ColumnAcc& c, const Term* k, std::size_t n, double q, double q_prev) {
    const double w = rho[n];
    c.add(k->coef, w * (k->n * t * q - k->gamma * q_prev), w * q, rho1[n] * q);
  };
  auto advance = [t](const Term* k, double& q, double& q_prev) {
    const double qn = k->alpha * t * q - k->beta * q_prev;
    q_prev = q;
    q = qn;
  };
  double q_mm = 1.0;  // Q_m^m = P_m^m / sin(theta)
  std::size_t m = 1;
  for (; m + 1 <= N; m += 2) {
    const Term* ka = term;                // column m: n = m..N
    const Term* kb = term + (N - m + 1);  // column m + 1: n = m+1..N
    if (m >= 2) q_mm *= sectoral_[m] * u;
    double qa = q_mm, qa_prev = 0.0;
    q_mm *= sectoral_[m + 1] * u;
    double qb = q_mm, qb_prev = 0.0;
    ColumnAcc a, b;
    add_term(a, ka++, m, qa, qa_prev);
    advance(ka, qa, qa_prev);
    add_term(a, ka++, m + 1, qa, qa_prev);
    add_term(b, kb++, m + 1, qb, qb_prev);
    for (std::size_t n = m + 2; n <= N; ++n) {
      advance(ka, qa, qa_prev);
      advance(kb, qb, qb_prev);
      add_term(a, ka++, n, qa, qa_prev);
      add_term(b, kb++, n, qb, qb_prev);
    }
    term = kb;
    sink(m, a.sum(u));
    sink(m + 1, b.sum(u));
  }
  if (m == N) {  // the last column alone (a single sectoral term)
    if (m >= 2) q_mm *= sectoral_[m] * u;
    ColumnAcc a;
    add_term(a, term, m, q_mm, 0.0);
    sink(m, a.sum(u));
  }
}

void Engine::column_sums(const SphericalPosition& pos, CircleSums& out) const {
  out.pos = pos;
  out.columns.resize(static_cast<std::size_t>(degree_) + 1);
  sum_columns(pos, [&out](std::size_t m, const ColumnSum& c) { out.columns[m] = c; });
}

NedFieldRate Engine::combine(const CircleSums& sums, double cos_lon, double sin_lon, double dt_yr) noexcept {
  Combiner comb(cos_lon, sin_lon);
  for (std::size_t m = 0; m < sums.columns.size(); ++m) comb.add(m, sums.columns[m]);
  return comb.result(sums.pos, dt_yr);
}

NedFieldRate Engine::evaluate(const SphericalPosition& pos, double lon_rad, double dt_yr) const {
  Combiner comb(std::cos(lon_rad), std::sin(lon_rad));
  sum_columns(pos, [&comb](std::size_t m, const ColumnSum& c) { comb.add(m, c); });
  return comb.result(pos, dt_yr);
}

}  // namespace maghead::geomag
