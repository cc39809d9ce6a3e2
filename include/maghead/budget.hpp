#pragma once
/// @file budget.hpp
/// Heading error budget of a scenario (the chain of scenario.hpp, Groves Example 6.1): which error source causes how
/// much of the heading error, how the heading reacts to each error parameter, and the statistics of the heading error
/// for given 1-sigma error levels.
///
///  - Deterministic breakdown: the heading error with every source, and with each source alone (all others zero);
///    the interaction remainder = total - sum of the one-at-a-time contributions.
///  - Sensitivities: analytic first-order partial derivatives of the heading psi = atan2(y, x) + alpha_hat (eq. 6.6,
///    6.7) with respect to the 18 error parameters, evaluated at the scenario as given (with its errors).
///  - Statistical budget: independent zero-mean Gaussian errors of the given 1-sigma added to the scenario's own
///    error values (which are the means), propagated linearly (J Sigma J^T, Sigma diagonal) and by Monte Carlo.
///  - Sweeps over yaw, dip or latitude, and the fit of the classic compass deviation curve
///      delta(psi) = A + B sin psi + C cos psi + D sin 2 psi + E cos 2 psi.
///
/// Units: radians inside the library; fields in microtesla (the scenario's unit); the soft-iron matrix M_m is
/// dimensionless. Heading errors are estimate minus truth, (-pi, pi].
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "maghead/deviation.hpp"
#include "maghead/scenario.hpp"

