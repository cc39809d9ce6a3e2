"""Type stub of the maghead package (units and frames: see the docstrings in maghead/__init__.py and docs/python.md).

NED navigation frame, forward-right-down body frame, degrees at this interface, fields in nT (geomagnetic models)
or the unit of the magnetometer data.
"""
import datetime
import os
from typing import Any, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
F64 = npt.NDArray[np.float64]
DateLike = Union[float, str, datetime.date, np.datetime64, npt.ArrayLike]
PathLike = Union[str, os.PathLike]

class InputError(ValueError):
    """Malformed input; the message names the argument, file, line or key (as the CLI prints it)."""

class CalibrationRefused(Exception):
    reason: str
    reason_code: str
    suggested_model: Optional[str]
    result: dict
    def __init__(self, reason: str, reason_code: str, suggested_model: Optional[str], result: dict) -> None: ...

class CalibrationPoor(CalibrationRefused):
    calibration: "Calibration"
    def __init__(self, reason: str, calibration: "Calibration") -> None: ...

class SensorCheckWarning(UserWarning): ...
class MagAxesWarning(SensorCheckWarning): ...
class GyroUnitWarning(SensorCheckWarning): ...
class FieldUnitWarning(SensorCheckWarning): ...
class FrameWarning(SensorCheckWarning): ...

class HeadingUndefined(ArithmeticError): ...

FLAGS: dict[str, int]
def flag_names(flags: int) -> list[str]: ...
def decimal_year(date: DateLike, name: str = ...) -> Union[float, F64]: ...

def example_6_1() -> dict[str, Any]: ...
def scenario(s: Union[dict, PathLike]) -> dict[str, Any]: ...
def budget(scenario: Union[dict, PathLike], monte_carlo: Optional[int] = ..., seed: Optional[int] = ...,
           sweep: Optional[Literal["yaw", "dip", "latitude"]] = ...) -> dict[str, Any]: ...
def budget_samples(scenario: Union[dict, PathLike], n: int = ..., seed: int = ...) -> F64: ...

def field(lat_deg: ArrayLike, lon_deg: ArrayLike, height_km: ArrayLike = ..., date: Optional[DateLike] = ...,
          model: Union[str, PathLike] = ..., extrapolate: bool = ...) -> dict[str, Any]:
    """X_nT, Y_nT, Z_nT (geodetic NED at the point), H_nT, F_nT, I_deg, D_deg, GV_deg, rates, uncertainty, zone."""

class Calibration:
    hard_iron: F64
    soft_iron: F64
    correction: F64
    field_magnitude: Optional[float]
    residual_rms: Optional[float]
    raw_residual_rms: Optional[float]
    fit_error_percent: Optional[float]
    coverage: Optional[float]
    condition_number: Optional[float]
    heading_error_deg: Optional[float]
    samples_used: Optional[int]
    outliers: Optional[int]
    repeated_rows_removed: Optional[int]
    model_selection: Optional[str]
    mag_axes_fit: Optional[str]
    def __init__(self, hard_iron: ArrayLike, soft_iron: Optional[ArrayLike] = ...,
                 field_magnitude: Optional[float] = ..., *, correction: Optional[ArrayLike] = ...,
                 info: Optional[dict] = ...) -> None: ...
    @classmethod
    def load(cls, path: PathLike) -> "Calibration": ...
    @classmethod
    def from_dict(cls, d: dict, source: str = ...) -> "Calibration": ...
    def apply(self, mag: ArrayLike) -> F64: ...
    def to_dict(self) -> dict[str, Any]: ...
    def save(self, path: PathLike) -> None: ...
    @property
    def model(self) -> Optional[str]: ...
    @property
    def status(self) -> Optional[str]: ...
    @property
    def consistency(self) -> Optional[dict[str, Any]]: ...
    @property
    def notes(self) -> list[str]: ...

