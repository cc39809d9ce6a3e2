"""maghead.simulate: analytic identities of the simulated readings, the AHRS against the truth it carries, and
bad arguments."""
import numpy as np
import pytest

import maghead


def test_readings_keep_gravity_field_and_dip_outside_the_shaking():
    # Noise-free: outside the shaking phase (80-105 s of the tour) the accelerometer reads gravity alone, so
    # |f| = g, |m| = F and the field's angle below the horizontal (down = -f / |f|) is the dip, in any attitude.
    s = maghead.simulate(gyro_noise_deg_s_sqrt_hz=0, acc_noise_m_s2=0, mag_noise_uT=0, field_norm=48, dip_deg=66)
    t, f, m = s["t_s"], s["acc"], s["mag"]
    assert t.shape == (12000,) and f.shape == m.shape == (12000, 3) and s["q"].shape == (12000, 4)
    keep = (t < 80) | (t > 105)
    rel = 1e-9  # rounding of a few operations on numbers of size 50
    assert np.allclose(np.linalg.norm(f[keep], axis=1), 9.80665, rtol=rel, atol=0)
    assert np.allclose(np.linalg.norm(m[keep], axis=1), 48.0, rtol=rel, atol=0)
    sin_dip = -np.einsum("ij,ij->i", m[keep], f[keep]) / (48.0 * 9.80665)
    assert np.allclose(sin_dip, np.sin(np.radians(66.0)), rtol=0, atol=rel)
    assert np.ptp(np.degrees(np.unwrap(s["heading_rad"]))) > 700  # two full turns
    assert s["field_norm"] == 48 and s["dip_deg"] == 66 and s["declination_deg"] == 10


def test_ahrs_on_the_tour_against_the_truth():
    # The default tour (Example 6.1's field, MEMS-class errors): the AHRS heading from 5 s on within twice its own
    # median sigma (a consistent filter's RMSE is about its sigma), the bias found to a tenth of its size.
    s = maghead.simulate()
    out = maghead.ahrs(s["gyr"], s["acc"], s["mag"], t_s=s["t_s"], declination_deg=s["declination_deg"])
    e = maghead.orientation_error(out["q"], s["q"])
    after = s["t_s"] >= 5
    rmse = np.sqrt(np.mean(e["heading_deg"][after] ** 2))
    sigma = np.median(out["heading_sigma_deg"][after])
    assert rmse < 2 * sigma, (rmse, sigma)
    bias = np.radians([0.2, -0.3, 0.25])
    found = np.array([out[f"gyro_bias_{a}_rad_s"][-1] for a in "xyz"])
    assert np.linalg.norm(found - bias) < 0.1 * np.linalg.norm(bias)


def test_latency_is_undone_by_the_ahrs_given_it():
    # An IMU 20 ms late: its readings are the motion's 20 ms ago, the truth now's. The AHRS's attitude is 20 ms old
    # (the rotation over 20 ms in the turns: up to 1 deg); with gyro_delay_s it is extrapolated over the latency and
    # within 1.2 times the run without latency (the C++ test's bound, simulate_test.cpp).
    def rms(s, **kw):
        out = maghead.ahrs(s["gyr"], s["acc"], s["mag"], t_s=s["t_s"], declination_deg=10.0, **kw)
        e = maghead.orientation_error(out["q"], s["q"])["total_deg"][s["t_s"] >= 5]
        return np.sqrt(np.mean(e ** 2))
    late = maghead.simulate(latency_s=0.02)
    clean = rms(maghead.simulate())
    assert rms(late, gyro_delay_s=0.02) < 1.2 * clean
    assert rms(late) > 5 * rms(late, gyro_delay_s=0.02)
    assert np.array_equal(late["q"], maghead.simulate()["q"])  # the truth is now's


def test_model_field_multi_rate_magnetometer_and_mounting():
    f = maghead.field(50.0, -1.0, 0.0, "2026-06-01")
    s = maghead.simulate("rest", duration_s=1, lat_deg=50.0, lon_deg=-1.0, date="2026-06-01", mag_rate_hz=20,
                         mag_noise_uT=0)
    assert s["dip_deg"] == pytest.approx(float(f["I_deg"]), abs=1e-12)
    assert s["field_norm"] == pytest.approx(float(f["F_nT"]) / 1000, rel=1e-12)
    have = ~np.isnan(s["mag"][:, 0])
    assert np.array_equal(np.flatnonzero(have), np.arange(0, 100, 5))
    assert np.allclose(np.linalg.norm(s["mag"][have], axis=1), float(f["F_nT"]) / 1000, rtol=1e-9)
    held = maghead.simulate("rest", duration_s=1, mag_rate_hz=20, mag_hold=True)
    assert not np.isnan(held["mag"]).any() and np.array_equal(held["mag"][7], held["mag"][5])
    # A z-up board (sensor_axes x,-y,-z): the accelerometer reads +g on z at rest; the AHRS with the same
    # mapping gives the truth's attitude as the body-axes log does.
    up = maghead.simulate("coning", duration_s=40, sensor_axes="x,-y,-z")
    assert np.mean(up["acc"][:100, 2]) > 9.5
    out = maghead.ahrs(up["gyr"], up["acc"], up["mag"], t_s=up["t_s"], sensor_axes="x,-y,-z", declination_deg=10)
    e = maghead.orientation_error(out["q"], up["q"])
    assert np.sqrt(np.mean(e["total_deg"][500:] ** 2)) < 2.0


def test_magnet_window_is_flagged_in_the_truth():
    s = maghead.simulate("rest", duration_s=20, magnet_uT=(10, -5, 2), disturbance_s=(5, 15))
    t = s["t_s"]
    assert s["disturbance_s"] == (5.0, 15.0)
    assert s["disturbed"][(t > 5.01) & (t < 14.99)].all() and not s["disturbed"][(t < 4.99) | (t > 15.01)].any()


@pytest.mark.parametrize("kwargs, words", [
    (dict(rate_hz=0), "rate_hz"),
    (dict(duration_s=-1), "duration_s"),
    (dict(mag_rate_hz=500), "mag_rate_hz"),
    (dict(dip_deg=95), "dip_deg"),
    (dict(gyro_bias_deg_s=(1, 2)), "gyro_bias_deg_s"),
    (dict(hard_iron_uT=(1, float("nan"), 2)), "hard_iron_uT"),
    (dict(mag_noise_uT=-0.1), "mag_noise_uT"),
    (dict(disturbance_s=(5, 4)), "start < end"),
    (dict(lat_deg=50), "needs all of lat_deg"),
    (dict(lat_deg=50, lon_deg=0, date="2026-01-01", dip_deg=60), "not both"),
    (dict(seed=-1), "seed"),
    (dict(latency_s=1.5), "latency_s"),
    (dict(latency_s="late"), "latency_s"),
    (dict(sensor_axes="x,y,y"), "sensor axes"),
    (dict(speed=3), "unknown keyword"),
])
def test_bad_arguments(kwargs, words):
    with pytest.raises(maghead.InputError, match=words):
        maghead.simulate(**kwargs)
    with pytest.raises(maghead.InputError, match="motion 'spin'"):
        maghead.simulate("spin")
