"""maghead.budget on Groves Example 6.1 (examples/scenarios/budget_example_6_1.json): the seed's total, analytic
identities of the breakdown and the sensitivities, and Monte Carlo statistics against their analytic values."""
import json
import math

import numpy as np
import pytest

import maghead

SEED_TOTAL_deg = 4.644700992  # the seed's heading error, printed to 9 decimals
TOTAL_TOL_deg = 0.5e-9


@pytest.fixture
def budget_file(examples_dir):
    return examples_dir / "budget_example_6_1.json"


def test_breakdown_of_example_6_1(budget_file):
    b = maghead.budget(budget_file)
    assert b["total_heading_error_deg"] == pytest.approx(SEED_TOTAL_deg, abs=TOTAL_TOL_deg)
    c = b["contributions_deg"]
    assert set(c) == {"roll_error", "pitch_error", "declination_error", "anomaly", "hard_iron", "soft_iron"}
    # The declination error enters eq. (6.7) additively: its contribution is the seed's 0.3 deg exactly.
    assert c["declination_error"] == pytest.approx(0.3, abs=1e-12)
    # By definition the interaction is the remainder.
    assert sum(c.values()) + b["interaction_deg"] == pytest.approx(b["total_heading_error_deg"], abs=1e-12)
    # d psi / d declination error = 1 (eq. 6.7); 18 sensitivities.
    s = b["sensitivities"]
    assert len(s) == 18
    assert s["declination_error_deg_per_deg"] == pytest.approx(1.0, abs=1e-12)


def test_dict_and_file_agree(budget_file):
    d = json.loads(budget_file.read_text())
    assert maghead.budget(d)["contributions_deg"] == maghead.budget(budget_file)["contributions_deg"]


def test_hard_iron_sensitivity_of_a_level_sensor():
    # Level, facing north, horizontal field H: a hard iron b_y (body right) turns the heading by
    # d psi / d b_y = -1 / H rad per uT (psi = atan2(-m_y, m_x)).
    H = 20.0
    s = {"attitude_deg": {"roll": 0, "pitch": 0, "yaw": 0},
         "earth_field": {"magnitude_uT": H / math.cos(math.radians(60)), "declination_deg": 0, "dip_deg": 60}}
    sens = maghead.budget(s)["sensitivities"]
    key = [k for k in sens if k.startswith("hard_iron_y")][0]
    assert sens[key] == pytest.approx(-math.degrees(1.0 / H), rel=1e-9)


def test_monte_carlo_of_the_declination_alone():
    # Only a declination sigma of 0.3 deg: the heading error is N(0, 0.3 deg) exactly (eq. 6.7 is linear in it).
    s = {"attitude_deg": {"roll": 2, "pitch": -3, "yaw": 40},
         "earth_field": {"magnitude_uT": 50, "declination_deg": 5, "dip_deg": 60},
         "sigma": {"declination_deg": 0.3}}
    n = 40000
    b = maghead.budget(s, monte_carlo=n, seed=3)
    mc = b["monte_carlo"]
    # Standard error of a sample std: sigma / sqrt(2 n); 5 standard errors.
    assert mc["std_deg"] == pytest.approx(0.3, abs=5 * 0.3 / math.sqrt(2 * n))
    assert mc["mean_deg"] == pytest.approx(0.0, abs=5 * 0.3 / math.sqrt(n))
    assert mc["linearised_std_deg"] == pytest.approx(0.3, abs=1e-12)
    # The 95th percentile of |N(0, s)| is 1.95996 s.
    assert mc["p95_abs_deg"] == pytest.approx(1.959964 * 0.3, rel=0.03)
    assert mc["n"] == n
    # Reproducible for a seed.
    assert maghead.budget(s, monte_carlo=1000, seed=9) == maghead.budget(s, monte_carlo=1000, seed=9)
    samples = maghead.budget_samples(s, n, seed=4)
    assert samples.std(ddof=1) == pytest.approx(0.3, abs=5 * 0.3 / math.sqrt(2 * n))


def test_monte_carlo_samples_follow_the_linearised_sigma(budget_file):
    # All of Example 6.1's sigmas: small errors, so the linearised 1-sigma describes the spread to a few percent.
    b = maghead.budget(budget_file, monte_carlo=20000, seed=1)
    x = maghead.budget_samples(budget_file, 20000, seed=2)
    lin = b["monte_carlo"]["linearised_std_deg"]
    assert x.std(ddof=1) == pytest.approx(lin, rel=0.05)
    assert x.std(ddof=1) == pytest.approx(b["monte_carlo"]["std_deg"], rel=0.05)


def test_yaw_sweep_and_deviation_curve():
    # A hard iron b_x on a level sensor: delta(psi) = atan2(-b_x sin psi, H + b_x cos psi) ~ -(b_x / H) sin psi,
    # so the fitted B ~ -(b_x / H) rad and A, C, E ~ 0 (second order in b_x / H).
    H, bx = 20.0, 0.2
    s = {"attitude_deg": {"roll": 0, "pitch": 0, "yaw": 0},
         "earth_field": {"magnitude_uT": H / math.cos(math.radians(60)), "declination_deg": 0, "dip_deg": 60},
         "hard_iron_body_uT": [bx, 0, 0]}
    sw = maghead.budget(s, sweep="yaw")["sweep"]
    assert sw["variable"] == "yaw" and len(sw["points"]) == 72
    d = sw["deviation_curve"]
    ratio = bx / H
    assert d["B_deg"] == pytest.approx(-math.degrees(ratio), abs=math.degrees(ratio ** 2))
    assert abs(d["A_deg"]) < math.degrees(ratio ** 2) and abs(d["C_deg"]) < math.degrees(ratio ** 2)


def test_bad_arguments(budget_file):
    with pytest.raises(maghead.InputError, match="sweep"):
        maghead.budget(budget_file, sweep="pitch")
    with pytest.raises(maghead.InputError, match="monte_carlo"):
        maghead.budget(budget_file, monte_carlo=0)
    with pytest.raises(maghead.InputError, match="sigma"):
        maghead.budget({"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 50, "declination_deg": 0,
                                                                     "dip_deg": 60}}, monte_carlo=10)
    with pytest.raises(maghead.InputError, match="sigma.roll_deg|roll_deg"):
        maghead.budget({"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 50, "declination_deg": 0,
                                                                     "dip_deg": 60}, "sigma": {"roll_deg": -1}})
    with pytest.raises(maghead.InputError, match="montecarlo"):
        maghead.budget(budget_file, montecarlo=10)
