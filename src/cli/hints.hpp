#pragma once
// Internal: the CLI's hints over the samples of a run, on stderr, one line each ("maghead: hint: ..."). They never
// change a result or the exit code. The plausibility of units and frames (nT against uT, a reversed dip, a board
// upside down) is the pipeline library's (maghead/plausibility.hpp, shared with Python); here: the magnetometer's
// axes from the dip's steadiness (`heading`), the axes a calibration file names, and the writing.
#include <cmath>
#include <cstddef>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "maghead/axes.hpp"
#include "maghead/calibration.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/pipeline.hpp"
#include "maghead/plausibility.hpp"
#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"

namespace maghead::cli {

/// The magnetometer's axes from the dip's steadiness (`heading` with the accelerometer): the field keeps its angle
/// to gravity in every orientation, so another mapping of the magnetometer's axes that keeps the calibrated dip four
/// times steadier than the given one is named (the calibration's consistency check, maghead/calibration.hpp, run
/// at the end over an even subsample of the run). add() keeps every stride-th sample, at most kMaxSamples: when
/// full, every other one is dropped and the stride doubles (no allocation after the first).
class DipEvidence {
 public:
  static constexpr std::size_t kMaxSamples = 8192;  // 12 heading sectors x ~700 samples: the spreads to 0.1 deg
  DipEvidence() {
    m_.reserve(kMaxSamples);
    f_.reserve(kMaxSamples);
  }
  /// A computed sample: the raw magnetometer reading (its own axes) and the specific force (sensor axes).
  void add(const Vec3& m_m, const Vec3& f_s) {
    if (seen_++ % stride_ != 0) return;
    if (m_.size() == kMaxSamples) {
      for (std::size_t i = 0; 2 * i < m_.size(); ++i) {
        m_[i] = m_[2 * i];
        f_[i] = f_[2 * i];
      }
      m_.resize((kMaxSamples + 1) / 2);
      f_.resize((kMaxSamples + 1) / 2);
      stride_ *= 2;
      if ((seen_ - 1) % stride_ != 0) return;
    }
    m_.push_back(m_m);
    f_.push_back(f_s);
  }
  std::size_t kept() const noexcept { return m_.size(); }
  /// The hint line when another mapping fits (`cal`: the run's calibration, in the magnetometer's axes; `given`:
  /// its --mag-axes), else nullopt.
  std::optional<std::string> hint(const MagCalibration& cal, const MagAxes& given) const;

 private:
  std::vector<Vec3> m_, f_;
  std::size_t stride_ = 1, seen_ = 0;
};

/// The hint's text for a mapping of the magnetometer's axes that steadies the dip (calibrate and heading): the dip's
/// spread with the given axes and with `s`, the mapping and its mirror, ending "give --mag-axes SPEC".
std::string dip_axes_text(double given_spread_deg, const MagAxesSuggestion& s);

/// The calibration file records the magnetometer axes `calibrate` found the dip steadiest with (mag_axes_fit) and
/// the run's --mag-axes is neither that mapping nor its mirror image: the hint line (naming the file), else
/// nullopt.
std::optional<std::string> calibration_axes_hint(const std::string& path, const CalibrationFile& file,
                                                 const MagAxes& given);

/// Writes each hint as "maghead: hint: TEXT" on `err`.
void write_hints(std::ostream& err, const std::vector<std::string>& hints);
void write_hints(std::ostream& err, const std::vector<PlausibilityHint>& hints);

}  // namespace maghead::cli
