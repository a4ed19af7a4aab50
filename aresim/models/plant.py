"""The Ares-I plant: state layout, derivative, fixed-step RK4 frame integration and outputs.

State x (29 floats), ECI positions and velocities, body rates, bending and TVC actuator states:

    ======  =================  =========================================================
    index   name               meaning
    ======  =================  =========================================================
    0:3     r_eci_ft           position of the cg, ECI (eq. 1)
    3:6     v_eci_ft_s         inertial velocity, ECI (eq. 2)
    6:10    q_bi               attitude quaternion of the body w.r.t. ECI, scalar last
    10:13   omega_b_rad_s      body rates (p, q, r)
    13:19   eta                bending-mode coordinates (eq. 50)
    19:25   eta_dot            their rates
    25, 26  delta_y, rate      achieved pitch gimbal angle (rad) and rate (rad/s)
    27, 28  delta_z, rate      achieved yaw gimbal angle and rate
    ======  =================  =========================================================

Input u (3 floats, held over a frame): pitch and yaw gimbal commands (rad) as they reach the
actuator, RCS roll torque command (ft-lbf). Dispersions d (``N_DISP`` floats, see ``DISP_NAMES``)
perturb the nominal vehicle; ``nominal_dispersion()`` leaves it untouched.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .atmosphere import AtmosTable, atmos
from .earth import EarthParams, eci_to_ecef, geodetic_exact, gravity_eci, ned_vector_to_eci
from .eom import cross, inertia_matrix, matvec, rigid_body_rates_dcm, tmatvec
from .quat import dcm, euler123
from .vehicle_models import (AeroParams, FlexParams, PropMassParams, aero_coeffs, alpha_beta, bracket, lerp,
                             tau_index, x_cp_ft)
from .wind import WindParams, wind_ned

N_STATE = 29
N_INPUT = 3
I_R, I_V, I_Q, I_W, I_ETA, I_ETAD, I_ACT = 0, 3, 6, 10, 13, 19, 25

DISP_NAMES = (
    "ca_scale", "cn_scale", "cp_shift_ft", "thrust_scale", "burn_rate_scale", "mass_add_slug",
    "cg_y_ft", "cg_z_ft", "misalign_y_rad", "misalign_z_rad", "bend_freq_scale", "bend_damp_scale",
    "act_wn_scale", "act_zeta_scale", "wind_scale", "wind_dir_offset_rad", "gust_extra_ft_s",
    "gyro_noise_rad_s", "att_noise_rad", "gyro_bias_x_rad_s", "gyro_bias_y_rad_s", "gyro_bias_z_rad_s",
    "noise_seed",
)
N_DISP = len(DISP_NAMES)
(D_CA, D_CN, D_CP, D_THRUST, D_BURN, D_MASS, D_CGY, D_CGZ, D_MISY, D_MISZ, D_BF, D_BD, D_AWN, D_AZ,
 D_WIND, D_WDIR, D_GUST, D_GYRO_N, D_ATT_N, D_BX, D_BY, D_BZ, D_SEED) = range(N_DISP)

OUTPUT_NAMES = (
    "altitude_ft", "v_rel_ft_s", "mach", "qbar_psf", "alpha_rad", "beta_rad", "thrust_lbf", "x_cp_ft",
    "wind_b_x_ft_s", "wind_b_y_ft_s", "wind_b_z_ft_s", "euler_phi_deg", "euler_theta_deg", "euler_psi_deg",
    "mass_slug", "cg_x_ft", "cg_y_ft", "cg_z_ft", "latitude_deg", "longitude_deg", "base_force_lbf",
    "ixx_slugft2", "iyy_slugft2", "izz_slugft2", "ixy_slugft2", "ixz_slugft2", "iyz_slugft2",
    "vm_b_x_ft_s", "vm_b_y_ft_s", "vm_b_z_ft_s", "weight_lbf",
)
N_OUT = len(OUTPUT_NAMES)
G0_FT_S2 = 32.174048556430446  # standard gravity, for weight only


class ActuatorParams(NamedTuple):
    wn_rad_s: float
    zeta: float
    rate_max_rad_s: float


class PlantParams(NamedTuple):
    earth: EarthParams
    atm: AtmosTable
    wind: WindParams
    aero: AeroParams
    pm: PropMassParams
    flex: FlexParams
    act: ActuatorParams


def nominal_dispersion():
    d = np.zeros(N_DISP)
    for i in (D_CA, D_CN, D_THRUST, D_BURN, D_BF, D_BD, D_AWN, D_AZ, D_WIND):
        d[i] = 1.0
    return d


@njit(cache=True)
def _evaluate(p, d, t, x, u):
    """Everything the derivative and the outputs share: forces, torques and flight condition."""
    ep = p.earth
    r = x[0:3]
    v = x[3:6]
    q = x[6:10]
    c = dcm(q)
    # flight condition
    r_ef = eci_to_ecef(ep, r, t)
    lat, lon, h = geodetic_exact(ep, r_ef)
    rho, p0, a = atmos(p.atm, h)
    w_ned = wind_ned(p.wind, h, d[D_WIND], d[D_WDIR], d[D_GUST])
    w_eci = ned_vector_to_eci(ep, lat, lon, t, w_ned[0], w_ned[1], w_ned[2])
    v_rel = np.empty(3)
    v_rel[0] = v[0] + ep.omega_e_rad_s * r[1]
    v_rel[1] = v[1] - ep.omega_e_rad_s * r[0]
    v_rel[2] = v[2]
    vm_b = matvec(c, v_rel - w_eci)  # eq. 24
    wind_b = matvec(c, w_eci)
    alpha, beta, vm = alpha_beta(vm_b)
    mach = vm / a
    qbar = 0.5 * rho * vm * vm
    # mass properties and thrust on the (dispersed) burn-time axis
    pm = p.pm
    tau = t * d[D_BURN]
    i, wt = tau_index(pm, tau)
    ts = d[D_THRUST]
    mdot = lerp(pm.mdot_slug_s, i, wt) * ts * d[D_BURN]
    pe = lerp(pm.pe_psf, i, wt) * ts * d[D_BURN]
    mass = pm.mass_slug[0] - (pm.mass_slug[0] - lerp(pm.mass_slug, i, wt)) * ts + d[D_MASS]
    cx = pm.cg_ft[i, 0] + wt * (pm.cg_ft[i + 1, 0] - pm.cg_ft[i, 0])
    cy = pm.cg_ft[i, 1] + wt * (pm.cg_ft[i + 1, 1] - pm.cg_ft[i, 1]) + d[D_CGY]
    cz = pm.cg_ft[i, 2] + wt * (pm.cg_ft[i + 1, 2] - pm.cg_ft[i, 2]) + d[D_CGZ]
    it = pm.inertia
    inertia = inertia_matrix(it[i, 0] + wt * (it[i + 1, 0] - it[i, 0]), it[i, 1] + wt * (it[i + 1, 1] - it[i, 1]),
                             it[i, 2] + wt * (it[i + 1, 2] - it[i, 2]), it[i, 3] + wt * (it[i + 1, 3] - it[i, 3]),
                             it[i, 4] + wt * (it[i + 1, 4] - it[i, 4]), it[i, 5] + wt * (it[i + 1, 5] - it[i, 5]))
    thrust = 0.0
    if mdot > 0.0:
        thrust = max(0.0, mdot * pm.ve_ft_s + (pe - p0) * pm.ae_ft2)  # eq. 41
    # aerodynamics, eq. 25-31
    ap = p.aero
    ca, cn0, cna, cyb, cmp0, cmpa, cmyb, cmrb = aero_coeffs(ap, mach)
    ca *= d[D_CA]
    cna *= d[D_CN]
    cyb *= d[D_CN]
    cmpa = cmpa * d[D_CN] - cna * d[D_CP] / ap.b_ref_ft
    cmyb = cmyb * d[D_CN] - cyb * d[D_CP] / ap.b_ref_ft
    qs = qbar * ap.s_ref_ft2
    ib, wb = bracket(ap.base_alt_ft, h)
    fbase = lerp(ap.base_force_lbf, ib, wb)
    f_aero = np.empty(3)
    f_aero[0] = -(ca * qs - fbase)
    f_aero[1] = cyb * beta * qs
    f_aero[2] = -(cn0 + cna * alpha) * qs
    # lever arms cg -> point in body axes: C^{B/S} (X - c) with C^{B/S} = diag(-1, 1, -1), eq. 9
    arm_a = np.empty(3)
    arm_a[0] = cx - ap.xa_ft
    arm_a[1] = -cy
    arm_a[2] = cz
    t_aero = cross(arm_a, f_aero)
    t_aero[0] += cmrb * beta * qs * ap.b_ref_ft
    t_aero[1] += (cmp0 + cmpa * alpha) * qs * ap.b_ref_ft
    t_aero[2] += cmyb * beta * qs * ap.b_ref_ft
    # thrust at the gimbal, eq. 42-43 (small gimbal angles, as the paper)
    dy = min(pm.delta_max_rad, max(-pm.delta_max_rad, x[25])) + d[D_MISY]
    dz = min(pm.delta_max_rad, max(-pm.delta_max_rad, x[27])) + d[D_MISZ]
    f_rkt = np.empty(3)
    f_rkt[0] = thrust
    f_rkt[1] = -thrust * dz
    f_rkt[2] = thrust * dy
    arm_g = np.empty(3)
    arm_g[0] = cx - pm.xg_ft
    arm_g[1] = -cy
    arm_g[2] = cz
    t_rkt = cross(arm_g, f_rkt)
    t_rcs = min(pm.rcs_max_ftlbf, max(-pm.rcs_max_ftlbf, u[2]))  # eq. 44
    force = f_aero + f_rkt
    torque = t_aero + t_rkt
    torque[0] += t_rcs
    xcp = x_cp_ft(ap, cn0, cna, cmp0, cmpa, alpha)
    return (h, lat, lon, vm_b, wind_b, alpha, beta, mach, qbar, thrust, mass, cx, cy, cz, inertia, force,
            torque, f_rkt, xcp, v_rel, fbase, c)


@njit(cache=True)
def deriv(p, d, t, x, u):
    """dx/dt of the plant at time t (s) with input u held."""
    (h, lat, lon, vm_b, wind_b, alpha, beta, mach, qbar, thrust, mass, cx, cy, cz, inertia, force,
     torque, f_rkt, xcp, v_rel, fbase, c) = _evaluate(p, d, t, x, u)
    xd = np.empty(N_STATE)
    xd[0:3] = x[3:6]
    g = gravity_eci(p.earth, x[0:3])
    rigid_body_rates_dcm(c, mass, inertia, force, torque, g, x[6:10], x[10:13], xd)
    # bending, eq. 50: one-way forcing by the rocket force at the gimbal
    fl = p.flex
    modal = tmatvec(fl.phi, f_rkt)
    for k in range(6):
        om = fl.omega_rad_s[k] * d[D_BF]
        ze = fl.zeta[k] * d[D_BD]
        xd[13 + k] = x[19 + k]
        xd[19 + k] = modal[k] - 2.0 * ze * om * x[19 + k] - om * om * x[13 + k]
    # TVC actuators: second order with rate and position limits
    ac = p.act
    wn = ac.wn_rad_s * d[D_AWN]
    ze = ac.zeta * d[D_AZ]
    lim = p.pm.delta_max_rad
    for j in range(2):
        i0 = 25 + 2 * j
        cmd = min(lim, max(-lim, u[j]))
        rate = min(ac.rate_max_rad_s, max(-ac.rate_max_rad_s, x[i0 + 1]))
        acc = wn * wn * (cmd - x[i0]) - 2.0 * ze * wn * x[i0 + 1]
        if (x[i0 + 1] >= ac.rate_max_rad_s and acc > 0.0) or (x[i0 + 1] <= -ac.rate_max_rad_s and acc < 0.0):
            acc = 0.0
        if (x[i0] >= lim and rate > 0.0) or (x[i0] <= -lim and rate < 0.0):
            rate = 0.0
            if acc * x[i0] > 0.0:
                acc = 0.0
        xd[i0] = rate
        xd[i0 + 1] = acc
    return xd


@njit(cache=True)
def _project(p, x):
    """Keep the actuator inside its rate and position limits after each step."""
    lim = p.pm.delta_max_rad
    rmax = p.act.rate_max_rad_s
    for j in range(2):
        i0 = 25 + 2 * j
        x[i0 + 1] = min(rmax, max(-rmax, x[i0 + 1]))
        if x[i0] > lim:
            x[i0] = lim
            x[i0 + 1] = min(0.0, x[i0 + 1])
        elif x[i0] < -lim:
            x[i0] = -lim
            x[i0 + 1] = max(0.0, x[i0 + 1])


@njit(cache=True)
def step(p, d, t, x, u, dt, n_sub):
    """Integrate the plant over one frame [t, t + dt] with u held, by n_sub RK4 substeps."""
    h = dt / n_sub
    y = x.copy()
    for k in range(n_sub):
        tk = t + k * h
        k1 = deriv(p, d, tk, y, u)
        k2 = deriv(p, d, tk + 0.5 * h, y + 0.5 * h * k1, u)
        k3 = deriv(p, d, tk + 0.5 * h, y + 0.5 * h * k2, u)
        k4 = deriv(p, d, tk + h, y + h * k3, u)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        _project(p, y)
    return y


@njit(cache=True)
def outputs(p, d, t, x, u):
    """The derived quantities published with the state (order of ``OUTPUT_NAMES``)."""
    (h, lat, lon, vm_b, wind_b, alpha, beta, mach, qbar, thrust, mass, cx, cy, cz, inertia, force,
     torque, f_rkt, xcp, v_rel, fbase, c) = _evaluate(p, d, t, x, u)
    y = np.empty(N_OUT)
    y[0] = h
    y[1] = math.sqrt(v_rel[0] ** 2 + v_rel[1] ** 2 + v_rel[2] ** 2)
    y[2] = mach
    y[3] = qbar
    y[4] = alpha
    y[5] = beta
    y[6] = thrust
    y[7] = xcp
    y[8:11] = wind_b
    e = euler123(x[6:10])
    for i in range(3):
        y[11 + i] = math.degrees(e[i])
    y[14] = mass
    y[15] = cx
    y[16] = cy
    y[17] = cz
    y[18] = math.degrees(lat)
    y[19] = math.degrees(lon)
    y[20] = fbase
    y[21] = inertia[0, 0]
    y[22] = inertia[1, 1]
    y[23] = inertia[2, 2]
    y[24] = inertia[0, 1]
    y[25] = inertia[0, 2]
    y[26] = inertia[1, 2]
    y[27:30] = vm_b
    y[30] = mass * G0_FT_S2
    return y
