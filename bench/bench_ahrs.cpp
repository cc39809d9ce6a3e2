// The AHRS per sample (issue 11: <= 300 ns for a full update; VQF 2.1.1 measured 323 ns/sample on this machine
// kind). VQF is not a Debian package and its code may not be committed, so the in-run peers are written here:
// VQF re-implemented from its paper and defaults (bench/peer/vqf_peer.hpp; validate_ahrs --vqf shows it scores
// VQF 2.1.1's figures on BROAD), and a plain textbook filter, Mahony's explicit complementary filter with
// gyro-bias integral and the magnetometer (Mahony, Hamel & Pflimlin 2008, "Nonlinear complementary filters on the
// special orthogonal group", eq. 32-33), on the same samples in the same run.
//
// Input: 10 s of a synthetic periodic coning motion at 100 Hz (1000 samples, every sample with gyro, accelerometer
// and a new magnetometer reading), replayed; the filter state keeps running so that every update is a full one.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "maghead/ahrs.hpp"
#include "vqf_peer.hpp"

namespace {

using maghead::Quat;
using maghead::Vec3;

std::vector<maghead::AhrsSample> make_samples() {
  std::vector<maghead::AhrsSample> v;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> N(0.0, 1.0);
  const double dt = 0.01;
  const Vec3 m_n(20.0, 1.0, 45.0);
  // Periodic over the 10 s, so that the replay continues the motion without a jump.
  const double w = 2 * 3.14159265358979323846 / 10.0;
  const auto attitude = [&](double t) {
    return Quat(Eigen::AngleAxisd(w * t, Vec3::UnitZ()) * Eigen::AngleAxisd(0.26 * std::cos(2 * w * t), Vec3::UnitY()) *
                Eigen::AngleAxisd(0.35 * std::sin(w * t), Vec3::UnitX()));
  };
  for (int k = 0; k < 1000; ++k) {
    const double t = k * dt;
    const Quat q = attitude(t);
    Quat dq = attitude(t - dt).conjugate() * q;
    if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
    const Eigen::AngleAxisd aa(dq);
    maghead::AhrsSample s;
    s.dt_s = dt;
    s.gyr_s = aa.angle() * aa.axis() / dt + Vec3(0.01, -0.005, 0.003) + 1e-3 * Vec3(N(rng), N(rng), N(rng));
    const maghead::Mat3 C_b_n = q.toRotationMatrix().transpose();
    s.acc_s = C_b_n * Vec3(0, 0, -9.80665) + 0.03 * Vec3(N(rng), N(rng), N(rng));
    s.mag_s = C_b_n * m_n + 0.2 * Vec3(N(rng), N(rng), N(rng));
    v.push_back(s);
  }
  return v;
}

// The peer: Mahony's complementary filter with bias estimation (kp, ki), gravity and magnetic-field errors as
// cross products, Euler integration of the quaternion (as the reference implementation does).
class Mahony {
 public:
  void update(const Vec3& w, const Vec3& f, const Vec3& m, double dt) noexcept {
    const Vec3 a = f.normalized() * -1.0;  // gravity direction (down) in body axes
    const maghead::Mat3 C_b_n = q_.toRotationMatrix().transpose();
    const Vec3 v_g = C_b_n.col(2);  // estimated down in body axes
    // Magnetometer: reference direction from the current estimate, horizontal part on north (Madgwick's b).
    const Vec3 mh = q_ * m.normalized();
    const Vec3 b(std::hypot(mh.x(), mh.y()), 0.0, mh.z());
    const Vec3 v_m = C_b_n * b;
    const Vec3 e = a.cross(v_g) + m.normalized().cross(v_m);
    bias_ -= ki_ * e * dt;
    const Vec3 wc = w - bias_ + kp_ * e;
    const Quat dq(1.0, 0.5 * wc.x() * dt, 0.5 * wc.y() * dt, 0.5 * wc.z() * dt);
    q_ = (q_ * dq).normalized();
  }
  const Quat& q() const noexcept { return q_; }

 private:
  Quat q_ = Quat::Identity();
  Vec3 bias_ = Vec3::Zero();
  double kp_ = 1.0, ki_ = 0.05;
};

void BM_AhrsUpdate(benchmark::State& state) {
  const auto samples = make_samples();
  maghead::AhrsFilter f{maghead::AhrsSettings{}};
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.update(samples[i]));
    if (++i == samples.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AhrsUpdate);

void BM_AhrsBatch(benchmark::State& state) {
  const auto samples = make_samples();
  std::vector<maghead::AhrsOutput> out(samples.size());
  maghead::AhrsFilter f{maghead::AhrsSettings{}};
  for (auto _ : state) {
    f.update(samples, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples.size()));
}
BENCHMARK(BM_AhrsBatch);

void BM_AhrsSmooth(benchmark::State& state) {
  const auto samples = make_samples();
  std::vector<maghead::AhrsOutput> out(samples.size());
  for (auto _ : state) {
    maghead::smooth_ahrs(maghead::AhrsSettings{}, samples, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples.size()));
}
BENCHMARK(BM_AhrsSmooth);

void BM_PeerMahony(benchmark::State& state) {
  const auto samples = make_samples();
  Mahony m;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& s = samples[i];
    m.update(s.gyr_s, s.acc_s, s.mag_s, s.dt_s);
    benchmark::DoNotOptimize(m.q());
    if (++i == samples.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PeerMahony);

// VQF at its defaults (9D: gyro, accelerometer, magnetometer every sample), sampling time 10 ms as the samples.
void BM_PeerVqf(benchmark::State& state) {
  const auto samples = make_samples();
  vqf_peer::Vqf vqf(samples[1].dt_s);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& s = samples[i];
    vqf.update(s.gyr_s.data(), s.acc_s.data(), s.mag_s.data());
    benchmark::DoNotOptimize(vqf.quat9d());
    if (++i == samples.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PeerVqf);

}  // namespace

BENCHMARK_MAIN();
