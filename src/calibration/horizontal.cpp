// Horizontal (level-swing) calibration: a vehicle, boat or robot turned about the vertical (Groves 6.1.1). Each
// sample is levelled with its down direction; the horizontal hard iron and a symmetric 2x2 soft iron are fitted as
// an ellipse in the levelled plane by robust Levenberg-Marquardt on r_i = |S2 (h_i - c_i(b))| - H.
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <vector>

#include "checks.hpp"
#include "covariance.hpp"
#include "geometric_fit.hpp"
#include "level.hpp"
#include "maghead/attitude.hpp"
#include "maghead/calibration.hpp"
#include "maghead/conventions.hpp"
#include "robust.hpp"

namespace maghead {

namespace {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;
using Vec5 = Eigen::Matrix<double, 5, 1>;
using Mat5 = Eigen::Matrix<double, 5, 5>;

constexpr int kHeadingSectors = 36;
// Levenberg-Marquardt settings, as in geometric_fit.cpp.
constexpr double kLambda0 = 1e-3, kLambdaDown = 0.3, kLambdaUp = 10.0, kLambdaMax = 1e12, kLambdaMin = 1e-12;
constexpr double kStepTol = 1e-10;
constexpr double kSigmaFloorRel = 1e-12;

Mat2 shape2(const Vec5& t) {
  Mat2 S;
  S << t(2), t(4), t(4), t(3);
  return S;
}
Mat2 shape2_derivative(int k) {
  Mat2 E = Mat2::Zero();
  if (k == 0) E(0, 0) = 1.0;
  if (k == 1) E(1, 1) = 1.0;
  if (k == 2) E(0, 1) = E(1, 0) = 1.0;
  return E;
}

// The hard iron is fitted in the mean level frame T (its vertical, along the mean down direction, unobservable and
// kept 0): b_body = T^T (bx, by, 0), and its levelled horizontal part at sample i is (L_i T^T (bx, by, 0)).head<2>().
struct Levelled {
  std::vector<Mat3> L;  // per sample: body -> levelled
  std::vector<Mat3> B;  // per sample: mean level frame -> levelled, L_i T^T (a small tilt correction)
  std::vector<Vec2> h;  // levelled horizontal components of the raw measurement
};

// Residuals (and, when H_out, the normal equations) at theta.
double evaluate(const Levelled& lv, const Vec5& t, double H, RobustLoss loss, double sigma, std::vector<double>& r,
                Mat5* A = nullptr, Vec5* g = nullptr) {
  const Mat2 S = shape2(t);
  const Vec3 b3(t(0), t(1), 0.0);
  if (A) A->setZero();
  if (g) g->setZero();
  double cost = 0.0;
  Vec5 J;
  for (std::size_t i = 0; i < lv.h.size(); ++i) {
    const Vec2 c = (lv.B[i] * b3).head<2>();
    const Vec2 y = lv.h[i] - c;
    const Vec2 z = S * y;
    const double n = z.norm();
    r[i] = n - H;
    cost += calib::robust_cost(loss, r[i], sigma);
    if (!A || !(n > 0.0)) continue;
    const Vec2 u = z / n;
    const Vec2 su = S.transpose() * u;
    J(0) = -su.dot(lv.B[i].block<2, 1>(0, 0));
    J(1) = -su.dot(lv.B[i].block<2, 1>(0, 1));
    J(2) = u.x() * y.x();
    J(3) = u.y() * y.y();
    J(4) = u.x() * y.y() + u.y() * y.x();
    const double w = calib::robust_weight(loss, r[i], sigma);
    calib::add_outer_lower(*A, J, w);
    g->noalias() += (w * r[i]) * J;
  }
  if (A) *A = A->selfadjointView<Eigen::Lower>();
  return cost;
}

double sigma_of(const std::vector<double>& r, double floor) {
  std::vector<double> a(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) a[i] = std::abs(r[i]);
  return calib::robust_sigma(a, floor);
}

double heading_coverage(std::span<const double> psi) {
  std::array<bool, kHeadingSectors> hit{};
  int count = 0;
  for (const double p : psi) {
    const int k = std::clamp(static_cast<int>((p + kPi) / kTwoPi * kHeadingSectors), 0, kHeadingSectors - 1);
    count += hit[static_cast<std::size_t>(k)] ? 0 : 1;
    hit[static_cast<std::size_t>(k)] = true;
  }
  return count / static_cast<double>(kHeadingSectors);
}

double wrap_pi(double a) noexcept { return std::remainder(a, kTwoPi); }

}  // namespace

CalibrationResult calibrate_horizontal(std::span<const Vec3> m_m_b, std::span<const Vec3> down_b,
                                       const CalibrationOptions& o, std::span<const Mat3> C_b_n,
                                       const std::optional<Vec3>& m_n) {
  CalibrationResult r;
  r.model = CalibrationModel::horizontal;
  r.samples_given = m_m_b.size();
  r.vertical_hard_iron_observable = false;
  r.raw_residual_rms = calib::magnitude_spread_rms(m_m_b);
  const std::size_t n = m_m_b.size();
  if (down_b.size() != n)
    return calib::refuse(r, RefusalReason::too_few_samples,
                         fmt::format("the horizontal model needs a down direction (accelerometer ax,ay,az or "
                                     "roll_deg,pitch_deg) for every sample: {} samples, {} down directions",
                                     n, down_b.size()));
  const std::size_t need = kMinSamplesPerParameter * static_cast<std::size_t>(calib::parameter_count(r.model));
  if (n < need)
    return calib::refuse(r, RefusalReason::too_few_samples,
                         fmt::format("too few samples: {} given, the horizontal model needs at least {}", n, need));
  {
    std::vector<double> tilt = calib::tilt_from_mean(down_b);
    const double p95 = rad_to_deg(calib::quantile(tilt, 0.95));
    if (p95 > kMaxHorizontalTilt_deg)
      return calib::refuse(r, RefusalReason::not_level,
                           fmt::format("not a level swing: 95 % of the samples are within {:.1f} deg of the mean "
                                       "tilt (maximum {} deg; the vertical hard iron, unobservable, would turn the "
                                       "levelled field)",
                                       p95, kMaxHorizontalTilt_deg));
  }

  const Mat3 T = calib::mean_level_frame(down_b);
  Levelled lv;
  lv.L.resize(n);
  lv.B.resize(n);
  lv.h.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    lv.L[i] = calib::level_rotation(T, down_b[i]);
    lv.B[i] = lv.L[i] * T.transpose();
    lv.h[i] = (lv.L[i] * m_m_b[i]).head<2>();
  }

