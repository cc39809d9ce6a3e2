"""maghead.heading against a numpy re-derivation of levelling + eq. (6.6) and against data simulated from known
attitudes (the heading must come back as the true yaw)."""
import numpy as np
import pytest

import maghead
from simulate import angle_diff_deg, body_readings, field_ned, numpy_heading_deg, random_attitudes

# The pipeline's trigonometry is accurate to 1e-11 rad (fast_trig); with float rounding of the chain a heading is
# within 1e-8 deg (1.7e-10 rad, 15x margin) of the double-precision numpy expression.
HEADING_TOL_deg = 1e-8
F_uT, D_deg, I_deg = 48.0, 2.0, 64.0


@pytest.fixture
def level_data():
    rng = np.random.default_rng(12)
    roll, pitch, yaw = random_attitudes(5000, rng)
    m_b, f_b = body_readings(roll, pitch, yaw, field_ned(F_uT, D_deg, I_deg))
    return roll, pitch, yaw, m_b, f_b


def test_matches_the_numpy_expression_on_random_data():
    rng = np.random.default_rng(3)
    m = rng.normal(0, 30, (20000, 3))
    f = rng.normal(0, 1, (20000, 3)) + [0, 0, -9.8]
    r = maghead.heading(m, f)
    assert set(r) >= {"roll_deg", "pitch_deg", "magnetic_heading_deg", "true_heading_deg", "declination_deg",
                      "horizontal_field", "field_norm", "dip_deg", "flags"}
    assert r["flags"].dtype == np.uint32 and r["true_heading_deg"].shape == (20000,)
    assert np.max(np.abs(angle_diff_deg(r["magnetic_heading_deg"], numpy_heading_deg(m, f)))) < HEADING_TOL_deg
    assert np.all((r["true_heading_deg"] >= 0) & (r["true_heading_deg"] < 360))
    roll = np.degrees(np.arctan2(-f[:, 1], -f[:, 2]))
    assert np.max(np.abs(r["roll_deg"] - roll)) < HEADING_TOL_deg
    assert np.allclose(r["field_norm"], np.linalg.norm(m, axis=1), rtol=1e-14)


def test_recovers_the_true_yaw(level_data):
    roll, pitch, yaw, m_b, f_b = level_data
    r = maghead.heading(m_b, f_b, declination_deg=D_deg)
    assert np.max(np.abs(angle_diff_deg(r["true_heading_deg"], np.degrees(yaw)))) < HEADING_TOL_deg
    assert np.max(np.abs(r["pitch_deg"] - np.degrees(pitch))) < HEADING_TOL_deg
    # Dip of the levelled field = the field's dip; no flags on clean data (after the references settle).
    assert np.max(np.abs(r["dip_deg"] - I_deg)) < 1e-8
    assert np.all(r["flags"] == 0)


def test_roll_pitch_given(level_data):
    roll, pitch, yaw, m_b, _ = level_data
    r = maghead.heading(m_b, roll_deg=np.degrees(roll), pitch_deg=np.degrees(pitch), declination_deg=D_deg)
    assert np.max(np.abs(angle_diff_deg(r["true_heading_deg"], np.degrees(yaw)))) < HEADING_TOL_deg
    ref = numpy_heading_deg(m_b, roll=roll, pitch=pitch)
    assert np.max(np.abs(angle_diff_deg(r["magnetic_heading_deg"], ref))) < HEADING_TOL_deg


def test_calibration_and_sensor_axes(level_data, tmp_path):
    roll, pitch, yaw, m_b, f_b = level_data
    # Raw FLU sensor readings (x forward, y left, z up) with hard and soft iron in sensor axes.
    C_s_b = np.diag([1.0, -1.0, -1.0])
    b = np.array([3.0, -7.0, 11.0])
    W = np.array([[1.05, 0.02, -0.01], [0.02, 0.97, 0.03], [-0.01, 0.03, 1.01]])
    m_s = (m_b @ C_s_b.T) @ W.T + b
    f_s = f_b @ C_s_b.T
    cal = maghead.Calibration(b, W, field_magnitude=F_uT)
    for c in (cal, cal.to_dict()):
        r = maghead.heading(m_s, f_s, calibration=c, sensor_axes="x,-y,-z", declination_deg=D_deg)
        assert np.max(np.abs(angle_diff_deg(r["true_heading_deg"], np.degrees(yaw)))) < 1e-7
        assert np.allclose(r["field_norm"], F_uT, rtol=1e-12)
        assert r.references["field_norm"] == F_uT
    path = tmp_path / "cal.json"
    cal.save(path)
    r = maghead.heading(m_s, f_s, calibration=path, sensor_axes="x,-y,-z", declination_deg=D_deg)
    assert np.max(np.abs(angle_diff_deg(r["true_heading_deg"], np.degrees(yaw)))) < 1e-7


