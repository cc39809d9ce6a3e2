"""maghead.plot: the figures people look at instead of reading numbers (matplotlib, no display needed).

Each function returns a ``matplotlib.figure.Figure`` (made without pyplot: no global state, any backend) and takes
the objects of the maghead package or the files the CLI writes:

  calibration(mag, cal=None)        raw and corrected samples in three projections with the fitted sphere, residual
                                    histogram, coverage of the sphere of directions (the 100 equal-area cells)
  heading(result, ...)              true heading against time with the flagged samples shaded by reason, field
                                    norm and dip against their references, optional reference heading and error
  ahrs(result, ...)                 roll, pitch, heading with 2-sigma bands, rejection flags, gyro bias
  field_map(element="D", ...)       world map of an element (default declination) with contours, the zero line,
                                    blackout and caution zones, an optional point
  budget(b, samples=None)           per-source contributions and the Monte Carlo histogram with the linearised sigma
  deviation(b)                      a yaw sweep's deviation against heading with the fitted A..E curve

Command line: ``python3 -m maghead.plot KIND ... -o FILE.png|svg|pdf`` (``--help`` per kind). Bad input raises
maghead.InputError (the command line prints it and exits 2).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import textwrap

import numpy as np

import maghead
from maghead import InputError

try:
    import matplotlib
    from matplotlib.figure import Figure
except ImportError as e:  # pragma: no cover - the package works without matplotlib, plots do not
    raise ImportError("maghead.plot needs matplotlib (Debian: python3-matplotlib)") from e

__all__ = ["calibration", "heading", "ahrs", "field_map", "budget", "deviation", "save", "read_csv",
           "MAX_POINTS"]

#: Time series longer than this are decimated for display (the figure says so).
MAX_POINTS = 20000
_FLAG_COLOURS = {"norm": "tab:red", "dip": "tab:orange", "tilt": "tab:purple", "weak_h": "tab:brown",
                 "stale": "tab:gray", "bad_row": "black"}


# ---------------------------------------------------------------------------------------------------------------
# input

def read_csv(path, required=(), optional=(), recognise=False) -> dict:
    """Columns of a CSV file (the CLI's outputs): numeric columns as float arrays (empty cells NaN), ``flags`` and
    other text columns as arrays of str. InputError names the file and the missing column or bad line.
    recognise: the sensor columns (mx, my, mz, ax, ay, az, gx, gy, gz, t_s) that the header lacks by name are found
    as the CLI finds them, by the names loggers give them ("Magnetometer X (uT)", "acc_x_m_s2"); the result is keyed
    by role."""
    p = os.fspath(path)
    try:
        f = open(p, newline="", encoding="utf-8")
    except OSError as e:
        raise InputError(f"{p}: cannot open ({e.strerror})") from None
    with f:
        rows = csv.reader(f)
        try:
            header = next(rows)
        except StopIteration:
            raise InputError(f"{p}: empty file (no header line)") from None
        col_of = {c: c for c in list(required) + list(optional) if c in header}
        if recognise:
            lacking = [c for c in list(required) + list(optional) if c not in header]
            col_of.update(dict(maghead._core.recognise_columns(header, lacking)))
        missing = [c for c in required if c not in col_of]
        if missing:
            raise InputError(f"{p}: missing required column(s) {', '.join(missing)}")
        wanted = [c for c in list(required) + list(optional) if c in col_of]
        idx = [header.index(col_of[c]) for c in wanted]
        data = [[] for _ in wanted]
        for line, row in enumerate(rows, start=2):
            if len(row) != len(header):
                raise InputError(f"{p}:{line}: {len(row)} fields, the header has {len(header)}")
            for k, i in enumerate(idx):
                data[k].append(row[i])
    out = {}
    for name, values in zip(wanted, data):
        if name == "flags":
            out[name] = np.array(values, dtype=str)
            continue
        try:
            out[name] = np.array([float(v) if v != "" else np.nan for v in values])
        except ValueError:
            bad = next(i for i, v in enumerate(values) if v != "" and not _is_float(v))
            raise InputError(f"{p}:{bad + 2}: column '{name}': not a number ('{values[bad]}')") from None
    return out


def _is_float(v):
    try:
        float(v)
        return True
    except ValueError:
        return False


def _flag_masks(flags, names) -> dict:
    """Masks of each named flag, from uint32 bits (the package) or 'norm|dip' text (the CLI's column)."""
    f = np.asarray(flags)
    if f.dtype.kind in "iu":
        return {n: (f & bit) != 0 for n, bit in names.items()}
    parts = np.char.split(f.astype(str), "|") if f.size else f
    return {n: np.array([n in p for p in parts], dtype=bool) for n in names}


def _decimate(n: int):
    """Index step for at most MAX_POINTS points."""
    return max(1, int(math.ceil(n / MAX_POINTS)))


def _any_in_bins(mask, step):
    """For decimated shading: whether any sample of each bin of `step` is set (a flagged sample is never lost)."""
    if step == 1:
        return mask
    n = len(mask) // step * step
    head = mask[:n].reshape(-1, step).any(axis=1)
    return np.concatenate([head, [mask[n:].any()]]) if n < len(mask) else head


def _shade(ax, t, mask, colour, label):
    if mask.any():
        ax.fill_between(t, 0, 1, where=mask, transform=ax.get_xaxis_transform(), color=colour, alpha=0.25,
                        step="mid", linewidth=0, label=label)


def _figure(figsize):
    fig = Figure(figsize=figsize, layout="constrained")
    return fig


# ---------------------------------------------------------------------------------------------------------------
# calibration

def _sphere_cells(v):
    """Hits of the 100 equal-area cells (10 bands of equal height in z times 10 longitude sectors), as calibrate
    counts them: a (10, 10) bool array, bands from z = -1 (row 0) to z = +1."""
    n = np.linalg.norm(v, axis=1)
    u = v[n > 0] / n[n > 0, None]
    band = np.clip(((u[:, 2] + 1) / 2 * 10).astype(int), 0, 9)
    sector = np.clip(((np.arctan2(u[:, 1], u[:, 0]) + np.pi) / (2 * np.pi) * 10).astype(int), 0, 9)
    cells = np.zeros((10, 10), bool)
    cells[band, sector] = True
    return cells


def _dip_and_heading_deg(m, f, C_s_m):
    """Per sample: the angle of m (magnetometer axes) below the level plane that the specific force f (sensor axes)
    defines, and the heading of the sensor's x axis from the field's horizontal direction (deg, [-180, 180))."""
    ms = m @ C_s_m.T
    d = -f / np.linalg.norm(f, axis=1, keepdims=True)
    dip = np.degrees(np.arcsin(np.clip(np.sum(ms * d, axis=1) / np.linalg.norm(ms, axis=1), -1, 1)))
    x = np.array([1.0, 0.0, 0.0]) - d[:, :1] * d                # the x axis projected on the level plane
    y = np.cross(d, x)                                          # level, 90 deg clockwise of x seen from above
    h = ms - np.sum(ms * d, axis=1, keepdims=True) * d
    psi = np.degrees(np.arctan2(-np.sum(h * y, axis=1), np.sum(h * x, axis=1)))
    return dip, psi


def _dip_panel(ax, m, corrected, f, mag_axes, cal, step):
    """Dip against heading, raw and corrected, over the quasi-static samples (|f| within 5 % of its median, as the
    library's consistency check)."""
    C_s_m = maghead._core.mag_axes_matrix(mag_axes)
    fn = np.linalg.norm(f, axis=1)
    ok = np.isfinite(fn) & (np.abs(fn - np.nanmedian(fn)) <= 0.05 * np.nanmedian(fn))
    ok &= np.all(np.isfinite(m), axis=1)
    dip_raw, _ = _dip_and_heading_deg(m[ok], f[ok], C_s_m)
    k = None
    if corrected is not None:
        dip_cal, psi = _dip_and_heading_deg(corrected[ok], f[ok], C_s_m)
        k = maghead._core.consistency(m, f, cal.hard_iron, cal.soft_iron, mag_axes)
    else:
        _, psi = _dip_and_heading_deg(m[ok], f[ok], C_s_m)
    s = max(1, step)
    lab_raw, lab_cal = "raw", "corrected"
    if k is not None:
        lab_raw += f" (spread {k['dip_spread_before_deg']:.2f} deg)"
        lab_cal += f" (spread {k['dip_spread_after_deg']:.2f} deg)"
    ax.plot(psi[::s], dip_raw[::s], ".", ms=2, color="tab:gray", alpha=0.6, label=lab_raw)
    if corrected is not None:
        ax.plot(psi[::s], dip_cal[::s], ".", ms=2, color="tab:blue", alpha=0.6, label=lab_cal)
    ax.set_xlim(-180, 180)
    ax.set_xticks(np.linspace(-180, 180, 7))
    ax.set_xlabel("heading of the sensor's x axis (deg, from the " +
                  ("corrected" if corrected is not None else "raw") + " field)")
    ax.set_ylabel("dip: field below the level plane (deg)")
    title = f"dip against heading, {ok.sum()} quasi-static samples"
    if k is not None and "axes_fit" in k:
        title += f"\nspread {k['axes_fit']['dip_spread_deg']:.2f} deg with mag_axes='{k['mag_axes_fit']}'"
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, markerscale=4)
    ax.grid(alpha=0.3)


def calibration(mag, cal=None, *, acc=None, unit="uT", title=None, **calibrate_options) -> Figure:
    """Raw and corrected magnetometer samples in the three orthogonal projections (sensor axes) with the fitted
    sphere's circle, the histogram of |corrected| - F in the data's unit, and the coverage of the sphere of
    directions (filled cells: hit). With the accelerometer, also the dip against heading, raw and corrected: the
    field keeps its angle to gravity in every orientation, so a good calibration makes it a flat line (its spread
    over heading sectors is the library's consistency check).

    mag: (N, 3) array or a CSV file with mx,my,mz columns (and ax,ay,az, used as acc when present); acc: (N, 3)
    specific force, sensor axes, any unit; cal: a Calibration, a calibration dict or file, or None to fit one here
    (maghead.calibrate with acc and calibrate_options). A refusal is drawn with its reason in the title.
    """
    if isinstance(mag, (str, os.PathLike)):
        c = read_csv(mag, required=("mx", "my", "mz"), optional=("ax", "ay", "az"), recognise=True)
        mag = np.column_stack([c["mx"], c["my"], c["mz"]])
        if acc is None and all(k in c for k in ("ax", "ay", "az")):
            acc = np.column_stack([c["ax"], c["ay"], c["az"]])
    m = np.asarray(mag, dtype=float)
    if m.ndim != 2 or m.shape[1] != 3:
        raise InputError(f"mag: expected an array of shape (N, 3), got shape {m.shape}")
    f = None
    if acc is not None:
        f = np.asarray(acc, dtype=float)
        if f.shape != m.shape:
            raise InputError(f"acc: expected an array of shape {m.shape} (as mag), got shape {f.shape}")
    mag_axes = calibrate_options.get("mag_axes", "x,y,z")
    refused = None
    if cal is None:
        try:
            cal = maghead.calibrate(m, f, **calibrate_options)
        except maghead.CalibrationPoor as e:
            cal = e.calibration  # drawn, and the title says why it is poor
        except maghead.CalibrationRefused as e:
            refused = e
    elif not isinstance(cal, maghead.Calibration):
        cal = (maghead.Calibration.load(cal) if isinstance(cal, (str, os.PathLike))
               else maghead.Calibration.from_dict(cal))
    fig = _figure((13, 8.5))
    gs = fig.add_gridspec(2, 3)
    corrected = None if cal is None else cal.apply(m)
    F = None if cal is None else (cal.field_magnitude or float(np.median(np.linalg.norm(corrected, axis=1))))
    step = max(1, len(m) // 5000)
    for k, (i, j) in enumerate([(0, 1), (0, 2), (1, 2)]):
        ax = fig.add_subplot(gs[0, k])
        ax.plot(m[::step, i], m[::step, j], ".", ms=2, color="tab:gray", alpha=0.6, label="raw")
        if corrected is not None:
            ax.plot(corrected[::step, i], corrected[::step, j], ".", ms=2, color="tab:blue", alpha=0.6,
                    label="corrected")
            a = np.linspace(0, 2 * np.pi, 361)
            ax.plot(F * np.cos(a), F * np.sin(a), "-", color="tab:red", lw=1.2, label=f"sphere F = {F:.2f} {unit}")
        ax.set_aspect("equal", adjustable="datalim")
        axes = "xyz"
        ax.set_xlabel(f"m_{axes[i]} ({unit}, sensor axes)")
        ax.set_ylabel(f"m_{axes[j]} ({unit}, sensor axes)")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(loc="upper right", fontsize=8, markerscale=4)
    if f is not None:
        _dip_panel(fig.add_subplot(gs[1, 1]), m, corrected, f, mag_axes, cal, step)
    ax = fig.add_subplot(gs[1, 0] if f is not None else gs[1, 0:2])
    raw_norm = np.linalg.norm(m, axis=1)
    if corrected is not None:
        res = np.linalg.norm(corrected, axis=1) - F
        raw_res = raw_norm - np.mean(raw_norm)
        lim = np.percentile(np.abs(np.concatenate([res, raw_res])), 99.5) or 1.0
        bins = np.linspace(-lim, lim, 81)
        ax.hist(raw_res, bins=bins, color="tab:gray", alpha=0.5,
                label=f"raw |m| - mean (RMS {np.std(raw_res):.3g}, all samples)")
        ax.hist(res, bins=bins, color="tab:blue", alpha=0.7,
                label=f"corrected |m| - F (RMS {np.sqrt(np.mean(res**2)):.3g}, all samples)")
        ax.set_xlabel(f"field norm residual ({unit})")
    else:
        ax.hist(raw_norm, bins=80, color="tab:gray", label="raw |m|")
        ax.set_xlabel(f"raw field norm ({unit})")
    ax.set_ylabel("samples")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(gs[1, 2])
    cells = _sphere_cells(corrected if corrected is not None else m - np.mean(m, axis=0))
    ax.imshow(cells, origin="lower", cmap="Blues", vmin=0, vmax=1.4, extent=(-180, 180, -1, 1), aspect="auto")
    ax.set_xticks(np.linspace(-180, 180, 11))
    ax.set_xticklabels([f"{x:.0f}" if i % 2 == 0 else "" for i, x in enumerate(np.linspace(-180, 180, 11))])
    ax.set_yticks(np.linspace(-1, 1, 11))
    ax.set_xlabel("direction longitude atan2(y, x) (deg)")
    ax.set_ylabel("direction z component (equal-area bands)")
    ax.set_title(f"coverage: {cells.sum()} of 100 cells", fontsize=10)
    if title is None:
        if refused is not None:
            title = f"calibration refused: {refused.reason}" + (
                f" (the data support model '{refused.suggested_model}')" if refused.suggested_model else "")
        else:
            q = []
            for name, fmt in (("residual_rms", "residual RMS {:.3g} " + unit), ("coverage", "coverage {:.0%}"),
                              ("condition_number", "condition {:.1f}"),
                              ("heading_error_deg", "heading error {:.2f} deg")):
                v = getattr(cal, name)
                if v is not None:
                    q.append(fmt.format(v))
            b = ", ".join(f"{x:.3g}" for x in cal.hard_iron)
            title = f"calibration ({cal.model or 'given'}): hard iron ({b}) {unit}; " + ", ".join(q)
            if cal.status == "poor":
                title = f"POOR {title}; {cal.reason}"
    fig.suptitle("\n".join(textwrap.wrap(title, 140)), fontsize=11)
    return fig


# ---------------------------------------------------------------------------------------------------------------
# heading

def _heading_columns(result, what, required):
    if isinstance(result, (str, os.PathLike)):
        return read_csv(result, required=required,
                        optional=("t_s", "field_norm", "dip_deg", "magnetic_heading_deg", "roll_deg", "pitch_deg",
                                  "heading_sigma_deg", "inclination_sigma_deg", "gyro_bias_x_rad_s",
                                  "gyro_bias_y_rad_s", "gyro_bias_z_rad_s", "declination_deg", "q_w", "q_x",
                                  "q_y", "q_z"))
    if not isinstance(result, dict):
        raise InputError(f"{what}: expected a result dict or a CSV file, got {type(result).__name__}")
    missing = [c for c in required if c not in result]
    if missing:
        raise InputError(f"{what}: missing column(s) {', '.join(missing)}")
    return result


def _break_wraps(h):
    """A heading series (deg) with NaN where it wraps through 0/360, so that no line is drawn across the plot."""
    h = np.array(h, float)
    jump = np.zeros(len(h), bool)
    jump[1:] = np.abs(np.diff(h)) > 180.0
    h[jump] = np.nan
    return h


def _wrap180(x):
    return (np.asarray(x) + 180.0) % 360.0 - 180.0


def heading(result, *, t_s=None, reference_heading_deg=None, field_norm_ref=None, dip_ref_deg=None,
            unit="uT", title="true heading") -> Figure:
    """True heading against time with the samples each flag marks shaded by reason; field norm and dip against
    their references; with ``reference_heading_deg`` (e.g. BROAD's optical heading) the reference and the error.

    result: a maghead.heading() result or the CSV of ``maghead heading`` (needs true_heading_deg and flags).
    Longer than MAX_POINTS samples: decimated for display (said on the figure; flagged spans are kept).
    """
    c = _heading_columns(result, "heading", ("true_heading_deg", "flags"))
    h = np.asarray(c["true_heading_deg"], float)
    n = len(h)
    t = np.asarray(t_s if t_s is not None else c.get("t_s", np.arange(n)), float)
    time_label = "time (s)" if (t_s is not None or "t_s" in c) else "sample"
    if len(t) != n:
        raise InputError(f"t_s: {len(t)} values, the result has {n}")
    refs = getattr(result, "references", None) if not isinstance(result, (str, os.PathLike)) else None
    if field_norm_ref is None and refs:
        field_norm_ref = refs.get("field_norm")
    if dip_ref_deg is None and refs:
        dip_ref_deg = refs.get("dip_deg")
    masks = _flag_masks(c["flags"], maghead.FLAGS)
    step = _decimate(n)
    sl = slice(None, None, step)
    td = t[sl]
    with_ref = reference_heading_deg is not None
    rows = 3 + with_ref
    fig = _figure((12, 2.6 * rows))
    axs = fig.subplots(rows, 1, sharex=True)
    ax = axs[0]
    ax.plot(td, h[sl], ".", ms=1.5, color="tab:blue", label="true heading")
    if with_ref:
        ref = np.asarray(reference_heading_deg, float)
        if len(ref) != n:
            raise InputError(f"reference_heading_deg: {len(ref)} values, the result has {n}")
        ax.plot(td, ref[sl], ".", ms=1, color="black", alpha=0.5, label="reference")
    for name, mask in masks.items():
        _shade(ax, td, _any_in_bins(mask, step)[:len(td)], _FLAG_COLOURS.get(name, "tab:olive"),
               f"{name} ({mask.sum()})")
    ax.set_ylim(0, 360)
    ax.set_yticks(range(0, 361, 90))
    ax.set_ylabel("heading (deg, clockwise from north)")
    ax.legend(loc="upper right", fontsize=8, ncol=4, markerscale=6)
    ax.grid(alpha=0.3)
    if with_ref:
        ax = axs[1]
        err = _wrap180(h - ref)
        ax.plot(td, err[sl], ".", ms=1.5, color="tab:red")
        ok = np.isfinite(err)
        if ok.any():
            ax.set_title(f"median |error| {np.median(np.abs(err[ok])):.2f} deg", fontsize=9, loc="left")
        ax.set_ylabel("heading error (deg)")
        ax.grid(alpha=0.3)
    ax = axs[1 + with_ref]
    if "field_norm" in c:
        ax.plot(td, np.asarray(c["field_norm"])[sl], "-", lw=0.8, color="tab:green", label="field norm")
        if field_norm_ref:
            ax.axhline(field_norm_ref, color="black", lw=1, ls="--", label=f"reference {field_norm_ref:.2f}")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_ylabel(f"|m| ({unit})")
    ax.grid(alpha=0.3)
    ax = axs[2 + with_ref]
    if "dip_deg" in c:
        ax.plot(td, np.asarray(c["dip_deg"])[sl], "-", lw=0.8, color="tab:purple", label="dip")
        if dip_ref_deg:
            ax.axhline(dip_ref_deg, color="black", lw=1, ls="--", label=f"reference {dip_ref_deg:.2f}")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_ylabel("dip (deg, + down)")
    ax.set_xlabel(time_label)
    ax.grid(alpha=0.3)
    note = f"decimated for display: 1 in {step} of {n} samples shown" if step > 1 else f"{n} samples"
    fig.suptitle(f"{title} ({note})", fontsize=11)
    return fig


def _reference_euler(q):
    """roll, pitch, heading (deg) of q_n_b (N, 4) quaternions, scalar first (NaN rows stay NaN)."""
    w, x, y, z = (q[:, k] for k in range(4))
    roll = np.degrees(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
    pitch = np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1)))
    heading = np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))) % 360
    return {"roll_deg": roll, "pitch_deg": pitch, "true_heading_deg": heading}


