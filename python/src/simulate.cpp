// maghead._maghead.simulate: a recording simulated from a known motion (maghead/simulate.hpp) as numpy arrays.
// The Python package (maghead.simulate) converts degrees and checks the keywords; the settings are checked again
// here by the library, whose messages name the Python keywords.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include "common.hpp"
#include "maghead/axes.hpp"
#include "maghead/error.hpp"
#include "maghead/simulate.hpp"

namespace maghead::python {

namespace {

Vec3 vec3_of(const F64Array& a, const char* name) {
  if (a.ndim() != 1 || a.shape(0) != 3) throw InputError(std::string(name) + ": expected three numbers");
  return {a.data()[0], a.data()[1], a.data()[2]};
}

py::dict simulate(const std::string& motion, double duration_s, double rate_hz, double mag_rate_hz, bool mag_hold,
                  double heading_rad, double F_uT, double declination_rad, double dip_rad, const F64Array& gyro_bias,
                  double gyro_noise, double acc_noise, double mag_noise, const F64Array& hard_iron,
                  const F64Array& magnet, const F64Array& anomaly, double from_s, double to_s,
                  const std::string& sensor_axes, double latency_s, std::uint64_t seed) {
  SimSettings s;
  s.motion = parse_sim_motion(motion);
  s.duration_s = duration_s;
  s.rate_hz = rate_hz;
  s.mag_rate_hz = mag_rate_hz;
  s.mag_hold = mag_hold;
  s.heading_rad = heading_rad;
  s.F_uT = F_uT;
  s.declination_rad = declination_rad;
  s.dip_rad = dip_rad;
  s.gyro_bias_rad_s = vec3_of(gyro_bias, "gyro_bias_deg_s");
  s.gyro_noise_rad_s_sqrt_hz = gyro_noise;
  s.acc_noise_m_s2 = acc_noise;
  s.mag_noise_uT = mag_noise;
  s.hard_iron_s_uT = vec3_of(hard_iron, "hard_iron_uT");
  s.magnet_b_uT = vec3_of(magnet, "magnet_uT");
  s.anomaly_n_uT = vec3_of(anomaly, "anomaly_uT");
  s.disturbance_from_s = from_s;
  s.disturbance_to_s = to_s;
  s.C_b_s = parse_sensor_axes(sensor_axes).C_b_s;
  s.latency_s = latency_s;
  s.seed = seed;
  RecordingSimulator sim(s, OptionStyle::python);
  const std::size_t n = sim.size();
  const auto ssize = static_cast<py::ssize_t>(n);
  py::array_t<double> t(ssize), gyr({ssize, py::ssize_t{3}}), acc({ssize, py::ssize_t{3}}),
      mag({ssize, py::ssize_t{3}}), q({ssize, py::ssize_t{4}}), roll(ssize), pitch(ssize), heading(ssize);
  py::array_t<bool> disturbed(ssize);
  {
    double *pt = t.mutable_data(), *pg = gyr.mutable_data(), *pa = acc.mutable_data(), *pm = mag.mutable_data(),
           *pq = q.mutable_data(), *pr = roll.mutable_data(), *pp = pitch.mutable_data(), *ph = heading.mutable_data();
    bool* pd = disturbed.mutable_data();
    const py::gil_scoped_release release;
    SimRow r;
    for (std::size_t i = 0; sim.next(r); ++i) {
      pt[i] = r.t_s;
      for (int k = 0; k < 3; ++k) {
        pg[3 * i + k] = r.gyr_s(k);
        pa[3 * i + k] = r.acc_s(k);
        pm[3 * i + k] = r.has_mag ? r.mag_s(k) : std::numeric_limits<double>::quiet_NaN();
      }
      pq[4 * i] = r.q_n_b.w();
      pq[4 * i + 1] = r.q_n_b.x();
      pq[4 * i + 2] = r.q_n_b.y();
      pq[4 * i + 3] = r.q_n_b.z();
      pr[i] = r.roll_rad;
      pp[i] = r.pitch_rad;
      ph[i] = r.heading_rad;
      pd[i] = r.disturbed;
    }
  }
  const Vec3& m = sim.field_n();
  py::array_t<double> field(3);
  for (int k = 0; k < 3; ++k) field.mutable_data()[k] = m(k);
  py::dict d;
  d["t_s"] = t;
  d["gyr"] = gyr;
  d["acc"] = acc;
  d["mag"] = mag;
  d["q"] = q;
  d["roll_rad"] = roll;
  d["pitch_rad"] = pitch;
  d["heading_rad"] = heading;
  d["disturbed"] = disturbed;
  d["field_ned_uT"] = field;
  d["disturbance_s"] = py::make_tuple(sim.disturbance_from_s(), sim.disturbance_to_s());
  return d;
}

}  // namespace

void bind_simulate(py::module_& m) {
  m.def("simulate", &simulate, py::arg("motion"), py::arg("duration_s"), py::arg("rate_hz"), py::arg("mag_rate_hz"),
        py::arg("mag_hold"), py::arg("heading_rad"), py::arg("F_uT"), py::arg("declination_rad"), py::arg("dip_rad"),
        py::arg("gyro_bias_rad_s"), py::arg("gyro_noise_rad_s_sqrt_hz"), py::arg("acc_noise_m_s2"),
        py::arg("mag_noise_uT"), py::arg("hard_iron_uT"), py::arg("magnet_uT"), py::arg("anomaly_uT"),
        py::arg("disturbance_from_s"), py::arg("disturbance_to_s"), py::arg("sensor_axes"), py::arg("latency_s"),
        py::arg("seed"));
}

}  // namespace maghead::python
