#pragma once
// Internal: robust Levenberg-Marquardt refinement of a magnetometer-only calibration on the geometric residual
//     r_i = |S (m_i - b)| - F,     S = W^-1 (symmetric), F fixed,
// with iteratively reweighted least squares (the robust scale re-estimated from the MAD after each accepted step).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include "maghead/calibration.hpp"

namespace maghead::calib {

/// Which elements of S are free.
enum class ShapeParameters {
  scalar,     ///< S = s I_3 (1 parameter)
  diagonal,   ///< diag(s_x, s_y, s_z) (3)
  symmetric,  ///< S_00, S_11, S_22, S_01, S_02, S_12 (6)
};
int shape_parameter_count(ShapeParameters p) noexcept;

struct GeometricFit {
  Vec3 b = Vec3::Zero();
  Mat3 S = Mat3::Identity();
  double condition_number = 0.0;  ///< of the column-scaled Jacobian at the solution
  double robust_sigma = 0.0;      ///< 1.4826 MAD of the final residuals
  int iterations = 0;
  std::vector<double> residuals;  ///< final r_i
  /// Sandwich covariance (covariance.hpp) of (b, shape parameters), empty when singular.
  Eigen::MatrixXd covariance;
  int covariance_blocks = 0;
};

/// dS / d s_k for shape parameter k.
Mat3 shape_derivative(ShapeParameters p, int k);

/// Refines (b0, S0). F > 0 in the unit of m.
GeometricFit refine_geometric(std::span<const Vec3> m, const Vec3& b0, const Mat3& S0, double F, ShapeParameters params,
                              RobustLoss loss, int max_iterations);

/// sqrt(lambda_max / lambda_min) of the Jacobi-scaled normal matrix H (i.e. the condition number of the
/// column-scaled design); kSingularCondition when singular.
inline constexpr double kSingularCondition = 1e300;
template <int N>
double scaled_condition_number(const Eigen::Matrix<double, N, N>& H) {
  const Eigen::Matrix<double, N, 1> d = H.diagonal().cwiseMax(0.0).cwiseSqrt();
  if (!(d.minCoeff() > 0.0)) return kSingularCondition;
  const Eigen::Matrix<double, N, 1> dinv = d.cwiseInverse();
  const Eigen::Matrix<double, N, N> Hs = dinv.asDiagonal() * H * dinv.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(Hs, Eigen::EigenvaluesOnly);
  const double lo = es.eigenvalues().minCoeff(), hi = es.eigenvalues().maxCoeff();
  if (!(lo > 0.0) || !(hi > 0.0)) return kSingularCondition;
  return std::min(std::sqrt(hi / lo), kSingularCondition);
}

}  // namespace maghead::calib
