"""Earth: zonal gravity (J2-J4, eq. 32-34), geodetic altitude (eq. 35-40 and an exact method),
Earth rotation, and the local north-east-down frame.

Earth parameters travel as an ``EarthParams`` tuple so that the same code serves the rotating oblate
Earth of the Ares-I and the spherical or non-rotating Earths of the NESC check-cases.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from . import ellipsoid


class EarthParams(NamedTuple):
    mu_ft3_s2: float
    re_ft: float          # equatorial radius
    flattening: float     # f = (Re - Rp) / Re; 0 for a sphere
    j2: float
    j3: float
    j4: float
    omega_e_rad_s: float  # 0 for a non-rotating Earth
    theta_g0_rad: float   # Greenwich hour angle at t = 0 (ECI longitude of the prime meridian)


@njit(cache=True)
def gravity_xyz(ep, x, y, z):
    """Gravitational acceleration (ft/s^2, ECI components as a tuple) of the J2-J4 zonal potential.

    V = mu/r [1 - sum_n Jn (Re/r)^n Pn(s)], s = z/r; g = grad V. Equivalent to eq. 32-34 (the paper's
    C1 is the radial factor, C2 the latitude-gradient factor); written from the potential so that it
    can be checked against a numerical gradient.
    """
    rn2 = x * x + y * y + z * z
    rn = math.sqrt(rn2)
    s = z / rn
    u = ep.re_ft / rn
    s2 = s * s
    p2 = 0.5 * (3.0 * s2 - 1.0)
    p3 = 0.5 * (5.0 * s2 * s - 3.0 * s)
    p4 = 0.125 * (35.0 * s2 * s2 - 30.0 * s2 + 3.0)
    dp2 = 3.0 * s
    dp3 = 0.5 * (15.0 * s2 - 3.0)
    dp4 = 0.5 * (35.0 * s2 * s - 15.0 * s)
    u2 = u * u
    u3 = u2 * u
    u4 = u3 * u
    # V = mu/r * (1 - S(r, s)); dV/dr and dV/ds
    sr = ep.j2 * u2 * p2 + ep.j3 * u3 * p3 + ep.j4 * u4 * p4
    # d/dr [mu/r (1 - S)] = -mu/r^2 (1 - S) + mu/r * sum n Jn u^n Pn / r
    nsr = 2.0 * ep.j2 * u2 * p2 + 3.0 * ep.j3 * u3 * p3 + 4.0 * ep.j4 * u4 * p4
    dv_dr = -ep.mu_ft3_s2 / rn2 * (1.0 - sr) + ep.mu_ft3_s2 / rn2 * nsr
    ds = ep.j2 * u2 * dp2 + ep.j3 * u3 * dp3 + ep.j4 * u4 * dp4
    dv_ds = -ep.mu_ft3_s2 / rn * ds
    # ds/dx_i = (e_z - s r_hat)_i / r
    return (dv_dr * x / rn + dv_ds * (-s * x / rn) / rn,
            dv_dr * y / rn + dv_ds * (-s * y / rn) / rn,
            dv_dr * z / rn + dv_ds * (1.0 - s * z / rn) / rn)


@njit(cache=True)
def gravity_eci(ep, r):
    """``gravity_xyz`` of a position array, as an array."""
    gx, gy, gz = gravity_xyz(ep, r[0], r[1], r[2])
    g = np.empty(3)
    g[0], g[1], g[2] = gx, gy, gz
    return g


@njit(cache=True)
def potential(ep, r):
    """The zonal potential V (ft^2/s^2) whose gradient is ``gravity_eci``."""
    rn = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
    s = r[2] / rn
    u = ep.re_ft / rn
    s2 = s * s
    p2 = 0.5 * (3.0 * s2 - 1.0)
    p3 = 0.5 * (5.0 * s2 * s - 3.0 * s)
    p4 = 0.125 * (35.0 * s2 * s2 - 30.0 * s2 + 3.0)
    return ep.mu_ft3_s2 / rn * (1.0 - ep.j2 * u ** 2 * p2 - ep.j3 * u ** 3 * p3 - ep.j4 * u ** 4 * p4)


@njit(cache=True)
def earth_angle(ep, t):
    return ep.theta_g0_rad + ep.omega_e_rad_s * t


@njit(cache=True)
def eci_to_ecef(ep, r, t):
    th = earth_angle(ep, t)
    c, s = math.cos(th), math.sin(th)
    out = np.empty(3)
    out[0] = c * r[0] + s * r[1]
    out[1] = -s * r[0] + c * r[1]
    out[2] = r[2]
    return out


@njit(cache=True)
def ecef_to_eci(ep, r, t):
    th = earth_angle(ep, t)
    c, s = math.cos(th), math.sin(th)
    out = np.empty(3)
    out[0] = c * r[0] - s * r[1]
    out[1] = s * r[0] + c * r[1]
    out[2] = r[2]
    return out


@njit(cache=True)
def geodetic_exact(ep, r_ecef):
    """(geodetic latitude rad, longitude rad, altitude ft) above the ellipsoid; see ``geodetic_xyz``."""
    return geodetic_xyz(ep, r_ecef[0], r_ecef[1], r_ecef[2])


_latitude_altitude = njit(cache=True)(ellipsoid.latitude_altitude)


@njit(cache=True)
def geodetic_xyz(ep, x, y, z):
    """(geodetic latitude rad, longitude rad, altitude ft) of ECEF (x, y, z): ``ellipsoid.latitude_altitude``."""
    lat, h = _latitude_altitude(ep.re_ft, ep.flattening, math.sqrt(x * x + y * y), z)
    return lat, math.atan2(y, x), h


@njit(cache=True)
def altitude_paper(ep, r):
    """Altitude by eq. 35-40 (the SAVANT method): geodetic latitude from the geocentric one with
    the surface relation tan(Phi) = tan(phi)/(1-f)^2, then the distance along that normal to the
    ellipsoid. Kept for comparison with ``geodetic_exact``."""
    re = ep.re_ft
    rp = re * (1.0 - ep.flattening)
    x, y, z = r[0], r[1], r[2]
    rho = math.sqrt(x * x + y * y)
    phi = math.atan2(z, rho)
    big_phi = math.atan(math.tan(phi) / (1.0 - ep.flattening) ** 2)
    cp, sp = math.cos(big_phi), math.sin(big_phi)
    a = (cp / re) ** 2 + (sp / rp) ** 2
    b = -(rho * cp / re ** 2 + z * sp / rp ** 2)
    c = (z / rp) ** 2 + rho * rho / re ** 2 - 1.0
    return -b / a - math.sqrt((b / a) ** 2 - c / a)


@njit(cache=True)
def ned_to_ecef(lat, lon):
    """Columns: north, east, down unit vectors in ECEF at geodetic (lat, lon)."""
    sl, cl = math.sin(lat), math.cos(lat)
    so, co = math.sin(lon), math.cos(lon)
    m = np.empty((3, 3))
    m[0, 0] = -sl * co
    m[1, 0] = -sl * so
    m[2, 0] = cl
    m[0, 1] = -so
    m[1, 1] = co
    m[2, 1] = 0.0
    m[0, 2] = -cl * co
    m[1, 2] = -cl * so
    m[2, 2] = -sl
    return m


@njit(cache=True)
def ned_to_eci(ep, lat, lon, t):
    """Columns: north, east, down unit vectors in ECI at geodetic (lat, lon) and time t."""
    m = ned_to_ecef(lat, lon)
    out = np.empty((3, 3))
    for j in range(3):
        out[:, j] = ecef_to_eci(ep, m[:, j].copy(), t)
    return out


@njit(cache=True)
def ned_vector_to_eci(ep, lat, lon, t, vn, ve, vd):
    """ECI components (array) of a vector given in north-east-down at geodetic (lat, lon) and time t."""
    ox, oy, oz = ned_to_eci_xyz(ep, lat, lon, t, vn, ve, vd)
    out = np.empty(3)
    out[0], out[1], out[2] = ox, oy, oz
    return out


@njit(cache=True)
def ned_to_eci_xyz(ep, lat, lon, t, vn, ve, vd):
    """``ned_vector_to_eci`` as a tuple."""
    sl, cl = math.sin(lat), math.cos(lat)
    so, co = math.sin(lon), math.cos(lon)
    x = -sl * co * vn - so * ve - cl * co * vd
    y = -sl * so * vn + co * ve - cl * so * vd
    z = cl * vn - sl * vd
    th = earth_angle(ep, t)
    c, s = math.cos(th), math.sin(th)
    return c * x - s * y, s * x + c * y, z
