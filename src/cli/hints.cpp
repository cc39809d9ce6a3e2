// Plausibility hints over a run's samples (hints.hpp).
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

namespace {

// nT against uT is a factor 1000. The Earth's field is 22 to 67 uT at the surface, so a reference taken at
// another site (or a calibration from elsewhere) is within a factor 3 of the data; a ratio of 1000 within that
// factor 3 either way is a unit mix-up, not a disturbance (disturbances that large would saturate the sensor).
constexpr double kUnitRatio = 1000.0;
constexpr double kUnitSlack = 3.0;
// Near the magnetic equator the inclination's sign says little: a site inclination below 10 deg in magnitude,
// or a mean dip below 10 deg, gives no dip-sign hint (the dip flag's default tolerance is 4 deg).
constexpr double kDipSignMin_rad = 10.0 * kPi / 180.0;
// "Throughout the log": at least 90 % of the computed samples (a few rows while the board is turned over do not
// hide the hint; a log that is upside down for a moment does not raise it).
constexpr double kMostSamples = 0.9;

std::string percent(std::size_t k, std::size_t n) {
  return fmt::format("{:.0f} %", 100.0 * static_cast<double>(k) / static_cast<double>(n));
}

}  // namespace

std::string flipped_about_x(const std::string& axes) {
  std::vector<std::string> t;
  std::string cur;
  for (char ch : axes) {
    if (ch == ',') {
      t.push_back(cur);
      cur.clear();
    } else if (ch != ' ') {
      cur += ch;
    }
  }
  t.push_back(cur);
  if (t.size() != 3) return axes;
  for (std::size_t i = 1; i < 3; ++i) {
    if (t[i].empty()) return axes;
    if (t[i][0] == '-')
      t[i].erase(0, 1);
    else if (t[i][0] == '+')
      t[i][0] = '-';
    else
      t[i].insert(0, "-");
  }
  return t[0] + "," + t[1] + "," + t[2];
}

std::vector<std::string> PlausibilityEvidence::hints(const HintContext& c) const {
  std::vector<std::string> out;
  if (n_ == 0) return out;

  if (c.reference_norm && *c.reference_norm > 0 && n_norm_ > 0) {
    const double mean = sum_norm_ / static_cast<double>(n_norm_);
    const double ratio = mean / *c.reference_norm;
    if (ratio > kUnitRatio / kUnitSlack && ratio < kUnitRatio * kUnitSlack)
      out.push_back(fmt::format(
          "the mean field norm {:.6g} is ~{:.0f}x {} ({:.6g}): the data look like nT and the reference like uT "
          "(every row is flagged norm); give --field-norm in the data's unit or a calibration fitted on data in it",
          mean, ratio, c.reference_norm_source, *c.reference_norm));
    else if (ratio < kUnitSlack / kUnitRatio && ratio > 1.0 / (kUnitRatio * kUnitSlack))
      out.push_back(fmt::format(
          "the mean field norm {:.6g} is ~1/{:.0f} of {} ({:.6g}): the data look like uT and the reference like "
          "nT (every row is flagged norm); give --field-norm in the data's unit or a calibration fitted on data in it",
          mean, 1.0 / ratio, c.reference_norm_source, *c.reference_norm));
  }

  const bool upside_down = static_cast<double>(n_upside_down_) >= kMostSamples * static_cast<double>(n_);
  const std::string upside =
      fmt::format("roll is near 180 deg (beyond +/-90 deg) on {} of the rows", percent(n_upside_down_, n_));
  const std::string axes_value = flipped_about_x(c.sensor_axes);
  bool dip_known = false, dip_wrong = false;
  double mean_dip = 0;
  if (c.site_dip_rad && std::abs(*c.site_dip_rad) >= kDipSignMin_rad && n_dip_ > 0) {
    mean_dip = sum_dip_rad_ / static_cast<double>(n_dip_);
    if (std::abs(mean_dip) >= kDipSignMin_rad) {
      dip_known = true;
      dip_wrong = (mean_dip > 0) != (*c.site_dip_rad > 0);
    }
  }
  const std::string dip_text =
      dip_known ? fmt::format("the mean dip is {:+.1f} deg but the model's inclination at the site is {:+.1f} deg",
                              rad_to_deg(mean_dip), rad_to_deg(*c.site_dip_rad))
                : std::string();

  if (dip_wrong && c.accelerometer && upside_down) {
    out.push_back(fmt::format(
        "{} and {}: the accelerometer seems to report gravity instead of specific force (+g along +z of the "
        "z-down body at rest), which puts the heading ~180 deg off; negate ax,ay,az",
        dip_text, upside));
  } else if (dip_wrong) {
    out.push_back(fmt::format(
        "{}: the vertical field has the wrong sign relative to the attitude; check the sign of mz (or of the "
        "accelerometer's axes) and --sensor-axes",
        dip_text));
  } else if (upside_down && c.accelerometer && dip_known) {
    out.push_back(fmt::format("{} with the dip of the right sign: a board mounted z-up needs --sensor-axes {}", upside,
                              axes_value));
  } else if (upside_down && c.accelerometer) {
    out.push_back(fmt::format(
        "{} (gravity along +z of the z-down body): a board mounted z-up needs --sensor-axes {}; an accelerometer "
        "that reports gravity instead of specific force needs ax,ay,az negated (heading ~180 deg off); "
        "--lat/--lon/--date let maghead tell the two apart",
        upside, axes_value));
  } else if (upside_down) {
    out.push_back(fmt::format(
        "{} (from the roll_deg column): attitudes of a z-up frame need converting to forward-right-down", upside));
  }
  return out;
}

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

}  // namespace maghead::cli
