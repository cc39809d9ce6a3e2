// Where the references of a heading run come from (maghead/reference_policy.hpp).
#include "maghead/reference_policy.hpp"

#include <utility>

#include "maghead/conventions.hpp"
#include "maghead/error.hpp"

namespace maghead {

ReferencePolicy::ReferencePolicy(ReferenceOptions options, const std::string& point_where) : o_(std::move(options)) {
  if (o_.point && o_.per_sample_points)
    throw InputError("a fixed position and date cannot be combined with per-sample positions");
  if (o_.declination_rad && (o_.point || o_.per_sample_points))
    throw InputError("a given declination cannot be combined with a geomagnetic model position");
  if (!o_.point && !o_.per_sample_points) return;
  model_ = geomag::resolve_model(o_.model);
  if (o_.point) {
    const auto& q = *o_.point;
    const geomag::FieldPoint p =
        geomag::lookup(model_, q.lat_deg, q.lon_deg, q.height_km, q.date, o_.extrapolate, point_where).point;
    fixed_ = ModelPoint{p.D_deg, p.I_deg, p.F_nT};
    ++evaluations_;
  }
}

void ReferencePolicy::start(HeadingPipeline& p) {
  if (fixed_) apply(*fixed_, p);
}

std::optional<ModelPoint> ReferencePolicy::at(double lat_deg, double lon_deg, double height_km, std::string_view date,
                                              const std::string& where) {
  if (cached_ && lat_deg == lat_ && lon_deg == lon_ && height_km == height_ && date == date_) return std::nullopt;
  cached_ = false;
  const geomag::FieldPoint p = geomag::lookup(model_, lat_deg, lon_deg, height_km, date, o_.extrapolate, where).point;
  lat_ = lat_deg;
  lon_ = lon_deg;
  height_ = height_km;
  date_.assign(date);
  cached_ = true;
  ++evaluations_;
  return ModelPoint{p.D_deg, p.I_deg, p.F_nT};
}

PointReferences ReferencePolicy::resolve(const ModelPoint& m) {
  PointReferences r;
  r.declination_rad = deg_to_rad(m.D_deg);
  if (!o_.dip_rad) r.dip_rad = deg_to_rad(m.I_deg);
  if (o_.calibration_field_magnitude && !o_.field_norm) {
    if (first_F_nT_ == 0.0) first_F_nT_ = m.F_nT;
    r.field_norm = *o_.calibration_field_magnitude * m.F_nT / first_F_nT_;
  }
  return r;
}

void ReferencePolicy::apply(const ModelPoint& m, HeadingPipeline& p) {
  const PointReferences r = resolve(m);
  p.set_declination_rad(r.declination_rad);
  if (r.dip_rad) p.set_reference_dip_rad(*r.dip_rad);
  if (r.field_norm) p.set_reference_field_norm(*r.field_norm);
}

std::string ReferencePolicy::model_name() const { return model_ ? geomag::model_name(*model_) : std::string(); }

ReferencePolicy::Description ReferencePolicy::describe(const Names& names) const {
  Description d;
  if (o_.declination_rad) {
    d.declination = names.declination;
  } else if (o_.point) {
    d.declination = "model at " + names.point;
  } else if (o_.per_sample_points) {
    d.declination = "model per row (lat_deg, lon_deg, height_km, date columns)";
  } else {
    d.declination = "none (declination 0: true heading = magnetic heading)";
  }
  if (o_.field_norm) {
    d.field_norm = names.field_norm;
  } else if (o_.calibration_field_magnitude) {
    d.field_norm = o_.per_sample_points ? "calibration field_magnitude, scaled by the model's F along the positions"
                                        : "calibration field_magnitude";
  } else {
    d.field_norm = "running estimate";
  }
  d.dip = o_.dip_rad ? names.dip : (model_ ? "model" : "running estimate");
  return d;
}

}  // namespace maghead