namespace maghead {

/// The error sources. The first six have a deterministic value in the scenario; `noise` (white noise on each
/// magnetometer axis) exists only in the statistical budget.
enum class ErrorSource { roll_error, pitch_error, declination_error, anomaly, hard_iron, soft_iron, noise };
inline constexpr std::size_t kBiasSourceCount = 6;   ///< roll_error .. soft_iron
inline constexpr std::size_t kErrorSourceCount = 7;  ///< and noise

/// "roll_error", "pitch_error", "declination_error", "anomaly", "hard_iron", "soft_iron", "noise".
const char* error_source_name(ErrorSource source) noexcept;
/// The source of index i (0 <= i < kErrorSourceCount), in the order of the enum.
constexpr ErrorSource error_source(std::size_t i) noexcept { return static_cast<ErrorSource>(i); }

/// The scenario without any error (true attitude, true declination, no anomaly, no hard or soft iron).
Scenario without_errors(const Scenario& s);
/// The scenario with the error of `source` only (its value in s), all other errors zero. `noise` gives
/// without_errors(s).
Scenario with_only_source(const Scenario& s, ErrorSource source);

// ---------------------------------------------------------------------------------------------------------------
// Deterministic breakdown

struct Breakdown {
  bool defined = false;  ///< false when the heading of any run is undefined (see run_scenario)
  const char* undefined_reason = nullptr;
  double total_rad = 0.0;                                   ///< heading error with all sources, (-pi, pi]
  std::array<double, kBiasSourceCount> contribution_rad{};  ///< each source alone, in ErrorSource order
  double interaction_rad = 0.0;                             ///< total - sum(contribution)
};

/// Runs the chain with all errors and with each source alone.
Breakdown error_breakdown(const Scenario& s);

// ---------------------------------------------------------------------------------------------------------------
// Sensitivities

/// One of the 18 scalar error parameters.
struct ErrorParameter {
  const char* key;  ///< JSON key of `maghead budget`, with the unit: "roll_error_deg_per_deg", ...
  ErrorSource source;
  const char* unit;  ///< unit of the parameter at the edge: "deg", "uT" or "1" (dimensionless)
};

/// Parameter order: roll error, pitch error, declination error (rad in the library); anomaly N, E, D (uT, NED);
/// hard iron x, y, z (uT, body); soft iron M_m row-major xx, xy, xz, yx, ..., zz (dimensionless, body).
inline constexpr std::size_t kErrorParameterCount = 18;
const std::array<ErrorParameter, kErrorParameterCount>& error_parameters() noexcept;

/// d(heading)/d(parameter) at the scenario as given.
struct Sensitivities {
  /// In rad per library unit of the parameter: rad/rad for angles, rad/uT for fields, rad per unit of M_m.
  std::array<double, kErrorParameterCount> rad_per_unit{};
  /// d(heading)/d(m_m^b): rad/uT for each magnetometer axis (= the hard-iron row; white noise enters here).
  Vec3 rad_per_uT_measurement = Vec3::Zero();
  bool defined = false;  ///< false where the horizontal field is zero (the derivative does not exist)
};

/// Analytic first-order sensitivities (chain rule through eq. 6.9, 6.6 and 6.7). Never throws.
Sensitivities heading_sensitivities(const Scenario& s) noexcept;

/// The sensitivity of parameter i in degrees of heading per edge unit of the parameter (deg/deg, deg/uT, deg/1).
double sensitivity_deg_per_unit(const Sensitivities& s, std::size_t i) noexcept;

// ---------------------------------------------------------------------------------------------------------------
// Statistical budget

/// 1-sigma of each error (zero-mean Gaussian, independent): every component independently (each axis of a vector,
/// each of the nine elements of M_m). All must be >= 0.
struct BudgetSigma {
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double declination_rad = 0.0;
  double anomaly_uT = 0.0;              ///< each NED component of m_A^n
  double hard_iron_uT = 0.0;            ///< each body component of b_m
  double soft_iron = 0.0;               ///< each element of M_m
  double noise_uT = 0.0;                ///< white noise on each magnetometer axis
  bool declination_from_model = false;  ///< declination_rad came from the geomagnetic model's uncertainty
};

/// The 1-sigma of `source`, in the library unit of its parameters.
double sigma_of(const BudgetSigma& sigma, ErrorSource source) noexcept;

/// Linearised (covariance-propagation) 1-sigma of the heading error: sqrt(J Sigma J^T).
struct LinearisedStd {
  double total_rad = 0.0;  ///< all sources, J at the scenario as given
  /// Each source alone, J at with_only_source(s, source) (the point the per-source Monte Carlo samples around).
  std::array<double, kErrorSourceCount> per_source_rad{};
};
LinearisedStd linearised_std(const Scenario& s, const BudgetSigma& sigma);

/// Mean, standard deviation (n - 1 denominator; undefined, NaN, for n = 1), RMS and 95th percentile of |error| (nearest
/// rank: the ceil(0.95 n)-th smallest).
struct ErrorStatistics {
  double mean_rad = 0.0;
  double std_rad = 0.0;
  double rms_rad = 0.0;
  double p95_abs_rad = 0.0;
};
/// Statistics of a sample of heading errors (rad). An empty sample gives zeros.
ErrorStatistics error_statistics(std::span<const double> errors_rad);

struct MonteCarloOptions {
  std::size_t n = 0;  ///< trials, 1 .. kMaxMonteCarloTrials
  std::uint64_t seed = 0;
  unsigned threads = 0;    ///< 0: std::thread::hardware_concurrency(). The result does not depend on it.
  bool per_source = true;  ///< also run each source alone (with the same random draws)
};
inline constexpr std::size_t kMaxMonteCarloTrials = 10'000'000;
/// Trials per chunk; chunk k draws from its own engine seeded from (seed, k), so results depend on the seed only.
inline constexpr std::size_t kMonteCarloChunk = 4096;

struct MonteCarloResult {
  std::size_t n = 0;
  ErrorStatistics overall;  ///< all sources: the scenario's errors plus the random errors
  /// Each source alone: its scenario error plus its random error, all other sources zero. Zeros unless
  /// options.per_source.
  std::array<ErrorStatistics, kErrorSourceCount> per_source{};
};

/// Monte Carlo of the heading error. Throws InputError when n is outside 1 .. kMaxMonteCarloTrials.
MonteCarloResult run_monte_carlo(const Scenario& s, const BudgetSigma& sigma, const MonteCarloOptions& options);

// ---------------------------------------------------------------------------------------------------------------
// Input: a scenario file with an optional `sigma` block (docs/budget.md)

struct BudgetInput {
  Scenario scenario;
  std::optional<BudgetSigma> sigma;
};

/// Reads a budget file (the schema of budget_input_from_json, maghead/budget_io.hpp). Throws InputError naming the
/// file and the key.
BudgetInput load_budget_file(const std::string& path);

/// The geomagnetic model's 1-sigma declination uncertainty (rad) at the query's position and date. Throws
/// InputError prefixed with `where` when the model has no error model (e.g. IGRF) or the query is invalid.
double model_declination_sigma_rad(const ModelFieldQuery& q, const std::string& where);

// ---------------------------------------------------------------------------------------------------------------
// Sweeps and the compass deviation curve

enum class SweepVariable { yaw, dip, latitude };
const char* sweep_variable_name(SweepVariable v) noexcept;  ///< "yaw", "dip", "latitude"

/// The swept values: yaw 0, 5, ..., 355 deg; dip and latitude -85, -80, ..., 85 deg.
std::vector<double> sweep_values_deg(SweepVariable v);

struct SweepPoint {
  double value_rad = 0.0;  ///< the swept variable
  bool defined = false;    ///< false where the heading is undefined (then error and sigma are 0)
  double error_rad = 0.0;  ///< deterministic heading error with all sources
  double sigma_rad = 0.0;  ///< linearised 1-sigma (0 without a sigma block)
};

/// Sweeps one input over sweep_values_deg(v) with everything else as in `in`. Latitude needs a model-based
/// earth_field (the field, and a "model" declination sigma, are re-evaluated at each latitude); otherwise throws
/// InputError prefixed with `where`.
std::vector<SweepPoint> run_sweep(const BudgetInput& in, SweepVariable v, const std::string& where);

// DeviationCurve and fit_deviation_curve: maghead/deviation.hpp (included above).

}  // namespace maghead
