"""Aerodynamics (eq. 23-31, 61), propulsion (eq. 41-44), mass properties and flexible modes (eq. 50)
of a launch vehicle, as table lookups on parameter tuples built by ``aresim.vehicle``."""
import math
from typing import NamedTuple

import numpy as np
from numba import njit


class AeroParams(NamedTuple):
    mach: np.ndarray        # breakpoints
    ca: np.ndarray          # axial force coefficient
    cn0: np.ndarray
    cn_alpha: np.ndarray    # per rad
    cy_beta: np.ndarray     # per rad
    cm_p0: np.ndarray
    cm_p_alpha: np.ndarray  # per rad, about the aero reference point Xa
    cm_y_beta: np.ndarray
    cm_r_beta: np.ndarray
    base_alt_ft: np.ndarray
    base_force_lbf: np.ndarray
    s_ref_ft2: float
    b_ref_ft: float
    xa_ft: float


class PropMassParams(NamedTuple):
    """Thrust and mass properties tabulated on a uniform grid of nominal burn time tau (s)."""
    dtau_s: float
    mdot_slug_s: np.ndarray   # propellant mass flow (positive)
    pe_psf: np.ndarray        # nozzle exit pressure
    mass_slug: np.ndarray
    cg_ft: np.ndarray         # (n, 3) structure frame
    inertia: np.ndarray       # (n, 6): Ixx, Iyy, Izz, Ixy, Ixz, Iyz slug-ft^2
    ve_ft_s: float            # exhaust velocity
    ae_ft2: float             # nozzle exit area
    xg_ft: float              # gimbal attach point, structure frame
    delta_max_rad: float
    rcs_max_ftlbf: float


class FlexParams(NamedTuple):
    omega_rad_s: np.ndarray   # (6,)
    zeta: np.ndarray          # (6,)
    phi: np.ndarray           # (3, 6) at the gimbal
    psi: np.ndarray           # (3, 6) at the instrument unit, rad per unit eta


@njit(cache=True)
def bracket(bp, v):
    """(i, w) with v = bp[i] + w (bp[i+1] - bp[i]), clamped to the table ends."""
    n = bp.shape[0]
    if v <= bp[0]:
        return 0, 0.0
    if v >= bp[n - 1]:
        return n - 2, 1.0
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if bp[mid] <= v:
            lo = mid
        else:
            hi = mid
    return lo, (v - bp[lo]) / (bp[lo + 1] - bp[lo])


@njit(cache=True)
def aero_coeffs(ap, mach):
    """(CA, CN0, CN_alpha, CY_beta, CM_p0, CM_p_alpha, CM_y_beta, CM_r_beta) at a Mach number.

    One bracket search serves all eight tables (eight np.interp calls cost four times as much).
    """
    i, w = bracket(ap.mach, mach)
    return (lerp(ap.ca, i, w), lerp(ap.cn0, i, w), lerp(ap.cn_alpha, i, w), lerp(ap.cy_beta, i, w),
            lerp(ap.cm_p0, i, w), lerp(ap.cm_p_alpha, i, w), lerp(ap.cm_y_beta, i, w), lerp(ap.cm_r_beta, i, w))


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
    n = pm.mass_slug.shape[0]
    x = tau / pm.dtau_s
    if x <= 0.0:
        return 0, 0.0
    if x >= n - 1:
        return n - 2, 1.0
    i = int(x)
    return i, x - i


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
