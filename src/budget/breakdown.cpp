// Error sources and the deterministic one-at-a-time breakdown.
#include "maghead/budget.hpp"

namespace maghead {

const char* error_source_name(ErrorSource source) noexcept {
  static constexpr const char* kNames[kErrorSourceCount] = {
      "roll_error", "pitch_error", "declination_error", "anomaly", "hard_iron", "soft_iron", "noise"};
  const auto i = static_cast<std::size_t>(source);
  return i < kErrorSourceCount ? kNames[i] : "unknown";
}

Scenario without_errors(const Scenario& s) {
  Scenario out = s;
  out.roll_error_rad = 0.0;
  out.pitch_error_rad = 0.0;
  out.declination_error_rad = 0.0;
  out.anomaly_n_uT.setZero();
  out.hard_iron_b_uT.setZero();
  out.soft_iron_M.setZero();
  return out;
}

Scenario with_only_source(const Scenario& s, ErrorSource source) {
  Scenario out = without_errors(s);
  switch (source) {
    case ErrorSource::roll_error:
      out.roll_error_rad = s.roll_error_rad;
      break;
    case ErrorSource::pitch_error:
      out.pitch_error_rad = s.pitch_error_rad;
      break;
    case ErrorSource::declination_error:
      out.declination_error_rad = s.declination_error_rad;
      break;
    case ErrorSource::anomaly:
      out.anomaly_n_uT = s.anomaly_n_uT;
      break;
    case ErrorSource::hard_iron:
      out.hard_iron_b_uT = s.hard_iron_b_uT;
      break;
    case ErrorSource::soft_iron:
      out.soft_iron_M = s.soft_iron_M;
      break;
    case ErrorSource::noise:
      break;
  }
  return out;
}

Breakdown error_breakdown(const Scenario& s) {
  Breakdown b;
  const auto note = [&b](const ScenarioResult& r) {
    if (!r.heading_defined && b.undefined_reason == nullptr) b.undefined_reason = r.undefined_reason;
    return r.heading_error_rad;
  };
  b.total_rad = note(run_scenario(s));
  double sum_rad = 0.0;
  for (std::size_t i = 0; i < kBiasSourceCount; ++i) {
    b.contribution_rad[i] = note(run_scenario(with_only_source(s, error_source(i))));
    sum_rad += b.contribution_rad[i];
  }
  b.interaction_rad = b.total_rad - sum_rad;
  b.defined = b.undefined_reason == nullptr;
  return b;
}

}  // namespace maghead
