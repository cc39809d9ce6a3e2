"""Data simulated from known truth for the Python tests (independent of maghead: numpy only)."""
import numpy as np


def dcm_body_from_nav(roll, pitch, yaw):
    """Groves eq. (2.22): C_n^b from Euler angles (rad), arrays of N -> (N, 3, 3)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    C = np.empty(np.shape(roll) + (3, 3))
    C[..., 0, 0] = cp * cy
    C[..., 0, 1] = cp * sy
    C[..., 0, 2] = -sp
    C[..., 1, 0] = -cr * sy + sr * sp * cy
    C[..., 1, 1] = cr * cy + sr * sp * sy
    C[..., 1, 2] = sr * cp
    C[..., 2, 0] = sr * sy + cr * sp * cy
    C[..., 2, 1] = -sr * cy + cr * sp * sy
    C[..., 2, 2] = cr * cp
    return C


def field_ned(F, D_deg, I_deg):
    """Groves eq. (6.1): the NED field of magnitude F, declination D and dip I (deg)."""
    D, I = np.radians(D_deg), np.radians(I_deg)
    return F * np.array([np.cos(D) * np.cos(I), np.sin(D) * np.cos(I), np.sin(I)])


def random_attitudes(n, rng, max_tilt_deg=40.0):
    roll = np.radians(rng.uniform(-max_tilt_deg, max_tilt_deg, n))
    pitch = np.radians(rng.uniform(-max_tilt_deg, max_tilt_deg, n))
    yaw = np.radians(rng.uniform(0, 360, n))
    return roll, pitch, yaw


def body_readings(roll, pitch, yaw, m_n, g=9.80665):
    """Error-free body-frame field and specific force f_b = C_b_n (0, 0, -g) at the attitudes."""
    C = dcm_body_from_nav(roll, pitch, yaw)
    m_b = C @ m_n
    f_b = C @ np.array([0.0, 0.0, -g])
    return m_b, f_b


def numpy_heading_deg(m_b, f_b=None, roll=None, pitch=None):
    """The plain numpy expression of levelling (Groves eq. 5.101) + eq. (6.6) + wrap to [0, 360)."""
    if f_b is not None:
        roll = np.arctan2(-f_b[:, 1], -f_b[:, 2])
        pitch = np.arctan2(f_b[:, 0], np.hypot(f_b[:, 1], f_b[:, 2]))
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    y = -m_b[:, 1] * cr + m_b[:, 2] * sr
    x = m_b[:, 0] * cp + m_b[:, 1] * sr * sp + m_b[:, 2] * cr * sp
    return np.degrees(np.arctan2(y, x)) % 360.0


def angle_diff_deg(a, b):
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0
