#pragma once
// Internal: parameter covariance of the calibration fits, the M-estimator's sandwich
//     Cov = A^-1 B A^-1,   A = sum_i psi'(r_i) J_i J_i^T,   B = sum_blocks g_k g_k^T,   g_k = sum_{i in k} psi(r_i)
//     J_i,
// with the scores summed over contiguous blocks of samples in time order. For independent residuals this is the
// usual (heteroscedasticity-robust) covariance, sigma^2 (J^T J)^-1 for Gaussian noise and plain least squares; for
// residuals correlated over a block (a slow disturbance, a model error that changes with the attitude the sensor
// dwells at) the block's samples count as one, which inflates the covariance by the correlation's actual effect.
// Small-sample factor (CR1): G / (G - 1) (N - 1) / (N - p).
#include <Eigen/Dense>
#include <cstddef>
#include <optional>

#include "maghead/calibration.hpp"
#include "scatter.hpp"

namespace maghead::calib {

/// Number of time blocks for n samples: min(kMaxCovarianceBlocks, n / kMinBlockSamples), at least 1.
int covariance_block_count(std::size_t n) noexcept;

/// d psi / d r of the loss (psi(r) = weight(r) r): 1 (squared), 1 or 0 (Huber), (1 - u^2) / (1 + u^2)^2 (Cauchy).
double robust_psi_derivative(RobustLoss loss, double r, double sigma) noexcept;

/// Smallest LDLT pivot, relative to the largest, for A to count as invertible.
inline constexpr double kMinPivotRatio = 1e-14;

template <int NP>
class Sandwich {
 public:
  using Vec = Eigen::Matrix<double, NP, 1>;
  using Mat = Eigen::Matrix<double, NP, NP>;

  explicit Sandwich(std::size_t n) : n_(n), blocks_(covariance_block_count(n)) {
    A_.setZero();
    Aw_.setZero();
    B_.setZero();
    g_.setZero();
  }

  /// Sample i (added in increasing i): Jacobian J of its residual r, loss weight w at r, psi = w r, psi'.
  void add(std::size_t i, const Vec& J, double w, double r, double dpsi) {
    const auto block = static_cast<int>(i * static_cast<std::size_t>(blocks_) / n_);
    if (block != current_) {
      flush();
      current_ = block;
    }
    add_outer_lower(A_, J, dpsi);
    add_outer_lower(Aw_, J, w);
    g_.noalias() += (w * r) * J;
    ++count_;
  }

  int blocks() const noexcept { return blocks_; }

  /// The covariance, or nullopt when A is singular (with psi' and with the weights) or there are too few blocks.
  std::optional<Mat> covariance() {
    flush();
    if (blocks_ < 2 || count_ <= static_cast<std::size_t>(NP)) return std::nullopt;
    B_ = B_.template selfadjointView<Eigen::Lower>();
    for (Mat* A : {&A_, &Aw_}) {
      const Mat As = A->template selfadjointView<Eigen::Lower>();
      const Eigen::LDLT<Mat> ldlt(As);
      if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) continue;
      const Vec D = ldlt.vectorD();  // (Eigen's rcond() trips a GCC 12 maybe-uninitialized warning)
      if (!(D.minCoeff() > kMinPivotRatio * D.maxCoeff())) continue;
      const Mat Ai = ldlt.solve(Mat::Identity());
      const double G = blocks_, N = static_cast<double>(count_);
      const Mat C = (G / (G - 1.0)) * ((N - 1.0) / (N - NP)) * (Ai * B_ * Ai.transpose());
      if (C.allFinite()) return Mat(0.5 * (C + C.transpose()));
    }
    return std::nullopt;
  }

 private:
  void flush() {
    if (current_ >= 0) add_outer_lower(B_, g_);
    g_.setZero();
  }
  std::size_t n_;
  int blocks_;
  int current_ = -1;
  std::size_t count_ = 0;
  Mat A_, Aw_, B_;
  Vec g_;
};

}  // namespace maghead::calib
