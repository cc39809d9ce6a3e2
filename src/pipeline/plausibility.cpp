// Plausibility hints over a run's samples (plausibility.hpp).
#include "maghead/plausibility.hpp"

#include <fmt/format.h>

#include <string>
#include <vector>

#include "maghead/conventions.hpp"

namespace maghead {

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

// The words that differ between the front ends.
struct Words {
  const char* row;  // what a sample is called
  const char* rows;
  const char* accelerometer;  // the accelerometer's three values
  const char* mag_z;          // the magnetometer's z reading
  const char* site;           // the options that give the site
  const char* roll_given;     // where a given roll comes from
};
Words words(OptionStyle s) {
  if (s == OptionStyle::cli) return {"row", "rows", "ax,ay,az", "mz", "--lat/--lon/--date", "from the roll_deg column"};
  return {"sample", "samples", "acc", "mag[:, 2]", "lat_deg/lon_deg/date", "from roll_deg"};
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

std::vector<PlausibilityHint> PlausibilityEvidence::hints(const PlausibilityContext& c) const {
  std::vector<PlausibilityHint> out;
  const auto unit = [&out](std::string t) { out.push_back({PlausibilityHint::Kind::field_unit, std::move(t)}); };
  const auto frame = [&out](std::string t) { out.push_back({PlausibilityHint::Kind::frame, std::move(t)}); };
  if (n_ == 0) return out;
  const Words w = words(c.style);
  const std::string field_norm = option_name(c.style, "field_norm");
  const std::string norm_effect = c.ahrs ? std::string("the magnetometer is rejected as disturbed, flag mag_norm")
                                         : fmt::format("every {} is flagged norm", w.row);

  if (c.reference_norm && *c.reference_norm > 0 && n_norm_ > 0) {
    const double mean = sum_norm_ / static_cast<double>(n_norm_);
    const double ratio = mean / *c.reference_norm;
    if (ratio > kUnitRatio / kUnitSlack && ratio < kUnitRatio * kUnitSlack)
      unit(fmt::format(
          "the mean field norm {:.6g} is ~{:.0f}x {} ({:.6g}): the data look like nT and the reference like uT "
          "({}); give {} in the data's unit or a calibration fitted on data in it",
          mean, ratio, c.reference_norm_source, *c.reference_norm, norm_effect, field_norm));
    else if (ratio < kUnitSlack / kUnitRatio && ratio > 1.0 / (kUnitRatio * kUnitSlack))
      unit(fmt::format(
          "the mean field norm {:.6g} is ~1/{:.0f} of {} ({:.6g}): the data look like uT and the reference like "
          "nT ({}); give {} in the data's unit or a calibration fitted on data in it",
          mean, 1.0 / ratio, c.reference_norm_source, *c.reference_norm, norm_effect, field_norm));
  }

  const bool upside_down = static_cast<double>(n_upside_down_) >= kMostSamples * static_cast<double>(n_);
  const std::string upside =
      fmt::format("roll is near 180 deg (beyond +/-90 deg) on {} of the {}", percent(n_upside_down_, n_), w.rows);
  const std::string axes_value = option_text(c.style, "sensor_axes", flipped_about_x(c.sensor_axes));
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
    frame(fmt::format(
        "{} and {}: the accelerometer seems to report gravity instead of specific force (+g along +z of the "
        "z-down body at rest), which puts the heading ~180 deg off; negate {}",
        dip_text, upside, w.accelerometer));
  } else if (dip_wrong) {
    frame(fmt::format(
        "{}: the vertical field has the wrong sign relative to the attitude; check the sign of {} (or of the "
        "accelerometer's axes) and {}",
        dip_text, w.mag_z, option_name(c.style, "sensor_axes")));
  } else if (upside_down && c.accelerometer && dip_known) {
    frame(fmt::format("{} with the dip of the right sign: a board mounted z-up needs {}", upside, axes_value));
  } else if (upside_down && c.accelerometer) {
    frame(fmt::format(
        "{} (gravity along +z of the z-down body): a board mounted z-up needs {}; an accelerometer that reports "
        "gravity instead of specific force needs {} negated (heading ~180 deg off); {} let maghead tell the two "
        "apart",
        upside, axes_value, w.accelerometer, w.site));
  } else if (upside_down) {
    frame(
        fmt::format("{} ({}): attitudes of a z-up frame need converting to forward-right-down", upside, w.roll_given));
  }
  return out;
}

}  // namespace maghead
