"""maghead.InputError carries the message the CLI prints (`maghead: error: MESSAGE`), for the same bad input.
Needs the CLI binary (MAGHEAD_CLI, set by CTest); skipped without it."""
import json
import os
import subprocess

import numpy as np
import pytest

import maghead

CLI = os.environ.get("MAGHEAD_CLI", "")
pytestmark = pytest.mark.skipif(not (CLI and os.path.exists(CLI)), reason="the maghead CLI binary is not available")


def cli_error(*args):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    line = [l for l in r.stderr.splitlines() if l.startswith("maghead: error: ")][0]
    return line[len("maghead: error: "):]


def python_error(fn, *args, **kw):
    with pytest.raises(maghead.InputError) as e:
        fn(*args, **kw)
    return str(e.value)


def test_scenario_file_messages(tmp_path):
    for name, doc in [("typo.json", {"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 50,
                                                                                  "declination_deg": 0,
                                                                                  "dip_deg": 60}, "typo": 1}),
                      ("short.json", {"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 50,
                                                                                   "declination_deg": 0,
                                                                                   "dip_deg": 60},
                                      "anomaly_ned_uT": [1, 2]}),
                      ("sigma.json", {"attitude_deg": {"yaw": 1}, "earth_field": {"magnitude_uT": 50,
                                                                                   "declination_deg": 0,
                                                                                   "dip_deg": 60},
                                      "sigma": {"roll_deg": -1}})]:
        p = tmp_path / name
        p.write_text(json.dumps(doc))
        if name == "sigma.json":
            assert python_error(maghead.budget, p) == cli_error("budget", p)
        else:
            assert python_error(maghead.scenario, p) == cli_error("scenario", p)
    p = tmp_path / "broken.json"
    p.write_text("{ not json")
    assert python_error(maghead.scenario, p) == cli_error("scenario", p)


def test_calibration_file_messages(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("mx,my,mz,ax,ay,az\n20,0,40,0,0,-9.8\n")
    for doc in ({"hard_iron": [0, 0], "soft_iron": np.eye(3).tolist()},
                {"hard_iron": [0, 0, 0], "soft_iron": [[1, 0, 0], [0, 1, 0], [0, 0, 0]]},
                {"hard_iron": [0, 0, 0], "soft_iron": np.eye(3).tolist(), "colour": 1}):
        p = tmp_path / "cal.json"
        p.write_text(json.dumps(doc))
        assert python_error(maghead.Calibration.load, p) == cli_error("heading", "--input", log, "--calibration", p)


def test_field_messages():
    assert python_error(maghead.field, 91, 0, 0, 2026.0) == cli_error("field", "--lat", 91, "--lon", 0, "--date",
                                                                        "2026.0")
    # Outside the model's validity: the same message, with the hint in each one's words.
    assert python_error(maghead.field, 10, 0, 0, 2031.0).replace("extrapolate=True", "--extrapolate") == cli_error(
        "field", "--lat", 10, "--lon", 0, "--date", "2031.0")
