// `maghead budget FILE.json [--json] [--monte-carlo N [--seed S]] [--sweep yaw|dip|latitude]`: the heading error
// budget of a scenario (docs/budget.md).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <optional>
#include <ostream>

#include "commands.hpp"
#include "maghead/budget.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

struct Opts {
  std::string file;
  bool json = false;
  long long monte_carlo = 0;  // signed so that a negative N is reported as such, not as a parse error
  std::uint64_t seed = 0;
  std::string sweep;
};

// Everything the command computes.
struct Report {
  BudgetInput in;
  Breakdown breakdown;
  Sensitivities sensitivities;
  std::optional<LinearisedStd> linearised;
  std::optional<MonteCarloResult> monte_carlo;
  std::optional<SweepVariable> sweep_variable;
  std::vector<SweepPoint> sweep;
  std::optional<DeviationCurve> deviation;
};

SweepVariable sweep_variable_of(const std::string& name) {
  if (name == "yaw") return SweepVariable::yaw;
  if (name == "dip") return SweepVariable::dip;
  if (name == "latitude") return SweepVariable::latitude;
  throw InputError("--sweep: expected yaw, dip or latitude, got '" + name + "'");
}

Report compute(const Opts& o, bool monte_carlo_given) {
  Report r;
  if (!o.sweep.empty()) r.sweep_variable = sweep_variable_of(o.sweep);
  r.in = load_budget_file(o.file);
  r.breakdown = error_breakdown(r.in.scenario);
  r.sensitivities = heading_sensitivities(r.in.scenario);
  if (r.in.sigma) r.linearised = linearised_std(r.in.scenario, *r.in.sigma);
  if (monte_carlo_given) {
    if (o.monte_carlo < 1)
      throw InputError("--monte-carlo: N must be at least 1, got " + std::to_string(o.monte_carlo));
    if (!r.in.sigma) throw InputError(o.file + ": --monte-carlo needs a 'sigma' block in the scenario file");
    MonteCarloOptions mc;
    mc.n = static_cast<std::size_t>(o.monte_carlo);
    mc.seed = o.seed;
    r.monte_carlo = run_monte_carlo(r.in.scenario, *r.in.sigma, mc);
  }
  if (r.sweep_variable) {
    r.sweep = run_sweep(r.in, *r.sweep_variable, o.file);
    if (*r.sweep_variable == SweepVariable::yaw) {
      std::vector<double> psi, delta;
      for (const SweepPoint& p : r.sweep) {
        if (!p.defined) continue;
        psi.push_back(p.value_rad);
        delta.push_back(p.error_rad);
      }
      r.deviation = fit_deviation_curve(psi, delta);
    }
  }
  return r;
}

// ---- JSON ----

nlohmann::json statistics_json(const ErrorStatistics& st, double linearised_rad) {
  return {{"mean_deg", rad_to_deg(st.mean_rad)},
          {"std_deg", std::isnan(st.std_rad) ? nlohmann::json(nullptr) : nlohmann::json(rad_to_deg(st.std_rad))},
          {"rms_deg", rad_to_deg(st.rms_rad)},
          {"p95_abs_deg", rad_to_deg(st.p95_abs_rad)},
          {"linearised_std_deg", rad_to_deg(linearised_rad)}};
}

nlohmann::json report_json(const Report& r) {
  nlohmann::json j;
  j["total_heading_error_deg"] = rad_to_deg(r.breakdown.total_rad);
  nlohmann::json c = nlohmann::json::object();
  for (std::size_t k = 0; k < kBiasSourceCount; ++k)
    c[error_source_name(error_source(k))] = rad_to_deg(r.breakdown.contribution_rad[k]);
  j["contributions_deg"] = c;
  j["interaction_deg"] = rad_to_deg(r.breakdown.interaction_rad);
  nlohmann::json s = nlohmann::json::object();
  for (std::size_t i = 0; i < kErrorParameterCount; ++i)
    s[error_parameters()[i].key] = sensitivity_deg_per_unit(r.sensitivities, i);
  j["sensitivities"] = s;
  if (r.monte_carlo) {
    nlohmann::json mc = statistics_json(r.monte_carlo->overall, r.linearised->total_rad);
    mc["n"] = r.monte_carlo->n;
    nlohmann::json per = nlohmann::json::object();
    for (std::size_t k = 0; k < kErrorSourceCount; ++k)
      per[error_source_name(error_source(k))] =
          statistics_json(r.monte_carlo->per_source[k], r.linearised->per_source_rad[k]);
    mc["per_source"] = per;
    j["monte_carlo"] = mc;
  }
  if (r.sweep_variable) {
    nlohmann::json pts = nlohmann::json::array();
    const std::string value_key = std::string(sweep_variable_name(*r.sweep_variable)) + "_deg";
    for (const SweepPoint& p : r.sweep) {
      nlohmann::json q = {{value_key, rad_to_deg(p.value_rad)}, {"defined", p.defined}};
      if (p.defined) {
        q["heading_error_deg"] = rad_to_deg(p.error_rad);
        q["sigma_deg"] = rad_to_deg(p.sigma_rad);
      }
      pts.push_back(q);
    }
    nlohmann::json sw = {{"variable", sweep_variable_name(*r.sweep_variable)}, {"points", pts}};
    if (r.deviation) {
      const DeviationCurve& d = *r.deviation;
      sw["deviation_curve"] = {{"A_deg", rad_to_deg(d.A_rad)}, {"B_deg", rad_to_deg(d.B_rad)},
                               {"C_deg", rad_to_deg(d.C_rad)}, {"D_deg", rad_to_deg(d.D_rad)},
                               {"E_deg", rad_to_deg(d.E_rad)}, {"rms_residual_deg", rad_to_deg(d.rms_residual_rad)}};
    }
    j["sweep"] = sw;
  }
  return j;
}

