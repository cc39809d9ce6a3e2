"""maghead.calibrate on data simulated from a known hard and soft iron; the Calibration object and its file; the
refusals (CalibrationRefused with .reason and .suggested_model)."""
import json
import warnings

import numpy as np
import pytest

import maghead
from simulate import body_readings, dcm_body_from_nav, field_ned, random_attitudes

F_uT = 50.0
NOISE_uT = 0.05
B_TRUE = np.array([12.0, -5.0, 3.0])
# A symmetric positive definite W (the magnetometer-only fit determines W up to a rotation: it returns the
# symmetric one, so the truth is taken symmetric).
W_TRUE = np.array([[1.08, 0.03, -0.02], [0.03, 0.95, 0.04], [-0.02, 0.04, 1.02]])


def sphere_directions(n, rng):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.fixture
def recording():
    rng = np.random.default_rng(7)
    m = F_uT * sphere_directions(3000, rng)
    raw = m @ W_TRUE.T + B_TRUE + rng.normal(0, NOISE_uT, m.shape)
    return raw


def test_ellipsoid_recovers_the_truth(recording):
    cal = maghead.calibrate(recording, field_magnitude=F_uT)
    # With 3000 samples of 0.05 uT noise the parameters are determined to ~NOISE / sqrt(N / 9) = 0.003 uT; 0.02 uT
    # (and 5e-4 on W) leaves a wide margin.
    assert cal.hard_iron == pytest.approx(B_TRUE, abs=0.02)
    assert cal.soft_iron == pytest.approx(W_TRUE, abs=5e-4)
    assert np.allclose(cal.correction @ cal.soft_iron, np.eye(3), atol=1e-12)
    assert cal.field_magnitude == F_uT
    assert cal.model == "ellipsoid" and cal.status == "ok"
    # The residual RMS of a correct fit is the noise along the field direction: NOISE_uT (10 % for sampling).
    assert cal.residual_rms == pytest.approx(NOISE_uT, rel=0.1)
    assert cal.coverage > 0.9
    corrected = cal.apply(recording)
    assert np.linalg.norm(corrected, axis=1).mean() == pytest.approx(F_uT, abs=0.01)
    assert cal.apply(recording[0]).shape == (3,)


def test_without_a_reference_det_W_is_one(recording):
    cal = maghead.calibrate(recording)
    assert np.linalg.det(cal.soft_iron) == pytest.approx(1.0, abs=1e-9)
    # The fitted F is the true one scaled by det(W_true)^(1/3).
    assert cal.field_magnitude == pytest.approx(F_uT * np.linalg.det(W_TRUE) ** (1 / 3), rel=1e-3)


def test_sphere_and_field_ned(recording):
    rng = np.random.default_rng(8)
    raw = F_uT * sphere_directions(2000, rng) + B_TRUE
    cal = maghead.calibrate(raw, model="sphere", field_ned=[20.0, 1.0, 45.0])
    assert cal.hard_iron == pytest.approx(B_TRUE, abs=1e-6)
    assert cal.field_magnitude == pytest.approx(np.linalg.norm([20.0, 1.0, 45.0]), rel=1e-12)


ATTITUDE_AIDED_W = np.array([[1.02, 0.05, 0.0], [-0.03, 0.98, 0.02], [0.01, -0.02, 1.01]])  # not symmetric


def attitude_aided_recording(C_s_m=np.eye(3)):
    """Random attitudes (deg), the field m_n and raw readings b + W C_s_m^T C_b_n m_n of a magnetometer whose axes
    are C_s_m from the attitudes' (the identity: the same axes)."""
    rng = np.random.default_rng(9)
    n = 2000
    roll, pitch, yaw = (np.radians(rng.uniform(-60, 60, n)), np.radians(rng.uniform(-60, 60, n)),
                        np.radians(rng.uniform(0, 360, n)))
    m_n = field_ned(F_uT, 3.0, 60.0)
    raw = ((dcm_body_from_nav(roll, pitch, yaw) @ m_n) @ C_s_m) @ ATTITUDE_AIDED_W.T + B_TRUE
    return raw, np.degrees(np.column_stack([roll, pitch, yaw])), m_n


def test_attitude_aided_recovers_the_full_W():
    raw, att, m_n = attitude_aided_recording()
    cal = maghead.calibrate(raw, model="attitude-aided", attitude_deg=att, field_ned=m_n)
    assert cal.soft_iron == pytest.approx(ATTITUDE_AIDED_W, abs=1e-9)
    assert cal.hard_iron == pytest.approx(B_TRUE, abs=1e-8)