  // Initial circle (Kasa): |h|^2 = 2 c.h + k, centred and scaled for conditioning.
  Vec2 mean = Vec2::Zero();
  for (const Vec2& h : lv.h) mean += h;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  double scale = 0.0;
  for (const Vec2& h : lv.h) scale += (h - mean).squaredNorm();
  scale = std::sqrt(scale / static_cast<double>(n));
  if (!(scale > 0.0)) return calib::refuse(r, RefusalReason::not_an_ellipsoid, "the horizontal field does not turn");
  for (const Vec2& h : lv.h) {
    const Vec2 x = (h - mean) / scale;
    const Eigen::Vector3d row(2.0 * x.x(), 2.0 * x.y(), 1.0);
    N += row * row.transpose();
    rhs += row * x.squaredNorm();
  }
  const Eigen::Vector3d sol = N.ldlt().solve(rhs);
  const double rad2 = sol(2) + sol.head<2>().squaredNorm();
  if (!sol.allFinite() || !(rad2 > 0.0))
    return calib::refuse(r, RefusalReason::not_an_ellipsoid, "the levelled horizontal field is not on an ellipse");
  const Vec2 c0 = mean + scale * sol.head<2>();
  const double radius = scale * std::sqrt(rad2);
  {
    std::vector<double> psi(n);
    for (std::size_t i = 0; i < n; ++i) psi[i] = std::atan2(-(lv.h[i] - c0).y(), (lv.h[i] - c0).x());
    r.coverage = heading_coverage(psi);
  }
  if (!calib::check_coverage(r)) return r;

