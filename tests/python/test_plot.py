"""maghead.plot: every kind rendered to PNG and SVG (valid files of the requested size, data drawn in every axes,
labels with units in the SVG text), bad input raising InputError, the command line exiting 2, and a 1-million-
sample heading plot under 5 s."""
import json
import struct
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import maghead

mpl = pytest.importorskip("matplotlib")
mpl.use("Agg")
import maghead.plot as mp  # noqa: E402

from simulate import body_readings, field_ned, random_attitudes  # noqa: E402

DPI = 50  # small files, fast tests; the pixel size is figsize * DPI


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG file"
    w, h = struct.unpack(">II", data[16:24])
    return w, h


def axes_with_data(fig):
    """Every axes must have something drawn from data (lines with points, collections, patches or images)."""
    for ax in fig.axes:
        if ax.get_label() == "<colorbar>":
            continue
        drawn = sum(len(l.get_xdata()) for l in ax.lines) + len(ax.collections) + len(ax.patches) + len(ax.images)
        assert drawn > 0, f"empty axes: {ax.get_title()!r} {ax.get_ylabel()!r}"


def render(fig, tmp_path, name, units):
    axes_with_data(fig)
    png, svg = tmp_path / f"{name}.png", tmp_path / f"{name}.svg"
    mp.save(fig, png, dpi=DPI)
    mp.save(fig, svg)
    w, h = fig.get_size_inches() * DPI
    assert png_size(png) == (round(w), round(h))
    root = ET.parse(svg).getroot()
    text = " ".join(t for t in root.itertext())
    for u in units:
        assert u in text, f"{name}: no '{u}' in the SVG text"
    # Not blank: a PNG of a drawn figure is far larger than one of a uniform image of the same size.
    assert png.stat().st_size > 5000


