#include "geometric_fit.hpp"

#include <cmath>

#include "covariance.hpp"
#include "robust.hpp"

namespace maghead::calib {

namespace {

// Levenberg-Marquardt damping: start, factors on success / failure, and the give-up limit.
constexpr double kLambda0 = 1e-3;
constexpr double kLambdaDown = 0.3;
constexpr double kLambdaUp = 10.0;
constexpr double kLambdaMax = 1e12;
constexpr double kLambdaMin = 1e-12;
// Convergence: relative parameter step below kStepTol (of F for b, of |S| for S; far below the noise-limited
// accuracy of ~1e-5) and robust scale changing by less than kSigmaTol of itself.
constexpr double kStepTol = 1e-8;
constexpr double kSigmaTol = 1e-3;
// Gauss-Newton steps on all samples after the subsample fit.
constexpr int kPolishSteps = 2;

// Robust sigma is never taken below this fraction of F (noise-free data would otherwise give 0).
constexpr double kSigmaFloorRel = 1e-12;

Mat3 shape_from(ShapeParameters p, const double* s) {
  Mat3 S = Mat3::Zero();
  switch (p) {
    case ShapeParameters::scalar:
      S = s[0] * Mat3::Identity();
      break;
    case ShapeParameters::diagonal:
      S.diagonal() << s[0], s[1], s[2];
      break;
    case ShapeParameters::symmetric:
      S << s[0], s[3], s[4], s[3], s[1], s[5], s[4], s[5], s[2];
      break;
  }
  return S;
}

void shape_to(ShapeParameters p, const Mat3& S, double* s) {
  switch (p) {
    case ShapeParameters::scalar:
      s[0] = S.trace() / 3.0;
      break;
    case ShapeParameters::diagonal:
      s[0] = S(0, 0), s[1] = S(1, 1), s[2] = S(2, 2);
      break;
    case ShapeParameters::symmetric:
      s[0] = S(0, 0), s[1] = S(1, 1), s[2] = S(2, 2);
      s[3] = 0.5 * (S(0, 1) + S(1, 0)), s[4] = 0.5 * (S(0, 2) + S(2, 0)), s[5] = 0.5 * (S(1, 2) + S(2, 1));
      break;
  }
}

// d r / d s for the shape parameters, given u = S y / |S y| and y = m - b.
void shape_jacobian(ShapeParameters p, const Vec3& u, const Vec3& y, double* J) {
  switch (p) {
    case ShapeParameters::scalar:
      J[0] = u.dot(y);
      break;
    case ShapeParameters::diagonal:
      J[0] = u.x() * y.x(), J[1] = u.y() * y.y(), J[2] = u.z() * y.z();
      break;
    case ShapeParameters::symmetric:
      J[0] = u.x() * y.x(), J[1] = u.y() * y.y(), J[2] = u.z() * y.z();
      J[3] = u.x() * y.y() + u.y() * y.x();
      J[4] = u.x() * y.z() + u.z() * y.x();
      J[5] = u.y() * y.z() + u.z() * y.y();
      break;
  }
}

struct Params {
  Vec3 b;
  Mat3 S;
};

template <int NP>
Params unpack(ShapeParameters p, const Eigen::Matrix<double, NP, 1>& theta) {
  return {theta.template head<3>(), shape_from(p, theta.data() + 3)};
}

// Residuals into r; returns the robust cost at scale sigma.
double evaluate(std::span<const Vec3> m, const Params& q, double F, RobustLoss loss, double sigma,
                std::vector<double>& r) {
  double cost = 0.0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    r[i] = (q.S * (m[i] - q.b)).norm() - F;
    cost += robust_cost(loss, r[i], sigma);
  }
  return cost;
}

// Weighted normal equations H = sum w J J^T, g = sum w J r of the linearised problem and the residuals r, in one
// pass; returns the robust cost.
template <int NP>
double normal_equations(std::span<const Vec3> m, const Params& q, double F, ShapeParameters params, RobustLoss loss,
                        double sigma, Eigen::Matrix<double, NP, NP>& H, Eigen::Matrix<double, NP, 1>& g,
                        std::vector<double>& r) {
  H.setZero();
  g.setZero();
  Eigen::Matrix<double, NP, 1> J;
  double cost = 0.0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    const Vec3 y = m[i] - q.b;
    const Vec3 z = q.S * y;
    const double n = z.norm();
    const double ri = r[i] = n - F;
    if (!(n > 0.0)) continue;
    const Vec3 u = z / n;
    J.template head<3>() = -(q.S.transpose() * u);
    shape_jacobian(params, u, y, J.data() + 3);
    const double w = robust_weight(loss, ri, sigma);
    H.noalias() += (w * J) * J.transpose();
    g.noalias() += (w * ri) * J;
    cost += robust_cost(loss, ri, sigma);
  }
  return cost;
}