def ahrs(result, *, t_s=None, reference=None, movement=None, title="AHRS") -> Figure:
    """Roll, pitch and heading with their 2-sigma bands (inclination_sigma_deg for roll and pitch,
    heading_sigma_deg for heading), the rejection flags and the gyro bias, from the CSV (or dict) of the AHRS CLI
    columns (roll_deg, pitch_deg, true_heading_deg, heading_sigma_deg, inclination_sigma_deg, gyro_bias_*_rad_s,
    flags). reference: optional dict of roll_deg / pitch_deg / true_heading_deg arrays, or of ``q`` (N, 4), q_n_b as
    :func:`maghead.ahrs` gives it (:func:`maghead.nav_from_enu_sensor` converts ENU references), drawn in black;
    with a reference heading, a panel of the heading error against its 1- and 2-sigma bands (how far the sigma is to
    be trusted: the error should stay inside the 2-sigma band about 95 % of the time), with the RMSE and the share
    within 2 sigma. With ``q`` in both the result and the reference the error is BROAD's metric
    (:func:`maghead.orientation_error`: signed heading error, and the inclination error's RMSE in the title),
    otherwise the difference of the headings. movement: optional (N,) bool, the samples the figures are taken over
    (BROAD's movement phases; default all); NaN reference samples are left out."""
    c = _heading_columns(result, "ahrs", ("roll_deg", "pitch_deg", "true_heading_deg", "flags"))
    n = len(c["true_heading_deg"])
    t = np.asarray(t_s if t_s is not None else c.get("t_s", np.arange(n)), float)
    step = _decimate(n)
    sl = slice(None, None, step)
    td = t[sl]
    metric = None
    if reference is not None and "q" in reference:
        q_ref = maghead._array("reference q", reference["q"], 2, 4)
        if len(q_ref) != n:
            raise maghead.InputError(f"reference q: {len(q_ref)} rows, the result has {n}")
        q_est = c["q"] if "q" in c else (np.column_stack([c[k] for k in ("q_w", "q_x", "q_y", "q_z")])
                                         if all(k in c for k in ("q_w", "q_x", "q_y", "q_z")) else None)
        if q_est is not None:
            metric = maghead.orientation_error(q_est, q_ref)
        reference = {**_reference_euler(q_ref), **{k: v for k, v in reference.items() if k != "q"}}
    used = np.ones(n, bool)
    if movement is not None:
        used = np.asarray(movement).astype(bool).reshape(-1)
        if used.shape != (n,):
            raise maghead.InputError(f"movement: expected {n} values (one per sample), got shape {used.shape}")
    error_panel = reference is not None and "true_heading_deg" in reference
    fig = _figure((12, 13 if error_panel else 11))
    ratios = [1, 1, 1.3] + ([1.1] if error_panel else []) + [0.8, 1]
    axs = list(fig.subplots(len(ratios), 1, sharex=True, height_ratios=ratios))
    if error_panel:
        ax = axs.pop(3)
        if metric is not None:
            err = metric["heading_signed_deg"]
        else:
            err = _wrap180(np.asarray(c["true_heading_deg"], float) - np.asarray(reference["true_heading_deg"], float))
        ok = np.isfinite(err) & used
        sig = np.asarray(c["heading_sigma_deg"], float) if "heading_sigma_deg" in c else np.full(n, np.nan)
        for k, alpha in ((2, 0.15), (1, 0.25)):
            ax.fill_between(td, -k * sig[sl], k * sig[sl], color="tab:orange", alpha=alpha, linewidth=0,
                            label=f"{k} sigma")
        ax.plot(td, err[sl], "-", lw=0.7, color="black", label="error")
        if ok.any():
            rmse = float(np.sqrt(np.mean(err[ok] ** 2)))
            within = float(np.mean(np.abs(err[ok]) <= 2 * sig[ok])) if np.isfinite(sig[ok]).all() else np.nan
            what = "BROAD's metric" if metric is not None else "heading difference"
            over = f"{ok.sum()} movement samples" if movement is not None else f"{ok.sum()} samples"
            text = f"heading error ({what}, over {over}): RMSE {rmse:.2f} deg, {100 * within:.0f} % within 2 sigma"
            if metric is not None:
                text += f"; inclination RMSE {np.sqrt(np.mean(metric['inclination_deg'][ok] ** 2)):.2f} deg"
            ax.set_title(text, fontsize=9)
        ax.set_ylabel("heading error (deg)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    for ax, key, sig, label in ((axs[0], "roll_deg", "inclination_sigma_deg", "roll (deg)"),
                                (axs[1], "pitch_deg", "inclination_sigma_deg", "pitch (deg)"),
                                (axs[2], "true_heading_deg", "heading_sigma_deg", "true heading (deg)")):
        y = np.asarray(c[key], float)[sl]
        ax.plot(td, _break_wraps(y) if key == "true_heading_deg" else y, "-", lw=0.8, color="tab:blue", label=key)
        if sig in c:
            s2 = 2 * np.asarray(c[sig], float)[sl]
            ax.fill_between(td, y - s2, y + s2, color="tab:blue", alpha=0.2, linewidth=0, label="2 sigma")
        if reference is not None and key in reference:
            r = np.asarray(reference[key], float)[sl]
            ax.plot(td, _break_wraps(r) if key == "true_heading_deg" else r, "-", lw=0.6, color="black",
                    label="reference")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    ax = axs[3]
    flags = np.asarray(c["flags"])
    if flags.dtype.kind in "iu":
        # maghead.ahrs's uint32 flags: the AHRS bits (not the heading pipeline's FLAGS)
        names = sorted({n for v in np.unique(flags) for n in maghead.ahrs_flag_names(v)})
        masks = _flag_masks(flags, {k: maghead.AHRS_FLAGS[k] for k in names})
    else:
        names = sorted({p for v in np.unique(flags.astype(str)) for p in v.split("|") if p})
        masks = _flag_masks(flags, {k: 0 for k in names})
    for k, name in enumerate(names):
        m = _any_in_bins(masks[name], step)[:len(td)]
        ax.plot(td[m], np.full(m.sum(), k), "|", ms=6, color=f"C{k % 10}")
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=7)
    ax.set_ylim(-0.5, max(len(names), 1) - 0.5)
    ax.set_ylabel("flags")
    ax.grid(alpha=0.3, axis="x")
    ax = axs[4]
    for k, axis in enumerate("xyz"):
        key = f"gyro_bias_{axis}_rad_s"
        if key in c:
            ax.plot(td, np.degrees(np.asarray(c[key], float)[sl]), "-", lw=0.8, label=f"b_g {axis}")
    ax.set_ylabel("gyro bias (deg/s, body)")
    ax.set_xlabel("time (s)" if (t_s is not None or "t_s" in c) else "sample")
    ax.grid(alpha=0.3)
    if ax.lines:
        ax.legend(loc="upper right", fontsize=8)
    note = f"decimated for display: 1 in {step} of {n} samples shown" if step > 1 else f"{n} samples"
    fig.suptitle(f"{title} ({note})", fontsize=11)
    return fig