def test_flags_mark_a_disturbance_and_held_values(level_data):
    _, _, _, m_b, f_b = level_data
    m = m_b.copy()
    m[3000:3100] *= 1.2  # 20 % too strong: beyond the 6 % norm tolerance
    m[4000:4010] = m[3999]  # a held magnetometer value
    r = maghead.heading(m, f_b, field_norm=F_uT)
    norm = (r["flags"] & maghead.FLAGS["norm"]) != 0
    stale = (r["flags"] & maghead.FLAGS["stale"]) != 0
    assert norm[3000:3100].all() and not norm[:3000].any() and not norm[3100:].any()
    assert stale[4000:4010].all() and stale.sum() == 10
    assert maghead.flag_names(r["flags"][3000]) == ["norm"]
    # Tighter and looser thresholds through the keyword options.
    loose = maghead.heading(m, f_b, field_norm=F_uT, norm_tol=0.25)
    assert not (loose["flags"] & maghead.FLAGS["norm"]).any()
    # Tilt: a 10 % accelerometer norm error (linear acceleration).
    f = f_b.copy()
    f[100:110] *= 1.1
    t = maghead.heading(m_b, f)
    tilt = (t["flags"] & maghead.FLAGS["tilt"]) != 0
    assert tilt[100:110].all() and tilt.sum() == 10


