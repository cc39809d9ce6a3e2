"""maghead: magnetometer (and accelerometer) readings to an accurate true heading, on numpy arrays.

Conventions (as the C++ library and the CLI): NED navigation frame (x north, y east, z down), body frame
forward-right-down, angles in degrees at this interface (radians inside), headings in [0, 360) clockwise from
north, declination positive east, dip positive down. Geomagnetic fields in nT; magnetometer data in any one unit
(the outputs that are fields are in that unit).

Bad input raises :class:`InputError` (a ``ValueError``) with the message the CLI prints; a calibration that the
data cannot determine raises :class:`CalibrationRefused`; a heading that does not exist (horizontal field zero,
pitch +/-90 deg) raises :class:`HeadingUndefined`. Long calls release the GIL.
"""
from __future__ import annotations

import datetime as _dt
import json as _json
import os as _os
import warnings as _warnings

import numpy as _np

from . import _maghead as _core

__all__ = [
    "__version__", "InputError", "CalibrationRefused", "CalibrationPoor", "SensorCheckWarning", "MagAxesWarning",
    "GyroUnitWarning", "FieldUnitWarning", "FrameWarning", "HeadingUndefined", "FLAGS", "flag_names",
    "example_6_1", "scenario", "field", "heading", "HeadingResult", "calibrate", "Calibration", "budget",
    "budget_samples", "decimal_year", "HeadingPipeline", "ahrs", "Ahrs", "AHRS_FLAGS", "AHRS_PARAMS",
    "ahrs_flag_names", "orientation_error", "nav_from_enu_sensor", "simulate",
]

__version__: str = _core.__version__

InputError = _core.InputError
InputError.__doc__ = ("Malformed input (an argument, a file, a JSON key): a ValueError whose message names the "
                      "argument, file, line or key, as the CLI prints it.")

#: Flag bits of :func:`heading`'s ``flags`` array, by name (as in the CLI's ``flags`` column).
FLAGS: dict = dict(_core.FLAGS)
_ZONES = _np.array(_core.ZONE_NAMES)


class CalibrationRefused(Exception):
    """The data cannot determine the calibration's parameters (the CLI's exit code 3).

    Attributes: ``reason`` (one line, as the ``reason`` key of the calibration JSON), ``reason_code`` (the
    category: "too few samples", "rotation about one axis only", "coverage too low", "not an ellipsoid",
    "ill-conditioned"), ``suggested_model`` (the most complete simpler model the data support, or None) and
    ``result`` (the calibration JSON object, with ``coverage`` and ``samples_used``).
    """

    def __init__(self, reason: str, reason_code: str, suggested_model, result: dict):
        msg = "calibration refused: " + reason
        if suggested_model:
            msg += f"; the data support model='{suggested_model}'"
        super().__init__(msg)
        self.reason = reason
        self.reason_code = reason_code
        self.suggested_model = suggested_model
        self.result = result


class CalibrationPoor(CalibrationRefused):
    """The fit makes the dip or the field norm less consistent between orientations, or the hard iron is barely
    determined (the CLI's status "poor", exit 3 without --accept-poor). ``calibration`` is the Calibration
    (``status`` "poor"); ``maghead.calibrate(..., accept_poor=True)`` returns it instead of raising."""

    def __init__(self, reason: str, calibration):
        super().__init__(reason, "poor", None, calibration.to_dict())
        self.args = ("calibration poor: " + reason + "; accept_poor=True to use it anyway",)
        self.calibration = calibration


class SensorCheckWarning(UserWarning):
    """The data say a sensor setting is wrong (the message names the fix); results are not changed by it."""


class MagAxesWarning(SensorCheckWarning):
    """The magnetometer's axes are not the accelerometer's and gyro's (the dip is steadier, or the field turns with
    the gyro, with another mapping): the message names the ``mag_axes``."""


class FieldUnitWarning(SensorCheckWarning):
    """The magnetometer's field norms are far off the reference magnitude: a unit mix-up (:func:`calibrate`: nT
    against a model in uT, milligauss, gauss; :func:`heading` and :func:`ahrs`: ~1000 times a given field_norm or
    the calibration's field_magnitude); the message says which unit the ratio suggests."""


class FrameWarning(SensorCheckWarning):
    """The attitude looks like another frame's or a sign is reversed (:func:`heading`, :func:`ahrs`): roll near 180
    deg throughout (a board mounted z-up without ``sensor_axes``, or an accelerometer reporting gravity instead of
    specific force), or a dip of the other sign than the model's inclination at the site; the message names the
    fix (the CLI's hints)."""


class GyroUnitWarning(SensorCheckWarning):
    """A stream's gyro does not fit the accelerometer and magnetometer in the declared unit (:class:`Ahrs`; the
    batch :func:`ahrs` raises InputError): the message names the ``gyro_unit``."""


class HeadingUndefined(ArithmeticError):
    """No heading exists for the inputs (horizontal field zero, or pitch +/-90 deg): the CLI's exit code 3."""


def flag_names(flags) -> list:
    """Names of the bits set in one ``flags`` value (e.g. ``['norm', 'dip']``), in bit order."""
    f = int(flags)
    return [name for name, bit in FLAGS.items() if f & bit]


# ---------------------------------------------------------------------------------------------------------------
# argument conversion

def _array(name: str, x, ndim=None, cols=None) -> _np.ndarray:
    """x as a float64 C-contiguous array (no copy when it already is one); InputError naming `name` otherwise."""
    if type(x) is _np.ndarray and x.dtype == _np.float64 and x.flags.c_contiguous:
        a = x
    else:
        try:
            a = _np.asarray(x, dtype=_np.float64, order="C")
        except (TypeError, ValueError) as e:
            raise InputError(f"{name}: not an array of numbers ({e})") from None
    if ndim is not None and a.ndim != ndim:
        want = f"(N, {cols})" if cols is not None else "(N,)" if ndim == 1 else f"{ndim} dimensions"
        raise InputError(f"{name}: expected an array of shape {want}, got shape {a.shape}")
    if cols is not None and a.shape[-1] != cols:
        raise InputError(f"{name}: expected an array of shape (N, {cols}), got shape {a.shape}")
    return a