def calibrate(mag: ArrayLike, acc: Optional[ArrayLike] = ..., *,
              model: Optional[Literal["sphere", "diagonal", "ellipsoid", "attitude-aided", "horizontal"]] = ...,
              field_magnitude: Optional[float] = ..., field_ned: Optional[ArrayLike] = ...,
              attitude_deg: Optional[ArrayLike] = ..., lat_deg: Optional[float] = ..., lon_deg: Optional[float] = ...,
              height_km: float = ..., date: Optional[DateLike] = ...,
              robust: Literal["cauchy", "huber", "none"] = ..., geomag_model: str = ...,
              drop_repeated: bool = ..., mag_axes: str = ..., accept_poor: bool = ...) -> Calibration: ...

class HeadingResult(dict[str, np.ndarray]):
    references: dict[str, Any]

def heading(mag: ArrayLike, acc: Optional[ArrayLike] = ..., *, roll_deg: Optional[ArrayLike] = ...,
            pitch_deg: Optional[ArrayLike] = ..., calibration: Union[Calibration, dict, PathLike, None] = ...,
            declination_deg: Optional[ArrayLike] = ..., lat_deg: Optional[ArrayLike] = ...,
            lon_deg: Optional[ArrayLike] = ..., height_km: ArrayLike = ..., date: Optional[DateLike] = ...,
            model: str = ..., sensor_axes: str = ..., mag_axes: str = ..., norm_tol: float = ..., dip_tol_deg: float = ...,
            tilt_tol: float = ..., weak_h: float = ..., field_norm: float = ..., dip_deg: float = ...,
            gravity: float = ..., extrapolate: bool = ..., t_s: Optional[ArrayLike] = ...) -> HeadingResult:
    """(N,) arrays: roll_deg, pitch_deg, magnetic_heading_deg, true_heading_deg, declination_deg,
    horizontal_field, field_norm, dip_deg (unit of mag), flags (uint32, bits in FLAGS)."""

class HeadingPipeline:
    """The heading pipeline as a stream (state kept between calls)."""
    def __init__(self, *, calibration: Union[Calibration, dict, PathLike, None] = ..., declination_deg: Optional[float] = ...,
                 lat_deg: Optional[float] = ..., lon_deg: Optional[float] = ..., height_km: float = ...,
                 date: Optional[DateLike] = ..., model: str = ..., sensor_axes: str = ..., mag_axes: str = ..., norm_tol: float = ...,
                 dip_tol_deg: float = ..., tilt_tol: float = ..., weak_h: float = ..., field_norm: float = ...,
                 dip_deg: float = ..., gravity: float = ..., extrapolate: bool = ...) -> None: ...
    def update(self, mag: ArrayLike, acc: Optional[ArrayLike] = ..., roll_deg: Optional[float] = ...,
               pitch_deg: Optional[float] = ...) -> dict[str, float]:
        """One sample: mag (3,), acc (3,) or roll/pitch (deg); the columns of heading() as floats, flags an int."""
    def update_batch(self, mag: ArrayLike, acc: Optional[ArrayLike] = ..., roll_deg: Optional[ArrayLike] = ...,
                     pitch_deg: Optional[ArrayLike] = ...) -> HeadingResult: ...
    def set_declination_deg(self, declination_deg: float) -> None: ...
    @property
    def references(self) -> dict[str, Any]: ...

AHRS_FLAGS: dict[str, int]
AHRS_PARAMS: dict[str, float]
def ahrs_flag_names(flags: int) -> list[str]: ...