  const std::optional<double> H_given =
      m_n ? std::optional<double>(std::hypot(m_n->x(), m_n->y())) : o.horizontal_field;
  const double H = H_given.value_or(radius);
  // c_i = (L_i T^T (bx, by, 0)) ~ (bx, by) for small tilts: start there.
  Vec5 t;
  t << c0.x(), c0.y(), H / radius, H / radius, 0.0;
  const double floor = kSigmaFloorRel * H;
  std::vector<double> res(n), trial(n);
  (void)evaluate(lv, t, H, RobustLoss::squared, 1.0, res);
  double sigma = sigma_of(res, floor), lambda = kLambda0;
  Mat5 A;
  Vec5 g;
  for (int it = 0; it < o.max_iterations; ++it) {
    r.iterations = it + 1;
    const double cost = evaluate(lv, t, H, o.loss, sigma, res, &A, &g);
    Vec5 step = Vec5::Zero();
    bool accepted = false;
    while (lambda < kLambdaMax) {
      Mat5 Ad = A;
      Ad.diagonal() += lambda * A.diagonal();
      step = -Ad.ldlt().solve(g);
      const double c = evaluate(lv, t + step, H, o.loss, sigma, trial);
      if (std::isfinite(c) && c <= cost) {
        accepted = true;
        break;
      }
      lambda *= kLambdaUp;
    }
    if (!accepted) break;
    t += step;
    res.swap(trial);
    lambda = std::max(lambda * kLambdaDown, kLambdaMin);
    const double new_sigma = sigma_of(res, floor);
    const bool converged = step.head<2>().norm() / H + step.tail<3>().norm() / t.tail<3>().norm() < kStepTol &&
                           std::abs(new_sigma - sigma) <= 1e-3 * sigma;
    sigma = new_sigma;
    if (converged) break;
  }
  // Condition of the unweighted design at the solution.
  {
    Mat5 A0;
    Vec5 g0;
    (void)evaluate(lv, t, H, RobustLoss::squared, 1.0, res, &A0, &g0);
    r.condition_number = calib::scaled_condition_number<5>(A0);
  }
  sigma = sigma_of(res, floor);
  if (!calib::check_condition(r)) return r;

  const Mat2 S2 = shape2(t);
  Mat2 W2 = S2.inverse();
  const Eigen::SelfAdjointEigenSolver<Mat2> es(W2, Eigen::EigenvaluesOnly);
  if (!W2.allFinite() || !(es.eigenvalues().minCoeff() > 0.0))
    return calib::refuse(r, RefusalReason::not_an_ellipsoid, "the refined fit is not an ellipse");
  const bool normalise = !H_given.has_value();
  const double c = normalise ? std::sqrt(W2.determinant()) : 1.0;  // det(W2 / c) = 1
  const Mat2 W2u = W2;
  W2 /= c;
  const double H_fit = c * H;
  for (double& x : res) x *= c;
  sigma *= c;

  Mat3 W_lev = Mat3::Identity();
  W_lev.topLeftCorner<2, 2>() = W2;
  r.calibration.W = T.transpose() * W_lev * T;
  r.calibration.hard_iron_s = T.transpose() * Vec3(t(0), t(1), 0.0);
  const calib::ResidualSummary s = calib::summarize_residuals(res, sigma);
  r.residual_rms = s.rms;
  r.outliers = s.outliers;
  r.samples_used = n - s.outliers;
  r.field_magnitude_given = false;

