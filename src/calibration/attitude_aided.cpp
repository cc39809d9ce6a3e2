// Attitude-aided calibration: m_m^b = b_m + W C_n^b m^n, all 12 parameters by (reweighted) linear least squares.
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <vector>

#include "checks.hpp"
#include "covariance.hpp"
#include "geometric_fit.hpp"
#include "maghead/calibration.hpp"
#include "robust.hpp"
#include "scatter.hpp"

namespace maghead {

namespace {

// Reweighting stops when the parameters change by less than this, relative to |m^n| (b) and 1 (W).
constexpr double kReweightTol = 1e-9;
// Reweighting steps on all samples after converging on a subsample of a long recording.
constexpr int kPolishSteps = 2;
// The per-sample residual is |e| / sqrt(3): the RMS of its three components.
const double kInvSqrt3 = 1.0 / std::sqrt(3.0);
// A fitted W closer to singular than this (reciprocal condition number) cannot be inverted usefully.
constexpr double kMinReciprocalCondition = 1e-12;

struct LinearFit {
  Mat3 W = Mat3::Identity();
  Vec3 b = Vec3::Zero();
  bool ok = false;
};

// Weighted least squares of m_i = b + W v_i: rows [v_i^T 1], one 4x4 normal matrix shared by the three axes.
LinearFit solve_weighted(std::span<const Vec3> m, std::span<const Vec3> v, std::span<const double> w,
                         Eigen::Matrix4d& A) {
  A.setZero();
  Eigen::Matrix<double, 4, 3> B = Eigen::Matrix<double, 4, 3>::Zero();
  for (std::size_t i = 0; i < m.size(); ++i) {
    const Eigen::Vector4d x(v[i].x(), v[i].y(), v[i].z(), 1.0);
    calib::add_outer_lower(A, x, w[i]);
    B.noalias() += (w[i] * x) * m[i].transpose();
  }
  A = A.selfadjointView<Eigen::Lower>();
  LinearFit f;
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(A);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-15)) return f;
  const Eigen::Matrix<double, 4, 3> P = ldlt.solve(B);
  f.W = P.topRows<3>().transpose();
  f.b = P.row(3).transpose();
  f.ok = f.W.allFinite() && f.b.allFinite();
  return f;
}

// Per-sample residuals |m - b - W v| / sqrt(3) and their robust scale: for Gaussian noise of sigma per axis,
// |e|^2 / sigma^2 is chi-square with 3 degrees of freedom, median 2.366, so median(|e| / sqrt(3)) = 0.888 sigma.
double residuals(std::span<const Vec3> m, std::span<const Vec3> v, const LinearFit& f, std::vector<double>& r) {
  constexpr double kMedianToSigma = 1.0 / 0.8881;
  std::vector<double> abs_r(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) abs_r[i] = r[i] = (m[i] - f.b - f.W * v[i]).norm() * kInvSqrt3;
  return calib::median_of(abs_r) * kMedianToSigma;
}

// Iteratively reweighted least squares from f; r holds the residuals of the result. Returns the robust sigma.
double reweight(std::span<const Vec3> m, std::span<const Vec3> v, const CalibrationOptions& o, int max_iterations,
                LinearFit& f, std::vector<double>& r, int& iterations) {
  const double F = v.empty() ? 1.0 : v.front().norm();
  r.resize(m.size());
  double sigma = residuals(m, v, f, r);
  std::vector<double> w(m.size());
  Eigen::Matrix4d A;
  for (int it = 0; it < max_iterations && sigma > 0.0; ++it) {
    for (std::size_t i = 0; i < m.size(); ++i) w[i] = calib::robust_weight(o.loss, r[i], sigma);
    const LinearFit next = solve_weighted(m, v, w, A);
    if (!next.ok) break;
    const double change = (next.b - f.b).norm() / F + (next.W - f.W).norm();
    f = next;
    sigma = residuals(m, v, f, r);
    ++iterations;
    if (change < kReweightTol) break;
  }
  return sigma;
}

}  // namespace