def ahrs(gyr: ArrayLike, acc: ArrayLike, mag: Optional[ArrayLike] = ..., *, t_s: Optional[ArrayLike] = ...,
         rate_hz: Optional[float] = ..., calibration: Union[Calibration, dict, PathLike, None] = ...,
         declination_deg: Optional[ArrayLike] = ..., lat_deg: Optional[ArrayLike] = ...,
         lon_deg: Optional[ArrayLike] = ..., height_km: ArrayLike = ..., date: Optional[DateLike] = ...,
         model: str = ..., extrapolate: bool = ..., sensor_axes: str = ..., mag_axes: str = ..., gyro_unit: Literal["rad/s", "deg/s"] = ...,
         field_norm: Optional[float] = ..., dip_deg: Optional[float] = ..., smooth: bool = ...,
         sensor_checks: bool = ..., **params: float) -> dict[str, np.ndarray]:
    """gyr (N, 3) rad/s (or deg/s), acc (N, 3) m/s^2 or g, mag (N, 3) any unit (NaN row = no sample), sensor axes;
    t_s (N,) s or rate_hz; declination_deg, lat_deg/lon_deg/height_km/date one value or (N,) along a route. Returns (N,) roll_deg, pitch_deg, magnetic_heading_deg, true_heading_deg,
    declination_deg, heading_sigma_deg, inclination_sigma_deg, gyro_bias_{x,y,z}_rad_s (body), flags (uint32, bits
    in AHRS_FLAGS), q (N, 4) Hamilton scalar-first body FRD -> NED (true north), q_w >= 0; t_s when given."""

def orientation_error(q_est: ArrayLike, q_ref: ArrayLike) -> dict[str, np.ndarray]:
    """BROAD's metric per sample of (N, 4) quaternions (same body, same earth frame with a vertical third axis):
    total_deg, heading_deg, heading_signed_deg, inclination_deg; NaN where either is missing."""
def simulate(motion: str = ..., *, duration_s: float = ..., rate_hz: float = ..., mag_rate_hz: Optional[float] = ...,
             mag_hold: bool = ..., heading_deg: float = ..., field_norm: Optional[float] = ...,
             dip_deg: Optional[float] = ..., declination_deg: Optional[float] = ..., lat_deg: Optional[float] = ...,
             lon_deg: Optional[float] = ..., height_km: float = ..., date: Optional[DateLike] = ...,
             model: str = ..., extrapolate: bool = ..., gyro_bias_deg_s: ArrayLike = ...,
             gyro_noise_deg_s_sqrt_hz: float = ..., acc_noise_m_s2: float = ..., mag_noise_uT: float = ...,
             hard_iron_uT: ArrayLike = ..., magnet_uT: ArrayLike = ..., anomaly_uT: ArrayLike = ...,
             disturbance_s: Optional[ArrayLike] = ..., sensor_axes: str = ..., latency_s: float = ...,
             seed: int = ...) -> dict[str, Any]:
    """A recording simulated from a known motion: t_s, gyr, acc, mag (sensor axes) and the truth q, roll_rad,
    pitch_rad, heading_rad, disturbed."""
def nav_from_enu_sensor(q_enu_s: ArrayLike, sensor_axes: str = ...) -> np.ndarray:
    """(N, 4) references rotating the sensor frame into ENU as q_n_b (body FRD -> NED, w >= 0)."""

class Ahrs:
    """The AHRS as a stream (state kept between calls); the same numbers as ahrs() on the concatenated samples."""
    def __init__(self, *, rate_hz: Optional[float] = ..., calibration: Union[Calibration, dict, PathLike, None] = ...,
                 declination_deg: Optional[float] = ..., lat_deg: Optional[float] = ..., lon_deg: Optional[float] = ...,
                 height_km: float = ..., date: Optional[DateLike] = ..., model: str = ..., extrapolate: bool = ...,
                 sensor_axes: str = ..., mag_axes: str = ..., gyro_unit: Literal["rad/s", "deg/s"] = ..., field_norm: Optional[float] = ...,
                 dip_deg: Optional[float] = ..., sensor_checks: bool = ..., **params: float) -> None: ...
    def update(self, gyr: ArrayLike, acc: ArrayLike, mag: Optional[ArrayLike] = ..., *, t_s: Optional[float] = ...,
               dt_s: Optional[float] = ...) -> dict[str, Any]:
        """One sample (3 values each); the columns of ahrs() as floats, q a (4,) array, flags an int."""
    def update_batch(self, gyr: ArrayLike, acc: ArrayLike, mag: Optional[ArrayLike] = ..., *,
                     t_s: Optional[ArrayLike] = ...) -> dict[str, np.ndarray]: ...
    def set_declination_deg(self, declination_deg: float) -> None: ...
    def reset(self) -> None: ...
    @property
    def references(self) -> dict[str, Any]: ...
