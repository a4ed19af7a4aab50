"""Aerodynamics (eq. 23-31, 61), propulsion (eq. 41-44), mass properties and flexible modes (eq. 50)
of a launch vehicle, as table lookups on parameter tuples built by ``aresim.vehicle``."""
import math
from typing import NamedTuple

import numpy as np
from numba import njit


# the columns of AeroParams.coeffs, in the order aero_coeffs returns them (angles in rad; moments
# about the aero reference point Xa)
AERO_COLUMNS = ("ca", "cn0", "cn_alpha", "cy_beta", "cm_p0", "cm_p_alpha", "cm_y_beta", "cm_r_beta")
A_CA, A_CN0, A_CN_ALPHA, A_CY_BETA, A_CM_P0, A_CM_P_ALPHA, A_CM_Y_BETA, A_CM_R_BETA = range(len(AERO_COLUMNS))


class AeroParams(NamedTuple):
    mach: np.ndarray        # breakpoints
    coeffs: np.ndarray      # (n, 8): one row per Mach breakpoint, AERO_COLUMNS; one array, not eight,
                            # because each array reached through a tuple costs the hot path a reference count
    base_alt_ft: np.ndarray
    base_force_lbf: np.ndarray
    s_ref_ft2: float
    b_ref_ft: float
    xa_ft: float


# the columns of PropMassParams.table: mass flow slug/s (positive), nozzle exit pressure psf, mass slug,
# cg ft (structure frame) and the inertia Ixx, Iyy, Izz, Ixy, Ixz, Iyz slug-ft^2
PROP_COLUMNS = ("mdot_slug_s", "pe_psf", "mass_slug", "cg_x_ft", "cg_y_ft", "cg_z_ft",
                "ixx_slugft2", "iyy_slugft2", "izz_slugft2", "ixy_slugft2", "ixz_slugft2", "iyz_slugft2")
(P_MDOT, P_PE, P_MASS, P_CG_X, P_CG_Y, P_CG_Z, P_IXX, P_IYY, P_IZZ, P_IXY, P_IXZ,
 P_IYZ) = range(len(PROP_COLUMNS))
P_CG = slice(P_CG_X, P_CG_Z + 1)
P_INERTIA = slice(P_IXX, P_IYZ + 1)


class PropMassParams(NamedTuple):
    """Thrust and mass properties tabulated on a uniform grid of nominal burn time tau (s): one row of
    ``PROP_COLUMNS`` per grid point, in one array (each array reached through a tuple costs the hot path
    a reference count). The properties give the columns by name, for analysis tools."""
    dtau_s: float
    table: np.ndarray
    ve_ft_s: float            # exhaust velocity
    ae_ft2: float             # nozzle exit area
    xg_ft: float              # gimbal attach point, structure frame
    delta_max_rad: float
    rcs_max_ftlbf: float

    mdot_slug_s = property(lambda self: self.table[:, P_MDOT])
    pe_psf = property(lambda self: self.table[:, P_PE])
    mass_slug = property(lambda self: self.table[:, P_MASS])
    cg_ft = property(lambda self: self.table[:, P_CG])            # (n, 3)
    inertia = property(lambda self: self.table[:, P_INERTIA])     # (n, 6)


class FlexParams(NamedTuple):
    omega_rad_s: np.ndarray   # (6,)
    zeta: np.ndarray          # (6,)
    phi: np.ndarray           # (3, 6) at the gimbal
    psi: np.ndarray           # (3, 6) at the instrument unit, rad per unit eta
    psi_aft: np.ndarray       # (3, 6) at the aft-skirt rate gyros, rad per unit eta


@njit(cache=True)
def _floor_index(bp, v):
    """The largest i with bp[i] <= v, for bp[0] <= v < bp[-1] (binary search)."""
    lo, hi = 0, bp.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if bp[mid] <= v:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def bracket(bp, v):
    """(i, w) with v = bp[i] + w (bp[i+1] - bp[i]), clamped to the table ends."""
    n = bp.shape[0]
    if v <= bp[0]:
        return 0, 0.0
    if v >= bp[n - 1]:
        return n - 2, 1.0
    lo = _floor_index(bp, v)
    return lo, (v - bp[lo]) / (bp[lo + 1] - bp[lo])


