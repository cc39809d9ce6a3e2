#pragma once
// Internal: accumulation of normal equations, S += w u u^T on the lower triangle only (complete it with
// S = S.selfadjointView<Eigen::Lower>() after the pass). Written out instead of Eigen's rankUpdate, whose
// stack-or-heap buffer macro the static analyzer reports as a leak (a false positive that would fail clang-tidy).
#include <Eigen/Core>

namespace maghead::calib {

template <int N>
inline void add_outer_lower(Eigen::Matrix<double, N, N>& S, const Eigen::Matrix<double, N, 1>& u,
                            double w = 1.0) noexcept {
  for (int c = 0; c < N; ++c) {
    const double wc = w * u(c);
    for (int r = c; r < N; ++r) S(r, c) += u(r) * wc;
  }
}

}  // namespace maghead::calib
