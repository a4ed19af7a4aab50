"""The NESC check-case plant: a rigid body with drag and linear rate damping, flown on the shared core.

State x and the output row of NESC columns are laid out as ``aresim.checkcases.layout`` names them.

Gravitation (``gravity_eci``), geodesy (``geodetic_exact``, ``ned_to_eci``), atmosphere (``atmos``),
wind (``wind_ned``) and the equations of motion (``rigid_body_rates``) are the shared functions that
fly the Ares-I; only the force model of the sphere and brick is written here.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..models.atmosphere import AtmosTable, atmos
from ..models.earth import EarthParams, eci_to_ecef, geodetic_exact, gravity_eci, ned_to_eci, ned_vector_to_eci
from ..models.eom import matvec, rigid_body_rates
from ..models.quat import dcm, normalize
from ..models.wind import WindParams, wind_ned
from . import layout as lo
from .frames import euler321_from_dcm
from .layout import COL, COLUMNS, N_COL, N_STATE  # noqa: F401 (the model's sizes and columns, re-exported)

KT_PER_FT_S = 3600.0 / 6076.115485564304  # 1 nmi = 1852 m exactly
# specific gas constant of US 1976 air, 287.05287 J/(kg K), in ft lbf / (slug degR)
R_AIR_FT2_S2_R = 287.05287 / 0.3048 ** 2 / 1.8


class BodyParams(NamedTuple):
    """Mass properties and aerodynamic model of a check-case vehicle (DAVE-ML values)."""
    mass_slug: float
    inertia_slug_ft2: np.ndarray  # 3x3 about the cg, body axes
    s_ref_ft2: float
    b_ref_ft: float               # lateral reference length (roll, yaw damping)
    c_ref_ft: float               # longitudinal reference length (pitch damping)
    cd: float
    cl_p: float                   # per rad of p b / (2 V)
    cl_r: float
    cm_q: float                   # per rad of q c / (2 V)
    cn_p: float
    cn_r: float
    damp_earth_rates: bool        # damping on rates relative to the Earth (air) instead of inertial


class CaseParams(NamedTuple):
    earth: EarthParams
    atm: AtmosTable
    wind: WindParams
    body: BodyParams


@njit(cache=True)
def _evaluate(p, t, x):
    """Flight condition, aerodynamic force (body, lbf) and moment (body, ft lbf) at state x."""
    ep = p.earth
    bp = p.body
    r = x[lo.X_R_ECI_FT]
    v = x[lo.X_V_ECI_FT_S]
    w = x[lo.X_OMEGA_B_RAD_S]
    c_bi = dcm(x[lo.X_Q_BI])
    lat, lon, h = geodetic_exact(ep, eci_to_ecef(ep, r, t))
    rho, p_psf, a = atmos(p.atm, h)
    # the wind path of the Ares-I plant: profile in NED at the geodetic altitude, then to ECI
    w_ned = wind_ned(p.wind, h, 1.0, 0.0, 0.0)
    wind_eci = ned_vector_to_eci(ep, lat, lon, t, w_ned[0], w_ned[1], w_ned[2])
    # Earth-relative velocity v - omega_e x r (omega_e along ECI z), then relative to the air mass
    v_e = np.empty(3)
    v_e[0] = v[0] + ep.omega_e_rad_s * r[1]
    v_e[1] = v[1] - ep.omega_e_rad_s * r[0]
    v_e[2] = v[2]
    v_air = v_e - wind_eci
    tas = math.sqrt(v_air[0] ** 2 + v_air[1] ** 2 + v_air[2] ** 2)
    qbar = 0.5 * rho * tas * tas
    # drag along -v_air: -qbar S CD v_air / V, written without the division so V = 0 is regular
    f_b = matvec(c_bi, -0.5 * rho * tas * bp.s_ref_ft2 * bp.cd * v_air)
    w_d = w.copy()
    if bp.damp_earth_rates:
        # in still air the body's rotation relative to the air is its rotation relative to the Earth
        w_d[0] -= c_bi[0, 2] * ep.omega_e_rad_s
        w_d[1] -= c_bi[1, 2] * ep.omega_e_rad_s
        w_d[2] -= c_bi[2, 2] * ep.omega_e_rad_s
    # qbar S b Cl_p p b / (2V) = rho V S b^2 Cl_p p / 4: regular at V = 0 as well
    kb = 0.25 * rho * tas * bp.s_ref_ft2 * bp.b_ref_ft * bp.b_ref_ft
    kc = 0.25 * rho * tas * bp.s_ref_ft2 * bp.c_ref_ft * bp.c_ref_ft
    m_b = np.empty(3)
    m_b[0] = kb * (bp.cl_p * w_d[0] + bp.cl_r * w_d[2])
    m_b[1] = kc * bp.cm_q * w_d[1]
    m_b[2] = kb * (bp.cn_p * w_d[0] + bp.cn_r * w_d[2])
    return lat, lon, h, rho, p_psf, a, c_bi, v_e, tas, qbar, f_b, m_b


@njit(cache=True)
def deriv(p, t, x):
    """dx/dt of the check-case plant at time t (s)."""
    lat, lon, h, rho, p_psf, a, c_bi, v_e, tas, qbar, f_b, m_b = _evaluate(p, t, x)
    xd = np.empty(N_STATE)
    xd[lo.X_R_ECI_FT] = x[lo.X_V_ECI_FT_S]
    rigid_body_rates(p.body.mass_slug, p.body.inertia_slug_ft2, f_b, m_b, gravity_eci(p.earth, x[lo.X_R_ECI_FT]),
                     x[lo.X_Q_BI], x[lo.X_OMEGA_B_RAD_S], xd)
    return xd


@njit(cache=True)
def outputs(p, t, x):
    """One row of the NESC columns (order of ``COLUMNS``) at time t and state x."""
    lat, lon, h, rho, p_psf, a, c_bi, v_e, tas, qbar, f_b, m_b = _evaluate(p, t, x)
    c_in = ned_to_eci(p.earth, lat, lon, t)  # C^{I/NED}: columns north, east, down in ECI
    r = x[lo.X_R_ECI_FT]
    y = np.empty(N_COL)
    y[lo.C_TIME] = t
    y[lo.C_EI_POSITION_FT] = r
    y[lo.C_GE_POSITION_FT] = eci_to_ecef(p.earth, r, t)
    y[lo.C_EI_VELOCITY_FT_S] = x[lo.X_V_ECI_FT_S]
    v_ned = c_in.T @ v_e
    y[lo.C_FE_VELOCITY_FT_S] = v_ned
    y[lo.C_ALTITUDE_MSL_FT] = h
    y[lo.C_LONGITUDE_DEG] = math.degrees(lon)
    y[lo.C_LATITUDE_DEG] = math.degrees(lat)
    g = gravity_eci(p.earth, r)
    y[lo.C_LOCAL_GRAVITY_FT_S2] = math.sqrt(g[0] ** 2 + g[1] ** 2 + g[2] ** 2)
    e = euler321_from_dcm(c_bi @ c_in)  # C^{B/NED} = C^{B/I} C^{I/NED}
    euler, rate, w = y[lo.C_EULER_321_DEG], y[lo.C_BODY_RATE_DEG_S], x[lo.X_OMEGA_B_RAD_S]
    for i in range(3):
        euler[i] = math.degrees(e[i])
        rate[i] = math.degrees(w[i])
    y[lo.C_ALTITUDE_RATE_FT_MIN] = -60.0 * v_ned[2]
    y[lo.C_SPEED_OF_SOUND_FT_S] = a
    y[lo.C_AIR_DENSITY_SLUG_FT3] = rho
    y[lo.C_AMBIENT_PRESSURE_PSF] = p_psf
    y[lo.C_AMBIENT_TEMPERATURE_R] = p_psf / (rho * R_AIR_FT2_S2_R)  # ideal gas: T = p / (rho R)
    y[lo.C_AERO_FORCE_B_LBF] = f_b
    y[lo.C_AERO_MOMENT_B_FTLBF] = m_b
    y[lo.C_MACH] = tas / a
    y[lo.C_QBAR_PSF] = qbar
    y[lo.C_TRUE_AIRSPEED_KT] = tas * KT_PER_FT_S
    return y


@njit(cache=True)
def run(p, x0, dt_out_s, n_sub, n_out):
    """Fly from t = 0 with fixed-step RK4 (n_sub steps per output interval); n_out + 1 output rows.

    The quaternion is renormalized after each step (RK4 does not preserve its norm exactly).
    Output times are k dt_out_s exactly, so no interpolation to the reference times is needed.
    """
    h = dt_out_s / n_sub
    rec = np.empty((n_out + 1, N_COL))
    x = x0.copy()
    rec[0] = outputs(p, 0.0, x)
    for k in range(n_out):
        t0 = k * dt_out_s
        for j in range(n_sub):
            t = t0 + j * h
            k1 = deriv(p, t, x)
            k2 = deriv(p, t + 0.5 * h, x + 0.5 * h * k1)
            k3 = deriv(p, t + 0.5 * h, x + 0.5 * h * k2)
            k4 = deriv(p, t + h, x + h * k3)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            x[lo.X_Q_BI] = normalize(x[lo.X_Q_BI])
        rec[k + 1] = outputs(p, (k + 1) * dt_out_s, x)
    return rec