@njit(cache=True)
def aero_coeffs(ap, mach):
    """(CA, CN0, CN_alpha, CY_beta, CM_p0, CM_p_alpha, CM_y_beta, CM_r_beta) at a Mach number.

    One bracket search serves the eight columns.
    """
    i, w = bracket(ap.mach, mach)
    a, b = ap.coeffs[i], ap.coeffs[i + 1]
    return (a[A_CA] + w * (b[A_CA] - a[A_CA]), a[A_CN0] + w * (b[A_CN0] - a[A_CN0]),
            a[A_CN_ALPHA] + w * (b[A_CN_ALPHA] - a[A_CN_ALPHA]), a[A_CY_BETA] + w * (b[A_CY_BETA] - a[A_CY_BETA]),
            a[A_CM_P0] + w * (b[A_CM_P0] - a[A_CM_P0]), a[A_CM_P_ALPHA] + w * (b[A_CM_P_ALPHA] - a[A_CM_P_ALPHA]),
            a[A_CM_Y_BETA] + w * (b[A_CM_Y_BETA] - a[A_CM_Y_BETA]),
            a[A_CM_R_BETA] + w * (b[A_CM_R_BETA] - a[A_CM_R_BETA]))


@njit(cache=True)
def alpha_beta(vm_b):
    """Angle of attack and sideslip of eq. 28-29 (atan2 so that alpha stays defined at any speed)."""
    vm = math.sqrt(vm_b[0] ** 2 + vm_b[1] ** 2 + vm_b[2] ** 2)
    if vm < 1e-9:
        return 0.0, 0.0, 0.0
    return math.atan2(vm_b[2], vm_b[0]), math.asin(max(-1.0, min(1.0, vm_b[1] / vm))), vm


@njit(cache=True)
def tau_index(pm, tau):
    """Grid index and weight for a nominal burn time (clamped to the table)."""
    n = pm.table.shape[0]
    x = tau / pm.dtau_s
    if x <= 0.0:
        return 0, 0.0
    if x >= n - 1:
        return n - 2, 1.0
    i = int(x)
    return i, x - i


@njit(cache=True, inline="always")
def search(bp, x):
    """The bracket np.interp uses for x in the increasing breakpoints bp: -1 below bp[0], len(bp) above
    the last breakpoint, else the largest j with bp[j] <= x."""
    n = bp.shape[0]
    if x > bp[n - 1]:
        return n
    if x < bp[0]:
        return -1
    if x == bp[n - 1]:
        return n - 1
    return _floor_index(bp, x)


@njit(cache=True, inline="always")
def interp_at(bp, fv, j, x):
    """np.interp(x, bp, fv) for the bracket j = search(bp, x), to the bit: the same cases and the same
    arithmetic, so that one search serves several tables on the same breakpoints (np.interp searches
    again on every call, and the hot path calls it for several tables at one time)."""
    n = bp.shape[0]
    if n == 1:
        return fv[0]
    if x != x:
        return x
    if j == -1:
        return fv[0]
    if j >= n - 1:
        return fv[n - 1]
    if bp[j] == x:
        return fv[j]
    slope = (fv[j + 1] - fv[j]) / (bp[j + 1] - bp[j])
    out = slope * (x - bp[j]) + fv[j]
    if out != out:
        out = slope * (x - bp[j + 1]) + fv[j + 1]
        if out != out and fv[j] == fv[j + 1]:
            out = fv[j]
    return out


@njit(cache=True)
def lerp(tab, i, w):
    return tab[i] + w * (tab[i + 1] - tab[i])


@njit(cache=True)
def x_cp_ft(ap, cn0, cna, cmp0, cmpa, alpha):
    """Centre of pressure from the top of the vehicle, eq. 61 (alpha-independent limit at alpha 0)."""
    den = cn0 + cna * alpha
    if abs(den) < 1e-9:
        # alpha -> 0 with CN0 = CMp0 = 0: the ratio tends to CMp_alpha / CN_alpha
        return ap.xa_ft - cmpa * ap.b_ref_ft / cna if cna != 0.0 else ap.xa_ft
    return ap.xa_ft - (cmp0 + cmpa * alpha) * ap.b_ref_ft / den
