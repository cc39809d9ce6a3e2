"""maghead.calibrate on data simulated from a known hard and soft iron; the Calibration object and its file; the
refusals (CalibrationRefused with .reason and .suggested_model)."""
import json

import numpy as np
import pytest

import maghead
from simulate import dcm_body_from_nav, field_ned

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