  // Covariance of (bx, by, s00, s11, s01) and what it means for b, W (body axes) and the deviation coefficients.
  calib::Sandwich<5> sw(n);
  {
    const Vec3 b3(t(0), t(1), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2 y = lv.h[i] - (lv.B[i] * b3).head<2>();
      const Vec2 z = S2 * y;
      const double nz = z.norm();
      if (!(nz > 0.0)) continue;
      const Vec2 u = z / nz, su = S2.transpose() * u;
      Vec5 J;
      J << -su.dot(lv.B[i].block<2, 1>(0, 0)), -su.dot(lv.B[i].block<2, 1>(0, 1)), u.x() * y.x(), u.y() * y.y(),
          u.x() * y.y() + u.y() * y.x();
      const double ri = res[i] / c, sg = sigma / c;
      sw.add(i, J, calib::robust_weight(o.loss, ri, sg), ri, calib::robust_psi_derivative(o.loss, ri, sg));
    }
  }
  r.covariance_blocks = sw.blocks();
  const auto C = sw.covariance();
  Eigen::Matrix<double, 4, 3> G2;  // d vec(W2) / d (s00, s11, s01), normalised
  for (int k = 0; k < 3; ++k) {
    Mat2 dW = -W2u * shape2_derivative(k) * W2u;
    if (normalise) dW = (dW - W2u * ((W2u.inverse() * dW).trace() / 2.0)) / c;
    G2.col(k) << dW(0, 0), dW(0, 1), dW(1, 0), dW(1, 1);
  }
  Eigen::Matrix4d CW2 = Eigen::Matrix4d::Zero();
  if (C) {
    const Mat2 Cb = C->topLeftCorner<2, 2>();
    Mat3 Cb3 = Mat3::Zero();
    Cb3.topLeftCorner<2, 2>() = Cb;
    const Mat3 Cb_body = T.transpose() * Cb3 * T;
    for (int k = 0; k < 3; ++k) r.hard_iron_sigma(k) = std::sqrt(std::max(Cb_body(k, k), 0.0));
    CW2 = G2 * C->bottomRightCorner<3, 3>() * G2.transpose();
    // Body-frame W = T^T blockdiag(W2, 1) T: element (i, j) = sum_kl T(k, i) T(l, j) W2(k, l).
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        Eigen::Vector4d a;
        a << T(0, i) * T(0, j), T(0, i) * T(1, j), T(1, i) * T(0, j), T(1, i) * T(1, j);
        r.soft_iron_sigma(i, j) = std::sqrt(std::max(a.dot(CW2 * a), 0.0));
      }
  }

  // Corrected samples: field magnitude (the norm `heading` checks against) and headings.
  const Mat3 Cinv = r.calibration.correction();
  std::vector<double> norms(n), psi_raw(n), psi_cal(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 mc = Cinv * (m_m_b[i] - r.calibration.hard_iron_s);
    norms[i] = mc.norm();
    psi_raw[i] = calib::levelled_heading(lv.L[i] * m_m_b[i]);
    psi_cal[i] = calib::levelled_heading(lv.L[i] * mc);
  }
  r.coverage = heading_coverage(psi_cal);
  r.field_magnitude = calib::median_of(norms);
  r.horizontal_field_given = true;  // H is the fitted (or given) horizontal magnitude of the swing itself
  r.horizontal_field = H_fit;
  calib::fill_derived_figures(r, H_fit);

  // Deviation curves (deviation.hpp): against the attitude's yaw when attitudes and the field are given.
  try {
    std::vector<double> before(n), after(n), ref(n);
    if (m_n && C_b_n.size() == n) {
      const double D = std::atan2(m_n->y(), m_n->x());
      for (std::size_t i = 0; i < n; ++i) {
        ref[i] = wrap_pi(euler_from_dcm(C_b_n[i]).euler.yaw_rad - D);
        before[i] = wrap_pi(psi_raw[i] - ref[i]);
        after[i] = wrap_pi(psi_cal[i] - ref[i]);
      }
      r.deviation_before = fit_deviation_curve(ref, before);
      r.deviation_after = fit_deviation_curve(ref, after);
      r.deviation_against_truth = true;
    } else {
      for (std::size_t i = 0; i < n; ++i) before[i] = wrap_pi(psi_raw[i] - psi_cal[i]);
      r.deviation_before = fit_deviation_curve(psi_cal, before);
      // Residual deviation left by the parameter uncertainty (level, levelled frame): B = -dbx / H, C = -dby / H,
      // D = (dW22 - dW11) / 2, E = -dW12 (derivation in docs/calibration.md).
      DeviationCurve a;
      if (C) {
        a.B_rad = std::sqrt(std::max((*C)(0, 0), 0.0)) / H_fit;
        a.C_rad = std::sqrt(std::max((*C)(1, 1), 0.0)) / H_fit;
        a.D_rad = 0.5 * std::sqrt(std::max(CW2(0, 0) + CW2(3, 3) - 2.0 * CW2(0, 3), 0.0));
        a.E_rad = std::sqrt(std::max(CW2(1, 1), 0.0));
      }
      r.deviation_after = a;
    }
  } catch (const std::exception&) {
    // The headings do not span the circle: no deviation curve.
  }
  calib::set_status_from_uncertainty(r, C.has_value());
  return r;
}

}  // namespace maghead
