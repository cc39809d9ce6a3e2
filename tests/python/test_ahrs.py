"""maghead.ahrs / maghead.Ahrs: the AHRS on numpy arrays, against trajectories simulated from known truth (numpy
only, simulate.py), the streaming object against the batch call, causality, and the CLI on the same CSV."""
import os
import subprocess

import numpy as np
import pytest

import maghead
from simulate import angle_diff_deg, dcm_body_from_nav, field_ned

CLI = os.environ.get("MAGHEAD_CLI", "")
G = 9.80665

# Example 6.1's Earth field (Groves): B_E = 45 uT, declination 10 deg, dip 40 deg.
F_uT, D_deg, I_deg = 45.0, 10.0, 40.0
M_N = field_ned(F_uT, D_deg, I_deg)
RATE_HZ = 100.0
BIAS = np.array([0.002, -0.003, 0.005])  # rad/s: a MEMS turn-on bias (0.1 to 0.3 deg/s), within the filter's prior

# The bias is learned to 80 % of the smallest injected component (0.002 rad/s).
kBiasTol_rad_s = 0.2 * 0.002
# In a level turn at rate w a horizontal gyro-bias error b turns with the body: the tilt it causes is the integral
# of a rotating vector, bounded by |b| / w (less as the accelerometer corrects it). Before the horizontal bias is
# learned b is the injected one; once learned (kHorizontalBiasAfter_s) it is within kBiasTol_rad_s.
TURN_RATE_DEG_S = 10.0
kTiltEarlyTol_deg = np.degrees(np.hypot(BIAS[0], BIAS[1]) / np.radians(TURN_RATE_DEG_S))  # 1.18 deg
kTiltTol_deg = np.degrees(kBiasTol_rad_s / np.radians(TURN_RATE_DEG_S))  # 0.13 deg
# A tilt error delta shows in the magnetic heading as up to delta tan(dip) (Groves 6.1.3); a residual yaw-bias error
# integrates over the magnetometer's correlation time mag_corr_time_s before the magnetometer corrects it.
kHeadingTol_deg = kTiltTol_deg * np.tan(np.radians(I_deg)) + np.degrees(
    kBiasTol_rad_s * maghead.AHRS_PARAMS["mag_corr_time_s"])
# The same before the horizontal bias is learned (kConvergedAfter_s to kHorizontalBiasAfter_s), with that window's
# tilt bound: 0.99 deg.
kHeadingEarlyTol_deg = kTiltEarlyTol_deg * np.tan(np.radians(I_deg)) + np.degrees(
    kBiasTol_rad_s * maghead.AHRS_PARAMS["mag_corr_time_s"])
kConvergedAfter_s = 20.0  # "converging within a few seconds" for the level; the bias needs some turning first
# The horizontal bias components show only through the tilt they cause, seen through the accelerometer's low-pass
# (acc_tau_s = 3 s) while the turn modulates them: they are learned later than the vertical one (magnetometer).
kHorizontalBiasAfter_s = 40.0


