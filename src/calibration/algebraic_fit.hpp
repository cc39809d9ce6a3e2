#pragma once
// Internal: closed-form (algebraic) fits of a sphere and of an ellipsoid to 3-D points, each from normal equations
// accumulated in one pass over the data. The points are first centred and scaled (Normalisation) so that the
// quadratic and constant columns have comparable size.
#include <Eigen/Dense>
#include <span>

#include "maghead/types.hpp"

namespace maghead::calib {

/// x' = (x - centre) / scale, with centre the mean and scale the RMS distance from it.
struct Normalisation {
  Vec3 centre = Vec3::Zero();
  double scale = 1.0;
};
Normalisation normalisation(std::span<const Vec3> m);

/// |x - c| = radius.
struct SphereFit {
  bool ok = false;  ///< false when radius^2 is not positive or the normal equations are singular
  Vec3 centre = Vec3::Zero();
  double radius = 0.0;
};
/// Linear least squares |x|^2 = 2 c.x + (r^2 - |c|^2).
SphereFit fit_sphere_linear(std::span<const Vec3> m, const Normalisation& nrm);

/// Scatter matrix D^T D of the 10-column design [x^2, y^2, z^2, 2yz, 2xz, 2xy, 2x, 2y, 2z, 1] (normalised points).
using Scatter10 = Eigen::Matrix<double, 10, 10>;
Scatter10 ellipsoid_scatter(std::span<const Vec3> m, const Normalisation& nrm);
/// The design row of one normalised point.
Eigen::Matrix<double, 10, 1> ellipsoid_design_row(const Vec3& x_normalised);

/// (x - c)^T M (x - c) = 1 with M symmetric positive definite (original units).
struct EllipsoidFit {
  bool ok = false;  ///< false when no ellipsoid solution exists (no positive eigenvalue, M not definite)
  Vec3 centre = Vec3::Zero();
  Mat3 M = Mat3::Identity();
};
/// True when the unconstrained least-squares quadric (the eigenvector of the smallest eigenvalue of S, |v| = 1) is an
/// ellipsoid, i.e. its quadratic part is definite: the data themselves, without the ellipsoid constraint, describe
/// an ellipsoid.
bool unconstrained_quadric_is_ellipsoid(const Scatter10& S);
/// Li & Griffiths (2004) ellipsoid-specific fit, constraint 4J - I^2 = 1, from the scatter matrix.
EllipsoidFit fit_ellipsoid_li_griffiths(const Scatter10& S, const Normalisation& nrm);

}  // namespace maghead::calib
