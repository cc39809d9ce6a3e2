// The CLI's hints over a run's samples (hints.hpp).
#include "hints.hpp"

#include <fmt/format.h>

#include <ostream>
#include <string>
#include <vector>

#include "maghead/axes.hpp"
#include "maghead/calibration.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"

namespace maghead::cli {

std::optional<std::string> DipEvidence::hint(const MagCalibration& cal, const MagAxes& given) const {
  const Mat3 C_m_s = given.C_s_m.transpose();
  std::vector<Vec3> down(f_.size());
  for (std::size_t i = 0; i < f_.size(); ++i) down[i] = C_m_s * -f_[i];  // the specific force points up
  const auto k = consistency_check(m_, down, cal);
  const auto s = k ? suggested_mag_axes(*k, given.C_s_m) : std::nullopt;
  if (!s) return std::nullopt;
  return dip_axes_text(k->dip_spread_after_deg, *s);
}

std::string dip_axes_text(double given_spread_deg, const MagAxesSuggestion& s) {
  return fmt::format(
      "the calibrated field's angle to gravity (the dip) spreads over {:.1f} deg between orientations, {:.1f} deg "
      "with the magnetometer's axes taken as {} (sensor x, y, z = those magnetometer axes; mean dip {:.1f} deg, "
      "north of the magnetic equator; south of it {}): is the magnetometer a chip with axes of its own? give "
      "--mag-axes {}",
      given_spread_deg, s.dip_spread_deg, s.spec, s.dip_deg, s.mirror_spec, s.spec);
}

std::optional<std::string> calibration_axes_hint(const std::string& path, const CalibrationFile& file,
                                                 const MagAxes& given) {
  if (!file.mag_axes_fit) return std::nullopt;
  const Mat3 fit = parse_mag_axes(*file.mag_axes_fit).C_s_m;
  if (given.C_s_m == fit || given.C_s_m == -fit) return std::nullopt;
  return fmt::format(
      "{}: calibrate found the dip steadiest with the magnetometer's axes taken as {} (mag_axes_fit; "
      "south of the magnetic equator {}), and this run's --mag-axes is {}: is the magnetometer a chip with axes of "
      "its own? give --mag-axes {}",
      path, *file.mag_axes_fit, axis_mapping_spec(-fit), given.spec, *file.mag_axes_fit);
}

void write_hints(std::ostream& err, const std::vector<std::string>& hints) {
  for (const auto& h : hints) err << "maghead: hint: " << h << '\n';
}

void write_hints(std::ostream& err, const std::vector<PlausibilityHint>& hints) {
  for (const auto& h : hints) err << "maghead: hint: " << h.text << '\n';
}

}  // namespace maghead::cli
