"""Horizontal wind versus altitude with an optional embedded (1 - cos) gust.

The wind is given as the velocity of the air relative to the Earth (the direction it blows toward),
in north/east components, so that it enters eq. 23 as V_w. A profile of zeros is still air.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .vehicle_models import interp_at, search


class WindParams(NamedTuple):
    alt_ft: np.ndarray
    north_ft_s: np.ndarray
    east_ft_s: np.ndarray
    gust_amp_ft_s: float
    gust_center_ft: float
    gust_half_width_ft: float
    gust_toward_rad: float  # azimuth (from north, clockwise) that the gust blows toward


def still_air():
    z = np.zeros(2)
    return WindParams(np.array([0.0, 1.0e6]), z, z.copy(), 0.0, 0.0, 1.0, 0.0)


@njit(cache=True)
def wind_ned(wp, h_ft, scale, dir_offset_rad, gust_extra_ft_s):
    """Wind (north, east, down) in ft/s at altitude h_ft, as an array; see ``wind_ned_xyz``."""
    n, e, dn = wind_ned_xyz(wp, h_ft, scale, dir_offset_rad, gust_extra_ft_s)
    out = np.empty(3)
    out[0], out[1], out[2] = n, e, dn
    return out


@njit(cache=True)
def wind_ned_xyz(wp, h_ft, scale, dir_offset_rad, gust_extra_ft_s):
    """Wind (north, east, down) in ft/s at altitude h_ft.

    scale, dir_offset_rad and gust_extra_ft_s are the Monte Carlo dispersions of the profile
    magnitude, its direction (rotated clockwise seen from above) and the gust amplitude.
    """
    j = search(wp.alt_ft, h_ft)
    vn = interp_at(wp.alt_ft, wp.north_ft_s, j, h_ft) * scale
    ve = interp_at(wp.alt_ft, wp.east_ft_s, j, h_ft) * scale
    amp = wp.gust_amp_ft_s + gust_extra_ft_s
    if amp != 0.0:
        d = abs(h_ft - wp.gust_center_ft)
        if d < wp.gust_half_width_ft:
            g = 0.5 * amp * (1.0 + math.cos(math.pi * d / wp.gust_half_width_ft))
            vn += g * math.cos(wp.gust_toward_rad)
            ve += g * math.sin(wp.gust_toward_rad)
    c, s = math.cos(dir_offset_rad), math.sin(dir_offset_rad)
    return c * vn - s * ve, s * vn + c * ve, 0.0
