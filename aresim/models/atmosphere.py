"""US Standard Atmosphere 1976, tabulated at start-up from the maintained ``ambiance`` package.

ambiance costs about 0.7 ms per call, far too slow for the plant derivative, so its values are
sampled once on a uniform 20 m grid (geometric altitude) and read back by O(1) linear interpolation
(relative error below 2e-6, tested against ambiance). Above ambiance's 81.02 km ceiling the air is
extended isothermally (exponential pressure and density), which only matters past staging.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit

FT_PER_M = 1.0 / 0.3048
KGM3_TO_SLUGFT3 = 0.3048 ** 3 / 14.59390293720636
PA_TO_PSF = 1.0 / 47.88025898033584

H0_M = -1000.0
DH_M = 20.0
H_TOP_M = 81000.0


class AtmosTable(NamedTuple):
    h0_ft: float
    dh_ft: float
    rho_slug_ft3: np.ndarray
    p_psf: np.ndarray
    a_ft_s: np.ndarray
    scale_height_ft: float  # for the isothermal extension above the table


def build_table():
    """The table, from a cache file when one exists for this ambiance version and grid.

    Importing ambiance pulls in scipy.optimize (about 0.5 s); the cache keeps that out of every
    start-up but the first. The file is derived data only: delete it and it is rebuilt.
    """
    import os
    from importlib.metadata import version
    from pathlib import Path

    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "aresim"
    path = base / f"us76-ambiance{version('ambiance')}-{H0_M:g}-{DH_M:g}-{H_TOP_M:g}.npz"
    try:
        with np.load(path) as z:
            return AtmosTable(float(z["h0_ft"]), float(z["dh_ft"]), z["rho"], z["p"], z["a"], float(z["scale"]))
    except (OSError, KeyError, ValueError):
        pass
    tab = _tabulate()
    try:
        base.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, h0_ft=tab.h0_ft, dh_ft=tab.dh_ft, rho=tab.rho_slug_ft3, p=tab.p_psf, a=tab.a_ft_s,
                 scale=tab.scale_height_ft)
        os.replace(tmp, path)
    except OSError:
        pass
    return tab


def _tabulate():
    import ambiance  # only at start-up

    h_m = np.arange(H0_M, H_TOP_M + 0.5 * DH_M, DH_M)
    atm = ambiance.Atmosphere(h_m)
    rho = atm.density * KGM3_TO_SLUGFT3
    p = atm.pressure * PA_TO_PSF
    a = atm.speed_of_sound * FT_PER_M
    # isothermal scale height at the top: H = R T / g
    t_top = float(atm.temperature[-1])
    g_top = float(atm.grav_accel[-1])
    scale_m = 287.05287 * t_top / g_top
    return AtmosTable(H0_M * FT_PER_M, DH_M * FT_PER_M, rho, p, a, scale_m * FT_PER_M)


@njit(cache=True)
def atmos(tab, h_ft):
    """(density slug/ft^3, pressure psf, speed of sound ft/s) at geometric altitude h_ft."""
    n = tab.rho_slug_ft3.shape[0]
    x = (h_ft - tab.h0_ft) / tab.dh_ft
    if x <= 0.0:
        return tab.rho_slug_ft3[0], tab.p_psf[0], tab.a_ft_s[0]
    if x >= n - 1:
        top = tab.h0_ft + (n - 1) * tab.dh_ft
        e = math.exp(-(h_ft - top) / tab.scale_height_ft)
        return tab.rho_slug_ft3[n - 1] * e, tab.p_psf[n - 1] * e, tab.a_ft_s[n - 1]
    i = int(x)
    w = x - i
    return (tab.rho_slug_ft3[i] + w * (tab.rho_slug_ft3[i + 1] - tab.rho_slug_ft3[i]),
            tab.p_psf[i] + w * (tab.p_psf[i + 1] - tab.p_psf[i]),
            tab.a_ft_s[i] + w * (tab.a_ft_s[i + 1] - tab.a_ft_s[i]))
