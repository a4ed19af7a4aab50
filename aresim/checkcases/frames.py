"""Local-level frame helpers the NESC cases need beyond ``aresim.models.earth`` and ``quat``.

The NESC Euler angles are a yaw-pitch-roll (3-2-1) sequence from the local geodetic north-east-down
(NED) frame to body axes, so the body attitude relative to inertial space, C^{B/I}, is first
referred to NED: C^{B/NED} = C^{B/I} C^{I/NED}.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def geodetic_to_ecef(re_ft, flattening, lat_rad, lon_rad, h_ft):
    """ECEF position (ft) of a point at geodetic latitude, longitude and height above the ellipsoid.

    Parameters
    ----------
    re_ft : float
        Equatorial radius.
    flattening : float
        f = (a - b) / a; 0 for a sphere (then latitude is geocentric).
    lat_rad, lon_rad, h_ft : float
        Geodetic latitude and longitude (rad), height (ft).

    Returns
    -------
    ndarray (3,)
    """
    e2 = flattening * (2.0 - flattening)
    sl, cl = math.sin(lat_rad), math.cos(lat_rad)
    n_ft = re_ft / math.sqrt(1.0 - e2 * sl * sl)  # prime-vertical radius of curvature
    out = np.empty(3)
    out[0] = (n_ft + h_ft) * cl * math.cos(lon_rad)
    out[1] = (n_ft + h_ft) * cl * math.sin(lon_rad)
    out[2] = (n_ft * (1.0 - e2) + h_ft) * sl
    return out


@njit(cache=True)
def dcm_from_euler321(yaw_rad, pitch_rad, roll_rad):
    """C^{B/N} = C1(roll) C2(pitch) C3(yaw): maps local-level components into body components."""
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    c = np.empty((3, 3))
    c[0, 0] = cp * cy
    c[0, 1] = cp * sy
    c[0, 2] = -sp
    c[1, 0] = sr * sp * cy - cr * sy
    c[1, 1] = sr * sp * sy + cr * cy
    c[1, 2] = sr * cp
    c[2, 0] = cr * sp * cy + sr * sy
    c[2, 1] = cr * sp * sy - sr * cy
    c[2, 2] = cr * cp
    return c


@njit(cache=True)
def euler321_from_dcm(c):
    """(yaw, pitch, roll) in rad of C^{B/N}; yaw and roll in (-pi, pi], pitch in [-pi/2, pi/2]."""
    out = np.empty(3)
    out[0] = math.atan2(c[0, 1], c[0, 0])
    # clip: rounding can push |c02| a hair above 1 at pitch +-90 deg
    out[1] = -math.asin(min(1.0, max(-1.0, c[0, 2])))
    out[2] = math.atan2(c[1, 2], c[2, 2])
    return out