namespace {

CalibrationResult fit_with_attitude(std::span<const Vec3> m_m_b, std::span<const Mat3> C_b_n, const Vec3& m_n,
                                    const CalibrationOptions& o) {
  CalibrationResult r;
  r.model = CalibrationModel::attitude_aided;
  r.samples_given = std::min(m_m_b.size(), C_b_n.size());
  r.raw_residual_rms = calib::magnitude_spread_rms(m_m_b);
  const double F = m_n.norm();
  if (m_m_b.size() != C_b_n.size())
    return calib::refuse(r, RefusalReason::too_few_samples,
                         fmt::format("{} measurements but {} attitudes", m_m_b.size(), C_b_n.size()));
  if (!(F > 0.0)) return calib::refuse(r, RefusalReason::ill_conditioned, "the reference field m^n is zero");
  const std::size_t n = m_m_b.size();
  std::vector<Vec3> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = C_b_n[i] * m_n;
  if (!calib::check_samples(r, v)) return r;
  r.coverage = direction_coverage(v);
  if (!calib::check_coverage(r)) return r;

  std::vector<double> w(n, 1.0), res(n);
  Eigen::Matrix4d A;
  LinearFit f = solve_weighted(m_m_b, v, w, A);
  r.condition_number = f.ok ? calib::scaled_condition_number<4>(A) : calib::kSingularCondition;
  if (!calib::check_condition(r)) return r;
  double sigma = 0.0;
  if (o.refine && o.loss != RobustLoss::squared) {
    int full_iterations = o.max_iterations;
    if (n > 2 * calib::kWarmStartSamples) {  // converge on a subsample first, then polish on all samples
      std::vector<double> r_sub;
      (void)reweight(calib::strided_subsample<Vec3>(m_m_b, calib::kWarmStartSamples),
                     calib::strided_subsample<Vec3>(v, calib::kWarmStartSamples), o, o.max_iterations, f, r_sub,
                     r.iterations);
      full_iterations = std::min(full_iterations, kPolishSteps);
    }
    sigma = reweight(m_m_b, v, o, full_iterations, f, res, r.iterations);
  } else {
    sigma = residuals(m_m_b, v, f, res);
  }
  if (!(Eigen::PartialPivLU<Mat3>(f.W).rcond() > kMinReciprocalCondition))
    return calib::refuse(r, RefusalReason::ill_conditioned, "the fitted W is singular");

  r.calibration.W = f.W;
  r.calibration.hard_iron_s = f.b;
  // Sandwich covariance per axis k of (W row k, b_k): the design [v_i^T 1] and the weights are shared by the axes.
  bool cov_ok = true;
  {
    const bool weighted = o.refine && o.loss != RobustLoss::squared && sigma > 0.0;
    std::array<calib::Sandwich<4>, 3> sw{calib::Sandwich<4>(n), calib::Sandwich<4>(n), calib::Sandwich<4>(n)};
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector4d x(v[i].x(), v[i].y(), v[i].z(), 1.0);
      const Vec3 e = m_m_b[i] - f.b - f.W * v[i];
      const double wi = weighted ? calib::robust_weight(o.loss, e.norm() * kInvSqrt3, sigma) : 1.0;
      for (int k = 0; k < 3; ++k) sw[static_cast<std::size_t>(k)].add(i, x, wi, e(k), wi);
    }
    r.covariance_blocks = sw[0].blocks();
    for (int k = 0; k < 3 && cov_ok; ++k) {
      const auto C = sw[static_cast<std::size_t>(k)].covariance();
      if (!C) {
        cov_ok = false;
        break;
      }
      r.hard_iron_sigma(k) = std::sqrt(std::max((*C)(3, 3), 0.0));
      for (int j = 0; j < 3; ++j) r.soft_iron_sigma(k, j) = std::sqrt(std::max((*C)(j, j), 0.0));
    }
  }
  r.rotation_observable = true;
  r.field_magnitude_given = true;
  r.field_magnitude = F;
  // Residuals in corrected space, W^-1 (m - b) - C_n^b m^n.
  const Mat3 C = f.W.inverse();
  for (std::size_t i = 0; i < n; ++i) res[i] = (C * (m_m_b[i] - f.b) - v[i]).norm() * kInvSqrt3;
  const calib::ResidualSummary s = calib::summarize_residuals(res, sigma);
  r.residual_rms = s.rms;
  r.outliers = s.outliers;
  r.samples_used = n - s.outliers;
  calib::fill_derived_figures(r, o.horizontal_field.value_or(std::hypot(m_n.x(), m_n.y())));
  calib::set_status_from_uncertainty(r, cov_ok);
  return r;
}

}  // namespace

CalibrationResult calibrate_with_attitude(std::span<const Vec3> m_m_b, std::span<const Mat3> C_b_n, const Vec3& m_n,
                                          const CalibrationOptions& o) {
  CalibrationResult r = fit_with_attitude(m_m_b, C_b_n, m_n, o);
  if (r.status == CalibrationStatus::refused)
    r.suggested_model = calib::simpler_supported_model(m_m_b, o, CalibrationModel::attitude_aided);
  return r;
}

}  // namespace maghead
