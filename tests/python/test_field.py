"""maghead.field against the official test values carried in tests/data/geomag (WMM2025, WMMHR2025, IGRF-14),
each figure to half a unit in its last printed digit; broadcasting and date forms."""
import csv
import datetime

import numpy as np
import pytest

import maghead
from conftest import shared_file


def read_table(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def decimals(text):
    return len(text.split(".")[1]) if "." in text else 0


def half_ulp(text):
    """Half a unit in the last printed digit of a figure of the table."""
    return 0.5 * 10.0 ** -decimals(text)


# The 100-point files print 6 decimals, but their X column carries about 7.2e-4 nT of noise (every independent
# implementation differs from it by up to that; see tests/geomag/official_values_test.cpp): X, H and F at 1e-3 nT;
# through the geocentric-to-geodetic rotation (|psi| <= 0.19 deg) Z gets 1e-3 nT * sin(0.19 deg) + 0.5e-6 = 4e-6 nT;
# the rates that combine Xdot carry 1.5e-6 nT/yr of the same noise: 2e-6 nT/yr. The rest: printed precision.
NOISY_COLUMN_TOL_nT = 1e-3
NOISY_Z_TOL_nT = 4e-6
NOISY_RATE_TOL_nT_per_yr = 2e-6
HUNDRED_POINT_TOL = {"X_nT": NOISY_COLUMN_TOL_nT, "H_nT": NOISY_COLUMN_TOL_nT, "F_nT": NOISY_COLUMN_TOL_nT,
                     "Z_nT": NOISY_Z_TOL_nT, "Xdot_nT_per_yr": NOISY_RATE_TOL_nT_per_yr,
                     "Hdot_nT_per_yr": NOISY_RATE_TOL_nT_per_yr, "Fdot_nT_per_yr": NOISY_RATE_TOL_nT_per_yr}

ELEMENTS = ["X_nT", "Y_nT", "Z_nT", "H_nT", "F_nT", "I_deg", "D_deg", "GV_deg", "Xdot_nT_per_yr", "Ydot_nT_per_yr",
            "Zdot_nT_per_yr", "Hdot_nT_per_yr", "Fdot_nT_per_yr", "Idot_deg_per_yr", "Ddot_deg_per_yr"]


@pytest.mark.parametrize("name, model", [("wmm2025_report_12pt.csv", "wmm2025"), ("wmm2025_100pt.csv", "wmm2025"),
                                         ("wmmhr2025_report_12pt.csv", "wmmhr2025"),
                                         ("wmmhr2025_100pt.csv", "wmmhr2025")])
def test_official_values_as_arrays(geomag_data, name, model):
    rows = read_table(geomag_data / name)
    col = lambda k: np.array([float(r[k]) for r in rows])
    r = maghead.field(col("lat_deg"), col("lon_deg"), col("height_km"), col("date"), model=model)
    checked = 0
    for k in ELEMENTS:
        if k not in rows[0]:
            continue
        for i, row in enumerate(rows):
            text = row[k]
            if text == "":  # a published NaN grid variation: undefined there
                assert np.isnan(r[k][i]), (k, i)
                continue
            tol = half_ulp(text) * (1 + 1e-9)  # the printed precision (1e-9: the decimal-to-binary rounding)
            if "100pt" in name:
                tol = max(tol, HUNDRED_POINT_TOL.get(k, 0.0))
            assert r[k][i] == pytest.approx(float(text), abs=tol), (name, k, i)
            checked += 1
    assert checked >= len(rows) * 14


def test_igrf14_official_values(geomag_data):
    rows = read_table(geomag_data / "igrf14_16pt.csv")
    for row in rows:
        r = maghead.field(float(row["lat_deg"]), float(row["lon_deg"]), float(row["height_km"]), float(row["date"]),
                          model="igrf14")
        for k in ["X_nT", "Y_nT", "Z_nT", "H_nT", "F_nT", "I_deg", "D_deg", "Xdot_nT_per_yr", "Ydot_nT_per_yr",
                  "Zdot_nT_per_yr", "Hdot_nT_per_yr", "Fdot_nT_per_yr"]:
            assert r[k] == pytest.approx(float(row[k]), abs=half_ulp(row[k]) * (1 + 1e-9)), k
        # The IGRF table gives the angle rates in arc-minutes per year.
        for k, key in [("Idot_arcmin_per_yr", "Idot_deg_per_yr"), ("Ddot_arcmin_per_yr", "Ddot_deg_per_yr")]:
            assert r[key] * 60 == pytest.approx(float(row[k]), abs=half_ulp(row[k]) * (1 + 1e-9)), k
        assert r["uncertainty"] is None  # IGRF has no error model


def test_scalar_input_gives_scalars_and_the_cli_keys():
    r = maghead.field(48.85, 2.35, 0.1, "2026-06-21")
    assert isinstance(r["D_deg"], float) and isinstance(r["zone"], str)
    for k in ["model", "date_decimal_year", "lat_deg", "lon_deg", "height_km", *ELEMENTS, "uncertainty", "zone"]:
        assert k in r
    assert r["model"].lower().startswith("wmm")
    # Identities of the elements: H = hypot(X, Y), F = hypot(H, Z), D = atan2(Y, X), I = atan2(Z, H).
    assert r["H_nT"] == pytest.approx(np.hypot(r["X_nT"], r["Y_nT"]), rel=1e-12)
    assert r["F_nT"] == pytest.approx(np.hypot(r["H_nT"], r["Z_nT"]), rel=1e-12)
    assert r["D_deg"] == pytest.approx(np.degrees(np.arctan2(r["Y_nT"], r["X_nT"])), abs=1e-10)
    assert r["I_deg"] == pytest.approx(np.degrees(np.arctan2(r["Z_nT"], r["H_nT"])), abs=1e-10)
    # WMM error model: sigma_D = sqrt(D0^2 + (D_H / H)^2) grows as H falls; it exists for WMM.
    assert r["uncertainty"]["D_deg"] > 0


def test_broadcasting_follows_numpy_rules():
    lat = np.array([[-30.0], [0.0], [45.0]])
    lon = np.array([0.0, 90.0, 180.0, -90.0])
    r = maghead.field(lat, lon, 0.0, 2026.0)
    assert r["D_deg"].shape == (3, 4) and r["zone"].shape == (3, 4)
    one = maghead.field(45.0, 180.0, 0.0, 2026.0)
    assert r["D_deg"][2, 2] == one["D_deg"]
    with pytest.raises(maghead.InputError, match="broadcast"):
        maghead.field(np.zeros(3), np.zeros(4))


def test_date_forms_agree():
    # 2026-07-02 is day 183 of a 365-day year: 2026 + 182/365 (NOAA's decimal year).
    expected = 2026 + 182 / 365
    assert maghead.decimal_year("2026-07-02") == pytest.approx(expected, abs=1e-12)
    assert maghead.decimal_year(datetime.date(2026, 7, 2)) == pytest.approx(expected, abs=1e-12)
    assert maghead.decimal_year(np.datetime64("2026-07-02")) == pytest.approx(expected, abs=1e-12)
    # Noon adds half a day.
    assert maghead.decimal_year(datetime.datetime(2026, 7, 2, 12)) == pytest.approx(expected + 0.5 / 365, abs=1e-12)
    a = maghead.decimal_year(np.array(["2026-07-02", "2027-01-01"], dtype="datetime64[D]"))
    assert a == pytest.approx([expected, 2027.0], abs=1e-12)
    s = maghead.decimal_year(np.array(["2026-07-02", "2026.5"]))
    assert s == pytest.approx([expected, 2026.5], abs=1e-12)
    d = [maghead.field(10, 20, 0, x)["D_deg"] for x in ("2026-07-02", datetime.date(2026, 7, 2),
                                                          np.datetime64("2026-07-02"), expected)]
    assert max(d) - min(d) < 1e-12


def test_bad_input_names_the_argument():
    with pytest.raises(maghead.InputError, match="latitude 91"):
        maghead.field(91, 0, 0, 2026.0)
    with pytest.raises(maghead.InputError, match="point 1"):
        maghead.field([0, 95], 0, 0, 2026.0)
    with pytest.raises(maghead.InputError, match="2031"):
        maghead.field(0, 0, 0, 2031.0)
    assert np.isfinite(maghead.field(0, 0, 0, 2031.0, extrapolate=True)["D_deg"])
    with pytest.raises(maghead.InputError, match="month 13"):
        maghead.field(0, 0, 0, "2026-13-01")
    with pytest.raises(maghead.InputError, match="lat_deg"):
        maghead.field("north", 0)
    with pytest.raises(maghead.InputError):
        maghead.field(0, 0, model="wmm1850")


def test_unknown_keyword_is_an_input_error():
    with pytest.raises(maghead.InputError, match="heigth_km"):
        maghead.field(0, 0, heigth_km=1)


def check_table(rows, model, name, tolerances):
    col = lambda k: np.array([float(r[k]) for r in rows])
    r = maghead.field(col("lat_deg"), col("lon_deg"), col("height_km"), col("date"), model=model)
    checked = 0
    for k in ELEMENTS:
        if k not in rows[0]:
            continue
        for i, row in enumerate(rows):
            if row[k] == "":
                continue
            tol = max(half_ulp(row[k]) * (1 + 1e-9), tolerances.get(k, 0.0))
            assert r[k][i] == pytest.approx(float(row[k]), abs=tol), (name, k, i)
            checked += 1
    return checked, r


def test_wmm2020_through_the_cof_reader(geomag_data):
    # The published WMM2020.COF read at run time (a path as the model), against its 100 test values.
    cof = shared_file("geomag", "WMM2020.COF")
    rows = read_table(geomag_data / "wmm2020_100pt.csv")
    checked, r = check_table(rows, str(cof), "wmm2020", {})
    assert checked == 100 * 14
    assert r["model"] == "WMM-2020"


def test_igrf14_through_the_iaga_reader(geomag_data):
    table = shared_file("geomag", "igrf14coeffs.txt")
    rows = read_table(geomag_data / "igrf14_16pt.csv")
    builtin = maghead.field(*(np.array([float(r[k]) for r in rows]) for k in ("lat_deg", "lon_deg", "height_km",
                                                                                  "date")), model="igrf14")
    read = maghead.field(*(np.array([float(r[k]) for r in rows]) for k in ("lat_deg", "lon_deg", "height_km",
                                                                               "date")), model=str(table))
    # The same coefficients: identical to rounding (1e-9 nT is far below the 0.05 nT printed precision).
    assert np.allclose(read["X_nT"], builtin["X_nT"], atol=1e-9, rtol=0)


@pytest.mark.parametrize("bad", ["duplicated.cof", "missing_terminator.cof", "non_numeric.cof", "truncated.cof",
                                 "wrong_order.cof", "igrf_duplicated.txt", "igrf_h_for_m0.txt",
                                 "igrf_non_numeric.txt", "igrf_truncated.txt"])
def test_malformed_coefficient_files_name_the_file(geomag_data, bad):
    with pytest.raises(maghead.InputError, match=bad.replace(".", r"\.")):
        maghead.field(0.0, 0.0, 0.0, 2025.5, model=str(geomag_data / "bad" / bad), extrapolate=True)


def test_user_coefficient_files(geomag_data):
    for f in ("tiny_degree2.cof", "tiny_igrf.txt"):
        r = maghead.field([0.0, 45.0], [0.0, 90.0], 0.0, maghead.decimal_year("2025-01-01"),
                          model=str(geomag_data / f), extrapolate=True)
        assert np.all(np.isfinite(r["F_nT"])) and np.all(r["F_nT"] > 0)
        # The elements' identity F^2 = X^2 + Y^2 + Z^2 holds for any model.
        assert np.allclose(r["F_nT"] ** 2, r["X_nT"] ** 2 + r["Y_nT"] ** 2 + r["Z_nT"] ** 2, rtol=1e-12)


def test_lists_of_dates():
    d = [datetime.date(2026, 7, 2), datetime.datetime(2026, 7, 2, 12), "2026-07-02", 2026.5]
    y = maghead.decimal_year(d)
    assert y == pytest.approx([2026 + 182 / 365, 2026 + 182.5 / 365, 2026 + 182 / 365, 2026.5], abs=1e-12)
    with pytest.raises(maghead.InputError, match="date"):
        maghead.decimal_year([object()])