// Robust scale of r, from an evenly strided subsample of about kScaleSamples residuals (the MAD of 8192 samples
// has a relative standard error of 1.7 %; the weights need no more).
double sigma_of(const std::vector<double>& r, std::vector<double>& scratch, double floor) {
  constexpr std::size_t kScaleSamples = 8192;
  const std::size_t stride = std::max<std::size_t>(1, r.size() / kScaleSamples);
  scratch.clear();
  for (std::size_t i = 0; i < r.size(); i += stride) scratch.push_back(std::abs(r[i]));
  return robust_sigma(scratch, floor);
}

// The solution, its residuals and robust scale, and the condition number of the unweighted Jacobian there (the
// geometry of the data, not the robust weights).
template <int NP>
void finish(std::span<const Vec3> m, const Eigen::Matrix<double, NP, 1>& theta, double F, ShapeParameters params,
            RobustLoss loss, GeometricFit& out) {
  const Params q = unpack(params, theta);
  out.b = q.b;
  out.S = q.S;
  out.residuals.resize(m.size());
  Eigen::Matrix<double, NP, NP> H;
  Eigen::Matrix<double, NP, 1> g;
  (void)normal_equations<NP>(m, q, F, params, RobustLoss::squared, 1.0, H, g, out.residuals);
  std::vector<double> scratch;
  out.robust_sigma = sigma_of(out.residuals, scratch, kSigmaFloorRel * F);
  out.condition_number = scaled_condition_number<NP>(H);

  Sandwich<NP> sw(m.size());
  Eigen::Matrix<double, NP, 1> J;
  for (std::size_t i = 0; i < m.size(); ++i) {
    const Vec3 y = m[i] - q.b;
    const Vec3 z = q.S * y;
    const double n = z.norm();
    if (!(n > 0.0)) continue;
    const Vec3 u = z / n;
    J.template head<3>() = -(q.S.transpose() * u);
    shape_jacobian(params, u, y, J.data() + 3);
    const double ri = out.residuals[i];
    sw.add(i, J, robust_weight(loss, ri, out.robust_sigma), ri, robust_psi_derivative(loss, ri, out.robust_sigma));
  }
  out.covariance_blocks = sw.blocks();
  if (const auto C = sw.covariance()) out.covariance = *C;
}