def turn(seconds=60.0, rate_deg_s=TURN_RATE_DEG_S, yaw0_deg=30.0):
    """A level constant-rate yaw turn: gyro (with BIAS), specific force and field (error-free), times, true yaw."""
    n = int(seconds * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    r = np.radians(rate_deg_s)
    yaw = np.radians(yaw0_deg) + r * t
    C = dcm_body_from_nav(np.zeros(n), np.zeros(n), yaw)
    gyr = np.tile([0.0, 0.0, r], (n, 1)) + BIAS  # level turn about down: w_b = (0, 0, psi_dot)
    acc = np.tile([0.0, 0.0, -G], (n, 1))  # no linear acceleration at the sensor
    return gyr, acc, C @ M_N, t, np.degrees(yaw)


def bias_of(o):
    return np.c_[o["gyro_bias_x_rad_s"], o["gyro_bias_y_rad_s"], o["gyro_bias_z_rad_s"]]


def quat_rotate(q, v):
    """v_n = q v_b q* for Hamilton scalar-first quaternions q (N, 4), vectors v (N, 3)."""
    w, u = q[:, :1], q[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


@pytest.fixture(scope="module")
def turning():
    gyr, acc, mag, t, yaw = turn()
    return gyr, acc, mag, t, yaw, maghead.ahrs(gyr, acc, mag, t_s=t, declination_deg=D_deg)


def test_turn_heading_and_bias_converge(turning):
    gyr, acc, mag, t, yaw, o = turning
    assert set(o) == {"t_s", "roll_deg", "pitch_deg", "magnetic_heading_deg", "true_heading_deg", "declination_deg",
                      "heading_sigma_deg", "inclination_sigma_deg", "q", "gyro_bias_x_rad_s", "gyro_bias_y_rad_s",
                      "gyro_bias_z_rad_s", "flags"}
    assert o["q"].shape == (len(t), 4) and o["flags"].dtype == np.uint32
    late = t >= kConvergedAfter_s
    err = angle_diff_deg(o["true_heading_deg"], yaw)
    learned = t >= kHorizontalBiasAfter_s
    assert np.abs(err[late]).max() < kHeadingEarlyTol_deg
    assert np.abs(err[learned]).max() < kHeadingTol_deg
    assert np.abs(o["roll_deg"][late]).max() < kTiltEarlyTol_deg
    assert np.abs(o["pitch_deg"][late]).max() < kTiltEarlyTol_deg
    assert np.abs(o["roll_deg"][learned]).max() < kTiltTol_deg
    assert np.abs(o["pitch_deg"][learned]).max() < kTiltTol_deg
    assert np.abs(bias_of(o)[late, 2] - BIAS[2]).max() < kBiasTol_rad_s
    assert np.abs(bias_of(o)[t >= kHorizontalBiasAfter_s, :2] - BIAS[:2]).max() < kBiasTol_rad_s
    # The declination is added: true = magnetic + D.
    np.testing.assert_allclose(angle_diff_deg(o["true_heading_deg"], o["magnetic_heading_deg"]), D_deg, atol=1e-9)
    # Honest sigma: every error after the first seconds within 3 sigma, and the sigma shrinks as the turn goes on.
    assert np.all(np.abs(err[t > 3.0]) < 3.0 * o["heading_sigma_deg"][t > 3.0])
    assert o["heading_sigma_deg"][-1] < o["heading_sigma_deg"][int(5 * RATE_HZ)]
    # The init flag only at the start (init_time_s), then no flag on this clean turn.
    init = (o["flags"] & maghead.AHRS_FLAGS["init"]) != 0
    assert init[0] and not init[late].any()
    assert (o["flags"][late] == 0).all()


def test_quaternion_convention(turning):
    gyr, acc, mag, t, yaw, o = turning
    q = o["q"]
    assert (q[:, 0] >= 0).all()
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    # v_n = q v_b q*: the body forward axis points along the true heading, the body down axis along NED down.
    fwd = quat_rotate(q, np.tile([1.0, 0.0, 0.0], (len(q), 1)))
    np.testing.assert_allclose(angle_diff_deg(np.degrees(np.arctan2(fwd[:, 1], fwd[:, 0])), o["true_heading_deg"]),
                               0.0, atol=1e-6)
    down = quat_rotate(q, np.tile([0.0, 0.0, 1.0], (len(q), 1)))
    tilt_deg = np.degrees(np.arccos(np.clip(down[:, 2], -1, 1)))
    assert tilt_deg[t >= kHorizontalBiasAfter_s].max() < np.sqrt(2) * kTiltTol_deg  # roll and pitch each within it


def test_rest_measures_the_bias():
    n = int(30 * RATE_HZ)
    gyr = np.tile(BIAS, (n, 1))
    acc = np.tile([0.0, 0.0, -1.0], (n, 1))  # in g: detected from the first row, as the CLI does
    m = dcm_body_from_nav(0.0, 0.0, np.radians(30.0)) @ M_N
    o = maghead.ahrs(gyr, acc, np.tile(m, (n, 1)), rate_hz=RATE_HZ, declination_deg=D_deg)
    rest = (o["flags"] & maghead.AHRS_FLAGS["rest"]) != 0
    at_rest = np.arange(n) / RATE_HZ >= 10.0  # after rest_time_s and a few rest_filter_tau_s
    assert rest[at_rest].all()
    # At rest the gyro reads the bias itself: learned far better than in motion.
    assert np.abs(bias_of(o)[at_rest] - BIAS).max() < 0.1 * kBiasTol_rad_s
    assert np.abs(angle_diff_deg(o["true_heading_deg"][at_rest], 30.0)).max() < kHeadingTol_deg
    assert np.abs(o["roll_deg"][at_rest]).max() < kTiltTol_deg and np.abs(o["pitch_deg"][at_rest]).max() < kTiltTol_deg


def test_smooth(turning):
    gyr, acc, mag, t, yaw, o = turning
    s = maghead.ahrs(gyr, acc, mag, t_s=t, declination_deg=D_deg, smooth=True)
    assert set(s) == set(o)
    err = angle_diff_deg(s["true_heading_deg"], yaw)
    # The backward pass brings the converged knowledge to the start: the whole recording within the bound.
    assert np.abs(err).max() < kHeadingTol_deg
    assert np.abs(bias_of(s) - BIAS).max() < kBiasTol_rad_s


def test_causal_prefix(turning):
    gyr, acc, mag, t, yaw, o = turning
    k = 1234
    p = maghead.ahrs(gyr[:k], acc[:k], mag[:k], t_s=t[:k], declination_deg=D_deg)
    for key in o:
        np.testing.assert_array_equal(p[key], o[key][:k], err_msg=key)


def test_streaming_equals_batch(turning):
    gyr, acc, mag, t, yaw, o = turning
    k = 700
    # One sample at a time, with times (against the batch with times) and with the rate (against the batch with
    # the rate: 1/rate and the differences of t differ by an ulp, which can move a measurement epoch by a sample).
    o_rate = maghead.ahrs(gyr[:k], acc[:k], mag[:k], rate_hz=RATE_HZ, declination_deg=D_deg)
    a, b = maghead.Ahrs(declination_deg=D_deg), maghead.Ahrs(declination_deg=D_deg, rate_hz=RATE_HZ)
    keys = ("roll_deg", "pitch_deg", "magnetic_heading_deg", "true_heading_deg", "heading_sigma_deg",
            "inclination_sigma_deg", "gyro_bias_x_rad_s", "gyro_bias_z_rad_s", "flags")
    for i in range(k):
        r = a.update(gyr[i], acc[i], mag[i], t_s=t[i])
        rb = b.update(gyr[i], acc[i], mag[i])
        for key in keys:
            assert r[key] == o[key][i], (i, key)
            assert rb[key] == o_rate[key][i], (i, key)
        np.testing.assert_array_equal(r["q"], o["q"][i])
        np.testing.assert_array_equal(rb["q"], o_rate["q"][i])
    # Then batches, continuing the same state.
    rest = a.update_batch(gyr[k:2000], acc[k:2000], mag[k:2000], t_s=t[k:2000])
    more = a.update_batch(gyr[2000:], acc[2000:], mag[2000:], t_s=t[2000:])
    for key in o:
        np.testing.assert_array_equal(np.concatenate([rest[key], more[key]]), o[key][k:], err_msg=key)
    assert a.references["field_norm"] == pytest.approx(F_uT, rel=1e-6)  # learned from the clean start
    # The dip is measured through the estimated level while the bias is still unknown: within the tilt tolerance.
    assert a.references["dip_deg"] == pytest.approx(I_deg, abs=kTiltTol_deg)


def test_bad_batch_leaves_the_stream_as_it_was(turning):
    gyr, acc, mag, t, yaw, o = turning
    a = maghead.Ahrs(declination_deg=D_deg)
    a.update_batch(gyr[:300], acc[:300], mag[:300], t_s=t[:300])
    bad = acc[300:600].copy()
    bad[250] = np.inf
    with pytest.raises(maghead.InputError, match="acc: row 250"):
        a.update_batch(gyr[300:600], bad, mag[300:600], t_s=t[300:600])
    r = a.update_batch(gyr[300:], acc[300:], mag[300:], t_s=t[300:])
    np.testing.assert_array_equal(r["true_heading_deg"], o["true_heading_deg"][300:])
    assert maghead.ahrs(gyr[:0], acc[:0], mag[:0], t_s=t[:0])["q"].shape == (0, 4)


def test_missing_magnetometer_samples(turning):
    gyr, acc, mag, t, yaw, o = turning
    m = mag.copy()
    m[1::5] = np.nan  # a 20 Hz magnetometer in a 100 Hz stream: rows of NaN = no sample
    r = maghead.ahrs(gyr, acc, m, t_s=t, declination_deg=D_deg)
    no_mag = (r["flags"] & maghead.AHRS_FLAGS["no_mag"]) != 0
    np.testing.assert_array_equal(no_mag, np.isnan(m[:, 0]))
    assert np.abs(angle_diff_deg(r["true_heading_deg"], yaw)[t >= kHorizontalBiasAfter_s]).max() < kHeadingTol_deg
    # No magnetometer at all: still an attitude, the heading unreferenced (from the gyro), never NaN.
    g = maghead.ahrs(gyr[:500], acc[:500], None, t_s=t[:500])
    assert all(np.isfinite(v).all() for v in g.values())


def test_sensor_axes_and_units(turning):
    gyr, acc, mag, t, yaw, o = turning
    flip = np.array([1.0, -1.0, -1.0])  # an FLU sensor: body FRD = (x, -y, -z)
    r = maghead.ahrs(np.degrees(gyr * flip), acc * flip / G, mag * flip, t_s=t, declination_deg=D_deg,
                     sensor_axes="x,-y,-z", gyro_unit="deg/s")
    learned = t >= kHorizontalBiasAfter_s
    assert np.abs(angle_diff_deg(r["true_heading_deg"], yaw)[learned]).max() < kHeadingTol_deg


def test_calibration_and_model(turning, examples_dir):
    gyr, acc, mag, t, yaw, o = turning
    # Hard and soft iron of Example 6.1 (eq. 6.9, sensor = body axes), removed by the calibration.
    b = np.array([-1.0, -0.5, 1.0])
    W = np.eye(3) + np.array([[0.012, -0.014, 0.006], [-0.008, 0.007, 0.017], [0.003, -0.019, -0.011]])
    raw = b + mag @ W.T
    cal = maghead.Calibration(b, W, F_uT)
    r = maghead.ahrs(gyr, acc, raw, t_s=t, calibration=cal, declination_deg=D_deg)
    learned = t >= kHorizontalBiasAfter_s
    assert np.abs(angle_diff_deg(r["true_heading_deg"], yaw)[learned]).max() < kHeadingTol_deg
    # Declination from the model at a place and date: the model's D (maghead.field) is added.
    f = maghead.field(48.85, 2.35, 0.1, date="2026-06-21")
    r2 = maghead.ahrs(gyr[:300], acc[:300], mag[:300], t_s=t[:300], lat_deg=48.85, lon_deg=2.35, height_km=0.1,
                      date="2026-06-21")
    np.testing.assert_allclose(r2["declination_deg"], float(f["D_deg"]), atol=1e-12)
    with pytest.raises(maghead.InputError, match="calibration does not fit"):
        maghead.ahrs(gyr, acc, raw * 1000.0, t_s=t, calibration=cal)  # nT data with a uT calibration


def test_parameters():
    assert maghead.AHRS_PARAMS["acc_tau_s"] == 3.0 and maghead.AHRS_PARAMS["max_dt_s"] == 0.1  # ahrs.hpp defaults
    gyr, acc, mag, t, yaw = turn(5.0)
    a = maghead.ahrs(gyr, acc, mag, t_s=t)
    b = maghead.ahrs(gyr, acc, mag, t_s=t, mag_heading_sigma_rad=0.5)  # trust the magnetometer less
    assert b["heading_sigma_deg"][-1] > a["heading_sigma_deg"][-1]
    with pytest.raises(maghead.InputError, match="acc_tau_s"):
        maghead.ahrs(gyr, acc, mag, t_s=t, acc_tau_s=-1.0)


def test_every_library_parameter_is_a_keyword():
    # The keywords are the fields of AhrsParams (include/maghead/ahrs.hpp), each by its C++ name.
    import re
    header = os.path.join(os.path.dirname(__file__), "..", "..", "include", "maghead", "ahrs.hpp")
    with open(header) as f:
        text = f.read()
    body = text[text.index("struct AhrsParams {"):]
    body = body[:body.index("\n};")]
    fields = set(re.findall(r"^\s+(?:double|int) ([a-z0-9_]+) = ", body, flags=re.M))
    assert "mag_delay_s" in fields and "acc_lowpass_order" in fields
    assert fields == set(maghead.AHRS_PARAMS)


def test_bad_input():
    gyr, acc, mag, t, yaw = turn(2.0)
    E = maghead.InputError
    with pytest.raises(E, match=r"gyr: expected an array of shape \(N, 3\)"):
        maghead.ahrs(gyr[:, :2], acc, mag, t_s=t)
    with pytest.raises(E, match="acc: 10 rows, gyr has 200"):
        maghead.ahrs(gyr, acc[:10], mag, t_s=t)
    a = acc.copy()
    a[17, 1] = np.nan
    with pytest.raises(E, match="acc: row 17: not a finite number"):
        maghead.ahrs(gyr, a, mag, t_s=t)
    m = mag.copy()
    m[5, 0] = np.nan
    with pytest.raises(E, match="mag: row 5"):
        maghead.ahrs(gyr, acc, m, t_s=t)
    tt = t.copy()
    tt[50] = tt[49]
    with pytest.raises(E, match="t_s: row 50: .* does not increase"):
        maghead.ahrs(gyr, acc, mag, t_s=tt)
    with pytest.raises(E, match="t_s: 3 values"):
        maghead.ahrs(gyr, acc, mag, t_s=t[:3])
    with pytest.raises(E, match="give the sample times t_s"):
        maghead.ahrs(gyr, acc, mag)
    with pytest.raises(E, match="rate_hz"):
        maghead.ahrs(gyr, acc, mag, rate_hz=0.0)
    with pytest.raises(E, match="gyro_unit='deg/s'"):
        maghead.ahrs(np.degrees(gyr) * 300, acc, mag, t_s=t)  # a deg/s gyro declared as rad/s: implausible rate
    with pytest.raises(E, match="unknown keyword argument.*acc_tau"):
        maghead.ahrs(gyr, acc, mag, t_s=t, acc_tau=1.0)
    with pytest.raises(E, match="gyro_unit"):
        maghead.ahrs(gyr, acc, mag, t_s=t, gyro_unit="rpm")
    with pytest.raises(E, match="not both"):
        maghead.ahrs(gyr, acc, mag, t_s=t, declination_deg=1.0, lat_deg=1.0, lon_deg=2.0, date=2026.0)
    s = maghead.Ahrs(rate_hz=RATE_HZ)
    with pytest.raises(E, match=r"gyr: expected 3 values, got shape \(2,\)"):
        s.update([0.0, 0.0], acc[0])
    s.update(gyr[0], acc[0], mag[0])
    with pytest.raises(E, match="dt_s"):
        s.update(gyr[1], acc[1], mag[1], dt_s=-0.01)
    with pytest.raises(E, match="unknown keyword"):
        maghead.Ahrs(rate=100.0)


def test_no_copy_and_conversions(turning):
    gyr, acc, mag, t, yaw, o = turning
    # float32 and Fortran-ordered inputs are converted: the same numbers as the float64 C-contiguous call on the
    # same (float32-representable) values.
    g32 = gyr.astype(np.float32)
    a = maghead.ahrs(g32, np.asfortranarray(acc), mag, t_s=t, declination_deg=D_deg)
    b = maghead.ahrs(g32.astype(np.float64), acc, mag, t_s=t, declination_deg=D_deg)
    np.testing.assert_array_equal(a["true_heading_deg"], b["true_heading_deg"])
    # float64 C-contiguous arrays are passed through as they are (the argument conversion returns the same object).
    assert maghead._array("gyr", gyr, 2, 3) is gyr


def test_releases_the_gil():
    from test_gil import check  # the same check as heading and field: another thread keeps running
    gyr, acc, mag, t, yaw = turn(1000.0)  # 100 000 samples, ~30 ms of filter on an idle core
    check(lambda: maghead.ahrs(gyr, acc, mag, t_s=t))


def _write_csv(path, t, gyr, acc, mag):
    with open(path, "w") as f:
        f.write("t_s,gx,gy,gz,ax,ay,az,mx,my,mz\n")
        for i in range(len(t)):
            m = "" if np.isnan(mag[i]).all() else ",".join(f"{v:.17g}" for v in mag[i])
            f.write(",".join(f"{v:.17g}" for v in (t[i], *gyr[i], *acc[i])) + "," + (m or ",,") + "\n")


def _read_cli(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f]
    cols = {h: [r[k] for r in rows] for k, h in enumerate(header)}
    return {h: (np.array(v, dtype=float) if h != "flags" else v) for h, v in cols.items()}


def _noisy_turn(seed):
    """15 s of the turn with gyro (1e-3 rad/s) and magnetometer (0.05 uT) noise: gyr, acc, mag, t."""
    gyr, acc, mag, t, _ = turn(15.0)
    rng = np.random.default_rng(seed)
    return gyr + rng.normal(0, 1e-3, gyr.shape), acc, mag + rng.normal(0, 0.05, mag.shape), t


@pytest.mark.skipif(not (CLI and os.path.exists(CLI)), reason="the maghead CLI binary is not available")
@pytest.mark.parametrize("smooth", [False, True])
def test_same_numbers_as_the_cli(tmp_path, smooth):
    gyr, acc, mag, t = _noisy_turn(3)
    mag[2::4] = np.nan  # empty cells in the CSV
    src, out = tmp_path / "log.csv", tmp_path / "out.csv"
    _write_csv(src, t, gyr, acc, mag)
    args = [CLI, "ahrs", "--input", str(src), "--output", str(out), "--declination-deg", str(D_deg)]
    r = subprocess.run(args + (["--smooth"] if smooth else []), capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    c = _read_cli(out)
    p = maghead.ahrs(gyr, acc, mag, t_s=t, declination_deg=D_deg, smooth=smooth)
    # The CLI prints angles with 6 decimals and quaternions / biases with 9: half a unit of the last digit (plus the
    # rounding of the decimal value itself).
    kDegPrint, kQPrint = 0.5e-6 + 1e-12, 0.5e-9 + 1e-15
    np.testing.assert_array_equal(c["t_s"], t)
    for key in ("roll_deg", "pitch_deg", "magnetic_heading_deg", "true_heading_deg", "declination_deg",
                "heading_sigma_deg", "inclination_sigma_deg"):
        assert np.abs(angle_diff_deg(c[key], p[key])).max() <= kDegPrint, key
    for k, key in enumerate(("q_w", "q_x", "q_y", "q_z")):
        assert np.abs(c[key] - p["q"][:, k]).max() <= kQPrint, key
    for key in ("gyro_bias_x_rad_s", "gyro_bias_y_rad_s", "gyro_bias_z_rad_s"):
        assert np.abs(c[key] - p[key]).max() <= kQPrint, key
    assert c["flags"] == ["|".join(maghead.ahrs_flag_names(f)) for f in p["flags"]]


def _route(n):
    """Per-sample model positions of a route: three legs (the position jumps at a third and two thirds)."""
    leg = np.minimum(np.arange(n) * 3 // n, 2)
    lat = np.array([45.0, 50.0, 55.0])[leg]
    lon = np.array([-75.0, -70.0, -60.0])[leg]
    return lat, lon, np.full(n, 2026.5)


@pytest.mark.parametrize("smooth", [False, True])
def test_route_declination_is_the_model_along_the_positions(smooth):
    gyr, acc, mag, t, yaw = turn(15.0)
    lat, lon, year = _route(len(t))
    p = maghead.ahrs(gyr, acc, mag, t_s=t, lat_deg=lat, lon_deg=lon, date=year, smooth=smooth)
    # Independent of the filter: the model itself (maghead.field, held to NOAA's test values) at each position.
    expected = maghead.field(lat, lon, 0.0, date=year)["D_deg"]
    kDeclTol_deg = 1e-12  # the same model evaluation, through the reference policy
    assert np.abs(p["declination_deg"] - expected).max() <= kDeclTol_deg
    assert len(np.unique(p["declination_deg"])) == 3
    # true = magnetic + declination, sample by sample.
    assert np.abs(angle_diff_deg(p["true_heading_deg"], p["magnetic_heading_deg"] + expected)).max() < 1e-9
    # One position as (N,) equal values is the fixed-point case.
    one = maghead.ahrs(gyr, acc, mag, t_s=t, lat_deg=np.full(len(t), 45.0), lon_deg=-75.0, date=2026.5,
                       smooth=smooth)
    fixed = maghead.ahrs(gyr, acc, mag, t_s=t, lat_deg=45.0, lon_deg=-75.0, date=2026.5, smooth=smooth)
    np.testing.assert_array_equal(one["q"], fixed["q"])


def test_route_rejects_bad_positions():
    gyr, acc, mag, t, yaw = turn(2.0)
    lat, lon, year = _route(len(t))
    with pytest.raises(maghead.InputError, match="lat_deg: expected one value or"):
        maghead.ahrs(gyr, acc, mag, t_s=t, lat_deg=lat[:-1], lon_deg=lon, date=year)
    bad = lat.copy()
    bad[7] = np.nan
    with pytest.raises(maghead.InputError, match="lat_deg: value 7 is not finite"):
        maghead.ahrs(gyr, acc, mag, t_s=t, lat_deg=bad, lon_deg=lon, date=year)
    with pytest.raises(maghead.InputError, match="needs all of lat_deg, lon_deg and date"):
        maghead.ahrs(gyr, acc, mag, t_s=t, lat_deg=lat, lon_deg=lon)


@pytest.mark.skipif(not (CLI and os.path.exists(CLI)), reason="the maghead CLI binary is not available")
@pytest.mark.parametrize("smooth", [False, True])
def test_route_same_numbers_as_the_cli(tmp_path, smooth):
    gyr, acc, mag, t = _noisy_turn(5)
    lat, lon, year = _route(len(t))
    src, out = tmp_path / "route.csv", tmp_path / "out.csv"
    _write_csv(src, t, gyr, acc, mag)
    lines = open(src).read().splitlines()
    with open(src, "w") as f:
        f.write(lines[0] + ",lat_deg,lon_deg,date\n")
        for i, line in enumerate(lines[1:]):
            f.write(f"{line},{lat[i]:.17g},{lon[i]:.17g},{year[i]:.17g}\n")
    args = [CLI, "ahrs", "--input", str(src), "--output", str(out)]
    r = subprocess.run(args + (["--smooth"] if smooth else []), capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    c = _read_cli(out)
    p = maghead.ahrs(gyr, acc, mag, t_s=t, lat_deg=lat, lon_deg=lon, date=year, smooth=smooth)
    kDegPrint, kQPrint = 0.5e-6 + 1e-12, 0.5e-9 + 1e-15  # the CLI's printed digits, as above
    for key in ("true_heading_deg", "declination_deg", "heading_sigma_deg"):
        assert np.abs(angle_diff_deg(c[key], p[key])).max() <= kDegPrint, key
    for k, key in enumerate(("q_w", "q_x", "q_y", "q_z")):
        assert np.abs(c[key] - p["q"][:, k]).max() <= kQPrint, key


def test_mag_axes_maps_a_magnetometer_chip(turning):
    # A magnetometer on its own chip (the MPU-9250's AK8963: sensor x, y, z = its y, x, -z) reports
    # chip = C_s_m^T m_s; mag_axes maps it back, exactly (a signed permutation), so the output equals the
    # sensor-axes run's, batch, smoothed and streamed; the calibration is in the chip's axes.
    gyr, acc, mag, t, yaw, o = turning
    C_s_m = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    chip = mag @ C_s_m  # rows: (C_s_m^T m)^T = m^T C_s_m
    for smooth in (False, True):
        a = maghead.ahrs(gyr, acc, mag, t_s=t, declination_deg=D_deg, smooth=smooth)
        b = maghead.ahrs(gyr, acc, chip, t_s=t, declination_deg=D_deg, smooth=smooth, mag_axes="y,x,-z")
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    s = maghead.Ahrs(rate_hz=RATE_HZ, declination_deg=D_deg, mag_axes="y,x,-z").update_batch(gyr, acc, chip, t_s=t)
    np.testing.assert_array_equal(s["q"], maghead.ahrs(gyr, acc, mag, t_s=t, declination_deg=D_deg)["q"])
    # Hard iron in the chip's axes: raw chip readings b + chip, calibration (b, I).
    b_chip = np.array([3.0, -1.0, 2.0])
    c = maghead.ahrs(gyr, acc, chip + b_chip, t_s=t, declination_deg=D_deg, mag_axes="y,x,-z",
                     calibration=maghead.Calibration(b_chip, np.eye(3)))
    np.testing.assert_allclose(c["q"], maghead.ahrs(gyr, acc, mag, t_s=t, declination_deg=D_deg)["q"], atol=1e-12)
    with pytest.raises(maghead.InputError, match="magnetometer axes 'x,x,z': magnetometer axis x is used twice"):
        maghead.ahrs(gyr, acc, chip, t_s=t, mag_axes="x,x,z")
    with pytest.raises(maghead.InputError, match="mag_axes: expected a string"):
        maghead.ahrs(gyr, acc, chip, t_s=t, mag_axes=3)


def hand_turned(seconds=40.0):
    """A hand turning a board about all its axes (roll and pitch sways of 0.4 and 0.3 rad at unrelated periods, a
    turn at 0.2 rad/s, as the CLI's test): gyro (body rates of the Euler-angle rates, with BIAS), f_b, m_b, t."""
    t = np.arange(int(seconds * RATE_HZ)) / RATE_HZ
    r, p, y = 0.4 * np.sin(0.7 * t), 0.3 * np.sin(0.45 * t), 0.2 * t
    rd, pd, yd = 0.28 * np.cos(0.7 * t), 0.135 * np.cos(0.45 * t), 0.2
    gyr = np.column_stack([rd - yd * np.sin(p), pd * np.cos(r) + yd * np.sin(r) * np.cos(p),
                           -pd * np.sin(r) + yd * np.cos(r) * np.cos(p)]) + BIAS  # Euler rates in body axes
    C = dcm_body_from_nav(r, p, y)
    return gyr, C @ [0.0, 0.0, -G], C @ M_N, t


def test_sensor_checks_find_the_gyro_unit_and_a_chips_axes():
    # The CLI's checks (maghead/sensor_check.hpp) before the filter: a gyro in deg/s declared as rad/s turns at most
    # 20 "rad/s" here, under the 2000 deg/s (34.9 rad/s) test, and is caught by how gravity and the field turn; a
    # magnetometer in an MPU-9250's axes (sensor x, y, z = its y, x, -z) by the field turning the wrong way.
    gyr, acc, mag, t = hand_turned()
    maghead.ahrs(gyr, acc, mag, t_s=t)  # as simulated: no complaint
    with pytest.raises(maghead.InputError, match=r"gyr: row \d+: the gyro does not fit .* use gyro_unit='deg/s'"):
        maghead.ahrs(np.degrees(gyr), acc, mag, t_s=t)
    with pytest.raises(maghead.InputError, match=r"use gyro_unit='rad/s'"):
        maghead.ahrs(gyr, acc, mag, t_s=t, gyro_unit="deg/s")
    chip = mag @ np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    with pytest.raises(maghead.InputError, match=r"mag: row \d+: the magnetometer does not turn with the gyro.*"
                                                 r"use mag_axes='y,x,-z'.*sensor_checks=False skips this check"):
        maghead.ahrs(gyr, acc, chip, t_s=t)
    a = maghead.ahrs(gyr, acc, mag, t_s=t)
    b = maghead.ahrs(gyr, acc, chip, t_s=t, mag_axes="y,x,-z")
    np.testing.assert_array_equal(a["q"], b["q"])
    # sensor_checks=False: the axes and unit as given, used as they are (the 2000 deg/s test stays).
    wrong = maghead.ahrs(gyr, acc, chip, t_s=t, sensor_checks=False)
    assert np.all(np.isfinite(wrong["q"])) and not np.array_equal(wrong["q"], a["q"])
    maghead.ahrs(np.degrees(gyr), acc, mag, t_s=t, sensor_checks=False)
    with pytest.raises(maghead.InputError, match="2000 deg/s"):
        maghead.ahrs(np.degrees(gyr) * 3, acc, mag, t_s=t, sensor_checks=False)
    # Without a magnetometer only the unit is checked.
    with pytest.raises(maghead.InputError, match=r"use gyro_unit='deg/s'"):
        maghead.ahrs(np.degrees(gyr), acc, None, t_s=t)


def test_a_stream_warns_once_when_a_sensor_check_fails():
    # maghead.Ahrs cannot hold its samples until the verdict: the check's verdict is a warning from the update
    # that brought it, once; the samples as recorded give none; sensor_checks=False gives none.
    gyr, acc, mag, t = hand_turned()
    chip = mag @ np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maghead.Ahrs(rate_hz=RATE_HZ).update_batch(gyr, acc, mag, t_s=t)
        maghead.Ahrs(rate_hz=RATE_HZ, mag_axes="y,x,-z").update_batch(gyr, acc, chip, t_s=t)
        maghead.Ahrs(rate_hz=RATE_HZ, sensor_checks=False).update_batch(gyr, acc, chip, t_s=t)
    s = maghead.Ahrs(rate_hz=RATE_HZ)
    with pytest.warns(maghead.MagAxesWarning, match=r"use mag_axes='y,x,-z'.*create the Ahrs again") as w:
        for i in range(len(t)):
            s.update(gyr[i], acc[i], chip[i], t_s=t[i])
    assert len(w) == 1
    with pytest.warns(maghead.GyroUnitWarning, match=r"use gyro_unit='deg/s'"):
        maghead.Ahrs(rate_hz=RATE_HZ).update_batch(np.degrees(gyr), acc, mag, t_s=t)
    assert issubclass(maghead.GyroUnitWarning, maghead.SensorCheckWarning)
    # The stream's numbers are those of the batch call with the checks off (a warning changes no result).
    a = maghead.ahrs(gyr, acc, chip, t_s=t, sensor_checks=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = maghead.Ahrs(rate_hz=RATE_HZ).update_batch(gyr, acc, chip, t_s=t)
    np.testing.assert_array_equal(a["q"], b["q"])


def test_plausibility_warnings_name_the_fix():
    # The CLI's hints (maghead/plausibility.hpp) as warnings, as heading() gives them: a board mounted z-up (its
    # readings the body's with y and z negated) runs upside down, and with the suggested sensor_axes the filter's
    # numbers are the body-axes ones exactly (negation is exact); an accelerometer reporting gravity is told apart by
    # the dip's sign at a site whose model inclination (about +64 deg) has the simulated dip's sign (+40 deg); a
    # field norm given in uT for data in nT is named.
    import warnings
    gyr, acc, mag, t = hand_turned()
    flip = np.array([1.0, -1.0, -1.0])
    site = dict(lat_deg=48.1, lon_deg=11.6, date=2026.0)
    for smooth in (False, True):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            base = maghead.ahrs(gyr, acc, mag, t_s=t, smooth=smooth)
            fixed = maghead.ahrs(gyr * flip, acc * flip, mag * flip, t_s=t, sensor_axes="x,-y,-z", smooth=smooth)
        np.testing.assert_array_equal(fixed["q"], base["q"])
        with pytest.warns(maghead.FrameWarning, match=r"roll is near 180 deg \(beyond \+/-90 deg\) on 100 % of "
                          r"the samples .*needs sensor_axes='x,-y,-z'; an accelerometer .* needs acc negated"):
            up = maghead.ahrs(gyr * flip, acc * flip, mag * flip, t_s=t, smooth=smooth)
        assert np.all(np.abs(up["roll_deg"]) > 90)
    with pytest.warns(maghead.FrameWarning, match="with the dip of the right sign: a board mounted z-up needs "
                                                  "sensor_axes='x,-y,-z'"):
        maghead.ahrs(gyr * flip, acc * flip, mag * flip, t_s=t, **site)
    with pytest.warns(maghead.FrameWarning, match=r"the mean dip is -4.* deg but the model's inclination at the "
                      r"site is \+6.*report gravity instead of specific force.*negate acc"):
        maghead.ahrs(gyr, -acc, mag, t_s=t, **site)
    with pytest.warns(maghead.FieldUnitWarning, match=r"~1000x field_norm \(45\): the data look like nT .*flag "
                                                      r"mag_norm"):
        maghead.ahrs(gyr, acc, mag * 1000, t_s=t, field_norm=F_uT)


def test_a_stream_warns_the_plausibility_hints_once_over_its_first_two_minutes():
    # maghead.Ahrs has no end to wait for: the hints of ahrs() over the stream's first 120 s, once, from the update
    # that completes them (one-by-one and in batches alike); the body-axes stream gives none.
    import warnings
    gyr, acc, mag, t = hand_turned(130.0)
    flip = np.array([1.0, -1.0, -1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maghead.Ahrs(rate_hz=RATE_HZ).update_batch(gyr, acc, mag, t_s=t)
    window = int(120.0 * RATE_HZ)  # the update whose interval completes 120 s
    s = maghead.Ahrs(rate_hz=RATE_HZ)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s.update_batch(gyr[:window] * flip, acc[:window] * flip, mag[:window] * flip, t_s=t[:window])
    with pytest.warns(maghead.FrameWarning, match=r"needs sensor_axes='x,-y,-z'.* \(over the stream's first two "
                                                  r"minutes\)") as w:
        s.update_batch(gyr[window:] * flip, acc[window:] * flip, mag[window:] * flip, t_s=t[window:])
    assert len(w) == 1 and w[0].filename == __file__
    one = maghead.Ahrs(rate_hz=RATE_HZ, field_norm=F_uT)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        for i in range(len(t)):
            one.update(gyr[i], acc[i], mag[i] * 1000)
    assert [x.category for x in w] == [maghead.FieldUnitWarning], [str(x.message) for x in w]
    assert "~1000x field_norm (45)" in str(w[0].message) and w[0].filename == __file__


def _yaw_tilt(yaw_deg, tilt_deg, tilt_axis):
    """q (4,) = tilt about a horizontal earth axis times a turn about the vertical (Hamilton, scalar first)."""
    a, b = np.radians(yaw_deg) / 2, np.radians(tilt_deg) / 2
    u = np.asarray(tilt_axis, float) / np.linalg.norm(tilt_axis)
    w1, v1, w2, v2 = np.cos(b), np.sin(b) * u, np.cos(a), np.array([0.0, 0.0, np.sin(a)])
    return np.r_[w1 * w2 - v1 @ v2, w1 * v2 + w2 * v1 + np.cross(v1, v2)]


def _qmul(p, q):
    return np.r_[p[0] * q[0] - p[1:] @ q[1:], p[0] * q[1:] + q[0] * p[1:] + np.cross(p[1:], q[1:])]


def test_orientation_error_is_broads_metric():
    # Analytic cases: q_est = d q_ref with d a tilt of b about a horizontal axis after a turn of a about the vertical
    # gives heading |a| (signed a), inclination b, total 2 acos(cos(a/2) cos(b/2)); either quaternion's sign and
    # norm do not matter; a missing row is NaN.
    rng = np.random.default_rng(4)
    q_ref = rng.normal(size=(6, 4))
    q_ref /= np.linalg.norm(q_ref, axis=1)[:, None]
    a = np.array([3.0, -3.0, 40.0, -170.0, 0.0, 10.0])
    b = np.array([0.0, 1.0, 5.0, 2.0, 7.0, 0.0])
    q_est = np.array([_qmul(_yaw_tilt(a[i], b[i], [1.0, -2.0, 0.0]), q_ref[i]) for i in range(6)])
    q_est[1] *= -3.0  # sign and scale
    q_est[5] *= 1e300  # normalised without overflow
    e = maghead.orientation_error(q_est, q_ref)
    tol = 1e-9  # degrees: double-precision trigonometry
    # 2 acos(x) near x = 1: a rounding error of a few ulps (4e-16) in x is 2 sqrt(2 * 4e-16) rad = 3.2e-6 deg.
    acos_tol = np.degrees(2 * np.sqrt(2 * 4e-16))
    np.testing.assert_allclose(e["heading_signed_deg"], a, atol=tol)
    np.testing.assert_allclose(e["heading_deg"], np.abs(a), atol=tol)
    np.testing.assert_allclose(e["inclination_deg"], b, atol=acos_tol)
    total = np.degrees(2 * np.arccos(np.cos(np.radians(a) / 2) * np.cos(np.radians(b) / 2)))
    np.testing.assert_allclose(e["total_deg"], total, atol=acos_tol)
    q_ref[2] = np.nan
    q_est[3] = 0.0
    e = maghead.orientation_error(q_est, q_ref)
    assert np.isnan(e["heading_deg"][[2, 3]]).all() and np.isfinite(e["heading_deg"][[0, 1, 4, 5]]).all()
    with pytest.raises(maghead.InputError, match=r"q_ref: expected an array of shape \(N, 4\)"):
        maghead.orientation_error(q_est, q_ref[:, :3])
    with pytest.raises(maghead.InputError, match="q_ref: 5 rows, q_est has 6"):
        maghead.orientation_error(q_est, q_ref[:5])


def test_nav_from_enu_sensor_and_the_filter_against_its_truth():
    # A level FLU sensor (x forward, y left, z up) whose x points east: q_enu_s is the identity, and the body
    # (FRD: sensor x, -y, -z) has heading 90 deg: q_n_b = a turn of +90 deg about down. A missing row stays NaN.
    q = maghead.nav_from_enu_sensor(np.array([[1.0, 0, 0, 0], [np.nan] * 4]), "x,-y,-z")
    np.testing.assert_allclose(q[0], [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-15)
    assert np.isnan(q[1]).all()
    with pytest.raises(maghead.InputError, match="sensor axes"):
        maghead.nav_from_enu_sensor(np.array([[1.0, 0, 0, 0]]), "x,x,z")
    # The filter on the hand-turned board against the simulation's own attitude, through the ENU round trip: after
    # convergence, heading and inclination errors within the bounds derived for the turn before its horizontal bias
    # is learned (kHeadingEarlyTol_deg, kTiltEarlyTol_deg: the same bias, rates of the same size).
    gyr, acc, mag, t = hand_turned()
    o = maghead.ahrs(gyr, acc, mag, t_s=t, declination_deg=D_deg)
    r, p, y = 0.4 * np.sin(0.7 * t), 0.3 * np.sin(0.45 * t), 0.2 * t  # M_N carries the declination: y is true
    cr, sr, cp, sp, cy, sy = np.cos(r / 2), np.sin(r / 2), np.cos(p / 2), np.sin(p / 2), np.cos(y / 2), np.sin(y / 2)
    q_n_b = np.column_stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                             cr * cp * sy - sr * sp * cy])  # yaw-pitch-roll, Groves (2.22)
    # The same truth as an ENU reference of the FRD sensor (q_enu_b = q_enu_ned q_n_b), converted back.
    q_enu_ned = np.array([0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0])  # swaps x and y, flips z: 180 deg about (1, 1, 0)
    q_enu = np.array([_qmul(q_enu_ned, q) for q in q_n_b])
    back = maghead.nav_from_enu_sensor(q_enu, "x,y,z")
    np.testing.assert_allclose(np.abs(np.sum(back * q_n_b, axis=1)), 1.0, atol=1e-12)
    e = maghead.orientation_error(o["q"], back)
    late = t > kConvergedAfter_s
    assert np.max(e["heading_deg"][late]) < kHeadingEarlyTol_deg
    assert np.max(e["inclination_deg"][late]) < kTiltEarlyTol_deg
