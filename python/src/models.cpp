// maghead._maghead: scenario (Groves Example 6.1 chain), error budget and calibration bindings. The JSON objects
// are built from the library (scenario_result_json, calibration_result_json) or with the keys of the CLI's
// `--json` output (budget), so Python sees the documents the CLI prints.
#include <fmt/format.h>

#include <cmath>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "common.hpp"
#include "maghead/attitude.hpp"
#include "maghead/axes.hpp"
#include "maghead/budget.hpp"
#include "maghead/budget_io.hpp"
#include "maghead/calibration.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/calibration_json.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/json_input.hpp"
#include "maghead/scenario.hpp"
#include "maghead/scenario_io.hpp"

namespace maghead::python {

namespace {

// ---- scenario ----

// (defined, reason, result dict) of a scenario given as JSON text (source names it) or as a file path.
py::tuple scenario_result(const Scenario& s) {
  const ScenarioResult r = run_scenario(s);
  if (!r.heading_defined) return py::make_tuple(false, r.undefined_reason, py::none());
  return py::make_tuple(true, py::none(), to_python(scenario_result_json(r)));
}

py::tuple run_scenario_text(const std::string& text, const std::string& source) {
  return scenario_result(scenario_from_json(parse_json_text(text, source), source));
}

// ---- budget (the object of `maghead budget --json`) ----

nlohmann::json statistics_json(const ErrorStatistics& st, double linearised_rad) {
  return {{"mean_deg", rad_to_deg(st.mean_rad)},
          {"std_deg", rad_to_deg(st.std_rad)},
          {"rms_deg", rad_to_deg(st.rms_rad)},
          {"p95_abs_deg", rad_to_deg(st.p95_abs_rad)},
          {"linearised_std_deg", rad_to_deg(linearised_rad)}};
}

SweepVariable sweep_variable_of(const std::string& name) {
  if (name == "yaw") return SweepVariable::yaw;
  if (name == "dip") return SweepVariable::dip;
  if (name == "latitude") return SweepVariable::latitude;
  throw InputError("sweep: expected yaw, dip or latitude, got '" + name + "'");
}

// monte_carlo < 0: none. Returns (defined, reason, dict).
py::tuple budget_report(const BudgetInput& in, const std::string& source, long long monte_carlo, std::uint64_t seed,
                        const std::string& sweep) {
  std::optional<SweepVariable> sweep_variable;
  if (!sweep.empty()) sweep_variable = sweep_variable_of(sweep);
  if (monte_carlo >= 0 && monte_carlo < 1)
    throw InputError("monte_carlo: N must be at least 1, got " + std::to_string(monte_carlo));
  if (monte_carlo >= 1 && !in.sigma) throw InputError(source + ": monte_carlo needs a 'sigma' block in the scenario");
  nlohmann::json j;
  {
    py::gil_scoped_release release;
    const Breakdown b = error_breakdown(in.scenario);
    if (!b.defined) {
      py::gil_scoped_acquire acquire;
      return py::make_tuple(false, b.undefined_reason, py::none());
    }
    const Sensitivities sens = heading_sensitivities(in.scenario);
    std::optional<LinearisedStd> lin;
    if (in.sigma) lin = linearised_std(in.scenario, *in.sigma);
    j["total_heading_error_deg"] = rad_to_deg(b.total_rad);
    nlohmann::json c = nlohmann::json::object();
    for (std::size_t k = 0; k < kBiasSourceCount; ++k)
      c[error_source_name(error_source(k))] = rad_to_deg(b.contribution_rad[k]);
    j["contributions_deg"] = c;
    j["interaction_deg"] = rad_to_deg(b.interaction_rad);
    nlohmann::json s = nlohmann::json::object();
    for (std::size_t i = 0; i < kErrorParameterCount; ++i)
      s[error_parameters()[i].key] = sensitivity_deg_per_unit(sens, i);
    j["sensitivities"] = s;
    if (lin) {
      // Not in the CLI's --json without Monte Carlo; the linearised 1-sigma alone (deg), by source.
      nlohmann::json l = {{"total_deg", rad_to_deg(lin->total_rad)}};
      nlohmann::json per = nlohmann::json::object();
      for (std::size_t k = 0; k < kErrorSourceCount; ++k)
        per[error_source_name(error_source(k))] = rad_to_deg(lin->per_source_rad[k]);
      l["per_source_deg"] = per;
      j["linearised_std"] = l;
    }
    if (monte_carlo >= 1) {
      MonteCarloOptions mc;
      mc.n = static_cast<std::size_t>(monte_carlo);
      mc.seed = seed;
      const MonteCarloResult r = run_monte_carlo(in.scenario, *in.sigma, mc);
      nlohmann::json m = statistics_json(r.overall, lin->total_rad);
      m["n"] = r.n;
      nlohmann::json per = nlohmann::json::object();
      for (std::size_t k = 0; k < kErrorSourceCount; ++k)
        per[error_source_name(error_source(k))] = statistics_json(r.per_source[k], lin->per_source_rad[k]);
      m["per_source"] = per;
      j["monte_carlo"] = m;
    }
    if (sweep_variable) {
      const std::vector<SweepPoint> pts = run_sweep(in, *sweep_variable, source);
      nlohmann::json arr = nlohmann::json::array();
      const std::string value_key = std::string(sweep_variable_name(*sweep_variable)) + "_deg";
      std::vector<double> psi, delta;
      for (const SweepPoint& p : pts) {
        nlohmann::json q = {{value_key, rad_to_deg(p.value_rad)}, {"defined", p.defined}};
        if (p.defined) {
          q["heading_error_deg"] = rad_to_deg(p.error_rad);
          q["sigma_deg"] = rad_to_deg(p.sigma_rad);
          psi.push_back(p.value_rad);
          delta.push_back(p.error_rad);
        }
        arr.push_back(q);
      }
      nlohmann::json sw = {{"variable", sweep_variable_name(*sweep_variable)}, {"points", arr}};
      if (*sweep_variable == SweepVariable::yaw) {
        const DeviationCurve d = fit_deviation_curve(psi, delta);
        sw["deviation_curve"] = {{"A_deg", rad_to_deg(d.A_rad)}, {"B_deg", rad_to_deg(d.B_rad)},
                                 {"C_deg", rad_to_deg(d.C_rad)}, {"D_deg", rad_to_deg(d.D_rad)},
                                 {"E_deg", rad_to_deg(d.E_rad)}, {"rms_residual_deg", rad_to_deg(d.rms_residual_rad)}};
      }
      j["sweep"] = sw;
    }
  }
  return py::make_tuple(true, py::none(), to_python(j));
}

// The Monte Carlo heading errors themselves (deg), for histograms: n trials of all sources.
py::array_t<double> monte_carlo_samples(const BudgetInput& in, const std::string& source, long long n,
                                        std::uint64_t seed) {
  if (!in.sigma) throw InputError(source + ": monte_carlo needs a 'sigma' block in the scenario");
  if (n < 1 || static_cast<unsigned long long>(n) > kMaxMonteCarloTrials)
    throw InputError(fmt::format("monte_carlo: N must be 1 to {}, got {}", kMaxMonteCarloTrials, n));
  // run_monte_carlo keeps only statistics; the trials are drawn here the same way (independent Gaussian errors
  // added to the scenario's own), one engine per call.
  const BudgetSigma& sg = *in.sigma;
  py::array_t<double> out = new_f64(static_cast<std::size_t>(n));
  double* o = out.mutable_data();
  {
    py::gil_scoped_release release;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    for (long long t = 0; t < n; ++t) {
      Scenario s = in.scenario;
      s.roll_error_rad += sg.roll_rad * g(rng);
      s.pitch_error_rad += sg.pitch_rad * g(rng);
      s.declination_error_rad += sg.declination_rad * g(rng);
      for (int i = 0; i < 3; ++i) s.anomaly_n_uT(i) += sg.anomaly_uT * g(rng);
      for (int i = 0; i < 3; ++i) s.hard_iron_b_uT(i) += sg.hard_iron_uT * g(rng);
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) s.soft_iron_M(i, k) += sg.soft_iron * g(rng);
      Vec3 noise;
      for (int i = 0; i < 3; ++i) noise(i) = sg.noise_uT * g(rng);
      // White noise on the measurement equals a hard-iron perturbation (eq. 6.9 is additive in b_m).
      s.hard_iron_b_uT += noise;
      const ScenarioResult r = run_scenario(s);
      o[t] = r.heading_defined ? rad_to_deg(r.heading_error_rad) : std::nan("");
    }
  }
  return out;
}

BudgetInput budget_input(const std::optional<std::string>& text, const std::string& source) {
  return text ? budget_input_from_json(parse_json_text(*text, source), source) : load_budget_file(source);
}

// ---- calibration ----

RobustLoss loss_of(const std::string& name) {
  if (name == "cauchy") return RobustLoss::cauchy;
  if (name == "huber") return RobustLoss::huber;
  if (name == "none") return RobustLoss::squared;
  throw InputError("robust: '" + name + "' is not one of cauchy, huber, none");
}

// Returns (result dict as calibration_result_json, status, refusal reason name, suggested model or None, the
// magnetometer axes the dip's steadiness suggests as (spec, mirror spec, mean dip deg, dip spread deg) or None).
// An empty model_name: the model chosen from the input (maghead calibrate without --model).
py::tuple calibrate_samples(const F64Array& mag, const std::string& model_name, std::optional<double> field_magnitude,
                            std::optional<double> horizontal_field, const std::optional<F64Array>& attitude_deg,
                            const std::optional<F64Array>& acc, const std::optional<F64Array>& field_ned,
                            const std::string& loss, const std::string& mag_axes) {
  const std::size_t n = rows_of_n3(mag, "mag");
  // The attitudes and the accelerometer turned into the magnetometer's axes (C_m_s = C_s_m^T): the fit stays in
  // the axes of its data.
  const Mat3 C_s_m = parse_mag_axes(mag_axes).C_s_m;
  const Mat3 C_m_s = C_s_m.transpose();
  const bool choose = model_name.empty();
  CalibrationOptions opt;
  if (!choose) {
    const auto model = parse_calibration_model(model_name);
    if (!model)
      throw InputError("model: '" + model_name +
                       "' is not one of sphere, diagonal, ellipsoid, attitude-aided, horizontal (or None: chosen "
                       "from the input)");
    opt.model = *model;
  }
  opt.loss = loss_of(loss);
  opt.field_magnitude = field_magnitude;
  opt.horizontal_field = horizontal_field;
  std::optional<Vec3> m_n;
  if (field_ned) {
    if (field_ned->ndim() != 1 || field_ned->shape(0) != 3) throw InputError("field_ned: expected 3 values (N, E, D)");
    m_n = Vec3(field_ned->data()[0], field_ned->data()[1], field_ned->data()[2]);
    if (!(m_n->allFinite() && m_n->norm() > 0.0)) throw InputError("field_ned: must be finite and non-zero");
  }
  if (!choose && opt.model == CalibrationModel::attitude_aided) {
    if (!m_n) throw InputError("model 'attitude-aided' needs field_ned (N, E, D) or lat_deg/lon_deg/date");
    if (!attitude_deg) throw InputError("model 'attitude-aided' needs attitude_deg (N, 3): roll, pitch, yaw in deg");
  }
  if (!choose && opt.model == CalibrationModel::horizontal && !acc && !attitude_deg)
    throw InputError("model 'horizontal' needs acc (N, 3) or attitude_deg (N, 3): the down direction of each sample");
  if (attitude_deg && rows_of_n3(*attitude_deg, "attitude_deg") != n)
    throw InputError(fmt::format("attitude_deg: {} rows, mag has {}", attitude_deg->shape(0), n));
  if (acc && rows_of_n3(*acc, "acc") != n) throw InputError(fmt::format("acc: {} rows, mag has {}", acc->shape(0), n));
  CalibrationResult r;
  {
    py::gil_scoped_release release;
    const Vec3* m = as_vec3(mag);
    for (std::size_t i = 0; i < n; ++i)
      if (!m[i].allFinite()) throw InputError(fmt::format("mag: row {} is not finite", i));
    std::vector<Mat3> C;
    if (attitude_deg) {
      C.resize(n);
      const double* a = attitude_deg->data();
      for (std::size_t i = 0; i < n; ++i) {
        if (!(std::isfinite(a[3 * i]) && std::isfinite(a[3 * i + 1]) && std::isfinite(a[3 * i + 2])))
          throw InputError(fmt::format("attitude_deg: row {} is not finite", i));
        C[i] = C_m_s * dcm_body_from_nav({deg_to_rad(a[3 * i]), deg_to_rad(a[3 * i + 1]), deg_to_rad(a[3 * i + 2])});
      }
    }
    std::vector<Vec3> down;
    if (acc) {
      down.resize(n);
      const Vec3* f = as_vec3(*acc);
      for (std::size_t i = 0; i < n; ++i) {
        if (!(f[i].allFinite() && f[i].norm() > 0.0))
          throw InputError(fmt::format("acc: row {} is not finite and non-zero", i));
        down[i] = C_m_s * -f[i];  // the specific force points up
      }
    }
    CalibrationInput in;
    in.m_m_b = std::span<const Vec3>(m, n);
    in.C_b_n = C;
    in.down_b = down;
    in.m_n = m_n;
    r = calibrate(in, opt, choose);
  }
  const auto sug = r.consistency ? suggested_mag_axes(*r.consistency, C_s_m) : std::nullopt;
  nlohmann::json j = calibration_result_json(r);
  if (sug) j["mag_axes_fit"] = sug->spec;  // as maghead calibrate's JSON
  return py::make_tuple(
      to_python(j), calibration_status_name(r.status), refusal_reason_name(r.reason),
      r.suggested_model ? py::object(py::str(calibration_model_name(*r.suggested_model))) : py::object(py::none()),
      sug ? py::object(py::make_tuple(sug->spec, sug->mirror_spec, sug->dip_deg, sug->dip_spread_deg))
          : py::object(py::none()));
}

// The consistency check (dip and norm spread per heading sector, before and after) of the calibration b, W on mag
// (N, 3) with the accelerometer acc (N, 3, sensor axes, turned into the magnetometer's by mag_axes), as the
// calibration file's `consistency` object (with `mag_axes_fit`, `mag_axes_fit_mirror` and `mag_axes_fit_dip_deg`:
// suggested_mag_axes(), when another mapping steadies the dip), or None when too few samples or sectors are usable.
py::object consistency_of(const F64Array& mag, const F64Array& acc, const F64Array& hard_iron,
                          const F64Array& soft_iron, const std::string& mag_axes) {
  const std::size_t n = rows_of_n3(mag, "mag");
  if (rows_of_n3(acc, "acc") != n) throw InputError(fmt::format("acc: {} rows, mag has {}", acc.shape(0), n));
  if (hard_iron.ndim() != 1 || hard_iron.shape(0) != 3) throw InputError("hard_iron: expected shape (3,)");
  if (soft_iron.ndim() != 2 || soft_iron.shape(0) != 3 || soft_iron.shape(1) != 3)
    throw InputError("soft_iron: expected shape (3, 3)");
  const Mat3 C_s_m = parse_mag_axes(mag_axes).C_s_m;
  const Mat3 C_m_s = C_s_m.transpose();
  MagCalibration cal;
  for (int i = 0; i < 3; ++i) {
    cal.hard_iron_s(i) = hard_iron.data()[i];
    for (int k = 0; k < 3; ++k) cal.W(i, k) = soft_iron.data()[3 * i + k];
  }
  std::optional<ConsistencyCheck> k;
  {
    py::gil_scoped_release release;
    std::vector<Vec3> down(n);
    const Vec3* f = as_vec3(acc);
    for (std::size_t i = 0; i < n; ++i) down[i] = C_m_s * -f[i];  // non-finite rows are skipped by the check
    k = consistency_check(std::span<const Vec3>(as_vec3(mag), n), down, cal);
  }
  if (!k) return py::none();
  nlohmann::json j = consistency_json(*k);
  if (const auto s = suggested_mag_axes(*k, C_s_m)) {
    j["mag_axes_fit"] = s->spec;
    j["mag_axes_fit_mirror"] = s->mirror_spec;
    j["mag_axes_fit_dip_deg"] = s->dip_deg;
  }
  return to_python(j);
}

// (hard_iron (3,), W (3, 3), field_magnitude or None) of a calibration file, or of JSON text naming `source`.
py::tuple calibration_parts(const CalibrationFile& f) {
  py::array_t<double> b = new_f64(3);
  py::array_t<double> W({3, 3});
  for (int i = 0; i < 3; ++i) {
    b.mutable_data()[i] = f.calibration.hard_iron_s(i);
    for (int k = 0; k < 3; ++k) W.mutable_data()[3 * i + k] = f.calibration.W(i, k);
  }
  return py::make_tuple(b, W, f.field_magnitude ? py::object(py::float_(*f.field_magnitude)) : py::object(py::none()));
}

}  // namespace