# ---------------------------------------------------------------------------------------------------------------
# field map

_ELEMENT_UNITS = {"D_deg": "deg", "I_deg": "deg", "GV_deg": "deg"}


def _element_key(element: str) -> str:
    keys = ["X_nT", "Y_nT", "Z_nT", "H_nT", "F_nT", "I_deg", "D_deg", "GV_deg"]
    for k in keys:
        if element in (k, k.split("_")[0]):
            return k
    raise InputError(f"element: '{element}' is not one of {', '.join(keys)} (or X, Y, Z, H, F, I, D, GV)")


def field_map(element="D", *, grid=None, date=None, model="wmm2025", step_deg=1.0, point=None,
              contour_step=None, title=None) -> Figure:
    """World map (latitude against longitude, WGS84, plate carree) of a geomagnetic element, default the
    declination: filled contours, contour lines every ``contour_step`` (default 10 deg for angles, 5000 nT for
    intensities), the zero line bold, the WMM blackout (H <= 2000 nT) and caution (H <= 6000 nT) zones shaded, and
    ``point`` (lat, lon) marked with its value.

    The grid is computed with maghead.field (date, model, step_deg) or read from ``grid``: a CSV of ``maghead
    grid`` (lat_deg, lon_deg and the element; H_nT for the zones when present).
    """
    key = _element_key(element)
    unit = _ELEMENT_UNITS.get(key, "nT")
    if grid is not None:
        c = read_csv(grid, required=("lat_deg", "lon_deg", key), optional=("H_nT",))
        lats, lons = np.unique(c["lat_deg"]), np.unique(c["lon_deg"])
        if len(lats) * len(lons) != len(c["lat_deg"]) or len(lats) < 2 or len(lons) < 2:
            raise InputError(f"{os.fspath(grid)}: not a full latitude/longitude grid")
        order = np.lexsort((c["lon_deg"], c["lat_deg"]))
        V = c[key][order].reshape(len(lats), len(lons))
        H = c["H_nT"][order].reshape(len(lats), len(lons)) if "H_nT" in c else None
        when = ""
    else:
        lats = np.arange(-89.5, 89.6, step_deg)
        lons = np.arange(-180.0, 180.01, step_deg)
        year = maghead.decimal_year(date) if date is not None else None
        r = maghead.field(lats[:, None], lons[None, :], 0.0, year, model=model)
        V, H = np.asarray(r[key]), np.asarray(r["H_nT"])
        when = f", {r['model']} at {float(np.asarray(r['date_decimal_year']).flat[0]):.2f}, sea level"
    fig = _figure((13, 6.8))
    ax = fig.add_subplot()
    finite = np.isfinite(V)
    if contour_step is None:
        contour_step = 10.0 if unit == "deg" else 5000.0
    vmax = np.nanpercentile(np.abs(V), 98) if finite.any() else 1.0
    if unit == "deg":
        vmax = min(vmax, 60.0) if key == "D_deg" else vmax
        cf = ax.contourf(lons, lats, np.clip(V, -vmax, vmax), levels=np.linspace(-vmax, vmax, 25), cmap="RdBu_r",
                         extend="both")
    else:
        cf = ax.contourf(lons, lats, V, levels=25, cmap="viridis")
    levels = np.arange(math.floor(np.nanmin(V) / contour_step) * contour_step,
                       np.nanmax(V) + contour_step, contour_step)
    cs = ax.contour(lons, lats, V, levels=[lv for lv in levels if lv != 0], colors="k", linewidths=0.5)
    ax.clabel(cs, fontsize=7, fmt="%g")
    if np.nanmin(V) < 0 < np.nanmax(V):
        ax.contour(lons, lats, V, levels=[0.0], colors="k", linewidths=2.0)
        ax.plot([], [], "k-", lw=2, label=f"zero {key.split('_')[0]}")
    if H is not None:
        ax.contourf(lons, lats, H, levels=[0, 2000], colors="black", alpha=0.45)
        ax.contourf(lons, lats, H, levels=[2000, 6000], colors="gold", alpha=0.45)
        ax.fill([], [], color="black", alpha=0.45, label="blackout H <= 2000 nT")
        ax.fill([], [], color="gold", alpha=0.45, label="caution H <= 6000 nT")
    if point is not None:
        plat, plon = point
        pv = maghead.field(plat, plon, 0.0, maghead.decimal_year(date) if date is not None else None,
                           model=model)[key] if grid is None else None
        ax.plot(plon, plat, "*", ms=14, color="magenta", mec="black",
                label=f"({plat:g}, {plon:g})" + (f": {pv:.2f} {unit}" if pv is not None else ""))
    fig.colorbar(cf, ax=ax, label=f"{key.split('_')[0]} ({unit}{', + east' if key == 'D_deg' else ''})",
                 shrink=0.85)
    ax.set_xlim(lons.min(), lons.max())
    ax.set_ylim(lats.min(), lats.max())
    ax.set_xlabel("longitude (deg, + east)")
    ax.set_ylabel("latitude (deg, WGS84)")
    ax.set_xticks(range(-180, 181, 30))
    ax.set_yticks(range(-90, 91, 30))
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    names = {"D_deg": "declination", "I_deg": "inclination", "F_nT": "total intensity", "H_nT": "horizontal intensity"}
    ax.set_title(title or f"{names.get(key, key)}{when}; contours every {contour_step:g} {unit}", fontsize=11)
    return fig


