// The reading side of `maghead ahrs` (ahrs_input.hpp).
#include "ahrs_input.hpp"

#include <fmt/format.h>

#include <cmath>
#include <utility>

#include "csv_writer.hpp"
#include "maghead/conventions.hpp"
#include "maghead/error.hpp"
#include "maghead/sensor_model.hpp"
#include "output.hpp"

namespace maghead::cli {

namespace {

// Rates beyond 2000 deg/s (the largest full scale of MEMS gyros) are not rad/s readings of a real motion.
constexpr double kMaxPlausibleRate_rad_s = 2000.0 * kRadPerDeg;
constexpr double kStandardGravity = 9.80665;
constexpr const char* kG[] = {"gx", "gy", "gz"};
constexpr const char* kA[] = {"ax", "ay", "az"};
constexpr const char* kM[] = {"mx", "my", "mz"};

}  // namespace

AhrsLayout find_ahrs_layout(const LogInput& in, std::span<const std::string_view> outputs) {
  AhrsLayout L;
  L.t = in.find("t_s");
  for (int i = 0; i < 3; ++i) {
    L.g[i] = in.require(kG[i]);
    L.a[i] = in.require(kA[i]);
  }
  if (in.find("mx") || in.find("my") || in.find("mz"))
    L.m = std::array<std::size_t, 3>{in.require("mx"), in.require("my"), in.require("mz")};
  const PositionColumns pos = in.positions();
  L.lat = pos.lat;
  L.lon = pos.lon;
  L.date = pos.date;
  L.height = pos.height;
  std::vector<std::size_t> used;
  for (const auto& i : {L.t, L.lat, L.lon, L.date, L.height})
    if (i) used.push_back(*i);
  for (int i = 0; i < 3; ++i) {
    used.push_back(L.g[i]);
    used.push_back(L.a[i]);
    if (L.m) used.push_back((*L.m)[i]);
  }
  std::vector<std::string_view> reserved(outputs.begin(), outputs.end());
  if (L.t) reserved.push_back(in.header()[*L.t]);
  L.pass = in.passthrough(used, reserved);
  return L;
}

AhrsReader::AhrsReader(LogInput& in, const AhrsLayout& layout, Config config, ReferencePolicy& refs)
    : in_(in), L_(layout), c_(std::move(config)), refs_(refs), check_(c_.gyro_deg_s) {
  gyro_scale_ = c_.gyro_deg_s ? kRadPerDeg : 1.0;
  if (!L_.m) check_.without_magnetometer();
}

const char* AhrsReader::acc_unit() const { return acc_scale_ == 0.0 ? "" : acc_scale_ == 1.0 ? "m/s^2" : "g"; }

// The values of one row; false (and reason_) when the row is bad.
bool AhrsReader::read_row(AhrsRow& r) {
  if (!in_.complete()) {
    reason_ = in_.problem();
    return false;
  }
  AhrsSample& s = r.sample;
  for (int i = 0; i < 3; ++i)
    if (!in_.number(L_.g[i], kG[i], s.gyr_s[i], reason_) || !in_.number(L_.a[i], kA[i], s.acc_s[i], reason_))
      return false;
  s.has_mag = false;
  if (L_.m) {
    int empty = 0;
    for (int i = 0; i < 3; ++i) empty += in_.field((*L_.m)[i]).find_first_not_of(" \t") == std::string_view::npos;
    if (empty < 3) {
      for (int i = 0; i < 3; ++i)
        if (!in_.number((*L_.m)[i], kM[i], s.mag_s[i], reason_)) return false;
      s.has_mag = true;
    }
  }
  if (!(within_sensor_range(s.gyr_s) && within_sensor_range(s.acc_s) && within_sensor_range(s.mag_s))) {
    reason_ = kTooLarge;
    return false;
  }
  double t = 0.0;
  if (L_.t) {
    if (!in_.number(*L_.t, "t_s", t, reason_)) return false;
  } else {
    t = double(index_) / *c_.rate_hz;
  }
  if (t_prev_ && !(t > *t_prev_)) {
    reason_ = fmt::format("t_s = {} does not increase (previous row {})", round_trip(t), round_trip(*t_prev_));
    return false;
  }
  if (refs_.uses_model() && L_.lat) {
    double lat = 0, lon = 0, h = c_.height_km;
    if (!in_.number(*L_.lat, "lat_deg", lat, reason_) || !in_.number(*L_.lon, "lon_deg", lon, reason_) ||
        (L_.height && !in_.number(*L_.height, "height_km", h, reason_)))
      return false;
    try {
      if (auto p = refs_.at(lat, lon, h, in_.field(*L_.date), "lat_deg/lon_deg/height_km/date")) {
        r.new_point = true;
        r.point = *p;
      }
    } catch (const InputError& e) {
      reason_ = e.what();
      return false;
    }
  }
  s.gyr_s *= gyro_scale_;
  if (acc_scale_ == 0.0) acc_scale_ = s.acc_s.norm() > 3.0 ? 1.0 : kStandardGravity;  // m/s^2 or g
  s.acc_s *= acc_scale_;
  s.dt_s = t_prev_ ? t - *t_prev_ : 0.0;
  t_prev_ = t;
  return true;
}

// The whole-file checks on a good row: the gyro's rate and unit, the calibration's fit. Throw InputError.
void AhrsReader::checks(const AhrsRow& r) {
  const AhrsSample& s = r.sample;
  const auto where = [&] { return fmt::format("{}:{}: ", in_.name(), r.line); };
  const double rate = s.gyr_s.cwiseAbs().maxCoeff();
  if (rate > kMaxPlausibleRate_rad_s)
    throw InputError(fmt::format(
        "{}gyro rate {} rad/s is implausible (above 2000 deg/s = 34.9 rad/s): {}", where(), round_trip(rate),
        c_.gyro_deg_s ? "check the gyro columns and unit" : "is the gyro in deg/s? use --gyro-unit deg/s"));
  if (c_.unit_check)
    if (const auto f = check_.check(s, c_.C_s_m, OptionStyle::cli)) throw InputError(where() + f->message);
  if (!calibration_checked_ && s.has_mag && c_.calibration_F) {
    calibration_checked_ = true;
    const double n = apply_calibration(c_.calibration, s.mag_s).norm();
    const double F = *c_.calibration_F;
    if (!(n > 0.5 * F && n < 2.0 * F))
      throw InputError(
          fmt::format("{}the calibration does not fit the data: calibrated |m| = {} against its field_magnitude {} "
                      "(another sensor, unit or file?)",
                      where(), fixed(n, 3), fixed(F, 3)));
  }
}

bool AhrsReader::fill(AhrsBatch& b) {
  b.clear();
  // Pending from the start: a check that throws while this batch fills leaves it pending (held, not written).
  b.unit_pending = c_.unit_check && check_.pending();
  while (b.rows.size() < c_.batch_rows && in_.next()) {
    AhrsRow& r = b.rows.emplace_back();
    r.line = in_.line();
    r.good = read_row(r);
    ++index_;
    if (!r.good) {
      r.reason = b.reasons.size();
      b.reasons.push_back(reason_);
      continue;
    }
    if (c_.text) {
      r.text_begin = b.text.size();
      if (L_.t) {
        append_csv_field(b.text, in_.field(*L_.t));
        b.text += ',';
      }
      for (const std::size_t c : L_.pass.columns) {
        append_csv_field(b.text, in_.field(c));
        b.text += ',';
      }
      r.text_end = b.text.size();
    }
    try {
      checks(r);
    } catch (const InputError&) {
      b.rows.pop_back();  // the rows before it are computed and written; this one is not
      throw;
    }
  }
  if (b.rows.size() < c_.batch_rows && c_.unit_check)  // the input ended: what its samples tell
    if (const auto f = check_.check_end(c_.C_s_m, OptionStyle::cli))
      throw InputError(fmt::format("{}: ", in_.name()) + f->message);
  b.unit_pending = c_.unit_check && check_.pending();
  return !b.rows.empty();
}

}  // namespace maghead::cli