void bind_models(py::module_& m) {
  m.def("example_6_1", [] { return scenario_result(Scenario::example_6_1()); });
  m.def("scenario_text", &run_scenario_text, py::arg("text"), py::arg("source"));
  m.def(
      "scenario_file", [](const std::string& path) { return scenario_result(load_scenario_file(path)); },
      py::arg("path"));
  m.def(
      "budget",
      [](const std::optional<std::string>& text, const std::string& source, long long monte_carlo, std::uint64_t seed,
         const std::string& sweep) {
        return budget_report(budget_input(text, source), source, monte_carlo, seed, sweep);
      },
      py::arg("text"), py::arg("source"), py::arg("monte_carlo"), py::arg("seed"), py::arg("sweep"));
  m.def(
      "budget_samples",
      [](const std::optional<std::string>& text, const std::string& source, long long n, std::uint64_t seed) {
        return monte_carlo_samples(budget_input(text, source), source, n, seed);
      },
      py::arg("text"), py::arg("source"), py::arg("n"), py::arg("seed"));
  m.def("calibrate", &calibrate_samples, py::arg("mag"), py::arg("model"), py::arg("field_magnitude"),
        py::arg("horizontal_field"), py::arg("attitude_deg"), py::arg("acc"), py::arg("field_ned"), py::arg("robust"),
        py::arg("mag_axes"));
  m.def(
      "read_calibration_file", [](const std::string& path) { return calibration_parts(read_calibration_file(path)); },
      py::arg("path"));
  m.def(
      "calibration_from_text",
      [](const std::string& text, const std::string& source) {
        return calibration_parts(calibration_file_from_json(parse_json_text(text, source), source));
      },
      py::arg("text"), py::arg("source"));
  m.def("consistency", &consistency_of, py::arg("mag"), py::arg("acc"), py::arg("hard_iron"), py::arg("soft_iron"),
        py::arg("mag_axes"));
  m.def(
      "field_unit_check",
      [](const F64Array& mag, double reference) -> py::object {
        const std::size_t n = rows_of_n3(mag, "mag");
        const auto u = check_field_unit(std::span<const Vec3>(as_vec3(mag), n), reference);
        if (!u) return py::none();
        return py::make_tuple(u->median_norm, u->ratio, u->suggestion);
      },
      py::arg("mag"), py::arg("reference"));
  m.def(
      "mag_axes_matrix",
      [](const std::string& spec) {
        const Mat3 C = parse_mag_axes(spec).C_s_m;
        py::array_t<double> a({3, 3});
        for (int i = 0; i < 3; ++i)
          for (int k = 0; k < 3; ++k) a.mutable_data()[3 * i + k] = C(i, k);
        return a;
      },
      py::arg("spec"));
  m.def(
      "direction_coverage",
      [](const F64Array& v) {
        const std::size_t n = rows_of_n3(v, "v");
        return direction_coverage(std::span<const Vec3>(as_vec3(v), n));
      },
      py::arg("v"));
}

}  // namespace maghead::python
