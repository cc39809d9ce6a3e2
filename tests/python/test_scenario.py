"""maghead.example_6_1 / maghead.scenario against the figures printed in Groves Example 6.1 (the seed,
../shared/seed/example-6.1-magnetic-heading.txt; the figures are copied here so the test needs no ../shared)."""
import json
import math

import numpy as np
import pytest

import maghead

# Each tolerance is half a unit in the last printed digit of the seed's figure.
DCM_TOL = 0.5e-9          # C_n^b, 9 decimals (third column: 6 decimals)
FIELD_TOL_uT = 0.5e-8     # fields, 8 decimals
ARG_TOL_uT = 0.5e-5       # the two atan2 arguments of eq. (6.6), 5 decimals
HEADING_TOL_deg = 0.5e-8  # 24.34470099 and 34.64470099 deg
ERROR_TOL_deg = 0.5e-9    # 4.644700992 deg
ANGLE_TOL_rad = 0.5e-9    # measured roll and pitch, heading in rad

SEED_DCM = [[0.861281226, 0.497260948, 0.104528],
            [-0.505096681, 0.860270041, 0.069374],
            [-0.055425555, -0.112547797, 0.992099]]


def check_example(r):
    C = np.array(r["dcm_nav_to_body"])
    for i in range(3):
        for k in range(3):
            assert C[i, k] == pytest.approx(SEED_DCM[i][k], abs=0.5e-6 if k == 2 else DCM_TOL)
    assert r["earth_field_ned_uT"] == pytest.approx([33.9482928, 5.98599997, 28.92544244], abs=0.5e-7)
    assert r["total_field_body_uT"] == pytest.approx([36.38024145, -12.34146652, 29.20962962], abs=FIELD_TOL_uT)
    assert r["magnetometer_body_uT"] == pytest.approx([36.16484265, -12.72233501, 30.23195228], abs=FIELD_TOL_uT)
    assert r["roll_measured_rad"] == pytest.approx(0.071558499, abs=ANGLE_TOL_rad)
    assert r["pitch_measured_rad"] == pytest.approx(-0.107337749, abs=ANGLE_TOL_rad)
    assert r["heading_y_uT"] == pytest.approx(14.85128, abs=ARG_TOL_uT)
    assert r["heading_x_uT"] == pytest.approx(32.82364, abs=ARG_TOL_uT)
    assert r["magnetic_heading_rad"] == pytest.approx(0.424895188, abs=ANGLE_TOL_rad)
    assert r["magnetic_heading_deg"] == pytest.approx(24.34470099, abs=HEADING_TOL_deg)
    assert r["declination_used_deg"] == pytest.approx(10.3, abs=1e-12)
    assert r["true_heading_deg"] == pytest.approx(34.64470099, abs=HEADING_TOL_deg)
    assert r["heading_error_deg"] == pytest.approx(4.644700992, abs=ERROR_TOL_deg)


def test_example_6_1_matches_the_seed():
    check_example(maghead.example_6_1())


SEED_SCENARIO = {
    "attitude_deg": {"roll": 4, "pitch": -6, "yaw": 30},
    "attitude_error_deg": {"roll": 0.1, "pitch": -0.15},
    "earth_field": {"magnitude_uT": 45, "declination_deg": 10, "dip_deg": 40},
    "declination_error_deg": 0.3,
    "anomaly_ned_uT": [2, -1.8, 3],
    "hard_iron_body_uT": [-1, -0.5, 1],
    "soft_iron_body": [[0.012, -0.014, 0.006], [-0.008, 0.007, 0.017], [0.003, -0.019, -0.011]],
}


def test_scenario_dict_with_the_seed_inputs_matches_the_seed():
    check_example(maghead.scenario(SEED_SCENARIO))


def test_scenario_file(tmp_path):
    p = tmp_path / "s.json"
    p.write_text(json.dumps(SEED_SCENARIO))
    check_example(maghead.scenario(p))
    check_example(maghead.scenario(str(p)))


def test_scenario_level_hard_iron_only_is_atan_of_the_ratio(examples_dir):
    # examples/scenarios/level_hard_iron_only.json: level, facing east (yaw 90), hard iron b_x forward. Analytic:
    # body x = east, body y = south, so m_b = (H sin D + b_x, -H cos D, V) and eq. (6.6) at zero tilt gives
    # psi_mb = atan2(H cos D, H sin D + b_x); true heading psi_mb + D.
    r = maghead.scenario(examples_dir / "level_hard_iron_only.json")
    spec = json.loads((examples_dir / "level_hard_iron_only.json").read_text())
    ef = spec["earth_field"]
    H = ef["magnitude_uT"] * math.cos(math.radians(ef["dip_deg"]))
    D = math.radians(ef["declination_deg"])
    bx = spec["hard_iron_body_uT"][0]
    expected = math.degrees(math.atan2(H * math.cos(D), H * math.sin(D) + bx) + D)
    assert r["true_heading_deg"] == pytest.approx(expected, abs=1e-9)


def test_scenario_errors_name_the_key():
    bad = dict(SEED_SCENARIO, anomaly_ned_uT=[1, 2])
    with pytest.raises(maghead.InputError, match="anomaly_ned_uT"):
        maghead.scenario(bad)
    with pytest.raises(maghead.InputError, match="typo"):
        maghead.scenario(dict(SEED_SCENARIO, typo=1))
    with pytest.raises(ValueError):  # InputError is a ValueError
        maghead.scenario({"attitude_deg": "north"})
    with pytest.raises(maghead.InputError, match="cannot open|no_such"):
        maghead.scenario("/no_such_dir/x.json")
    with pytest.raises(maghead.InputError):
        maghead.scenario(42)


def test_undefined_heading_raises():
    # Pitch +90 deg: roll and yaw are not separable (the CLI exits 3).
    s = {"attitude_deg": {"roll": 0, "pitch": 90, "yaw": 0},
         "earth_field": {"magnitude_uT": 50, "declination_deg": 0, "dip_deg": 60}}
    with pytest.raises(maghead.HeadingUndefined):
        maghead.scenario(s)


def test_version():
    assert isinstance(maghead.__version__, str) and maghead.__version__.count(".") == 2
