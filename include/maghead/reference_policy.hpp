#pragma once
/// @file reference_policy.hpp
/// Where a heading run's references come from: the declination, the dip reference and the reference field norm,
/// each given, from the calibration, from the geomagnetic model (at one position and date, or along per-sample
/// positions), or left to the pipeline's running estimate (pipeline.hpp). `maghead heading` is one user; a C++
/// program that processes its own samples gets the same policy without the CLI:
///
///   ReferencePolicy refs(options);            // throws InputError for a bad model, date or combination
///   PipelineSettings s; refs.configure(s);    // the references known before the first sample
///   HeadingPipeline p(s); refs.start(p);      // the model at the fixed position, if any
///   // per-sample positions: if (auto m = refs.at(lat, lon, h, date, where)) refs.apply(*m, p);
///
/// Another estimator (the AHRS, ahrs.hpp) takes the same values through configure(settings) (any settings type with
/// declination_rad and reference.field_norm / reference.dip_rad), fixed_point() and resolve(): the rules stay here.
///
/// The rules (in this order):
/// - declination: given; else the model (at the fixed point, or per sample); else none (true = magnetic heading).
/// - field norm: given; else the calibration's field_magnitude (the data's unit at the first model point), scaled
///   by the model's F relative to the first model point when positions change; else the running estimate.
/// - dip: given; else the model's inclination; else the running estimate.
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "maghead/geomag.hpp"
#include "maghead/pipeline.hpp"

namespace maghead {

struct ReferenceOptions {
  std::optional<double> declination_rad;              ///< a given declination (no model then)
  std::optional<double> field_norm;                   ///< a given reference field norm, data units
  std::optional<double> dip_rad;                      ///< a given reference dip
  std::optional<double> calibration_field_magnitude;  ///< the calibration's field_magnitude, data units
  std::string model{geomag::kDefaultModel};           ///< geomagnetic model name or coefficient file
  bool extrapolate = false;                           ///< allow dates outside the model's validity
  struct Point {
    double lat_deg = 0.0, lon_deg = 0.0, height_km = 0.0;
    std::string date;  ///< decimal year or YYYY-MM-DD
  };
  std::optional<Point> point;      ///< one position and date for the whole recording
  bool per_sample_points = false;  ///< positions and dates come with the samples (at())
};

/// The model's elements at one point, as the pipeline takes them.
struct ModelPoint {
  double D_deg = 0.0, I_deg = 0.0, F_nT = 0.0;
};

/// The references from a model point for the following samples, as resolve() gives them: the declination, the dip
/// reference (none when given: it stays) and the field norm (none without a calibration or when given).
struct PointReferences {
  double declination_rad = 0.0;
  std::optional<double> dip_rad;
  std::optional<double> field_norm;
};

class ReferencePolicy {
 public:
  /// Resolves the model and evaluates it at the fixed point. Throws InputError: a given declination with a model
  /// point or per-sample points, both a fixed point and per-sample points, a bad model, date or position
  /// (the message prefixed with `point_where`, the name of the fixed point for the user).
  explicit ReferencePolicy(ReferenceOptions options, const std::string& point_where = "position and date");

  /// The references known before the first sample: declination, field norm and dip (given or calibration), into
  /// any settings with declination_rad and reference.field_norm / reference.dip_rad (PipelineSettings, AhrsSettings).
  template <class Settings>
  void configure(Settings& settings) const {
    if (o_.declination_rad) settings.declination_rad = *o_.declination_rad;
    if (o_.field_norm) {
      settings.reference.field_norm = *o_.field_norm;
    } else if (o_.calibration_field_magnitude) {
      settings.reference.field_norm = *o_.calibration_field_magnitude;
    }
    if (o_.dip_rad) settings.reference.dip_rad = *o_.dip_rad;
  }
  /// Applies the fixed point's model elements to a pipeline built from configure()'s settings (no-op without).
  void start(HeadingPipeline& pipeline);
  /// The model at a per-sample point, evaluated only when the point differs from the previous call's: the
  /// elements of a new point, nullopt for the same point. Throws InputError prefixed with `where`.
  std::optional<ModelPoint> at(double lat_deg, double lon_deg, double height_km, std::string_view date,
                               const std::string& where);
  /// A new model point for the following samples: its declination, its inclination as the dip reference (unless
  /// given), and the calibration's field_magnitude scaled by its F relative to the first point's.
  void apply(const ModelPoint& m, HeadingPipeline& pipeline);
  /// What apply() sets, for other estimators: the declination, the inclination as the dip reference (unless
  /// given), the calibration's field_magnitude scaled by F relative to the first resolved point's (the first call
  /// fixes that point).
  PointReferences resolve(const ModelPoint& m);
  /// The model at the fixed position and date (nullopt without one).
  const std::optional<ModelPoint>& fixed_point() const { return fixed_; }

  bool uses_model() const { return model_ != nullptr; }
  std::string model_name() const;                                 ///< "" without a model
  std::size_t model_evaluations() const { return evaluations_; }  ///< at the fixed point and at new points

  /// How the sources are named in describe(): what the user gave them with.
  struct Names {
    std::string declination = "given";
    std::string field_norm = "given";
    std::string dip = "given";
    std::string point = "the given position and date";
  };
  /// One line per reference saying where it comes from, for run summaries.
  struct Description {
    std::string declination, field_norm, dip;
  };
  Description describe(const Names& names) const;
  Description describe() const { return describe(Names{}); }

 private:
  ReferenceOptions o_;
  std::shared_ptr<const geomag::Model> model_;
  std::optional<ModelPoint> fixed_;
  // The per-sample cache (the reading side) and the first point's F (the computing side).
  bool cached_ = false;
  double lat_ = 0, lon_ = 0, height_ = 0;
  std::string date_;
  std::size_t evaluations_ = 0;
  double first_F_nT_ = 0.0;
};

}  // namespace maghead
