#!/usr/bin/env python3
"""Regenerates the pictures of docs/images/ (`make images`) from the shared recordings and the examples.

  calibration_fusion.png     the x-io Fusion log (../shared/data/fusion_sensor_data.csv): its ellipsoid fit is
                             refused, the sphere the data support is drawn with the dip against heading (the
                             log's accelerometer), which shows the sphere poor
  heading_broad_magnet.png   BROAD trial 30 (a magnet near the course) with its flags and the optical reference
  ahrs_broad_magnet.png      BROAD trial 36 (a magnet attached to the board from ~40 s to ~100 s) through the
                             AHRS in real time, its heading error against the optical reference and its sigma
  ahrs_simulated_magnet.png  maghead.simulate's tour with a 18 uT magnet attached from 45 to 75 s (the coning), through
                             the AHRS in real time against the simulation's truth
  declination_map.png        WMM2025 declination, 2026.0, with Berlin marked
  budget_example_6_1.png     the error budget of Groves Example 6.1 with its Monte Carlo
  deviation_example_6_1.png  Example 6.1's yaw sweep and the fitted deviation curve

Pictures whose source is missing (no ../shared) are skipped with a message. Usage:
  PYTHONPATH=build/python /usr/bin/python3 tools/images/make_images.py [SHARED_DIR] [OUT_DIR]
"""
import os
import sys

import numpy as np

import matplotlib

matplotlib.use("Agg")
import maghead  # noqa: E402
import maghead.plot as mp  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SHARED = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(ROOT), "shared")
OUT = sys.argv[2] if len(sys.argv) > 2 else os.path.join(ROOT, "docs", "images")
DPI = 90


def save(fig, name):
    path = os.path.join(OUT, name)
    mp.save(fig, path, dpi=DPI)
    print(f"wrote {os.path.relpath(path, ROOT)}")


def fusion():
    path = os.path.join(SHARED, "data", "fusion_sensor_data.csv")
    if not os.path.exists(path):
        print(f"skipped calibration_fusion.png: {path} not found")
        return
    names = ("Magnetometer X (uT)", "Magnetometer Y (uT)", "Magnetometer Z (uT)", "Accelerometer X (g)",
             "Accelerometer Y (g)", "Accelerometer Z (g)")
    c = mp.read_csv(path, required=names)
    mag = np.column_stack([c[n] for n in names[:3]])
    acc = np.column_stack([c[n] for n in names[3:]])
    model, title = None, None
    try:
        maghead.calibrate(mag, acc)
    except maghead.CalibrationRefused as e:
        model = e.suggested_model or "sphere"
        cal = maghead.calibrate(mag, acc, model=model, accept_poor=True)
        title = (f"x-io Fusion log: ellipsoid refused ({e.reason}); {model} fit: hard iron "
                 f"({', '.join(f'{x:.2f}' for x in cal.hard_iron)}) uT, F {cal.field_magnitude:.1f} uT, residual RMS "
                 f"{cal.residual_rms:.2f} uT" + (f"; POOR: {cal.reason}" if cal.status == "poor" else ""))
    keep = np.ones(len(mag), bool)
    keep[1:] = np.any(mag[1:] != mag[:-1], axis=1)  # the held 20 Hz values, as calibrate drops them
    save(mp.calibration(mag[keep], acc=acc[keep], model=model, accept_poor=True, title=title),
         "calibration_fusion.png")


def broad():
    path = os.path.join(SHARED, "data", "broad", "30_disturbed_stationary_magnet_C.csv")
    if not os.path.exists(path):
        print(f"skipped heading_broad_magnet.png: {path} not found")
        return
    cols = ("t_s", "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2", "mag_x_uT", "mag_y_uT", "mag_z_uT", "opt_qw", "opt_qx",
            "opt_qy", "opt_qz")
    c = mp.read_csv(path, required=cols)
    acc = np.column_stack([c["acc_x_m_s2"], c["acc_y_m_s2"], c["acc_z_m_s2"]])
    mag = np.column_stack([c["mag_x_uT"], c["mag_y_uT"], c["mag_z_uT"]])
    # Sensor z up at rest (the accelerometer reads +g on z): FLU, spec x,-y,-z (tools/validate_broad). The
    # reference's north is magnetic north (data README): no declination. Reference heading of sensor x in ENU.
    w, x, y, z = (c[k] for k in ("opt_qw", "opt_qx", "opt_qy", "opt_qz"))
    ref = np.degrees(np.arctan2(1 - 2 * (y * y + z * z), 2 * (x * y + w * z))) % 360
    h = maghead.heading(mag, acc, sensor_axes="x,-y,-z", t_s=c["t_s"])
    save(mp.heading(h, reference_heading_deg=ref, title="BROAD trial 30 (stationary magnet), accelerometer levelling"),
         "heading_broad_magnet.png")


def broad_ahrs():
    path = os.path.join(SHARED, "data", "broad", "36_disturbed_attached_magnet_5cm.csv")
    if not os.path.exists(path):
        print(f"skipped ahrs_broad_magnet.png: {path} not found")
        return
    cols = ("t_s", "gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s", "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2",
            "mag_x_uT", "mag_y_uT", "mag_z_uT", "opt_qw", "opt_qx", "opt_qy", "opt_qz", "movement")
    c = mp.read_csv(path, required=cols)
    def triple(name, unit):
        return np.column_stack([c[f"{name}_{axis}_{unit}"] for axis in "xyz"])

    a = maghead.ahrs(triple("gyr", "rad_s"), triple("acc", "m_s2"), triple("mag", "uT"), t_s=c["t_s"],
                     sensor_axes="x,-y,-z")
    # The reference (sensor to ENU, magnetic north: no declination) as q_n_b of the body FRD (sensor x,-y,-z); the
    # error panel is then BROAD's metric over the movement samples, the figures of docs/ahrs.md's table.
    q_ref = maghead.nav_from_enu_sensor(np.column_stack([c[k] for k in ("opt_qw", "opt_qx", "opt_qy", "opt_qz")]),
                                        "x,-y,-z")
    save(mp.ahrs(a, t_s=c["t_s"], reference={"q": q_ref}, movement=c["movement"] == 1,
                 title="BROAD trial 36 (magnet attached ~40-100 s), real time"),
         "ahrs_broad_magnet.png")


def simulated():
    s = maghead.simulate(magnet_uT=(15, 0, -10), disturbance_s=(45, 75))
    a = maghead.ahrs(s["gyr"], s["acc"], s["mag"], t_s=s["t_s"], declination_deg=s["declination_deg"])
    save(mp.ahrs(a, reference={"q": s["q"]},
                 title="maghead.simulate: the tour, a magnet attached 45-75 s (during the coning), real time"),
         "ahrs_simulated_magnet.png")


def examples():
    simulated()
    save(mp.field_map("D", date=2026.0, point=(52.51, 13.32)), "declination_map.png")
    s = os.path.join(ROOT, "examples", "scenarios", "budget_example_6_1.json")
    save(mp.budget(s, monte_carlo=100000, seed=1, title="Groves Example 6.1: heading error budget"),
         "budget_example_6_1.png")
    save(mp.deviation(s, title="Groves Example 6.1: deviation over a yaw sweep"), "deviation_example_6_1.png")


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    fusion()
    broad()
    broad_ahrs()
    examples()