// ---- table ----

constexpr int kBarWidth = 40;

// "  ####" proportional to |value| / largest, or "" for a zero-length bar (no trailing blanks).
std::string bar(double value, double largest) {
  if (!(largest > 0.0)) return "";
  const auto n = static_cast<std::size_t>(std::lround(kBarWidth * std::abs(value) / largest));
  return n == 0 ? std::string() : "  " + std::string(n, '#');
}

// Indices 0..n-1 ordered by decreasing |key(i)|.
template <class Key>
std::vector<std::size_t> by_size(std::size_t n, Key key) {
  std::vector<std::size_t> idx(n);
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  std::stable_sort(idx.begin(), idx.end(),
                   [&](std::size_t a, std::size_t b) { return std::abs(key(a)) > std::abs(key(b)); });
  return idx;
}

void print_contributions(std::ostream& out, const Breakdown& b) {
  out << fmt::format("{:<38}{:>14} deg\n\n", "total heading error (all sources)", fixed(rad_to_deg(b.total_rad), 9));
  out << "CONTRIBUTIONS (each source alone, all others zero), sorted by size\n";
  const auto c = [&](std::size_t k) { return rad_to_deg(b.contribution_rad[k]); };
  double largest = std::abs(rad_to_deg(b.interaction_rad));
  for (std::size_t k = 0; k < kBiasSourceCount; ++k) largest = std::max(largest, std::abs(c(k)));
  for (const std::size_t k : by_size(kBiasSourceCount, c))
    out << fmt::format("  {:<20}{:>14} deg{}\n", error_source_name(error_source(k)), fixed(c(k), 9),
                       bar(c(k), largest));
  out << fmt::format("  {:<20}{:>14} deg{}\n", "interaction", fixed(rad_to_deg(b.interaction_rad), 9),
                     bar(rad_to_deg(b.interaction_rad), largest));
}

void print_sensitivities(std::ostream& out, const Sensitivities& s) {
  out << "\nSENSITIVITIES (first-order d heading / d parameter, at the scenario as given)\n";
  for (std::size_t i = 0; i < kErrorParameterCount; ++i) {
    const ErrorParameter& p = error_parameters()[i];
    std::string name = p.key;
    name = name.substr(0, name.find("_deg_per_"));
    const std::string unit = std::string("deg/") + (std::string(p.unit) == "1" ? "unit" : p.unit);
    out << fmt::format("  {:<26}{:>16} {}\n", name, fixed(sensitivity_deg_per_unit(s, i), 9), unit);
  }
}

void print_linearised(std::ostream& out, const LinearisedStd& lin) {
  out << "\nLINEARISED 1-SIGMA (J Sigma J^T), sorted by size\n";
  out << fmt::format("  {:<20}{:>14} deg\n", "all sources", fixed(rad_to_deg(lin.total_rad), 6));
  const auto v = [&](std::size_t k) { return rad_to_deg(lin.per_source_rad[k]); };
  const double largest = v(by_size(kErrorSourceCount, v).front());
  for (const std::size_t k : by_size(kErrorSourceCount, v))
    out << fmt::format("  {:<20}{:>14} deg{}\n", error_source_name(error_source(k)), fixed(v(k), 6),
                       bar(v(k), largest));
}