def test_attitude_aided_in_the_axes_of_a_magnetometer_chip():
    # The MPU-9250's magnetometer (sensor x, y, z = its y, x, -z): its readings are chip = C_s_m^T m_s, the
    # attitudes are the sensor's. With mag_axes the fit is made in the chip's axes: b and W of the chip's own model
    # chip_raw = b_m + W_m C_s_m^T C_b_n m_n, recovered as in the sensor-axes test above.
    raw, att, m_n = attitude_aided_recording(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
    cal = maghead.calibrate(raw, model="attitude-aided", attitude_deg=att, field_ned=m_n, mag_axes="y,x,-z")
    assert cal.soft_iron == pytest.approx(ATTITUDE_AIDED_W, abs=1e-9)
    assert cal.hard_iron == pytest.approx(B_TRUE, abs=1e-8)
    with pytest.raises(maghead.InputError, match="magnetometer axes"):
        maghead.calibrate(raw, model="attitude-aided", attitude_deg=att, field_ned=m_n, mag_axes="x,z")


def test_geomagnetic_reference(recording):
    p = maghead.field(48.85, 2.35, 0.0, "2026-06-21")
    cal = maghead.calibrate(recording * (p["F_nT"] / 1000 / F_uT), lat_deg=48.85, lon_deg=2.35, date="2026-06-21")
    assert cal.field_magnitude == pytest.approx(p["F_nT"] / 1000, rel=1e-12)  # nT -> uT


def test_repeated_rows_are_dropped(recording):
    doubled = np.repeat(recording, 2, axis=0)
    cal = maghead.calibrate(doubled, field_magnitude=F_uT)
    assert cal.repeated_rows_removed == len(recording)
    assert cal.samples_used <= len(recording)


def test_save_and_load_the_cli_format(recording, tmp_path):
    cal = maghead.calibrate(recording, field_magnitude=F_uT)
    path = tmp_path / "cal.json"
    cal.save(path)
    doc = json.loads(path.read_text())
    for k in ("hard_iron", "soft_iron", "correction", "field_magnitude", "method", "status", "residual_rms",
              "coverage", "condition_number", "heading_error_deg", "samples_used"):
        assert k in doc
    back = maghead.Calibration.load(path)
    assert np.array_equal(back.hard_iron, cal.hard_iron) and np.array_equal(back.soft_iron, cal.soft_iron)
    assert back.field_magnitude == cal.field_magnitude and back.coverage == cal.coverage


def test_bad_calibration_files_name_the_file_and_key(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps({"hard_iron": [0, 0], "soft_iron": np.eye(3).tolist()}))
    with pytest.raises(maghead.InputError, match=r"bad\.json.*hard_iron"):
        maghead.Calibration.load(p)
    p.write_text(json.dumps({"hard_iron": [0, 0, 0], "soft_iron": [[1, 0, 0], [0, 1, 0]]}))
    with pytest.raises(maghead.InputError, match="soft_iron"):
        maghead.Calibration.load(p)
    p.write_text(json.dumps({"hard_iron": [0, 0, 0], "soft_iron": np.eye(3).tolist(), "colour": "red"}))
    with pytest.raises(maghead.InputError, match="colour"):
        maghead.Calibration.load(p)
    p.write_text("{not json")
    with pytest.raises(maghead.InputError, match="bad.json"):
        maghead.Calibration.load(p)
    with pytest.raises(maghead.InputError, match="singular"):
        maghead.Calibration([0, 0, 0], np.zeros((3, 3)))


def test_rotation_about_one_axis_is_refused_with_a_suggestion():
    # Turning about the vertical only: the directions lie on a cone; the ellipsoid is not determined.
    rng = np.random.default_rng(5)
    yaw = np.radians(np.linspace(0, 720, 800))
    m = np.column_stack([20 * np.cos(yaw), -20 * np.sin(yaw), np.full_like(yaw, 44.0)]) + B_TRUE
    m += rng.normal(0, NOISE_uT, m.shape)
    with pytest.raises(maghead.CalibrationRefused) as e:
        maghead.calibrate(m)
    err = e.value
    assert not isinstance(err, maghead.InputError)
    assert err.reason and err.reason == err.result["reason"]
    assert err.reason_code in {"rotation about one axis only", "coverage too low", "not an ellipsoid",
                               "ill-conditioned", "ill conditioned"}
    assert err.suggested_model in {None, "sphere", "diagonal"}
    assert "calibration refused" in str(err)


def test_too_few_samples():
    with pytest.raises(maghead.CalibrationRefused) as e:
        maghead.calibrate(np.eye(3) * 50)
    assert e.value.reason_code == "too few samples"


def test_bad_arguments(recording):
    with pytest.raises(maghead.InputError, match="model"):
        maghead.calibrate(recording, model="blob")
    with pytest.raises(maghead.InputError, match="only one of"):
        maghead.calibrate(recording, field_magnitude=50, field_ned=[1, 2, 3])
    with pytest.raises(maghead.InputError, match="field_magnitude"):
        maghead.calibrate(recording, field_magnitude=-1)
    with pytest.raises(maghead.InputError, match="robust"):
        maghead.calibrate(recording, robust="l1")
    bad = recording.copy()
    bad[4, 0] = np.inf
    with pytest.raises(maghead.InputError, match="mag: row 4"):
        maghead.calibrate(bad)
    with pytest.raises(maghead.InputError, match="attitude"):
        maghead.calibrate(recording, model="attitude-aided", field_ned=[20, 1, 45])
    with pytest.raises(maghead.InputError, match="colour"):
        maghead.calibrate(recording, colour="red")


def test_parameter_sigmas_cover_the_truth_and_scale_with_the_noise(recording):
    # Issue 16: hard_iron_sigma from the fit's covariance. For white noise sigma_m on N samples spread over the
    # sphere, each hard-iron component is determined to about sigma_m * sqrt(3 / N) (the radial residual carries one
    # third of each axis' information): 0.05 * sqrt(3 / 3000) = 0.0016 uT. The estimate must be of that size
    # (within a factor 2: soft iron and the robust weights share the information) and cover the error at 5 sigma.
    cal = maghead.calibrate(recording, field_magnitude=F_uT)
    expected_uT = NOISE_uT * np.sqrt(3.0 / len(recording))
    sigma = cal.hard_iron_sigma
    assert sigma.shape == (3,)
    assert np.all(sigma > 0.5 * expected_uT) and np.all(sigma < 2.0 * expected_uT)
    assert np.all(np.abs(cal.hard_iron - B_TRUE) <= 5.0 * sigma)
    assert cal.soft_iron_sigma.shape == (3, 3)
    assert cal.status == "ok"


# ---- the accelerometer: level swings, the consistency check, a chip's axes, poor fits ----

MPU9250 = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # sensor x, y, z = the chip's y, x, -z


def tumbling(n=3000, C_s_m=np.eye(3), seed=12):
    """A hand turned every way (tilts to 80 deg, all headings) with the accelerometer: raw readings of a
    magnetometer whose axes are C_s_m from the accelerometer's, b + W C_s_m^T m_b, and f_b (the sensor's axes)."""
    rng = np.random.default_rng(seed)
    roll, pitch, yaw = random_attitudes(n, rng, 80.0)
    m_b, f_b = body_readings(roll, pitch, yaw, field_ned(F_uT, 3.0, 65.0))
    raw = (m_b @ C_s_m) @ W_TRUE.T + B_TRUE + rng.normal(0, NOISE_uT, m_b.shape)
    return raw, f_b


def test_the_accelerometer_gives_the_consistency_check():
    raw, f = tumbling()
    cal = maghead.calibrate(raw, f, field_magnitude=F_uT)
    assert cal.model == "ellipsoid" and cal.status == "ok"
    assert "not a level swing" in cal.model_selection
    k = cal.consistency
    assert k["sectors"] == 12 and k["samples"] == len(raw)
    # Raw: a 13 uT hard iron in a 50 uT field swings the dip by up to asin(13 / 50) = 15 deg with orientation.
    assert k["dip_spread_before_deg"] > 5.0
    # Calibrated: what the noise leaves, NOISE_uT / F = 1e-3 rad = 0.06 deg per sample (and the fit's own error,
    # smaller); 0.3 deg is five times that.
    assert k["dip_spread_after_deg"] < 0.3
    assert not (k["dip_worse"] or k["norm_worse"]) and "axes_fit" not in k
    assert cal.mag_axes_fit is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maghead.heading(raw, f, calibration=cal)  # the right axes: heading's dip check says nothing
    # Without the accelerometer: the same fit, no check.
    plain = maghead.calibrate(raw, field_magnitude=F_uT)
    assert np.array_equal(plain.hard_iron, cal.hard_iron) and plain.consistency is None


def level_swing(n=3600, seed=13, z_up=False):
    """A z-down (or z-up) board swung once around, level within 1 deg, with a horizontal hard iron and a 2x2 soft
    iron in the level plane (no vertical hard iron: a swing cannot see it)."""
    rng = np.random.default_rng(seed)
    roll, pitch = np.radians(rng.normal(0, 0.5, n)), np.radians(rng.normal(0, 0.5, n))
    yaw = np.linspace(0, 2 * np.pi, n, endpoint=False)
    m_b, f_b = body_readings(roll, pitch, yaw, field_ned(F_uT, 3.0, 65.0))
    flip = np.diag([1.0, -1.0, -1.0]) if z_up else np.eye(3)  # z-up: the sensor's y and z are the body's -y, -z
    W = np.array([[1.06, 0.02, 0.0], [0.02, 0.95, 0.0], [0.0, 0.0, 1.0]])
    b = np.array([6.0, -4.5, 0.0])
    raw = ((m_b @ flip) @ W.T) + b + rng.normal(0, NOISE_uT, m_b.shape)
    return raw, f_b @ flip, b, W


@pytest.mark.parametrize("z_up", [False, True])
def test_a_level_swing_with_the_accelerometer_is_calibrated_horizontally(z_up):
    raw, f, b, W = level_swing(z_up=z_up)
    cal = maghead.calibrate(raw, f)
    assert cal.model == "horizontal" and cal.status == "ok"
    assert cal.model_selection.startswith("level swing")
    # The 0.5 deg tilts turn the 45 uT vertical field into the level plane by 0.4 uT with W - I (6 % at most):
    # 0.03 uT of model error, and the noise averages to 0.05 / sqrt(3600 / 5) = 0.002 uT; 0.1 uT bounds both.
    assert cal.hard_iron[:2] == pytest.approx(b[:2], abs=0.1)
    # Kept 0 along the mean down direction (the board's z to the tilts' mean, 0.01 deg here: 1e-3 uT of z).
    d = -f / np.linalg.norm(f, axis=1, keepdims=True)
    assert abs(cal.hard_iron @ d.mean(axis=0)) < 1e-12
    assert abs(cal.hard_iron[2]) < 0.01
    assert any("vertical hard iron is not observable" in n for n in cal.notes)
    forced = maghead.calibrate(raw, f, model="horizontal")
    assert np.array_equal(forced.hard_iron, cal.hard_iron)
    # A level swing without the accelerometer: its directions lie on a cone, which an ellipsoid cannot fit.
    with pytest.raises(maghead.CalibrationRefused):
        maghead.calibrate(raw)


def test_a_chips_axes_are_named_by_the_dips_steadiness(tmp_path):
    raw, f = tumbling(C_s_m=MPU9250)
    with pytest.warns(maghead.MagAxesWarning, match=r"mag_axes='y,x,-z'.*\(this fit holds as it is") as w:
        cal = maghead.calibrate(raw, f, field_magnitude=F_uT)
    assert len(w) == 1 and "south of it -y,-x,z" in str(w[0].message)
    assert cal.mag_axes_fit == "y,x,-z"
    # The field's dip at the simulated site is 65 deg; the right axes keep it to the noise (0.06 deg).
    assert cal.consistency["axes_fit"]["mean_dip_deg"] == pytest.approx(65.0, abs=0.5)
    assert cal.consistency["axes_fit"]["dip_spread_deg"] < 0.3
    # With the mapping: no warning, the same fit (a magnitude fit holds in any axes), the dip steady.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mapped = maghead.calibrate(raw, f, field_magnitude=F_uT, mag_axes="y,x,-z")
    assert mapped.mag_axes_fit is None and mapped.consistency["dip_spread_after_deg"] < 0.3
    assert np.array_equal(mapped.hard_iron, cal.hard_iron)
    # The file keeps the finding, and heading and the AHRS repeat it until mag_axes is given (or its mirror).
    path = tmp_path / "cal.json"
    cal.save(path)
    assert maghead.Calibration.load(path).mag_axes_fit == "y,x,-z"
    with pytest.warns(maghead.MagAxesWarning, match=r"give mag_axes='y,x,-z'"):
        maghead.heading(raw, f, calibration=path)
    with pytest.warns(maghead.MagAxesWarning, match=r"give mag_axes='y,x,-z'"):
        maghead.Ahrs(rate_hz=100, calibration=path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for axes in ("y,x,-z", "-y,-x,z"):
            maghead.heading(raw, f, calibration=path, mag_axes=axes)
            maghead.HeadingPipeline(calibration=path, mag_axes=axes)
        maghead.heading(raw, f, calibration=mapped, mag_axes="y,x,-z")
    # heading finds the axes by itself, from the dip over the run, with a calibration that does not name them
    # (the one made with mag_axes: the same fit, no mag_axes_fit).
    with pytest.warns(maghead.MagAxesWarning, match=r"mean dip 6[45]\.\d deg.*give mag_axes='y,x,-z'"):
        maghead.heading(raw, f, calibration=mapped)
    # The stream runs the same check over its first 4096 samples, once, from the update that completes them.
    raw2, f2 = tumbling(n=5000, C_s_m=MPU9250, seed=13)
    stream = maghead.HeadingPipeline(calibration=mapped)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        stream.update_batch(raw2[:4095], f2[:4095])
    with pytest.warns(maghead.MagAxesWarning, match=r"mean dip 6[45]\.\d deg.*give mag_axes='y,x,-z'") as w:
        stream.update(raw2[4095], f2[4095])
    assert len(w) == 1 and w[0].filename == __file__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        stream.update_batch(raw2[4096:], f2[4096:])
        maghead.HeadingPipeline(calibration=mapped, mag_axes="y,x,-z").update_batch(raw2, f2)


def test_a_poor_fit_raises_unless_accepted():
    # Well-spread directions but 10 uT of noise on 100 samples: the hard iron's sigma (about 10 / sqrt(100 / 3)
    # = 1.7 uT per axis) is far above 5 % of H = 20 uT (as the CLI's test).
    rng = np.random.default_rng(3)
    m_n = np.array([20.0, 0.0, 46.0])
    raw = np.linalg.norm(m_n) * sphere_directions(100, rng) + [1.0, 2.0, 3.0] + rng.normal(0, 10.0, (100, 3))
    with pytest.raises(maghead.CalibrationPoor) as e:
        maghead.calibrate(raw, model="sphere", field_ned=m_n)
    assert isinstance(e.value, maghead.CalibrationRefused)
    assert "calibration poor" in str(e.value) and "accept_poor=True" in str(e.value)
    assert "poorly determined" in e.value.reason
    assert e.value.calibration.status == "poor"
    cal = maghead.calibrate(raw, model="sphere", field_ned=m_n, accept_poor=True)
    assert cal.status == "poor" and np.array_equal(cal.hard_iron, e.value.calibration.hard_iron)


def test_bad_accelerometer_arguments():
    raw, f = tumbling(300)
    with pytest.raises(maghead.InputError, match=r"acc: 299 rows, mag has 300"):
        maghead.calibrate(raw, f[:-1])
    bad = f.copy()
    bad[7] = np.nan
    with pytest.raises(maghead.InputError, match=r"acc: row 7 is not finite"):
        maghead.calibrate(raw, bad)
    with pytest.raises(maghead.InputError, match=r"acc"):
        maghead.calibrate(raw, f[:, :2])
    with pytest.raises(maghead.InputError, match=r"model 'horizontal' needs acc"):
        maghead.calibrate(raw, model="horizontal")
    with pytest.raises(maghead.InputError, match=r"model: expected a model name or None"):
        maghead.calibrate(raw, f, model=3)


def test_data_in_nanotesla_against_the_model_get_a_warning(recording):
    # The geomagnetic model's F is in uT: data 1000 times larger are nT (the CLI's hint); gauss and milligauss too.
    p = maghead.field(48.85, 2.35, 0.0, "2026-06-21")
    uT = recording * (p["F_nT"] / 1000 / F_uT)
    kw = dict(lat_deg=48.85, lon_deg=2.35, date="2026-06-21")

    def fit(m, **k):  # the warning comes before the fit, whose result with the wrong unit does not matter here
        try:
            maghead.calibrate(m, **k)
        except maghead.CalibrationRefused:
            pass

    with pytest.warns(maghead.FieldUnitWarning, match=r"1.0.e\+03 times the reference magnitude .*divide by 1000"):
        fit(uT * 1000, **kw)
    with pytest.warns(maghead.FieldUnitWarning, match=r"gauss \(1 G = 100 uT\)"):
        fit(uT / 100, **kw)
    with pytest.warns(maghead.FieldUnitWarning, match=r"milligauss"):
        fit(uT * 10, field_magnitude=p["F_nT"] / 1000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maghead.calibrate(uT, **kw)
        maghead.calibrate(uT * 1000)  # no reference: nothing to compare with