@pytest.fixture(scope="module")
def recording():
    rng = np.random.default_rng(0)
    u = rng.normal(size=(1500, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return (48 * u) @ np.diag([1.05, 0.97, 1.0]).T + [9, -4, 2.5] + rng.normal(0, 0.1, u.shape)


def test_calibration(tmp_path, recording):
    render(mp.calibration(recording, field_magnitude=48), tmp_path, "cal", ["(uT, sensor axes)", "uT)", "(deg)"])
    cal = maghead.calibrate(recording, field_magnitude=48)
    cal.save(tmp_path / "c.json")
    render(mp.calibration(recording, tmp_path / "c.json"), tmp_path, "cal2", ["uT"])
    # A refusal: rotation about the vertical only; the reason is in the title.
    yaw = np.radians(np.linspace(0, 720, 600))
    flat = np.column_stack([20 * np.cos(yaw), -20 * np.sin(yaw), np.full_like(yaw, 44.0)])
    fig = mp.calibration(flat)
    assert "refused" in fig._suptitle.get_text()
    render(fig, tmp_path, "refused", ["refused"])


def test_calibration_with_the_accelerometer(tmp_path):
    # A hand-turned magnetometer of a chip whose axes are the MPU-9250's (sensor x, y, z = its y, x, -z), with the
    # accelerometer: the dip against heading is drawn, raw and corrected, with the library's spreads; the wrong
    # axes spread the dip over tens of degrees and the panel names the mapping that keeps it steady.
    rng = np.random.default_rng(4)
    roll, pitch, yaw = random_attitudes(2000, rng, 80)
    m, f = body_readings(roll, pitch, yaw, field_ned(48, 2, 64))
    chip = m[:, [1, 0, 2]] * [1, 1, -1] + [9, -4, 2.5] + rng.normal(0, 0.1, m.shape)
    with pytest.warns(maghead.MagAxesWarning):
        fig = mp.calibration(chip, acc=f)
    dip = [ax for ax in fig.axes if ax.get_ylabel().startswith("dip")]
    assert len(dip) == 1 and "mag_axes='y,x,-z'" in dip[0].get_title()
    assert "spread" in dip[0].get_legend().get_texts()[1].get_text()
    render(fig, tmp_path, "cal_acc", ["dip", "(deg)", "uT"])
    fig = mp.calibration(chip, acc=f, mag_axes="y,x,-z")
    dip = [ax for ax in fig.axes if ax.get_ylabel().startswith("dip")][0]
    corrected = dip.lines[1].get_ydata()
    assert np.ptp(corrected) < 2.0 and np.median(corrected) == pytest.approx(64, abs=0.5)  # the field's dip
    assert "mag_axes" not in dip.get_title()
    with pytest.raises(maghead.InputError, match="acc: expected an array of shape"):
        mp.calibration(chip, acc=f[:10])
    # From a CSV with ax, ay, az (the command line too).
    rec = tmp_path / "chip.csv"
    np.savetxt(rec, np.column_stack([chip, f]), delimiter=",", header="mx,my,mz,ax,ay,az", comments="")
    r = run_cli("calibration", "--input", rec, "--mag-axes", "y,x,-z", "-o", tmp_path / "c.svg")
    assert r.returncode == 0, r.stderr
    assert "dip: field below the level plane" in (tmp_path / "c.svg").read_text()
    # A logger's column names (x-io's) are found as the CLI finds them, without --columns.
    xio = tmp_path / "xio.csv"
    np.savetxt(xio, np.column_stack([chip, f / 9.80665]), delimiter=",", comments="",
               header="Magnetometer X (uT),Magnetometer Y (uT),Magnetometer Z (uT),Accelerometer X (g),"
                      "Accelerometer Y (g),Accelerometer Z (g)")
    r = run_cli("calibration", "--input", xio, "--mag-axes", "y,x,-z", "-o", tmp_path / "x.svg")
    assert r.returncode == 0, r.stderr
    assert "dip: field below the level plane" in (tmp_path / "x.svg").read_text()
    c = mp.read_csv(xio, required=("mx", "my", "mz"), optional=("ax", "ay", "az"), recognise=True)
    assert sorted(c) == ["ax", "ay", "az", "mx", "my", "mz"] and np.array_equal(c["mx"], chip[:, 0])


def test_heading(tmp_path):
    rng = np.random.default_rng(1)
    roll, pitch, yaw = random_attitudes(3000, rng, 20)
    m, f = body_readings(roll, pitch, np.sort(yaw), field_ned(48, 2, 64))
    m[1000:1100] *= 1.3
    h = maghead.heading(m, f, t_s=np.arange(3000) * 0.01, field_norm=48)
    fig = mp.heading(h, reference_heading_deg=np.degrees(np.sort(yaw)))
    render(fig, tmp_path, "heading", ["(deg", "(uT)", "time (s)"])
    assert any("norm" in t.get_text() for t in fig.axes[0].get_legend().get_texts())


def heading_csv(path, h):
    names = maghead.flag_names
    with open(path, "w") as f:
        f.write("t_s,roll_deg,pitch_deg,magnetic_heading_deg,true_heading_deg,declination_deg,horizontal_field,"
                "field_norm,dip_deg,flags\n")
        for i in range(len(h["flags"])):
            vals = [h[k][i] for k in ("t_s", "roll_deg", "pitch_deg", "magnetic_heading_deg", "true_heading_deg",
                                      "declination_deg", "horizontal_field", "field_norm", "dip_deg")]
            f.write(",".join(f"{v:.6f}" for v in vals) + "," + "|".join(names(h["flags"][i])) + "\n")


def test_heading_from_the_cli_file(tmp_path):
    rng = np.random.default_rng(2)
    roll, pitch, yaw = random_attitudes(500, rng, 20)
    m, f = body_readings(roll, pitch, yaw, field_ned(48, 2, 64))
    m[100:120] *= 1.5
    h = maghead.heading(m, f, t_s=np.arange(500) * 0.1, field_norm=48)
    heading_csv(tmp_path / "h.csv", h)
    fig = mp.heading(tmp_path / "h.csv")
    render(fig, tmp_path, "heading_csv", ["(deg", "time (s)"])
    assert any("norm (20)" in t.get_text() for t in fig.axes[0].get_legend().get_texts())


def test_ahrs_columns(tmp_path):
    # The AHRS CLI's columns (issue 11), written here from a known trajectory with a known sigma.
    n = 2000
    t = np.arange(n) * 0.01
    cols = {"t_s": t, "roll_deg": 5 * np.sin(t), "pitch_deg": 3 * np.cos(t), "magnetic_heading_deg": (20 * t) % 360,
            "true_heading_deg": (20 * t + 3) % 360, "declination_deg": np.full(n, 3.0),
            "heading_sigma_deg": np.full(n, 1.5), "inclination_sigma_deg": np.full(n, 0.3),
            "q_w": np.ones(n), "q_x": np.zeros(n), "q_y": np.zeros(n), "q_z": np.zeros(n),
            "gyro_bias_x_rad_s": np.full(n, 1e-3), "gyro_bias_y_rad_s": np.full(n, -2e-3),
            "gyro_bias_z_rad_s": np.full(n, 5e-4)}
    flags = np.where((t > 5) & (t < 8), "mag_rejected|mag_norm", np.where(t < 3, "init", ""))
    with open(tmp_path / "a.csv", "w") as f:
        f.write(",".join(cols) + ",flags\n")
        for i in range(n):
            f.write(",".join(f"{cols[k][i]:.6f}" for k in cols) + f",{flags[i]}\n")
    fig = mp.ahrs(tmp_path / "a.csv")
    render(fig, tmp_path, "ahrs", ["roll (deg)", "(deg/s, body)", "mag_rejected"])
    # Against a reference 1 deg off the estimate (sigma 1.5): an error panel, RMSE 1 deg, all within 2 sigma.
    ref = {"true_heading_deg": (cols["true_heading_deg"] - 1.0) % 360}
    ref["true_heading_deg"][:10] = np.nan  # lost reference samples are left out
    fig = mp.ahrs(tmp_path / "a.csv", reference=ref)
    assert len(fig.axes) == 6
    render(fig, tmp_path, "ahrs_error", ["heading error (deg)", "RMSE 1.00 deg, 100 % within 2 sigma"])
    # A quaternion reference: BROAD's metric against the CSV's q (the identity). The reference turned 2 deg about
    # down and tilted 0.5 deg about north: heading error -2 deg (the estimate's heading the smaller), inclination
    # 0.5 deg; the figures over the movement samples only (here the second half, the first half's reference 5 deg
    # off does not count).
    a, b = np.radians(2.0) / 2, np.radians(0.5) / 2
    q_ref = np.tile([np.cos(b) * np.cos(a), np.sin(b) * np.cos(a), -np.sin(b) * np.sin(a), np.cos(b) * np.sin(a)],
                    (n, 1))  # tilt(b about north) * yaw(2a about down)
    q_ref[: n // 2] = [np.cos(np.radians(2.5)), 0, 0, np.sin(np.radians(2.5))]
    fig = mp.ahrs(tmp_path / "a.csv", reference={"q": q_ref}, movement=t >= t[n // 2])
    render(fig, tmp_path, "ahrs_metric", [f"BROAD's metric, over {n // 2} movement samples): RMSE 2.00 deg, 100 % "
                                          "within 2 sigma; inclination RMSE 0.50 deg"])
    with pytest.raises(maghead.InputError, match="movement: expected 2000 values"):
        mp.ahrs(tmp_path / "a.csv", reference={"q": q_ref}, movement=np.ones(3, bool))
    with pytest.raises(maghead.InputError, match=r"reference q: expected an array of shape \(N, 4\)"):
        mp.ahrs(tmp_path / "a.csv", reference={"q": q_ref[:, :3]})


def test_ahrs_command_line_takes_the_truth_of_a_simulated_log(tmp_path):
    # The plot's command line on an AHRS output that carries maghead simulate's ref_q_* columns (here written from
    # maghead.simulate and maghead.ahrs as the CLI writes them): the error panel is BROAD's metric against them,
    # and the figures in its title are those of maghead.orientation_error over the same rows.
    s = maghead.simulate("turns", duration_s=40)
    out = maghead.ahrs(s["gyr"], s["acc"], s["mag"], t_s=s["t_s"], declination_deg=10)
    cols = {k: out[k] for k in ("t_s", "roll_deg", "pitch_deg", "true_heading_deg", "heading_sigma_deg",
                                "inclination_sigma_deg", "gyro_bias_x_rad_s", "gyro_bias_y_rad_s",
                                "gyro_bias_z_rad_s")}
    for i, k in enumerate(("q_w", "q_x", "q_y", "q_z")):
        cols[k] = out["q"][:, i]
        cols["ref_" + k] = s["q"][:, i]
    with open(tmp_path / "est.csv", "w") as f:
        f.write(",".join(cols) + ",flags\n")
        for i in range(len(s["t_s"])):
            f.write(",".join(repr(float(cols[k][i])) for k in cols) + ",\n")
    e = maghead.orientation_error(out["q"], s["q"])["heading_deg"]
    svg = tmp_path / "est.svg"
    assert mp.main(["ahrs", "--input", str(tmp_path / "est.csv"), "-o", str(svg)]) == 0
    text = " ".join(ET.parse(svg).getroot().itertext())
    assert f"RMSE {np.sqrt(np.mean(e ** 2)):.2f} deg" in text and "BROAD's metric" in text
    # --reference names another file; one without the columns is refused.
    assert mp.main(["ahrs", "--input", str(tmp_path / "est.csv"), "--reference", str(tmp_path / "est.csv"),
                    "-o", str(svg)]) == 0
    (tmp_path / "bad.csv").write_text("t_s\n0\n")
    assert mp.main(["ahrs", "--input", str(tmp_path / "est.csv"), "--reference", str(tmp_path / "bad.csv"),
                    "-o", str(svg)]) == 2


def test_field_map(tmp_path):
    fig = mp.field_map("D", date=2026.5, step_deg=5, point=(48.85, 2.35))
    render(fig, tmp_path, "map", ["latitude (deg", "longitude (deg", "(deg, + east)", "blackout", "2000 nT"])
    fig = mp.field_map("F", date=2026.5, step_deg=10)
    render(fig, tmp_path, "map_f", ["(nT)"])


def test_field_map_from_a_grid_file(tmp_path):
    lat = np.arange(-80, 81, 10.0)
    lon = np.arange(-180, 181, 20.0)
    r = maghead.field(lat[:, None], lon[None, :], 0, 2026.5)
    with open(tmp_path / "g.csv", "w") as f:
        f.write("lat_deg,lon_deg,D_deg,H_nT\n")
        for i, la in enumerate(lat):
            for k, lo in enumerate(lon):
                f.write(f"{la},{lo},{r['D_deg'][i, k]},{r['H_nT'][i, k]}\n")
    render(mp.field_map(grid=tmp_path / "g.csv"), tmp_path, "grid", ["(deg, + east)"])


def test_budget_and_deviation(tmp_path, examples_dir):
    s = examples_dir / "budget_example_6_1.json"
    fig = mp.budget(s, monte_carlo=5000)
    render(fig, tmp_path, "budget", ["(deg, estimate - truth)", "(1/deg)", "anomaly"])
    b = maghead.budget(s)
    render(mp.budget(b), tmp_path, "budget_dict", ["(deg"])
    render(mp.deviation(s), tmp_path, "deviation", ["(deg, clockwise from north)", "(deg)"])


def test_bad_input(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("mx,my\n1,2\n")
    with pytest.raises(maghead.InputError, match=r"x\.csv: missing required column\(s\) mz"):
        mp.calibration(p)
    c = tmp_path / "bad.json"
    c.write_text(json.dumps({"hard_iron": [0, 0, 0], "soft_iron": [[1, 0, 0], [0, 1, 0]]}))
    with pytest.raises(maghead.InputError, match="soft_iron"):
        mp.calibration(np.ones((100, 3)), c)
    with pytest.raises(maghead.InputError, match="true_heading_deg"):
        mp.heading({"flags": np.zeros(3, np.uint32)})
    with pytest.raises(maghead.InputError, match="element"):
        mp.field_map("Q")
    with pytest.raises(maghead.InputError, match=".png, .svg or .pdf"):
        mp.save(mp.deviation({"attitude_deg": {"yaw": 0}, "earth_field": {"magnitude_uT": 50, "declination_deg": 0,
                                                                          "dip_deg": 60},
                              "hard_iron_body_uT": [1, 0, 0]}), tmp_path / "x.gif")


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "maghead.plot", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def test_command_line(tmp_path, examples_dir, recording):
    out = tmp_path / "b.svg"
    r = run_cli("budget", examples_dir / "budget_example_6_1.json", "--monte-carlo", 2000, "-o", out)
    assert r.returncode == 0, r.stderr
    assert "anomaly" in out.read_text()
    rec = tmp_path / "rec.csv"
    np.savetxt(rec, recording, delimiter=",", header="mx,my,mz", comments="")
    r = run_cli("calibration", "--input", rec, "-o", tmp_path / "c.png")
    assert r.returncode == 0, r.stderr
    assert png_size(tmp_path / "c.png")[0] > 100
    bad = tmp_path / "bad.csv"
    bad.write_text("mx,my\n1,2\n")
    r = run_cli("calibration", "--input", bad, "-o", tmp_path / "x.png")
    assert r.returncode == 2 and "missing required column(s) mz" in r.stderr
    c = tmp_path / "bad.json"
    c.write_text(json.dumps({"hard_iron": [0, 0], "soft_iron": np.eye(3).tolist()}))
    r = run_cli("calibration", "--input", rec, "--calibration", c, "-o", tmp_path / "x.png")
    assert r.returncode == 2 and "hard_iron" in r.stderr
    r = run_cli("calibration", "--input", rec, "--columns", "mx", "-o", tmp_path / "x.png")
    assert r.returncode == 2 and "--columns: entry 'mx' is not of the form name=Header Name" in r.stderr
    r = run_cli("field-map", "--element", "Q", "-o", tmp_path / "m.png")
    assert r.returncode == 2 and "element" in r.stderr
    r = run_cli("heading", "-o", tmp_path / "m.png")  # --input missing: argparse's usage error, also exit 2
    assert r.returncode == 2


def test_a_million_samples_render_in_under_5_s(tmp_path):
    n = 1_000_000
    yaw = np.linspace(0, 20 * np.pi, n)
    m = np.column_stack([20 * np.cos(yaw), -20 * np.sin(yaw), np.full(n, 40.0)])
    m[300000:310000] *= 1.3
    f = np.tile([0.0, 0.0, -9.81], (n, 1))
    h = maghead.heading(m, f, t_s=np.arange(n) * 0.01, field_norm=float(np.hypot(20, 40)))
    t0 = time.perf_counter()
    fig = mp.heading(h)
    mp.save(fig, tmp_path / "big.png", dpi=DPI)
    elapsed = time.perf_counter() - t0
    assert elapsed < 5.0, f"{elapsed:.1f} s"
    assert "decimated for display" in fig._suptitle.get_text()