def test_declination_from_the_model_per_sample(level_data):
    _, _, yaw, m_b, f_b = level_data
    n = len(m_b)
    lat = np.where(np.arange(n) < n // 2, 48.85, -33.9)
    lon = np.where(np.arange(n) < n // 2, 2.35, 151.2)
    r = maghead.heading(m_b, f_b, lat_deg=lat, lon_deg=lon, date="2026-06-21", dip_deg=I_deg)
    D = maghead.field(lat, lon, 0.0, "2026-06-21")["D_deg"]
    assert np.max(np.abs(angle_diff_deg(r["true_heading_deg"] - r["magnetic_heading_deg"], D))) < 1e-9
    assert np.allclose(r["declination_deg"], D, atol=1e-12)
    one = maghead.heading(m_b, f_b, lat_deg=48.85, lon_deg=2.35, date="2026-06-21")
    assert np.allclose(one["declination_deg"], maghead.field(48.85, 2.35, 0, "2026-06-21")["D_deg"], atol=1e-12)
    assert one.references["sources"]["dip"] == "model"


def test_other_dtypes_and_layouts_are_converted(level_data):
    _, _, _, m_b, f_b = level_data
    ref = maghead.heading(m_b.astype(np.float32).astype(np.float64), f_b, declination_deg=1.0)
    r32 = maghead.heading(m_b.astype(np.float32), f_b.tolist(), declination_deg=1.0)
    assert np.array_equal(ref["true_heading_deg"], r32["true_heading_deg"])
    fortran = np.asfortranarray(m_b)
    assert np.array_equal(maghead.heading(fortran, f_b)["true_heading_deg"],
                          maghead.heading(m_b, f_b)["true_heading_deg"])
    strided = np.zeros((len(m_b), 6))
    strided[:, ::2] = m_b
    assert np.array_equal(maghead.heading(strided[:, ::2], f_b)["true_heading_deg"],
                          maghead.heading(m_b, f_b)["true_heading_deg"])


def test_single_sample():
    r = maghead.heading([[20.0, 0.0, 40.0]], [[0.0, 0.0, -9.81]])
    assert r["true_heading_deg"][0] == 0.0
    r = maghead.heading([[0.0, -20.0, 40.0]], [[0.0, 0.0, -9.81]])
    assert r["true_heading_deg"][0] == pytest.approx(90.0, abs=HEADING_TOL_deg)


def test_t_s_is_passed_through(level_data):
    _, _, _, m_b, f_b = level_data
    t = np.arange(len(m_b)) * 0.01
    r = maghead.heading(m_b, f_b, t_s=t)
    assert list(r)[0] == "t_s" and np.array_equal(r["t_s"], t)


def test_bad_input_names_the_argument(level_data):
    _, _, _, m_b, f_b = level_data
    with pytest.raises(maghead.InputError, match=r"mag: expected .*\(N, 3\)"):
        maghead.heading(m_b[:, :2], f_b)
    bad = m_b.copy()
    bad[7, 1] = np.nan
    with pytest.raises(maghead.InputError, match="mag: row 7"):
        maghead.heading(bad, f_b)
    with pytest.raises(maghead.InputError, match="acc"):
        maghead.heading(m_b, f_b[:10])
    with pytest.raises(maghead.InputError, match="norm_tool"):
        maghead.heading(m_b, f_b, norm_tool=0.1)
    with pytest.raises(maghead.InputError, match="sensor axes 'x,x,z'"):
        maghead.heading(m_b, f_b, sensor_axes="x,x,z")
    with pytest.raises(maghead.InputError, match="not both"):
        maghead.heading(m_b, f_b, roll_deg=np.zeros(len(m_b)), pitch_deg=np.zeros(len(m_b)))
    with pytest.raises(maghead.InputError, match="roll_deg"):
        maghead.heading(m_b, roll_deg=np.zeros(3), pitch_deg=np.zeros(3))
    with pytest.raises(maghead.InputError, match="declination_deg cannot be combined"):
        maghead.heading(m_b, f_b, declination_deg=1, lat_deg=1, lon_deg=2, date=2026.0)
    with pytest.raises(maghead.InputError, match="needs all of"):
        maghead.heading(m_b, f_b, lat_deg=1)
    with pytest.raises(maghead.InputError, match="norm_tol"):
        maghead.heading(m_b, f_b, norm_tol=-1)
    with pytest.raises(maghead.InputError, match="mag"):
        maghead.heading("north", f_b)
    with pytest.raises(maghead.InputError, match="soft_iron"):
        maghead.heading(m_b, f_b, calibration={"hard_iron": [0, 0, 0], "soft_iron": [[1, 0], [0, 1]]})


def test_streaming_pipeline_equals_the_batch(level_data):
    _, _, yaw, m_b, f_b = level_data
    m = m_b.copy()
    m[1000:1005] = m[999]  # held values: the stream must carry the previous sample between calls
    batch = maghead.heading(m, f_b, declination_deg=D_deg, field_norm=F_uT)
    p = maghead.HeadingPipeline(declination_deg=D_deg, field_norm=F_uT)
    one = [p.update(m[i], f_b[i]) for i in range(1500)]
    rest = p.update_batch(m[1500:], f_b[1500:])
    heading = np.concatenate([[o["true_heading_deg"] for o in one], rest["true_heading_deg"]])
    flags = np.concatenate([[o["flags"] for o in one], rest["flags"]])
    # The span path and the single-sample path agree to 1e-13 rad (pipeline.hpp).
    assert np.max(np.abs(angle_diff_deg(heading, batch["true_heading_deg"]))) < 1e-9
    assert np.array_equal(flags, batch["flags"])
    assert ((flags & maghead.FLAGS["stale"]) != 0).sum() == 5
    assert p.references["field_norm"] == F_uT
    p.set_declination_deg(0.0)
    o = p.update(m[0], f_b[0])
    assert o["true_heading_deg"] == pytest.approx(o["magnetic_heading_deg"], abs=1e-12)
    q = maghead.HeadingPipeline()
    r = q.update(m_b[0], roll_deg=0.0, pitch_deg=0.0)
    assert set(r) == set(batch) - {"t_s"}
    with pytest.raises(maghead.InputError, match="mag"):
        q.update([1.0, 2.0], f_b[0])
    with pytest.raises(maghead.InputError, match="mag"):
        q.update([np.nan, 2.0, 3.0], f_b[0])


def test_mag_axes_maps_a_magnetometer_chip(level_data):
    # The ICM-20948's AK09916 (sensor x, y, z = its x, -y, -z) reports chip = C_s_m^T m_s; mag_axes maps it back
    # exactly (a signed permutation): the result equals the sensor-axes run's, batch and streamed.
    roll, pitch, yaw, m_b, f_b = level_data
    C_s_m = np.diag([1.0, -1.0, -1.0])
    chip = m_b @ C_s_m
    a = maghead.heading(m_b, f_b, declination_deg=D_deg)
    b = maghead.heading(chip, f_b, declination_deg=D_deg, mag_axes="x,-y,-z")
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    p = maghead.HeadingPipeline(declination_deg=D_deg, mag_axes="x,-y,-z")
    np.testing.assert_array_equal(p.update_batch(chip, f_b)["true_heading_deg"], a["true_heading_deg"])
    with pytest.raises(maghead.InputError, match="magnetometer axes 'x,y': expected 3 comma-separated items"):
        maghead.heading(chip, f_b, mag_axes="x,y")
    with pytest.raises(maghead.InputError, match="mag_axes: expected a string"):
        maghead.HeadingPipeline(mag_axes=None)


# A site whose model inclination (WMM2025, about +64 deg) has the sign of the simulated dip (+64 deg).
SITE = dict(lat_deg=48.1, lon_deg=11.6, date=2026.0)


def test_plausibility_warnings_name_the_fix(level_data):
    # The CLI's hints (maghead/plausibility.hpp) as warnings: a board mounted z-up (its readings the body's with y
    # and z negated) runs upside down; with the suggested sensor_axes the results are the body-axes ones exactly
    # (negation is exact). An accelerometer reporting gravity is told apart by the dip's sign at a site; a field
    # norm given in uT for data in nT is named. Results are not changed by a warning.
    import warnings
    _, _, _, m_b, f_b = level_data
    flip = np.array([1.0, -1.0, -1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        base = maghead.heading(m_b, f_b, **SITE)
        fixed = maghead.heading(m_b * flip, f_b * flip, sensor_axes="x,-y,-z", **SITE)
    np.testing.assert_array_equal(fixed["true_heading_deg"], base["true_heading_deg"])
    with pytest.warns(maghead.FrameWarning, match=r"roll is near 180 deg \(beyond \+/-90 deg\) on 100 % of the "
                      r"samples .*needs sensor_axes='x,-y,-z'; an accelerometer .* needs acc negated"):
        up = maghead.heading(m_b * flip, f_b * flip)
    assert np.all(np.abs(up["roll_deg"]) > 90)
    with pytest.warns(maghead.FrameWarning, match="with the dip of the right sign: a board mounted z-up needs "
                                                  "sensor_axes='x,-y,-z'"):
        maghead.heading(m_b * flip, f_b * flip, **SITE)
    with pytest.warns(maghead.FrameWarning, match=r"the mean dip is -64\.0 deg but the model's inclination at the "
                      r"site is \+6.*report gravity instead of specific force.*negate acc"):
        maghead.heading(m_b, -f_b, **SITE)
    with pytest.warns(maghead.FieldUnitWarning, match=r"~1000x field_norm \(48\): the data look like nT .*every "
                                                      r"sample is flagged norm"):
        nT = maghead.heading(m_b * 1000, f_b, field_norm=F_uT)
    assert np.all(nT["flags"] & maghead.FLAGS["norm"])


def test_the_stream_warns_as_the_batch_over_its_first_samples(level_data):
    # HeadingPipeline gives heading()'s warnings over its first 4096 samples (a stream has no end to wait for),
    # once, from the call that completes them, pointing at the caller's line; the results are the batch's.
    import warnings
    _, _, _, m_b, f_b = level_data
    window = 4096
    flip = np.array([1.0, -1.0, -1.0])
    up_m, up_f = m_b * flip, f_b * flip
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        p = maghead.HeadingPipeline()
        first = p.update_batch(up_m[:1000], up_f[:1000])
        assert not w
        singles = [p.update(up_m[i], up_f[i]) for i in range(1000, window - 1)]
        assert not w
        p.update(up_m[window - 1], up_f[window - 1])  # the window's last sample
        assert len(w) == 1 and w[0].category is maghead.FrameWarning and w[0].filename == __file__
        assert "sensor_axes='x,-y,-z'" in str(w[0].message)
        assert "(over the stream's first 4096 samples)" in str(w[0].message)
        rest = p.update_batch(up_m[window:], up_f[window:])
        assert len(w) == 1  # once
    heading = np.concatenate([first["true_heading_deg"], [o["true_heading_deg"] for o in singles]])
    with pytest.warns(maghead.FrameWarning):
        whole = maghead.heading(up_m, up_f)
    # The span path and the single-sample path agree to 1e-13 rad (pipeline.hpp), as in the test above.
    assert np.max(np.abs(angle_diff_deg(heading, whole["true_heading_deg"][:window - 1]))) < 1e-9
    assert np.array_equal(rest["true_heading_deg"], whole["true_heading_deg"][window:])
    # A batch that completes the window warns from update_batch's caller; field_norm given in uT for nT data.
    with pytest.warns(maghead.FieldUnitWarning, match=r"~1000x field_norm \(48\).*over the stream's first") as w:
        maghead.HeadingPipeline(field_norm=F_uT).update_batch(m_b * 1000, f_b)
    assert w[0].filename == __file__
    # Given roll and pitch (here a z-up frame's): the hint speaks of them, as heading()'s does.
    roll, pitch = np.full(len(m_b), 180.0), np.zeros(len(m_b))
    with pytest.warns(maghead.FrameWarning, match=r"\(from roll_deg\): attitudes of a z-up frame"):
        maghead.HeadingPipeline().update_batch(m_b, roll_deg=roll, pitch_deg=pitch)
    # Nothing to say: no warning, before the window, at it or after; a shorter stream says nothing either.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maghead.HeadingPipeline(**SITE).update_batch(m_b, f_b)
        maghead.HeadingPipeline().update_batch(up_m[:window - 1], up_f[:window - 1])