template <int NP>
GeometricFit refine_on(std::span<const Vec3> m, const Vec3& b0, const Mat3& S0, double F, ShapeParameters params,
                       RobustLoss loss, int max_iterations) {
  using Vec = Eigen::Matrix<double, NP, 1>;
  using Mat = Eigen::Matrix<double, NP, NP>;
  Vec theta;
  theta.template head<3>() = b0;
  shape_to(params, S0, theta.data() + 3);

  const double sigma_floor = kSigmaFloorRel * F;
  std::vector<double> r(m.size()), r_trial(m.size()), scratch;
  (void)evaluate(m, unpack(params, theta), F, RobustLoss::squared, 1.0, r);
  double sigma = sigma_of(r, scratch, sigma_floor);

  double lambda = kLambda0;
  Mat H;
  Vec g, step;
  GeometricFit out;
  for (int it = 0; it < max_iterations; ++it) {
    out.iterations = it + 1;
    const double cost = normal_equations<NP>(m, unpack(params, theta), F, params, loss, sigma, H, g, r);
    bool accepted = false;
    while (lambda < kLambdaMax) {
      Mat A = H;
      A.diagonal() += lambda * H.diagonal();
      step = -A.ldlt().solve(g);
      const double trial = evaluate(m, unpack<NP>(params, theta + step), F, loss, sigma, r_trial);
      if (std::isfinite(trial) && trial <= cost) {
        accepted = true;
        break;
      }
      lambda *= kLambdaUp;
    }
    if (!accepted) break;
    theta += step;
    r.swap(r_trial);
    lambda = std::max(lambda * kLambdaDown, kLambdaMin);
    const double new_sigma = sigma_of(r, scratch, sigma_floor);
    const double rel_step =
        step.template head<3>().norm() / F + step.template tail<NP - 3>().norm() / theta.template tail<NP - 3>().norm();
    const bool converged = rel_step < kStepTol && std::abs(new_sigma - sigma) <= kSigmaTol * sigma;
    sigma = new_sigma;
    if (converged) break;
  }
  finish<NP>(m, theta, F, params, loss, out);
  return out;
}

// Long recordings: converge (Levenberg-Marquardt) on an evenly strided subsample first, then polish on all
// samples with kPolishSteps reweighted Gauss-Newton steps from that solution (its error is ~sqrt(N / 4096) times
// the full-data one, well inside the quadratic-convergence region), so the cost is a fixed number of passes.
template <int NP>
GeometricFit refine(std::span<const Vec3> m, const Vec3& b0, const Mat3& S0, double F, ShapeParameters params,
                    RobustLoss loss, int max_iterations) {
  if (m.size() <= 2 * kWarmStartSamples) return refine_on<NP>(m, b0, S0, F, params, loss, max_iterations);
  const GeometricFit warm =
      refine_on<NP>(strided_subsample<Vec3>(m, kWarmStartSamples), b0, S0, F, params, loss, max_iterations);
  Eigen::Matrix<double, NP, 1> theta, step;
  theta.template head<3>() = warm.b;
  shape_to(params, warm.S, theta.data() + 3);
  Eigen::Matrix<double, NP, NP> H;
  Eigen::Matrix<double, NP, 1> g;
  std::vector<double> r(m.size()), scratch;
  double sigma = warm.robust_sigma;
  GeometricFit out;
  out.iterations = warm.iterations;
  for (int k = 0; k < kPolishSteps; ++k) {
    (void)normal_equations<NP>(m, unpack(params, theta), F, params, loss, sigma, H, g, r);
    step = -H.ldlt().solve(g);
    if (!step.allFinite()) break;
    theta += step;
    sigma = sigma_of(r, scratch, kSigmaFloorRel * F);
    ++out.iterations;
  }
  finish<NP>(m, theta, F, params, loss, out);
  return out;
}

}  // namespace

Mat3 shape_derivative(ShapeParameters p, int k) {
  double s[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  s[k] = 1.0;
  if (p == ShapeParameters::scalar) return Mat3::Identity();
  return shape_from(p, s);
}

int shape_parameter_count(ShapeParameters p) noexcept {
  switch (p) {
    case ShapeParameters::scalar:
      return 1;
    case ShapeParameters::diagonal:
      return 3;
    case ShapeParameters::symmetric:
      return 6;
  }
  return 6;
}

GeometricFit refine_geometric(std::span<const Vec3> m, const Vec3& b0, const Mat3& S0, double F, ShapeParameters params,
                              RobustLoss loss, int max_iterations) {
  switch (params) {
    case ShapeParameters::scalar:
      return refine<4>(m, b0, S0, F, params, loss, max_iterations);
    case ShapeParameters::diagonal:
      return refine<6>(m, b0, S0, F, params, loss, max_iterations);
    case ShapeParameters::symmetric:
      break;
  }
  return refine<9>(m, b0, S0, F, params, loss, max_iterations);
}

}  // namespace maghead::calib