# ---------------------------------------------------------------------------------------------------------------
# budget and deviation

def _budget_of(b, monte_carlo=None, seed=0, sweep=None):
    """A budget dict, or one computed from a scenario (dict with the scenario keys, or a file)."""
    if isinstance(b, dict) and "contributions_deg" in b:
        return b, None
    if isinstance(b, (str, os.PathLike)):
        p = os.fspath(b)
        try:
            with open(p, encoding="utf-8") as f:
                doc = json.load(f)
        except OSError as e:
            raise InputError(f"{p}: cannot open ({e.strerror})") from None
        except ValueError as e:
            raise InputError(f"{p}: not JSON ({e})") from None
        if isinstance(doc, dict) and "contributions_deg" in doc:
            return doc, None
    return maghead.budget(b, monte_carlo=monte_carlo, seed=seed if monte_carlo else None, sweep=sweep), b


def budget(b, *, samples=None, monte_carlo=20000, seed=1, title=None) -> Figure:
    """The per-source heading error contributions (each source alone, sorted by size, signed, with the
    interaction) and, when a Monte Carlo is known, the histogram of the heading error with the linearised
    1-sigma drawn on it.

    b: the dict of maghead.budget (or ``maghead budget --json`` saved to a file), or a scenario (dict or file) to
    run (with ``monte_carlo`` trials when it has a sigma block; ``samples`` from maghead.budget_samples).
    """
    scenario = None
    try:
        b, scenario = _budget_of(b, monte_carlo=monte_carlo, seed=seed)
    except InputError as e:
        if "sigma" not in str(e):
            raise
        b, scenario = _budget_of(b)  # no sigma block: the breakdown only
    if not isinstance(b.get("contributions_deg"), dict):
        raise InputError("budget: the dict has no 'contributions_deg' object")
    mc = b.get("monte_carlo")
    if samples is None and scenario is not None and mc is not None:
        samples = maghead.budget_samples(scenario, monte_carlo, seed + 1)
    fig = _figure((13, 5.2) if mc else (8, 5.2))
    axs = fig.subplots(1, 2 if mc else 1, squeeze=False)[0]
    ax = axs[0]
    items = sorted(b["contributions_deg"].items(), key=lambda kv: -abs(kv[1]))
    items.append(("interaction", b.get("interaction_deg", 0.0)))
    names = [k for k, _ in items]
    vals = np.array([v for _, v in items])
    y = np.arange(len(items))[::-1]
    ax.barh(y, vals, color=["tab:red" if v > 0 else "tab:blue" for v in vals])
    for yi, v in zip(y, vals):
        ax.text(v, yi, f" {v:+.3f} ", va="center", ha="left" if v >= 0 else "right", fontsize=8)
    ax.set_yticks(y)
    ax.set_yticklabels(names)
    ax.axvline(0, color="black", lw=0.8)
    lim = max(np.abs(vals).max() * 1.35, 1e-6)
    ax.set_xlim(-lim, lim)
    ax.set_xlabel("heading error contribution (deg, estimate - truth)")
    ax.set_title(f"total {b['total_heading_error_deg']:+.4f} deg (each source alone, all others zero)", fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    if mc:
        ax = axs[1]
        mean, lin = mc["mean_deg"], mc["linearised_std_deg"]
        if samples is not None and len(samples):
            x = np.asarray(samples, float)
            x = x[np.isfinite(x)]
            ax.hist(x, bins=80, density=True, color="tab:gray", alpha=0.6, label=f"{len(x)} trials")
        xs = np.linspace(mean - 4 * lin, mean + 4 * lin, 400) if lin > 0 else np.array([mean])
        if lin > 0:
            ax.plot(xs, np.exp(-0.5 * ((xs - mean) / lin) ** 2) / (lin * np.sqrt(2 * np.pi)), "-", color="tab:red",
                    label=f"linearised 1-sigma {lin:.3f} deg")
            for s in (-1, 1):
                ax.axvline(mean + s * lin, color="tab:red", ls="--", lw=1)
        ax.axvline(mean, color="black", lw=1, label=f"mean {mean:.3f} deg")
        ax.set_xlabel("heading error (deg)")
        ax.set_ylabel("probability density (1/deg)")
        ax.set_title(f"Monte Carlo: std {mc['std_deg']:.3f} deg, 95 % |error| <= {mc['p95_abs_deg']:.3f} deg",
                     fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(title or "heading error budget", fontsize=11)
    return fig


def deviation(b, *, title=None) -> Figure:
    """A yaw sweep's deviation (heading error) against heading, with the fitted compass deviation curve
    delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi. b: a budget dict with a yaw sweep, or a
    scenario (dict or file) to sweep."""
    if not (isinstance(b, dict) and "sweep" in b):
        b, _ = _budget_of(b, sweep="yaw")
        if "sweep" not in b:
            b = maghead.budget(b, sweep="yaw")
    sw = b.get("sweep") or {}
    if sw.get("variable") != "yaw" or "deviation_curve" not in sw:
        raise InputError("deviation: needs a yaw sweep (budget(..., sweep='yaw'))")
    pts = [p for p in sw["points"] if p.get("defined")]
    psi = np.array([p["yaw_deg"] for p in pts])
    err = np.array([p["heading_error_deg"] for p in pts])
    sig = np.array([p.get("sigma_deg", 0.0) for p in pts])
    d = sw["deviation_curve"]
    x = np.linspace(0, 360, 721)
    r = np.radians(x)
    curve = (d["A_deg"] + d["B_deg"] * np.sin(r) + d["C_deg"] * np.cos(r) + d["D_deg"] * np.sin(2 * r)
             + d["E_deg"] * np.cos(2 * r))
    fig = _figure((10, 5))
    ax = fig.add_subplot()
    if np.any(sig > 0):
        ax.errorbar(psi, err, yerr=sig, fmt="o", ms=4, color="tab:blue", ecolor="tab:blue", alpha=0.7,
                    label="sweep (1-sigma bars)")
    else:
        ax.plot(psi, err, "o", ms=4, color="tab:blue", label="sweep")
    ax.plot(x, curve, "-", color="tab:red",
            label=(f"A {d['A_deg']:+.3f}, B {d['B_deg']:+.3f}, C {d['C_deg']:+.3f}, D {d['D_deg']:+.3f}, "
                   f"E {d['E_deg']:+.3f} deg (RMS residual {d['rms_residual_deg']:.3g})"))
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xlim(0, 360)
    ax.set_xticks(range(0, 361, 45))
    ax.set_xlabel("true heading psi (deg, clockwise from north)")
    ax.set_ylabel("deviation: heading error (deg)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(title or "compass deviation curve", fontsize=11)
    return fig


# ---------------------------------------------------------------------------------------------------------------
# saving and the command line

def save(fig: Figure, path, dpi=100) -> None:
    """Writes the figure; the format from the extension (.png, .svg, .pdf). SVG keeps its text as text."""
    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower()
    if ext not in (".png", ".svg", ".pdf"):
        raise InputError(f"-o {p}: the file name must end in .png, .svg or .pdf")
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        try:
            fig.savefig(p, dpi=dpi)
        except OSError as e:
            raise InputError(f"-o {p}: cannot write ({e.strerror or e})") from None


def _parse_point(text):
    try:
        lat, lon = (float(x) for x in text.split(","))
    except ValueError:
        raise InputError(f"--point: expected LAT,LON in degrees, got '{text}'") from None
    return lat, lon


def _columns_option(text):
    """--columns canonical=Header,... as the CLI's (its checks and messages): the mapping from the names the plot
    needs to the file's."""
    return maghead._core.parse_column_map(text) if text else {}


def _renamed_csv(path, mapping, required, optional=()):
    """read_csv with the --columns mapping applied (canonical name -> file header name); the columns it does not
    map are found by their names as the CLI finds them."""
    inv = {v: k for k, v in mapping.items()}
    c = read_csv(path, required=[mapping.get(r, r) for r in required],
                 optional=[mapping.get(r, r) for r in optional], recognise=True)
    return {inv.get(k, k): v for k, v in c.items()}


_REF_Q = ("ref_q_w", "ref_q_x", "ref_q_y", "ref_q_z")


def _reference_q(input_path, reference_path):
    """The plot CLI's reference for ``ahrs``: {"q": (N, 4)} from --reference (its ref_q_* columns required) or from
    the input's own ref_q_* columns when it has them; else None."""
    path = reference_path if reference_path else input_path
    cols = read_csv(path, required=_REF_Q if reference_path else (), optional=() if reference_path else _REF_Q)
    if not all(k in cols for k in _REF_Q):
        return None
    return {"q": np.column_stack([cols[k] for k in _REF_Q])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m maghead.plot", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="kind", required=True)

    def common(p):
        p.add_argument("-o", "--output", required=True, help="FILE.png, FILE.svg or FILE.pdf")
        p.add_argument("--dpi", type=float, default=100, help="dots per inch of PNG output (default 100)")
        p.add_argument("--title", help="figure title")

    p = sub.add_parser("calibration", help="raw vs corrected samples, residuals, coverage")
    p.add_argument("--input", required=True,
                   help="CSV with mx,my,mz and optionally ax,ay,az (as maghead calibrate): with the accelerometer, "
                        "the dip against heading is drawn too")
    p.add_argument("--calibration", help="calibration JSON (default: fit one here)")
    p.add_argument("--model", help="model to fit when no --calibration is given (default: chosen from the input, "
                                   "as maghead calibrate)")
    p.add_argument("--field-magnitude", type=float, help="reference F for the fit, unit of the data")
    p.add_argument("--mag-axes", default="x,y,z",
                   help="the magnetometer's axes along the accelerometer's x,y,z (MPU-9250: y,x,-z)")
    p.add_argument("--columns", help="column mapping, e.g. 'mx=Magnetometer X (uT),my=...,mz=...'")
    p.add_argument("--unit", default="uT", help="unit of the data for the labels (default uT)")
    common(p)
    p = sub.add_parser("heading", help="heading against time, flags, field norm and dip")
    p.add_argument("--input", required=True, help="CSV written by maghead heading")
    p.add_argument("--reference", help="CSV with a reference heading column (same rows)")
    p.add_argument("--reference-column", default="reference_heading_deg")
    p.add_argument("--field-norm", type=float, help="reference field norm to draw")
    p.add_argument("--dip-deg", type=float, help="reference dip to draw, deg")
    p.add_argument("--unit", default="uT")
    common(p)
    p = sub.add_parser("ahrs", help="roll, pitch, heading with 2-sigma bands, flags, gyro bias")
    p.add_argument("--input", required=True, help="CSV written by the AHRS command")
    p.add_argument("--reference", help="CSV with the true attitude in ref_q_w, ref_q_x, ref_q_y, ref_q_z (q_n_b, same "
                   "rows; default: the input's own ref_q_* columns, which maghead simulate's logs carry through)")
    common(p)
    p = sub.add_parser("field-map", help="world map of a geomagnetic element")
    p.add_argument("--grid", help="CSV of maghead grid (default: compute with the package)")
    p.add_argument("--element", default="D")
    p.add_argument("--date", help="decimal year or YYYY-MM-DD (default today)")
    p.add_argument("--model", default="wmm2025")
    p.add_argument("--step-deg", type=float, default=1.0)
    p.add_argument("--point", help="LAT,LON to mark")
    common(p)
    p = sub.add_parser("budget", help="per-source contributions and the Monte Carlo histogram")
    p.add_argument("file", help="scenario JSON (with a sigma block for the Monte Carlo) or budget --json output")
    p.add_argument("--monte-carlo", type=int, default=20000)
    p.add_argument("--seed", type=int, default=1)
    common(p)
    p = sub.add_parser("deviation", help="yaw sweep deviation and the fitted A..E curve")
    p.add_argument("file", help="scenario JSON")
    common(p)
    a = ap.parse_args(argv)
    try:
        if a.kind == "calibration":
            cols = _renamed_csv(a.input, _columns_option(a.columns), ("mx", "my", "mz"), ("ax", "ay", "az"))
            mag = np.column_stack([cols["mx"], cols["my"], cols["mz"]])
            acc = np.column_stack([cols["ax"], cols["ay"], cols["az"]]) if "az" in cols and "ax" in cols and \
                "ay" in cols else None
            opts = {"model": a.model, "mag_axes": a.mag_axes}
            if a.field_magnitude is not None:
                opts["field_magnitude"] = a.field_magnitude
            fig = calibration(mag, a.calibration, acc=acc, unit=a.unit, title=a.title, **opts)
        elif a.kind == "heading":
            ref = None
            if a.reference:
                ref = read_csv(a.reference, required=(a.reference_column,))[a.reference_column]
            fig = heading(a.input, reference_heading_deg=ref, field_norm_ref=a.field_norm, dip_ref_deg=a.dip_deg,
                          unit=a.unit, **({"title": a.title} if a.title else {}))
        elif a.kind == "ahrs":
            fig = ahrs(a.input, reference=_reference_q(a.input, a.reference), **({"title": a.title} if a.title else {}))
        elif a.kind == "field-map":
            fig = field_map(a.element, grid=a.grid, date=a.date, model=a.model, step_deg=a.step_deg,
                            point=_parse_point(a.point) if a.point else None, title=a.title)
        elif a.kind == "budget":
            fig = budget(a.file, monte_carlo=a.monte_carlo, seed=a.seed, title=a.title)
        else:
            fig = deviation(a.file, title=a.title)
        save(fig, a.output, dpi=a.dpi)
    except (InputError, maghead.CalibrationRefused, maghead.HeadingUndefined) as e:
        print(f"maghead.plot: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    matplotlib.use("Agg")
    sys.exit(main())