def _scalar(name: str, x, positive=False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {x!r}") from None
    if not _np.isfinite(v) or (positive and not v > 0):
        raise InputError(f"{name}: must be a finite number{' > 0' if positive else ''}, got {x!r}")
    return v


def _check_kwargs(func: str, given: dict, allowed) -> None:
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise InputError(f"{func}: unknown keyword argument(s) {', '.join(unknown)} "
                         f"(expected one of {', '.join(sorted(allowed))})")


def _day_fraction_year(year: int, day_of_year0: float) -> float:
    days = 366 if (year % 4 == 0 and (year % 100 != 0 or year % 400 == 0)) else 365
    return year + day_of_year0 / days


def decimal_year(date, name: str = "date"):
    """A date as a decimal year (NOAA: year + (day_of_year - 1) / days_in_year; the time of day adds its fraction).

    Accepts a number (decimal year), a ``"YYYY-MM-DD"`` or ``"2025.5"`` string, a ``datetime.date`` /
    ``datetime.datetime``, a ``numpy.datetime64``, or an array of any of these. Returns a float or a float64 array.
    """
    if isinstance(date, (int, float, _np.integer, _np.floating)) and not isinstance(date, bool):
        return float(date)
    if isinstance(date, str):
        return _core.parse_date(date, name)
    if isinstance(date, _dt.datetime):
        start = _dt.datetime(date.year, 1, 1, tzinfo=date.tzinfo)
        return _day_fraction_year(date.year, (date - start).total_seconds() / 86400.0)
    if isinstance(date, _dt.date):
        return _day_fraction_year(date.year, date.timetuple().tm_yday - 1)
    a = _np.asarray(date)
    if a.dtype.kind == "M":
        years = a.astype("datetime64[Y]")
        y = years.astype(_np.int64) + 1970
        start = years.astype("datetime64[s]")
        secs = (a.astype("datetime64[s]") - start).astype(_np.float64)
        leap = (y % 4 == 0) & ((y % 100 != 0) | (y % 400 == 0))
        out = y + secs / (86400.0 * _np.where(leap, 366.0, 365.0))
        return out if a.ndim else float(out)
    if a.dtype.kind in "iuf":
        return a.astype(_np.float64)
    if a.dtype.kind == "O" and a.ndim > 0:
        return _np.array([decimal_year(v, name) for v in a.ravel()], dtype=_np.float64).reshape(a.shape)
    if a.dtype.kind in "US":
        flat = a.ravel()
        uniq, inv = _np.unique(flat.astype(str), return_inverse=True)
        vals = _np.array([decimal_year(u if not _is_number_text(u) else float(u), name) for u in uniq])
        return vals[inv].reshape(a.shape)
    raise InputError(f"{name}: expected a decimal year, 'YYYY-MM-DD', datetime.date or numpy.datetime64, "
                     f"got {type(date).__name__}")


def _is_number_text(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _today() -> float:
    return decimal_year(_dt.datetime.now(_dt.timezone.utc).date())


def _json_default(o):
    if isinstance(o, _np.ndarray):
        return o.tolist()
    if isinstance(o, (_np.integer, _np.floating, _np.bool_)):
        return o.item()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def _document(x, what: str):
    """(JSON text or None, source name) of a dict or a file path."""
    if isinstance(x, dict):
        try:
            return _json.dumps(x, default=_json_default, allow_nan=False), what
        except (TypeError, ValueError) as e:
            raise InputError(f"{what}: cannot be written as JSON ({e})") from None
    if isinstance(x, (str, _os.PathLike)):
        return None, _os.fspath(x)
    raise InputError(f"{what}: expected a dict or a file path, got {type(x).__name__}")


# ---------------------------------------------------------------------------------------------------------------
# scenario and budget

def _scenario_out(t):
    defined, reason, result = t
    if not defined:
        raise HeadingUndefined(reason)
    return result


def example_6_1() -> dict:
    """Groves Example 6.1 step by step: the object of ``maghead example --json`` (angles in deg and rad, uT)."""
    return _scenario_out(_core.example_6_1())


def scenario(s) -> dict:
    """The Example 6.1 chain on a scenario (a dict with the keys of docs/scenario.md, or a JSON file path).

    Returns the object of ``maghead scenario --json``. Raises InputError (bad key or value, naming it) or
    HeadingUndefined.
    """
    text, source = _document(s, "scenario")
    return _scenario_out(_core.scenario_text(text, source) if text is not None else _core.scenario_file(source))


def budget(scenario, monte_carlo=None, seed=None, sweep=None, **unknown) -> dict:
    """Heading error budget of a scenario (dict or path) with an optional ``sigma`` block: the object of
    ``maghead budget --json`` (contributions_deg, interaction_deg, sensitivities, monte_carlo, sweep), plus
    ``linearised_std`` (total_deg, per_source_deg) when a sigma block is given.

    monte_carlo: number of trials (needs ``sigma``); seed: its seed (default 0; results depend on it only);
    sweep: "yaw", "dip" or "latitude" (a yaw sweep adds the fitted deviation curve A..E).
    """
    if unknown:
        _check_kwargs("budget", unknown, ("monte_carlo", "seed", "sweep"))
    text, source = _document(scenario, "scenario")
    n = -1
    if monte_carlo is not None:
        if isinstance(monte_carlo, bool) or not isinstance(monte_carlo, (int, _np.integer)):
            raise InputError(f"monte_carlo: expected a number of trials, got {monte_carlo!r}")
        n = int(monte_carlo)
        if n < 1:
            raise InputError(f"monte_carlo: N must be at least 1, got {n}")
    if seed is not None and monte_carlo is None:
        raise InputError("seed: needs monte_carlo")
    s = 0 if seed is None else int(seed)
    if s < 0:
        raise InputError(f"seed: must be >= 0, got {s}")
    if sweep is not None and not isinstance(sweep, str):
        raise InputError(f"sweep: expected yaw, dip or latitude, got {sweep!r}")
    return _scenario_out(_core.budget(text, source, n, s, sweep or ""))


def budget_samples(scenario, n: int = 10000, seed: int = 0) -> _np.ndarray:
    """n heading errors (deg) of the scenario with random errors drawn from its ``sigma`` block (all sources at
    once), for histograms. Same distribution as :func:`budget`'s Monte Carlo, not the same draws."""
    text, source = _document(scenario, "scenario")
    return _core.budget_samples(text, source, int(n), int(seed))


# ---------------------------------------------------------------------------------------------------------------
# geomagnetic field

_FIELD_KEYS = ("X_nT", "Y_nT", "Z_nT", "H_nT", "F_nT", "I_deg", "D_deg", "GV_deg", "Xdot_nT_per_yr",
               "Ydot_nT_per_yr", "Zdot_nT_per_yr", "Hdot_nT_per_yr", "Fdot_nT_per_yr", "Idot_deg_per_yr",
               "Ddot_deg_per_yr")


def field(lat_deg, lon_deg, height_km=0.0, date=None, model="wmm2025", extrapolate=False, **unknown) -> dict:
    """The geomagnetic field of a model at WGS84 points.

    lat_deg, lon_deg (deg), height_km (above the ellipsoid, km) and date broadcast together (NumPy rules); date is a
    decimal year, a ``YYYY-MM-DD`` string, a ``datetime.date`` or a ``numpy.datetime64`` (default: today, UTC).
    model: "wmm2025" (default), "wmmhr2025", "igrf14" or a coefficient file path.

    Returns a dict with the keys of ``maghead field --json``: model, date_decimal_year, lat_deg, lon_deg, height_km,
    X_nT, Y_nT, Z_nT (north, east, down: geodetic NED at the point), H_nT, F_nT, I_deg (dip, + down), D_deg
    (declination, + east), GV_deg (grid variation, NaN where |lat| < 55 deg), the annual rates Xdot_nT_per_yr ...
    Ddot_deg_per_yr, uncertainty (dict of 1-sigma arrays X_nT ... D_deg, or None for models without an error
    model) and zone ("ok", "caution", "blackout"). Arrays have the broadcast shape (scalars for scalar input).
    """
    if unknown:
        _check_kwargs("field", unknown, ("height_km", "date", "model", "extrapolate"))
    if not isinstance(model, (str, _os.PathLike)):
        raise InputError(f"model: expected a model name or a file path, got {model!r}")
    year = decimal_year(_today() if date is None else date, "date")
    parts = [_array("lat_deg", lat_deg), _array("lon_deg", lon_deg), _array("height_km", height_km),
             _array("date", year)]
    try:
        b = _np.broadcast_arrays(*parts)
    except ValueError:
        raise InputError("field: lat_deg, lon_deg, height_km and date do not broadcast together (shapes "
                         + ", ".join(str(p.shape) for p in parts) + ")") from None
    shape = b[0].shape
    flat = [_np.ascontiguousarray(x.reshape(-1)) for x in b]
    r = _core.field_points(flat[0], flat[1], flat[2], flat[3], _os.fspath(model), bool(extrapolate))

    def shaped(a):
        a = a.reshape(shape)
        return a[()] if not shape else a

    out = {"model": r["model"], "date_decimal_year": shaped(flat[3]), "lat_deg": shaped(flat[0]),
           "lon_deg": shaped(flat[1]), "height_km": shaped(flat[2])}
    for k in _FIELD_KEYS:
        out[k] = shaped(r[k])
    u = r["uncertainty"]
    out["uncertainty"] = None if u is None else {k: shaped(v) for k, v in u.items()}
    zone = _ZONES[r["zone_code"]].reshape(shape)
    out["zone"] = str(zone[()]) if not shape else zone
    return out


# ---------------------------------------------------------------------------------------------------------------
# calibration

_CAL_FIGURES = ("residual_rms", "raw_residual_rms", "fit_error_percent", "coverage", "condition_number",
                "heading_error_deg", "samples_used", "outliers", "repeated_rows_removed",
                "heading_error_residual_deg", "heading_error_parameters_deg", "model_selection", "reason",
                "mag_axes_fit")


class Calibration:
    """Hard and soft iron of a magnetometer (Groves eq. 6.9): m_m = b_m + W m, corrected m = W^-1 (m_m - b_m).

    hard_iron: b_m (3,), unit of the data, sensor axes; soft_iron: W = I + M_m (3, 3); correction: W^-1 (3, 3)
    (Fusion/Magneto: m_c = S (m - h), S = correction, h = hard_iron); field_magnitude: the norm of the corrected
    field (reference F or fitted), unit of the data, or None. The quality figures (residual_rms, coverage, ...) are
    those of ``maghead calibrate`` (None when unknown, e.g. a file without them). ``to_dict()`` / ``save()`` give
    the CLI's calibration JSON; ``Calibration.load(path)`` reads one (as ``maghead heading --calibration``).
    """

    def __init__(self, hard_iron, soft_iron=None, field_magnitude=None, *, correction=None, info=None):
        b = _array("hard_iron", hard_iron, 1)
        if b.shape != (3,):
            raise InputError(f"hard_iron: expected shape (3,), got {b.shape}")
        if soft_iron is None and correction is None:
            soft_iron = _np.eye(3)
        if soft_iron is None:
            c = _array("correction", correction, 2)
            if c.shape != (3, 3):
                raise InputError(f"correction: expected shape (3, 3), got {c.shape}")
            W = _np.linalg.inv(c)
        else:
            W = _array("soft_iron", soft_iron, 2)
            if W.shape != (3, 3):
                raise InputError(f"soft_iron: expected shape (3, 3), got {W.shape}")
        # The library's checks (finite, invertible, field_magnitude > 0), with its messages.
        doc = {"hard_iron": b.tolist(), "soft_iron": W.tolist()}
        if field_magnitude is not None:
            doc["field_magnitude"] = _scalar("field_magnitude", field_magnitude)
        b2, W2, F = _core.calibration_from_text(_json.dumps(doc, allow_nan=True), "calibration")
        self.hard_iron = b2
        self.soft_iron = W2
        self.correction = _np.linalg.inv(W2)
        self.field_magnitude = F
        self._info = dict(info or {})

    @classmethod
    def load(cls, path) -> "Calibration":
        """Reads a calibration file (``maghead calibrate --output``); InputError names the file and key."""
        p = _os.fspath(path)
        b, W, F = _core.read_calibration_file(p)
        with open(p, encoding="utf-8") as f:
            info = _json.load(f)
        c = cls.__new__(cls)
        c.hard_iron, c.soft_iron, c.correction, c.field_magnitude = b, W, _np.linalg.inv(W), F
        c._info = info
        return c

    @classmethod
    def from_dict(cls, d: dict, source: str = "calibration") -> "Calibration":
        """A calibration from the JSON object of a calibration file (same checks and messages)."""
        text, _ = _document(d, source)
        b, W, F = _core.calibration_from_text(text, source)
        c = cls.__new__(cls)
        c.hard_iron, c.soft_iron, c.correction, c.field_magnitude = b, W, _np.linalg.inv(W), F
        c._info = dict(d)
        return c

    def apply(self, mag) -> _np.ndarray:
        """Corrected samples W^-1 (m - b_m) of mag (N, 3) (or one (3,) sample), in the unit of the data."""
        m = _array("mag", mag)
        if m.shape[-1:] != (3,) or m.ndim > 2:
            raise InputError(f"mag: expected shape (N, 3) or (3,), got {m.shape}")
        return (m - self.hard_iron) @ self.correction.T

    def to_dict(self) -> dict:
        """The calibration file's JSON object (required keys and the informative ones)."""
        d = dict(self._info)
        d["hard_iron"] = self.hard_iron.tolist()
        d["soft_iron"] = self.soft_iron.tolist()
        d["correction"] = self.correction.tolist()
        if self.field_magnitude is not None:
            d["field_magnitude"] = self.field_magnitude
        return d

    def save(self, path) -> None:
        """Writes the calibration file (the JSON of ``maghead calibrate --output``)."""
        with open(_os.fspath(path), "w", encoding="utf-8") as f:
            f.write(_json.dumps(self.to_dict(), indent=2, default=_json_default) + "\n")

    @property
    def model(self):
        """The fitted model ("sphere", "diagonal", "ellipsoid", "attitude-aided", "horizontal"), or None;
        ``model_selection`` says why it was chosen."""
        return self._info.get("method")

    @property
    def status(self):
        """"ok", or "poor" (the correction makes the dip/norm spread worse, or the hard iron is barely
        determined: ``reason`` says which); None for a file without it."""
        return self._info.get("status")

    @property
    def hard_iron_sigma(self):
        """1-sigma of hard_iron per axis (3,), unit of the data (from the fit's covariance over time blocks), or
        None when unknown (a file without it)."""
        v = self._info.get("hard_iron_sigma")
        return None if v is None else _np.asarray(v, dtype=_np.float64)

    @property
    def soft_iron_sigma(self):
        """1-sigma of each element of soft_iron (3, 3), or None when unknown."""
        v = self._info.get("soft_iron_sigma")
        return None if v is None else _np.asarray(v, dtype=_np.float64)

    @property
    def consistency(self):
        """With the down direction of each sample (acc or attitudes): the dip and field-norm spread over heading
        sectors before and after the correction (dict: dip_spread_before_deg, dip_spread_after_deg,
        norm_spread_before_percent, norm_spread_after_percent, dip_worse, norm_worse, samples, sectors, and
        axes_fit when another mapping of the magnetometer's axes steadies the dip), or None."""
        v = self._info.get("consistency")
        return None if v is None else _json.loads(_json.dumps(v))

    @property
    def notes(self) -> list:
        return list(self._info.get("notes", []))

    def __getattr__(self, name):
        if name in _CAL_FIGURES:
            return self.__dict__.get("_info", {}).get(name)
        raise AttributeError(name)

    def __repr__(self) -> str:
        b = ", ".join(f"{x:.4g}" for x in self.hard_iron)
        return f"Calibration(model={self.model!r}, hard_iron=[{b}], field_magnitude={self.field_magnitude!r})"


def _drop_repeated(m: _np.ndarray):
    """Rows kept when consecutive identical rows are dropped (a slow magnetometer's held value)."""
    if len(m) < 2:
        return _np.ones(len(m), bool)
    keep = _np.ones(len(m), bool)
    keep[1:] = _np.any(m[1:] != m[:-1], axis=1)
    return keep


def calibrate(mag, acc=None, *, model=None, field_magnitude=None, field_ned=None, attitude_deg=None, lat_deg=None,
              lon_deg=None, height_km=0.0, date=None, robust="cauchy", geomag_model="wmm2025",
              drop_repeated=True, mag_axes="x,y,z", accept_poor=False, **unknown) -> Calibration:
    """Hard and soft iron from a recording ``mag`` (N, 3), any one unit (as ``maghead calibrate``).

    acc: the accelerometer's specific force (N, 3), sensor axes, any unit (optional, as the CLI's ax, ay, az
    columns): the down direction of each sample, for the level-swing (horizontal) model and the consistency check
    (the dip and norm spread before and after, ``Calibration.consistency``). model: None (default: chosen from the
    input as the CLI does, and ``model_selection`` says why: attitudes and a nav-frame field -> "attitude-aided", a
    level swing -> "horizontal", else "ellipsoid"), "sphere", "diagonal", "ellipsoid", "attitude-aided" (needs
    attitude_deg (N, 3) roll, pitch, yaw in deg and field_ned or a position) or "horizontal" (needs acc or
    attitude_deg). Reference field: field_magnitude (data unit), field_ned (N, E, D, data unit) or
    lat_deg/lon_deg/date (the geomagnetic model, data assumed in uT); without one W has det 1 and F is fitted.
    robust: "cauchy", "huber" or "none". drop_repeated: drop rows that repeat the previous sample (the CLI's
    default). mag_axes: for a magnetometer on its own chip, the magnetometer axis along the sensor's x, y, z (the
    accelerometer's and the attitudes' frame; MPU-9250: "y,x,-z"): acc and the attitudes are turned into the
    magnetometer's axes and the result is in them, as the data are. With acc or attitudes, a dip that another
    mapping of the magnetometer's axes keeps four times steadier gives a warning naming it (``mag_axes_fit``).

    Raises CalibrationRefused when the data cannot determine the model (with the simpler model they support),
    CalibrationPoor (a CalibrationRefused) when the fit makes the dip or norm less consistent or the hard iron is
    barely determined, unless accept_poor (the Calibration is then returned, ``status`` "poor"; the CLI's
    --accept-poor), InputError for bad arguments.
    """
    if unknown:
        _check_kwargs("calibrate", unknown, ("acc", "model", "field_magnitude", "field_ned", "attitude_deg", "lat_deg",
                                             "lon_deg", "height_km", "date", "robust", "geomag_model",
                                             "drop_repeated", "mag_axes", "accept_poor"))
    m = _array("mag", mag, 2, 3)
    att = None if attitude_deg is None else _array("attitude_deg", attitude_deg, 2, 3)
    f = None if acc is None else _array("acc", acc, 2, 3)
    point = lat_deg is not None or lon_deg is not None or date is not None
    if (field_magnitude is not None) + (field_ned is not None) + point > 1:
        raise InputError("give only one of field_magnitude, field_ned and lat_deg/lon_deg/date")
    F = H = None
    ned = None
    source = None
    if field_magnitude is not None:
        F = _scalar("field_magnitude", field_magnitude, positive=True)
        source = "field_magnitude"
    elif field_ned is not None:
        ned = _array("field_ned", field_ned, 1)
        if ned.shape != (3,):
            raise InputError(f"field_ned: expected three numbers N, E, D, got shape {ned.shape}")
        if not (_np.all(_np.isfinite(ned)) and _np.linalg.norm(ned) > 0):
            raise InputError("field_ned: the field vector must be finite and non-zero")
        F = float(_np.linalg.norm(ned))
        source = "field_ned"
    elif point:
        if lat_deg is None or lon_deg is None or date is None:
            raise InputError("the geomagnetic model needs all of lat_deg, lon_deg and date")
        p = field(_scalar("lat_deg", lat_deg), _scalar("lon_deg", lon_deg), _scalar("height_km", height_km),
                  date, model=geomag_model)
        ned = _np.array([p["X_nT"], p["Y_nT"], p["Z_nT"]]) / 1000.0  # nT -> uT (the data are assumed in uT)
        F = float(p["F_nT"]) / 1000.0
        source = f"{geomag_model} at lat_deg/lon_deg/date, uT assumed"
    if ned is not None:
        H = float(_np.hypot(ned[0], ned[1]))
    for name, x in (("attitude_deg", att), ("acc", f)):
        if x is not None and len(x) != len(m):
            raise InputError(f"{name}: {len(x)} rows, mag has {len(m)}")
    repeated = 0
    if drop_repeated:
        keep = _drop_repeated(m)
        repeated = int(len(m) - keep.sum())
        if repeated:
            m = _np.ascontiguousarray(m[keep])
            att = None if att is None else _np.ascontiguousarray(att[keep])
            f = None if f is None else _np.ascontiguousarray(f[keep])
    if model is not None and not (isinstance(model, str) and model):
        raise InputError(f"model: expected a model name or None, got {model!r}")
    _check_axes("x,y,z", mag_axes)
    if F is not None and len(m) and _np.all(_np.isfinite(m)):
        u = _core.field_unit_check(m, F)
        if u is not None:
            _warnings.warn(f"the field norms (median {u[0]:.4g}) are {u[1]:.3g} times the reference magnitude {F:.4g} "
                           f"({source})" + (f"; {u[2]}" if u[2] else ""), FieldUnitWarning, stacklevel=2)
    result, status, reason_code, suggested, axes = _core.calibrate(m, model or "", F, H, att, f, ned, str(robust),
                                                                   mag_axes)
    result["repeated_rows_removed"] = repeated
    if axes is not None:
        spec, mirror, dip, spread = axes
        magnitude_only = result.get("method") in ("sphere", "diagonal", "ellipsoid")
        _warnings.warn(
            _axes_text(result["consistency"]["dip_spread_after_deg"], spec, mirror, dip, spread) + " to " +
            ("" if magnitude_only else "calibrate, ") + "heading and ahrs" +
            (" (this fit holds as it is: a fit of the field's magnitude is the same in any axes)"
             if magnitude_only else ""), MagAxesWarning, stacklevel=2)
    if status == "refused":
        raise CalibrationRefused(result.get("reason", reason_code), reason_code, suggested, result)
    cal = Calibration.from_dict(result, "calibration")
    if status == "poor" and not accept_poor:
        raise CalibrationPoor(result.get("reason", reason_code), cal)
    return cal


def _calibration_of(c):
    if c is None or isinstance(c, Calibration):
        return c
    if isinstance(c, (str, _os.PathLike)):
        return Calibration.load(c)
    if isinstance(c, dict):
        return Calibration.from_dict(c)
    raise InputError(f"calibration: expected a Calibration, a dict or a file path, got {type(c).__name__}")


# ---------------------------------------------------------------------------------------------------------------
# heading

class HeadingResult(dict):
    """A dict of (N,) arrays named like the ``maghead heading`` CLI's columns (roll_deg, pitch_deg,
    magnetic_heading_deg, true_heading_deg, declination_deg, horizontal_field, field_norm, dip_deg, flags; t_s first
    when given), with ``references``: the check references after the last sample (field_norm in the data's unit,
    dip_deg, gravity in the accelerometer's unit) and where they came from (``sources``)."""

    __slots__ = ("_refs", "_sources")

    @property
    def references(self) -> dict:
        f, d, g = self._refs
        return {"field_norm": f, "dip_deg": d, "gravity": g, "sources": dict(self._sources)}


_HEADING_OPTIONS = {"norm_tol", "dip_tol_deg", "tilt_tol", "weak_h", "field_norm", "dip_deg", "gravity",
                    "extrapolate", "t_s"}
_DEFAULTS = dict(_core.DEFAULT_THRESHOLDS)
_DEFAULT_OPTIONS = (_DEFAULTS["norm_tol"], _DEFAULTS["dip_tol_deg"] * _np.pi / 180.0, _DEFAULTS["tilt_tol"],
                    _DEFAULTS["weak_h"])

def _check_axes(sensor_axes, mag_axes):
    for name, v, example in (("sensor_axes", sensor_axes, "x,-y,-z"), ("mag_axes", mag_axes, "y,x,-z")):
        if not isinstance(v, str):
            raise InputError(f"{name}: expected a string such as '{example}', got {v!r}")


def _warn_calibration_axes(cal, mag_axes, stacklevel):
    """MagAxesWarning when the calibration records the axes calibrate found the dip steadiest with (mag_axes_fit)
    and mag_axes is neither that mapping nor its mirror (as the CLI's hint)."""
    fit = None if cal is None else cal.mag_axes_fit
    if not isinstance(fit, str):
        return False
    A, B = _core.mag_axes_matrix(fit), _core.mag_axes_matrix(mag_axes)
    if not (_np.array_equal(A, B) or _np.array_equal(A, -B)):
        _warnings.warn(f"the calibration was found to fit the dip steadiest with the magnetometer's axes taken as "
                       f"{fit} (mag_axes_fit), and mag_axes is {mag_axes!r}: is the magnetometer a chip with axes of "
                       f"its own? give mag_axes={fit!r}", MagAxesWarning, stacklevel=stacklevel + 1)
        return True
    return False


_EYE3 = _np.eye(3)
_ZERO3 = _np.zeros(3)
_DEG = _np.pi / 180.0


def heading(mag, acc=None, *, roll_deg=None, pitch_deg=None, calibration=None, declination_deg=None, lat_deg=None,
            lon_deg=None, height_km=0.0, date=None, model="wmm2025", sensor_axes="x,y,z", mag_axes="x,y,z",
            **thresholds) -> HeadingResult:
    """True heading, roll, pitch and disturbance flags for every sample (the ``maghead heading`` pipeline).

    mag: (N, 3) raw magnetometer, sensor axes, any one unit; acc: (N, 3) specific force, sensor axes (m/s^2 or g)
    for levelling, or roll_deg and pitch_deg (N,) given (body FRD relative to NED). calibration: a Calibration, a
    calibration dict or file (sensor axes, the data's unit). sensor_axes: the sensor axis along body forward,
    right, down (e.g. "x,-y,-z" for FLU/NWU sensors). mag_axes: for a magnetometer whose axes are not the
    accelerometer's, the magnetometer axis along the sensor's x, y, z (MPU-9250: "y,x,-z"; the calibration stays
    in the magnetometer's axes). Declination: declination_deg (deg, + east; one value or (N,)),
    or lat_deg/lon_deg (deg), height_km and date (one value each or (N,) per sample) from ``model``.

    Keyword options (as the CLI's): norm_tol (0.06), dip_tol_deg (4), tilt_tol (0.05), weak_h (0.15); references
    field_norm (data unit; default the calibration's field_magnitude, scaled by the model's F along per-sample
    positions, else a running estimate), dip_deg (default the model's inclination, else a running estimate),
    gravity (1 g in accelerometer units; default from the data); extrapolate (dates outside the model); t_s (N,)
    passed through. Returns a :class:`HeadingResult`; ``flags`` is uint32, bits named by :data:`FLAGS`.
    """
    if thresholds:
        _check_kwargs("heading", thresholds, _HEADING_OPTIONS)
    r = p = None
    if roll_deg is not None or pitch_deg is not None:
        if acc is not None:
            raise InputError("heading: give acc (N, 3) or roll_deg and pitch_deg (N,), not both")
        if roll_deg is None or pitch_deg is None:
            raise InputError("heading: roll_deg and pitch_deg must be given together")
        r = _array("roll_deg", roll_deg, 1) * _DEG
        p = _array("pitch_deg", pitch_deg, 1) * _DEG
    elif acc is None:
        raise InputError("heading: give acc (N, 3), or roll_deg and pitch_deg (N,)")
    if calibration is None:
        cal, b, W = None, _ZERO3, _EYE3
    else:
        cal = _calibration_of(calibration)
        b, W = cal.hard_iron, cal.soft_iron
    opt = _DEFAULT_OPTIONS
    field_norm = dip = gravity = None
    if thresholds:
        o = dict(_DEFAULTS)
        for k in ("norm_tol", "dip_tol_deg", "tilt_tol", "weak_h"):
            if k in thresholds:
                o[k] = _scalar(k, thresholds[k], positive=True)
        opt = (o["norm_tol"], o["dip_tol_deg"] * _DEG, o["tilt_tol"], o["weak_h"])
        if "field_norm" in thresholds:
            field_norm = _scalar("field_norm", thresholds["field_norm"], positive=True)
        if "dip_deg" in thresholds:
            dip = _scalar("dip_deg", thresholds["dip_deg"])
        if "gravity" in thresholds:
            gravity = _scalar("gravity", thresholds["gravity"], positive=True)
    decl = lat = lon = hgt = yr = None
    if declination_deg is not None:
        if lat_deg is not None or lon_deg is not None or date is not None:
            raise InputError("declination_deg cannot be combined with lat_deg/lon_deg/date")
        decl = _array("declination_deg", declination_deg).reshape(-1) * _DEG
    elif lat_deg is not None or lon_deg is not None or date is not None:
        lat, lon, hgt, yr = _model_points(lat_deg, lon_deg, height_km, date)
    if not isinstance(model, (str, _os.PathLike)):
        raise InputError(f"model: expected a model name or a file path, got {model!r}")
    out = HeadingResult()
    _check_axes(sensor_axes, mag_axes)
    warned = _warn_calibration_axes(cal, mag_axes, 2)
    args = (r, p, b, W, sensor_axes, mag_axes, decl, field_norm, None if dip is None else dip * _DEG,
            None if cal is None else cal.field_magnitude, lat, lon, hgt, yr, _os.fspath(model),
            bool(thresholds.get("extrapolate", False)) if thresholds else False, gravity) + opt
    try:
        refs, sources, hints = _core.heading_samples(out, mag, acc, *args)
    except TypeError:
        # pybind11 could not convert an argument: convert here, so that the error names it.
        m = _array("mag", mag, 2, 3)
        a = None if acc is None else _array("acc", acc, 2, 3)
        refs, sources, hints = _core.heading_samples(out, m, a, *args)
    _warn_plausibility(hints, 2)
    if thresholds and thresholds.get("t_s") is not None:
        t = _array("t_s", thresholds["t_s"], 1)
        if len(t) != len(out["flags"]):
            raise InputError(f"t_s: {len(t)} values, mag has {len(out['flags'])} rows")
        cols = dict(out)
        out.clear()
        out["t_s"] = t
        out.update(cols)
    out._refs = refs
    out._sources = sources
    if acc is not None and not warned:
        _dip_axes_check(mag, acc, b, W, mag_axes, 2)
    return out


def _warn_plausibility(hints, stacklevel):
    """The plausibility hints of heading() and ahrs() (maghead/plausibility.hpp; the CLI prints them as hints)."""
    for kind, text in hints:
        _warnings.warn(text, FieldUnitWarning if kind == "field_unit" else FrameWarning, stacklevel=stacklevel + 1)


#: heading()'s dip check runs on at most this many samples, evenly spaced over the recording (as the CLI's).
_DIP_CHECK_SAMPLES = 8192


def _dip_axes_check(mag, acc, b, W, mag_axes, stacklevel):
    """MagAxesWarning when another mapping of the magnetometer's axes keeps the calibrated dip four times steadier
    (the CLI's heading hint): the consistency check over an even subsample of the recording."""
    m, f = _np.asarray(mag, dtype=_np.float64), _np.asarray(acc, dtype=_np.float64)
    idx = _np.unique(_np.linspace(0, len(m) - 1, _DIP_CHECK_SAMPLES).astype(_np.int64)) if len(m) else []
    k = _core.consistency(_np.ascontiguousarray(m[idx]), _np.ascontiguousarray(f[idx]), b, W, mag_axes)
    if k is not None and "mag_axes_fit" in k:
        _warnings.warn(_axes_text(k["dip_spread_after_deg"], k["mag_axes_fit"], k["mag_axes_fit_mirror"],
                                  k["mag_axes_fit_dip_deg"], k["axes_fit"]["dip_spread_deg"]),
                       MagAxesWarning, stacklevel=stacklevel + 1)


def _axes_text(spread, spec, mirror, dip, fit_spread):
    return (f"the calibrated field's angle to gravity (the dip) spreads over {spread:.1f} deg between orientations, "
            f"{fit_spread:.1f} deg with the magnetometer's axes taken as {spec} (mean dip {dip:.1f} deg, north of "
            f"the magnetic equator; south of it {mirror}): is the magnetometer a chip with axes of its own? give "
            f"mag_axes={spec!r}")


def _model_points(lat_deg, lon_deg, height_km, date):
    """lat, lon, height and decimal year as flat arrays (one value each, or one per sample) for the model."""
    if lat_deg is None or lon_deg is None or date is None:
        raise InputError("the geomagnetic model needs all of lat_deg, lon_deg and date")
    return (_array("lat_deg", lat_deg).reshape(-1), _array("lon_deg", lon_deg).reshape(-1),
            _array("height_km", height_km).reshape(-1), _array("date", decimal_year(date, "date")).reshape(-1))


#: HeadingPipeline's plausibility warnings and magnetometer-axes check look at the stream's first this many samples
#: (a stream has no end to wait for; the samples carry no time): enough for the means the hints take and for the
#: board to turn through orientations the axes check can tell apart, early enough in a live loop (41 s at 100 Hz).
_STREAM_CHECK_SAMPLES = 4096


def _stream_window_checks(b, W, mag_axes, axes_warned):
    """HeadingPipeline's checks over its first _STREAM_CHECK_SAMPLES samples, called once by the pipeline with the
    plausibility hints of their results, the samples (mag, acc or None) and the Python frames between this function
    and the user's call: the warnings of heading() (FrameWarning, FieldUnitWarning, MagAxesWarning)."""
    def on_window(hints, mag, acc, callers):
        suffix = f" (over the stream's first {_STREAM_CHECK_SAMPLES} samples)"
        _warn_plausibility([(k, t + suffix) for k, t in hints], 1 + callers)
        if acc is not None and not axes_warned:
            _dip_axes_check(mag, acc, b, W, mag_axes, 1 + callers)
    return on_window


class HeadingPipeline:
    """The heading pipeline as a stream: one sample (or a batch) at a time, keeping its state between calls (the
    previous sample for ``stale``, the running references), as a real-time loop needs.

    Takes the keyword arguments of :func:`heading` except the data (one position: lat_deg, lon_deg, date scalars).
    ``update(mag, acc=None, roll_deg=None, pitch_deg=None)`` takes one sample (3 values each; roll/pitch in deg) and
    returns a dict of floats with the keys of heading()'s columns (``flags`` an int); ``update_batch(mag, acc=None,
    roll_deg=None, pitch_deg=None)`` takes (N, 3) arrays and returns a :class:`HeadingResult`, continuing the same
    state; ``set_declination_deg(d)`` changes the declination for the following samples. The warnings of
    :func:`heading` (FrameWarning, FieldUnitWarning, and MagAxesWarning from the dip's steadiness) come once, over
    the stream's first 4096 samples, from the update that completes them (a stream has no end to wait for).
    """

    def __init__(self, *, calibration=None, declination_deg=None, lat_deg=None, lon_deg=None, height_km=0.0,
                 date=None, model="wmm2025", sensor_axes="x,y,z", mag_axes="x,y,z", **thresholds):
        if thresholds:
            _check_kwargs("HeadingPipeline", thresholds, _HEADING_OPTIONS - {"t_s"})
        cal = _calibration_of(calibration)
        b, W = (_ZERO3, _EYE3) if cal is None else (cal.hard_iron, cal.soft_iron)
        o = dict(_DEFAULTS)
        for k in ("norm_tol", "dip_tol_deg", "tilt_tol", "weak_h"):
            if k in thresholds:
                o[k] = _scalar(k, thresholds[k], positive=True)
        field_norm = _scalar("field_norm", thresholds["field_norm"], True) if "field_norm" in thresholds else None
        dip = _scalar("dip_deg", thresholds["dip_deg"]) if "dip_deg" in thresholds else None
        gravity = _scalar("gravity", thresholds["gravity"], True) if "gravity" in thresholds else None
        for name, v in (("lat_deg", lat_deg), ("lon_deg", lon_deg), ("declination_deg", declination_deg)):
            if v is not None and _np.ndim(v) != 0:
                raise InputError(f"{name}: HeadingPipeline takes one value (use set_declination_deg to change it)")
        decl, point = None, None
        if declination_deg is not None:
            if lat_deg is not None or lon_deg is not None or date is not None:
                raise InputError("declination_deg cannot be combined with lat_deg/lon_deg/date")
            decl = _scalar("declination_deg", declination_deg) * _DEG
        elif lat_deg is not None or lon_deg is not None or date is not None:
            lat, lon, hgt, yr = _model_points(lat_deg, lon_deg, height_km, date)
            if yr.size != 1:
                raise InputError("date: HeadingPipeline takes one date")
            point = (float(lat[0]), float(lon[0]), float(hgt[0]), float(yr[0]))
        _check_axes(sensor_axes, mag_axes)
        axes_warned = _warn_calibration_axes(cal, mag_axes, 2)
        self._p = _core.Pipeline(b, W, sensor_axes, mag_axes, decl, field_norm, None if dip is None else dip * _DEG,
                                 None if cal is None else cal.field_magnitude, point, _os.fspath(model),
                                 bool(thresholds.get("extrapolate", False)), gravity, o["norm_tol"],
                                 o["dip_tol_deg"] * _DEG, o["tilt_tol"], o["weak_h"])
        self._sources = self._p.sources()
        self._p.set_on_window(_stream_window_checks(b, W, mag_axes, axes_warned), _STREAM_CHECK_SAMPLES)
        #: One sample: update(mag (3,), acc (3,) = None, roll_deg = None, pitch_deg = None) -> dict of floats.
        self.update = self._p.update

    def update_batch(self, mag, acc=None, roll_deg=None, pitch_deg=None) -> HeadingResult:
        """Samples (N, 3) in order, continuing the stream's state; returns a HeadingResult."""
        m = _array("mag", mag, 2, 3)
        a = None if acc is None else _array("acc", acc, 2, 3)
        r = None if roll_deg is None else _array("roll_deg", roll_deg, 1) * _DEG
        p = None if pitch_deg is None else _array("pitch_deg", pitch_deg, 1) * _DEG
        out = HeadingResult()
        out._refs = self._p.update_batch(out, m, a, r, p)
        out._sources = self._sources
        return out

    def set_declination_deg(self, declination_deg: float) -> None:
        """Declination (deg, + east) for the following samples."""
        self._p.set_declination_rad(_scalar("declination_deg", declination_deg) * _DEG)

    @property
    def references(self) -> dict:
        """The check references now (field_norm in the data's unit, dip_deg, gravity) and their sources."""
        f, d, g = self._p.references()
        return {"field_norm": f, "dip_deg": d, "gravity": g, "sources": dict(self._sources)}


# ---------------------------------------------------------------------------------------------------------------
# AHRS (gyro-aided attitude and heading, the ``maghead ahrs`` filter)

#: Flag bits of :func:`ahrs`'s ``flags`` array, by name (as in the ``maghead ahrs`` CLI's ``flags`` column).
AHRS_FLAGS: dict = dict(_core.AHRS_FLAGS)
#: The filter's tuning parameters (keyword arguments of :func:`ahrs` and :class:`Ahrs`) with their defaults; units
#: in the names (docs/ahrs.md explains each).
AHRS_PARAMS: dict = dict(_core.AHRS_DEFAULT_PARAMS)

_AHRS_OPTIONS = {"calibration", "declination_deg", "lat_deg", "lon_deg", "height_km", "date", "model",
                 "extrapolate", "sensor_axes", "mag_axes", "gyro_unit", "field_norm", "dip_deg", "sensor_checks"}
_STANDARD_GRAVITY = 9.80665


def ahrs_flag_names(flags) -> list:
    """Names of the AHRS flag bits set in one ``flags`` value (e.g. ``['init', 'rest']``), in bit order."""
    f = int(flags)
    return [name for name, bit in AHRS_FLAGS.items() if f & bit]


class _AhrsConfig:
    """The settings shared by ahrs() and Ahrs: calibration, declination/reference, axes, units, parameters."""

    def __init__(self, func, calibration=None, declination_deg=None, lat_deg=None, lon_deg=None, height_km=0.0,
                 date=None, model="wmm2025", extrapolate=False, sensor_axes="x,y,z", gyro_unit="rad/s",
                 field_norm=None, dip_deg=None, params=None, per_sample=False, mag_axes="x,y,z"):
        # per_sample (ahrs()): declination_deg and the model position may be one value or one per sample; they are
        # kept for the C++ side (the library's reference policy, as the CLI's) instead of evaluated here.
        params = params or {}
        unknown = sorted(set(params) - set(AHRS_PARAMS))
        if unknown:
            raise InputError(f"{func}: unknown keyword argument(s) {', '.join(unknown)} (options: "
                             f"{', '.join(sorted(_AHRS_OPTIONS))}; filter parameters: see maghead.AHRS_PARAMS)")
        self.params = {k: _scalar(k, v) for k, v in params.items()}
        if gyro_unit == "rad/s":
            self.gyro_scale = 1.0
        elif gyro_unit == "deg/s":
            self.gyro_scale = _DEG
        else:
            raise InputError(f"gyro_unit {gyro_unit!r}: use 'rad/s' or 'deg/s'")
        self.gyro_unit = gyro_unit
        cal = _calibration_of(calibration)
        self.cal = cal
        self.b, self.W = (_ZERO3, _EYE3) if cal is None else (cal.hard_iron, cal.soft_iron)
        # References as the CLI: F from the calibration's field_magnitude, dip (and declination) from the model.
        self.field_norm = None if cal is None else cal.field_magnitude
        self.dip_rad = None
        self.declination_rad = 0.0
        self.declination_source = "none (true heading = magnetic heading)"
        self.user_field_norm = None
        self.site_dip_rad = None
        self.declinations_rad = None  # per_sample: (N,) or (1,) array
        self.points = None            # per_sample: lat, lon, height, decimal year arrays
        if not isinstance(model, (str, _os.PathLike)):
            raise InputError(f"model: expected a model name or a file path, got {model!r}")
        self.model = _os.fspath(model)
        self.extrapolate = bool(extrapolate)
        if declination_deg is not None:
            if lat_deg is not None or lon_deg is not None or date is not None:
                raise InputError("give either declination_deg or lat_deg/lon_deg/date, not both")
            if per_sample:
                self.declinations_rad = _array("declination_deg", declination_deg).reshape(-1) * _DEG
            else:
                self.declination_rad = _scalar("declination_deg", declination_deg) * _DEG
            self.declination_source = "declination_deg"
        elif per_sample and (lat_deg is not None or lon_deg is not None or date is not None):
            self.points = _model_points(lat_deg, lon_deg, height_km, date)
            self.declination_source = f"model {model}"
        elif lat_deg is not None or lon_deg is not None or date is not None:
            if lat_deg is None or lon_deg is None or date is None:
                raise InputError("the geomagnetic model needs all of lat_deg, lon_deg and date")
            for name, v in (("lat_deg", lat_deg), ("lon_deg", lon_deg), ("height_km", height_km)):
                if _np.ndim(v) != 0:
                    raise InputError(f"{name}: the AHRS takes one position (one value)")
            f = field(_scalar("lat_deg", lat_deg), _scalar("lon_deg", lon_deg), _scalar("height_km", height_km),
                      date=date, model=model, extrapolate=extrapolate)
            if _np.ndim(f["D_deg"]) != 0:
                raise InputError("date: the AHRS takes one date")
            self.declination_rad = float(f["D_deg"]) * _DEG
            self.dip_rad = self.site_dip_rad = float(f["I_deg"]) * _DEG
            self.declination_source = f"model {model}"
        if field_norm is not None:
            self.field_norm = self.user_field_norm = _scalar("field_norm", field_norm, positive=True)
        if dip_deg is not None:
            self.dip_rad = _scalar("dip_deg", dip_deg) * _DEG
            self.site_dip_rad = None
        # What the stream's plausibility hints compare with: a fixed norm reference and the model's inclination.
        self.hint_norm_source = "field_norm" if self.user_field_norm is not None else (
            "the calibration's field_magnitude" if self.field_norm is not None else "")
        _check_axes(sensor_axes, mag_axes)
        _warn_calibration_axes(cal, mag_axes, 3)
        self.sensor_axes = sensor_axes
        self.mag_axes = mag_axes
        self.acc_scale = None  # m/s^2 (1) or g (9.80665), detected on the first sample as the CLI does
        self.cal_checked = False

    def core(self, sensor_checks=True):
        return _core.Ahrs(self.b, self.W, self.sensor_axes, self.mag_axes, self.declination_rad, self.field_norm,
                          self.dip_rad, self.params, bool(sensor_checks), self.field_norm, self.hint_norm_source,
                          self.site_dip_rad)

    def arrays(self, gyr, acc, mag, n_expected=None):
        """gyr, acc, mag as float64 (N, 3) (no copy when they already are; the units are converted in C++ as the
        samples are staged: self.gyro_scale to rad/s, self.acc_scale to m/s^2, detected here), shapes checked."""
        g = _array("gyr", gyr, 2, 3)
        a = _array("acc", acc, 2, 3)
        m = None if mag is None else _array("mag", mag, 2, 3)
        if len(a) != len(g):
            raise InputError(f"acc: {len(a)} rows, gyr has {len(g)}")
        if m is not None and len(m) != len(g):
            raise InputError(f"mag: {len(m)} rows, gyr has {len(g)}")
        if len(g) == 0:
            return g, a, m
        if self.acc_scale is None:
            n0 = float(_np.linalg.norm(a[0]))
            if not _np.isfinite(n0):
                raise InputError("acc: row 0: not a finite number")
            self.acc_scale = 1.0 if n0 > 3.0 else _STANDARD_GRAVITY
        if not self.cal_checked and m is not None and self.cal is not None and self.cal.field_magnitude:
            have = ~_np.isnan(m).all(axis=1)
            if have.any():
                self.cal_checked = True
                i = int(_np.argmax(have))
                F = float(self.cal.field_magnitude)
                nrm = float(_np.linalg.norm(self.cal.apply(m[i:i + 1])[0]))
                if not (0.5 * F < nrm < 2.0 * F):
                    raise InputError(f"mag: row {i}: the calibration does not fit the data: calibrated |m| = "
                                     f"{nrm:.3f} against its field_magnitude {F:.3f} (another sensor, unit or file?)")
        return g, a, m


def _dt_of(n, t_s, rate_hz, t_prev):
    """Per-sample dt (N,) from t_s (s, strictly increasing) or rate_hz; dt[0] from t_prev (None: first sample)."""
    if t_s is not None:
        t = _array("t_s", t_s, 1)
        if len(t) != n:
            raise InputError(f"t_s: {len(t)} values, gyr has {n} rows")
        if n and not _np.isfinite(t).all():
            raise InputError(f"t_s: row {int(_np.argmax(~_np.isfinite(t)))}: not a finite number")
        dt = _np.empty(n)
        if n:
            dt[0] = 0.0 if t_prev is None else t[0] - t_prev
            dt[1:] = _np.diff(t)
            bad = dt <= 0.0
            if t_prev is None:
                bad[0] = False
            if bad.any():
                i = int(_np.argmax(bad))
                prev = t[i - 1] if i > 0 else t_prev
                raise InputError(f"t_s: row {i}: t_s = {t[i]!r} does not increase (previous {prev!r})")
        return dt, (float(t[-1]) if n else t_prev)
    if rate_hz is None:
        raise InputError("give the sample times t_s (N,) or the sample rate rate_hz")
    dt = _np.full(n, 1.0 / rate_hz)
    return dt, None


_AHRS_DOC_COLUMNS = """roll_deg, pitch_deg (body FRD relative to NED), magnetic_heading_deg and
    true_heading_deg ([0, 360)), declination_deg, heading_sigma_deg and inclination_sigma_deg (1-sigma, deg),
    q (N, 4): Hamilton, scalar first,
    q_w >= 0, rotating body FRD vectors into NED with true north (v_n = q v_b q*), gyro_bias_x_rad_s ..
    gyro_bias_z_rad_s (rad/s, body axes), flags (uint32, bits named by :data:`AHRS_FLAGS`); t_s first when given."""


def ahrs(gyr, acc, mag=None, *, t_s=None, rate_hz=None, calibration=None, declination_deg=None, lat_deg=None,
         lon_deg=None, height_km=0.0, date=None, model="wmm2025", extrapolate=False, sensor_axes="x,y,z",
         mag_axes="x,y,z", gyro_unit="rad/s", field_norm=None, dip_deg=None, smooth=False, sensor_checks=True,
         **params) -> dict:
    """Attitude and heading through motion (the ``maghead ahrs`` filter) for every sample of a recording.

    gyr: (N, 3) angular rate, sensor axes, rad/s (or gyro_unit="deg/s"); acc: (N, 3) specific force, sensor axes,
    m/s^2 or g (detected from the first row, as the CLI); mag: (N, 3) magnetometer, sensor axes, any one unit, a row
    of three NaN = no magnetometer sample at that time (the CLI's empty cells), or None. t_s: (N,) sample times, s,
    strictly increasing; or rate_hz (Hz). calibration: a Calibration, dict or file (sensor axes, the data's unit).
    sensor_axes: the sensor axis along body forward, right, down (e.g. "x,-y,-z"). mag_axes: for a magnetometer on
    its own chip, the magnetometer axis along the sensor's x, y, z (MPU-9250: "y,x,-z"; ICM-20948: "x,-y,-z"; the
    calibration stays in the magnetometer's axes). Declination: declination_deg
    (deg, + east; one value or (N,) per sample) or lat_deg/lon_deg/height_km/date from ``model`` (one position, or
    (N,) per sample along a route, as the CLI's per-row columns: the model is evaluated where the position
    changes), which also gives the dip reference; the field-norm reference is the calibration's field_magnitude,
    scaled by the model's F along a route (field_norm, dip_deg override both; otherwise they are learned over the
    first seconds). smooth: offline forward filter and backward pass over the
    whole recording; else causal (row i depends on rows <= i only). sensor_checks: before the filter, the CLI's
    checks over the first two minutes: whether the gyro fits the accelerometer and magnetometer in gyro_unit (a
    deg/s gyro declared as rad/s moves slowly enough to pass the 2000 deg/s test) and the magnetometer turns with
    the gyro (a chip with axes of its own needs mag_axes); InputError names the row and the argument that fixes it.
    sensor_checks=False skips them (the CLI's --no-sensor-checks; the 2000 deg/s test stays). Further keyword
    arguments: the filter's parameters, by the names of :data:`AHRS_PARAMS`.

    Returns a dict of arrays (the CLI's output columns): """
    cfg = _AhrsConfig("ahrs", calibration, declination_deg, lat_deg, lon_deg, height_km, date, model, extrapolate,
                      sensor_axes, gyro_unit, field_norm, dip_deg, params, per_sample=True, mag_axes=mag_axes)
    if rate_hz is not None:
        rate_hz = _scalar("rate_hz", rate_hz, positive=True)
    g, a, m = cfg.arrays(gyr, acc, mag)
    dt, _ = _dt_of(len(g), t_s, rate_hz, None)
    out = {}
    if t_s is not None:
        out["t_s"] = _array("t_s", t_s, 1)
    lat, lon, hgt, yr = cfg.points if cfg.points is not None else (None, None, None, None)
    hints = _core.ahrs_samples(out, g, a, m, dt, cfg.gyro_scale, cfg.acc_scale or 1.0, cfg.b, cfg.W,
                               cfg.sensor_axes, cfg.mag_axes, cfg.declinations_rad, cfg.user_field_norm, cfg.dip_rad,
                               None if cfg.cal is None else cfg.cal.field_magnitude, lat, lon, hgt, yr, cfg.model,
                               cfg.extrapolate, cfg.params, bool(smooth), bool(sensor_checks))
    _warn_plausibility(hints, 2)
    return out


ahrs.__doc__ += _AHRS_DOC_COLUMNS


def orientation_error(q_est, q_ref) -> dict:
    """BROAD's orientation error metric (Laidig et al. 2021; ``include/maghead/orientation_error.hpp``) per sample:
    q_est and q_ref (N, 4) Hamilton quaternions, scalar first, rotating the same body frame into the same earth
    frame with a vertical third axis (NED as :func:`ahrs`'s ``q``, or ENU; any sign, normalised here). With
    q_diff = q_est q_ref^-1 = (w, x, y, z): ``total_deg`` 2 acos|w|, ``heading_deg`` 2 atan(|z| / |w|) (the rotation
    about the vertical), ``heading_signed_deg`` the same with its sign (positive: the estimate turned about the
    third axis, in NED its heading the larger), ``inclination_deg`` 2 acos sqrt(w^2 + z^2) (the tilt of the
    vertical). Rows where either quaternion is missing (NaN, zero) are NaN. BROAD's figure for a trial is the RMSE
    of each over its movement samples, NaN left out: ``numpy.sqrt(numpy.nanmean(e["heading_deg"][moving] ** 2))``.
    """
    return _core.orientation_error(_array("q_est", q_est, 2, 4), _array("q_ref", q_ref, 2, 4))


def _vec3(name: str, x) -> _np.ndarray:
    a = _array(name, x)
    if a.shape != (3,):
        raise InputError(f"{name}: expected three numbers (X, Y, Z), got shape {a.shape}")
    if not _np.all(_np.isfinite(a)):
        raise InputError(f"{name}: the components must be finite numbers")
    return a


def simulate(motion="tour", *, duration_s=120.0, rate_hz=100.0, mag_rate_hz=None, mag_hold=False, heading_deg=30.0,
             field_norm=None, dip_deg=None, declination_deg=None, lat_deg=None, lon_deg=None, height_km=0.0,
             date=None, model="wmm2025", extrapolate=False, gyro_bias_deg_s=(0.2, -0.3, 0.25),
             gyro_noise_deg_s_sqrt_hz=0.01, acc_noise_m_s2=0.02, mag_noise_uT=0.3, hard_iron_uT=(0, 0, 0),
             magnet_uT=(0, 0, 0), anomaly_uT=(0, 0, 0), disturbance_s=None, sensor_axes="x,y,z", latency_s=0.0,
             seed=1, **unknown) -> dict:
    """A recording simulated from a known motion (``maghead simulate``; ``include/maghead/simulate.hpp``): readings
    from the project's measurement models with the truth beside them, for trying :func:`ahrs`, :func:`heading` and
    :func:`calibrate` on data whose answer is known.

    motion: "tour" (default: rest, two full turns, coning, shaking translation, rests between; 120 s period),
    "turns", "coning", "shaking", "tumble" (a calibration swing: two rolls, a turn, the pitch +-60 deg; each after a
    10 s rest, 40 s period) or "rest". The Earth field: field_norm
    (uT), dip_deg and declination_deg (default: Example 6.1's 45 uT, 40 deg, 10 deg), or the model's at lat_deg,
    lon_deg, height_km and date (as :func:`field`). Sensor errors: gyro_bias_deg_s (sensor axes),
    gyro_noise_deg_s_sqrt_hz (white-noise density), acc_noise_m_s2 and mag_noise_uT (per sample and axis),
    hard_iron_uT (sensor axes, always present: what :func:`calibrate` should find). Disturbances inside
    disturbance_s = (from, to) s (default 40 % to 70 % of the duration), faded in and out over 1 s: magnet_uT (a
    magnet attached to the body, body axes) and anomaly_uT (an environmental field, N, E, D). mag_rate_hz: the
    magnetometer's own rate (rows between its samples are NaN, or repeat the last reading with mag_hold=True).
    sensor_axes: the sensor's mounting, as :func:`ahrs` reads it. latency_s: the IMU's latency (s, at most 1): each
    row's readings are the motion's that long before its time, the truth now's (``ahrs(..., gyro_delay_s=...)``
    undoes it). seed: of the noise (the same on every platform).

    Returns a dict: t_s (N,), gyr (N, 3) rad/s, acc (N, 3) m/s^2, mag (N, 3) uT (NaN rows: no reading), all in
    sensor axes; the truth q (N, 4) body FRD to NED with true north, scalar first (the form of :func:`ahrs`'s
    ``q``), roll_rad, pitch_rad, heading_rad (true, [0, 2 pi)), disturbed (N,) bool (the row's readings carry the
    magnet or the anomaly); field_ned_uT (3,),
    disturbance_s (from, to), declination_deg, dip_deg, field_norm (the field used).
    """
    if unknown:
        _check_kwargs("simulate", unknown, ())
    if not isinstance(motion, str):
        raise InputError(f"motion: expected one of tour, turns, coning, shaking, tumble, rest, got {motion!r}")
    _check_axes(sensor_axes, "x,y,z")
    place = lat_deg is not None or lon_deg is not None or date is not None
    given = field_norm is not None or dip_deg is not None or declination_deg is not None
    if place:
        if given:
            raise InputError("give either lat_deg/lon_deg/date or field_norm/dip_deg/declination_deg, not both")
        if lat_deg is None or lon_deg is None or date is None:
            raise InputError("the geomagnetic model needs all of lat_deg, lon_deg and date")
        f = field(_scalar("lat_deg", lat_deg), _scalar("lon_deg", lon_deg), _scalar("height_km", height_km), date,
                  model=model, extrapolate=extrapolate)
        F, I, D = float(f["F_nT"]) / 1000.0, float(f["I_deg"]), float(f["D_deg"])
    else:
        F = 45.0 if field_norm is None else _scalar("field_norm", field_norm, positive=True)
        I = 40.0 if dip_deg is None else _scalar("dip_deg", dip_deg)
        D = 10.0 if declination_deg is None else _scalar("declination_deg", declination_deg)
    if disturbance_s is None:
        window = (float("nan"), float("nan"))
    else:
        w = _array("disturbance_s", disturbance_s)
        if w.shape != (2,):
            raise InputError(f"disturbance_s: expected (from, to) in s, got shape {w.shape}")
        window = (float(w[0]), float(w[1]))
    if isinstance(seed, bool) or not isinstance(seed, (int, _np.integer)) or not 0 <= int(seed) < 2 ** 64:
        raise InputError(f"seed: expected an integer in [0, 2**64), got {seed!r}")
    mag_rate = 0.0 if mag_rate_hz is None else _scalar("mag_rate_hz", mag_rate_hz, positive=True)
    r = _core.simulate(motion, _scalar("duration_s", duration_s), _scalar("rate_hz", rate_hz), mag_rate,
                       bool(mag_hold), _np.radians(_scalar("heading_deg", heading_deg)), F, _np.radians(D),
                       _np.radians(I), _np.radians(_vec3("gyro_bias_deg_s", gyro_bias_deg_s)),
                       _np.radians(_scalar("gyro_noise_deg_s_sqrt_hz", gyro_noise_deg_s_sqrt_hz)),
                       _scalar("acc_noise_m_s2", acc_noise_m_s2), _scalar("mag_noise_uT", mag_noise_uT),
                       _vec3("hard_iron_uT", hard_iron_uT), _vec3("magnet_uT", magnet_uT),
                       _vec3("anomaly_uT", anomaly_uT), window[0], window[1], sensor_axes,
                       _scalar("latency_s", latency_s), int(seed))
    r["declination_deg"], r["dip_deg"], r["field_norm"] = D, I, F
    return r


def nav_from_enu_sensor(q_enu_s, sensor_axes="x,y,z"):
    """References that rotate the sensor frame into ENU (BROAD's, and many motion-capture systems') as :func:`ahrs`'s
    ``q``: body FRD to NED (w >= 0), the body as ``sensor_axes`` maps it (e.g. "x,-y,-z" for a sensor x forward, y
    left, z up). (N, 4) in, (N, 4) out; missing rows (NaN) stay NaN. The heading is the reference's north: a
    reference whose "north" is magnetic compares with magnetic_heading_deg."""
    _check_axes(sensor_axes, "x,y,z")
    return _core.nav_from_enu_sensor(_array("q_enu_s", q_enu_s, 2, 4), sensor_axes)


class Ahrs:
    """The AHRS as a stream (a real-time loop): one sample or a batch at a time, the filter's state kept between
    calls; the same numbers as :func:`ahrs` (causal) on the concatenated samples.

    Takes the keyword arguments of :func:`ahrs` except the data and ``smooth`` (rate_hz: the default sample
    interval when no time is given to update). ``update(gyr, acc, mag=None, *, t_s=None, dt_s=None)``: one sample
    (3 values each; mag None or three NaN = no magnetometer sample), the time as t_s (s, increasing), dt_s (s since
    the previous sample) or 1 / rate_hz; returns a dict of floats (q a (4,) array, flags an int).
    ``update_batch(gyr, acc, mag=None, *, t_s=None)``: (N, 3) arrays, returns the dict of arrays of :func:`ahrs`.
    ``set_declination_deg(d)`` changes the declination from the next sample; ``reset()`` re-initialises. The sensor
    checks of :func:`ahrs` (gyro unit, magnetometer axes) run on the stream's first two minutes too: a stream cannot
    hold its samples until the verdict, so a verdict against the input is a warning (GyroUnitWarning or
    MagAxesWarning, once, from the update that brought it) instead of an InputError; sensor_checks=False skips them.
    The plausibility warnings of :func:`ahrs` (FrameWarning, FieldUnitWarning) come once too, over the stream's first
    two minutes (from the update that completes them). ``reset()`` keeps what the checks found: the sensor is the
    same.
    """

    def __init__(self, *, rate_hz=None, calibration=None, declination_deg=None, lat_deg=None, lon_deg=None,
                 height_km=0.0, date=None, model="wmm2025", extrapolate=False, sensor_axes="x,y,z",
                 mag_axes="x,y,z", gyro_unit="rad/s", field_norm=None, dip_deg=None, sensor_checks=True, **params):
        self._cfg = _AhrsConfig("Ahrs", calibration, declination_deg, lat_deg, lon_deg, height_km, date, model,
                                extrapolate, sensor_axes, gyro_unit, field_norm, dip_deg, params, mag_axes=mag_axes)
        self._rate = None if rate_hz is None else _scalar("rate_hz", rate_hz, positive=True)
        self._f = self._cfg.core(sensor_checks)
        self._t_prev = None

    def update(self, gyr, acc, mag=None, *, t_s=None, dt_s=None) -> dict:
        """One sample; see the class docstring."""
        def one(name, x):
            v = _array(name, x)
            if v.shape != (3,):
                raise InputError(f"{name}: expected 3 values, got shape {v.shape}")
            return v.reshape(1, 3)

        g, a, m = self._cfg.arrays(one("gyr", gyr), one("acc", acc), None if mag is None else one("mag", mag))
        if t_s is not None and dt_s is not None:
            raise InputError("update: give t_s or dt_s, not both")
        if t_s is not None:
            t = _scalar("t_s", t_s)
            dt = 0.0 if self._t_prev is None else t - self._t_prev
            if self._t_prev is not None and not dt > 0:
                raise InputError(f"t_s: t_s = {t!r} does not increase (previous {self._t_prev!r})")
        elif dt_s is not None:
            dt = _scalar("dt_s", dt_s, positive=True)
        elif self._rate is not None:
            dt = 1.0 / self._rate
        elif not self._f.initialized():
            dt = 0.0  # the first sample's dt is not used
        else:
            raise InputError("update: give t_s or dt_s (or rate_hz when constructing Ahrs)")
        c = self._cfg
        r = self._f.update(g[0], a[0], None if m is None else m[0], dt, c.gyro_scale, c.acc_scale)
        if t_s is not None:
            self._t_prev = t  # only once the sample is taken
        self._warn_sensor_check()
        return r

    def update_batch(self, gyr, acc, mag=None, *, t_s=None) -> dict:
        """(N, 3) arrays in order, continuing the stream; returns the dict of arrays of :func:`ahrs`."""
        g, a, m = self._cfg.arrays(gyr, acc, mag)
        if t_s is None and self._rate is None:
            raise InputError("update_batch: give t_s (N,) (or rate_hz when constructing Ahrs)")
        dt, t_last = _dt_of(len(g), t_s, self._rate, self._t_prev if t_s is not None else None)
        if t_s is None and len(g) and not self._f.initialized():
            dt[0] = 0.0
        out = {}
        if t_s is not None:
            out["t_s"] = _array("t_s", t_s, 1)
        self._f.update_batch(out, g, a, m, dt, self._cfg.gyro_scale, self._cfg.acc_scale or 1.0)
        if t_s is not None:
            self._t_prev = t_last
        self._warn_sensor_check()
        return out

    def _warn_sensor_check(self):
        verdict = self._f.take_sensor_message()
        if verdict is not None:
            kind, message = verdict
            _warnings.warn(message + " (the results so far are computed with the settings given; create the Ahrs "
                           "again with the fix)", MagAxesWarning if kind == "mag_axes" else GyroUnitWarning,
                           stacklevel=3)
        _warn_plausibility([(k, t + " (over the stream's first two minutes)") for k, t in self._f.take_hints()], 3)

    def set_declination_deg(self, declination_deg: float) -> None:
        """Declination (deg, + east) from the next sample."""
        self._f.set_declination_rad(_scalar("declination_deg", declination_deg) * _DEG)

    def reset(self) -> None:
        """Back to the uninitialised state: the next sample initialises (levelling + compass)."""
        self._f.reset()
        self._t_prev = None

    @property
    def references(self) -> dict:
        """The magnetic references now (field_norm in the data's unit, dip_deg; 0 until known) and the estimated
        hard-iron change (body axes, the data's unit)."""
        f, d, x, y, z = self._f.references()
        return {"field_norm": f, "dip_deg": d, "hard_iron_change": _np.array([x, y, z]),
                "declination": self._cfg.declination_source}