void print_monte_carlo(std::ostream& out, const MonteCarloResult& mc, const LinearisedStd& lin, std::uint64_t seed) {
  out << fmt::format("\nMONTE CARLO: {} trials, seed {} (deg), sorted by standard deviation\n", mc.n, seed);
  const auto row = [&](const char* name, const ErrorStatistics& st, double lin_rad, const std::string& b) {
    out << fmt::format("  {:<20}{:>12}{:>12}{:>12}{:>12}{:>12}{}\n", name, fixed(rad_to_deg(st.mean_rad), 6),
                       std::isnan(st.std_rad) ? std::string("-") : fixed(rad_to_deg(st.std_rad), 6),
                       fixed(rad_to_deg(lin_rad), 6), fixed(rad_to_deg(st.rms_rad), 6),
                       fixed(rad_to_deg(st.p95_abs_rad), 6), b);
  };
  out << fmt::format("  {:<20}{:>12}{:>12}{:>12}{:>12}{:>12}\n", "source", "mean", "std", "lin. std", "rms",
                     "p95 |err|");
  row("all sources", mc.overall, lin.total_rad, "");
  // Sorted by std, by rms when it is undefined (one trial).
  const auto sd = [&](std::size_t k) {
    const ErrorStatistics& st = mc.per_source[k];
    return std::isnan(st.std_rad) ? st.rms_rad : st.std_rad;
  };
  const double largest = sd(by_size(kErrorSourceCount, sd).front());
  for (const std::size_t k : by_size(kErrorSourceCount, sd))
    row(error_source_name(error_source(k)), mc.per_source[k], lin.per_source_rad[k], bar(sd(k), largest));
}

void print_sweep(std::ostream& out, const Report& r) {
  out << fmt::format("\nSWEEP over {} (deg)\n", sweep_variable_name(*r.sweep_variable));
  out << fmt::format("  {:>10}{:>16}{:>12}\n", sweep_variable_name(*r.sweep_variable), "heading error", "1-sigma");
  for (const SweepPoint& p : r.sweep) {
    if (p.defined) {
      out << fmt::format("  {:>10}{:>16}{:>12}\n", fixed(rad_to_deg(p.value_rad), 1), fixed(rad_to_deg(p.error_rad), 6),
                         fixed(rad_to_deg(p.sigma_rad), 6));
    } else {
      out << fmt::format("  {:>10}{:>16}\n", fixed(rad_to_deg(p.value_rad), 1), "undefined");
    }
  }
  if (r.deviation) {
    const DeviationCurve& d = *r.deviation;
    out << "\nDEVIATION CURVE  delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi  (least squares)\n";
    out << fmt::format("  A = {} deg  B = {} deg  C = {} deg  D = {} deg  E = {} deg\n", fixed(rad_to_deg(d.A_rad), 6),
                       fixed(rad_to_deg(d.B_rad), 6), fixed(rad_to_deg(d.C_rad), 6), fixed(rad_to_deg(d.D_rad), 6),
                       fixed(rad_to_deg(d.E_rad), 6));
    out << fmt::format("  RMS residual = {} deg\n", fixed(rad_to_deg(d.rms_residual_rad), 6));
  }
}

void print_report(std::ostream& out, const Report& r, const Opts& o) {
  out << "Heading error budget of " << o.file << " (heading error = estimate - truth)\n\n";
  print_contributions(out, r.breakdown);
  print_sensitivities(out, r.sensitivities);
  if (r.linearised && !r.monte_carlo) print_linearised(out, *r.linearised);
  if (r.monte_carlo) print_monte_carlo(out, *r.monte_carlo, *r.linearised, o.seed);
  if (r.sweep_variable) print_sweep(out, r);
}

}  // namespace

void register_budget_command(CLI::App& app, Context& ctx) {
  auto o = std::make_shared<Opts>();
  CLI::App* b = app.add_subcommand("budget",
                                   "Heading error budget of a scenario: per-source contributions, "
                                   "sensitivities, Monte Carlo and sweeps (docs/budget.md)");
  b->add_option("file", o->file, "Scenario JSON file with an optional 'sigma' block")->required();
  b->add_flag("--json", o->json, "Print one JSON object instead of the table");
  CLI::Option* mc = b->add_option("--monte-carlo", o->monte_carlo, "Monte Carlo trials N (needs a 'sigma' block)");
  b->add_option("--seed", o->seed, "Seed of the Monte Carlo (default 0); results depend on it only")->needs(mc);
  b->add_option("--sweep", o->sweep, "Sweep yaw (0..355), dip or latitude (-85..85; latitude needs a model)");
  b->callback([&ctx, o, mc] {
    const Report r = compute(*o, mc->count() > 0);
    if (!r.breakdown.defined) {
      ctx.err << "maghead: " << r.breakdown.undefined_reason << '\n';
      ctx.exit_code = kExitUndetermined;
      return;
    }
    if (o->json) {
      write_json(ctx.out, report_json(r));
    } else {
      print_report(ctx.out, r, *o);
    }
    ctx.exit_code = kExitOk;
  });
}

}  // namespace maghead::cli
