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
from .earth import EarthParams, geodetic_xyz, gravity_xyz, ned_to_eci_xyz
from .eom import rigid_body_core
from .quat import dcm, euler123
from .vehicle_models import (AeroParams, FlexParams, PropMassParams, aero_coeffs, bracket, lerp, tau_index,
                             x_cp_ft)
from .wind import WindParams, wind_ned_xyz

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
    """Everything the derivative and the outputs share: forces, torques and flight condition.

    Written on scalars (vectors as component triples): this runs four times per RK4 substep, and
    small temporary arrays cost more here than the arithmetic. Returns a flat tuple, see the end.
    """
    ep = p.earth
    c = dcm(x[6:10])
    # flight condition
    th = ep.theta_g0_rad + ep.omega_e_rad_s * t
    ct, st = math.cos(th), math.sin(th)
    lat, lon, h = geodetic_xyz(ep, ct * x[0] + st * x[1], -st * x[0] + ct * x[1], x[2])
    rho, p0, a = atmos(p.atm, h)
    wn, we, wd = wind_ned_xyz(p.wind, h, d[D_WIND], d[D_WDIR], d[D_GUST])
    wx, wy, wz = ned_to_eci_xyz(ep, lat, lon, t, wn, we, wd)
    # Earth-relative velocity (eq. 23), then the air-stream velocity in body axes (eq. 24)
    vrx = x[3] + ep.omega_e_rad_s * x[1]
    vry = x[4] - ep.omega_e_rad_s * x[0]
    vrz = x[5]
    ax_, ay_, az_ = vrx - wx, vry - wy, vrz - wz
    vmx = c[0, 0] * ax_ + c[0, 1] * ay_ + c[0, 2] * az_
    vmy = c[1, 0] * ax_ + c[1, 1] * ay_ + c[1, 2] * az_
    vmz = c[2, 0] * ax_ + c[2, 1] * ay_ + c[2, 2] * az_
    wbx = c[0, 0] * wx + c[0, 1] * wy + c[0, 2] * wz
    wby = c[1, 0] * wx + c[1, 1] * wy + c[1, 2] * wz
    wbz = c[2, 0] * wx + c[2, 1] * wy + c[2, 2] * wz
    vm = math.sqrt(vmx * vmx + vmy * vmy + vmz * vmz)
    if vm < 1e-9:
        alpha, beta = 0.0, 0.0
    else:  # eq. 28-29, atan2 so that alpha stays defined at any speed
        alpha = math.atan2(vmz, vmx)
        beta = math.asin(max(-1.0, min(1.0, vmy / vm)))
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
    cg, it = pm.cg_ft, pm.inertia
    cx = cg[i, 0] + wt * (cg[i + 1, 0] - cg[i, 0])
    cy = cg[i, 1] + wt * (cg[i + 1, 1] - cg[i, 1]) + d[D_CGY]
    cz = cg[i, 2] + wt * (cg[i + 1, 2] - cg[i, 2]) + d[D_CGZ]
    ixx = it[i, 0] + wt * (it[i + 1, 0] - it[i, 0])
    iyy = it[i, 1] + wt * (it[i + 1, 1] - it[i, 1])
    izz = it[i, 2] + wt * (it[i + 1, 2] - it[i, 2])
    ixy = it[i, 3] + wt * (it[i + 1, 3] - it[i, 3])
    ixz = it[i, 4] + wt * (it[i + 1, 4] - it[i, 4])
    iyz = it[i, 5] + wt * (it[i + 1, 5] - it[i, 5])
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
    fax = -(ca * qs - fbase)
    fay = cyb * beta * qs
    faz = -(cn0 + cna * alpha) * qs
    # lever arms cg -> point in body axes: C^{B/S} (X - c) with C^{B/S} = diag(-1, 1, -1), eq. 9
    rax, ray, raz = cx - ap.xa_ft, -cy, cz
    qsb = qs * ap.b_ref_ft
    tx = ray * faz - raz * fay + cmrb * beta * qsb
    ty = raz * fax - rax * faz + (cmp0 + cmpa * alpha) * qsb
    tz = rax * fay - ray * fax + cmyb * beta * qsb
    # thrust at the gimbal, eq. 42-43 (small gimbal angles, as the paper)
    dy = min(pm.delta_max_rad, max(-pm.delta_max_rad, x[25])) + d[D_MISY]
    dz = min(pm.delta_max_rad, max(-pm.delta_max_rad, x[27])) + d[D_MISZ]
    frx, fry, frz = thrust, -thrust * dz, thrust * dy
    rgx, rgy, rgz = cx - pm.xg_ft, -cy, cz
    tx += rgy * frz - rgz * fry
    ty += rgz * frx - rgx * frz
    tz += rgx * fry - rgy * frx
    tx += min(pm.rcs_max_ftlbf, max(-pm.rcs_max_ftlbf, u[2]))  # eq. 44
    xcp = x_cp_ft(ap, cn0, cna, cmp0, cmpa, alpha)
    return (h, lat, lon, vmx, vmy, vmz, wbx, wby, wbz, alpha, beta, mach, qbar, thrust, mass, cx, cy, cz,
            ixx, iyy, izz, ixy, ixz, iyz, fax + frx, fay + fry, faz + frz, tx, ty, tz, frx, fry, frz, xcp,
            math.sqrt(vrx * vrx + vry * vry + vrz * vrz), fbase, c)


@njit(cache=True)
def deriv(p, d, t, x, u):
    """dx/dt of the plant at time t (s) with input u held."""
    (h, lat, lon, vmx, vmy, vmz, wbx, wby, wbz, alpha, beta, mach, qbar, thrust, mass, cx, cy, cz,
     ixx, iyy, izz, ixy, ixz, iyz, fx, fy, fz, tx, ty, tz, frx, fry, frz, xcp, vrel, fbase, c) = _evaluate(p, d, t, x, u)
    xd = np.empty(N_STATE)
    xd[0] = x[3]
    xd[1] = x[4]
    xd[2] = x[5]
    gx, gy, gz = gravity_xyz(p.earth, x[0], x[1], x[2])
    rigid_body_core(c, mass, ixx, iyy, izz, ixy, ixz, iyz, fx, fy, fz, tx, ty, tz, gx, gy, gz,
                    x[6:10], x[10:13], xd)
    # bending, eq. 50: one-way forcing by the rocket force at the gimbal
    fl = p.flex
    for k in range(6):
        modal = fl.phi[0, k] * frx + fl.phi[1, k] * fry + fl.phi[2, k] * frz
        om = fl.omega_rad_s[k] * d[D_BF]
        ze = fl.zeta[k] * d[D_BD]
        xd[13 + k] = x[19 + k]
        xd[19 + k] = modal - 2.0 * ze * om * x[19 + k] - om * om * x[13 + k]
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
    """Integrate the plant over one frame [t, t + dt] with u held, by n_sub RK4 substeps.

    The stage sums are written out element by element into one work array: the array expressions
    would allocate a dozen temporaries per substep, a measurable share of the hot path.
    """
    h = dt / n_sub
    y = x.copy()
    ys = np.empty(N_STATE)
    for k in range(n_sub):
        tk = t + k * h
        k1 = deriv(p, d, tk, y, u)
        for i in range(N_STATE):
            ys[i] = y[i] + 0.5 * h * k1[i]
        k2 = deriv(p, d, tk + 0.5 * h, ys, u)
        for i in range(N_STATE):
            ys[i] = y[i] + 0.5 * h * k2[i]
        k3 = deriv(p, d, tk + 0.5 * h, ys, u)
        for i in range(N_STATE):
            ys[i] = y[i] + h * k3[i]
        k4 = deriv(p, d, tk + h, ys, u)
        for i in range(N_STATE):
            y[i] = y[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        _project(p, y)
    return y


@njit(cache=True)
def outputs(p, d, t, x, u):
    """The derived quantities published with the state (order of ``OUTPUT_NAMES``)."""
    (h, lat, lon, vmx, vmy, vmz, wbx, wby, wbz, alpha, beta, mach, qbar, thrust, mass, cx, cy, cz,
     ixx, iyy, izz, ixy, ixz, iyz, fx, fy, fz, tx, ty, tz, frx, fry, frz, xcp, vrel, fbase, c) = _evaluate(p, d, t, x, u)
    e = euler123(x[6:10])
    vals = (h, vrel, mach, qbar, alpha, beta, thrust, xcp, wbx, wby, wbz, math.degrees(e[0]),
            math.degrees(e[1]), math.degrees(e[2]), mass, cx, cy, cz, math.degrees(lat), math.degrees(lon),
            fbase, ixx, iyy, izz, ixy, ixz, iyz, vmx, vmy, vmz, mass * G0_FT_S2)
    y = np.empty(N_OUT)
    for k in range(N_OUT):
        y[k] = vals[k]
    return y


class FlightCondition(NamedTuple):
    """The shared intermediate quantities of the plant at one instant (for analysis tools)."""
    altitude_ft: float
    latitude_rad: float
    longitude_rad: float
    vm_b_ft_s: np.ndarray
    wind_b_ft_s: np.ndarray
    alpha_rad: float
    beta_rad: float
    mach: float
    qbar_psf: float
    thrust_lbf: float
    mass_slug: float
    cg_ft: np.ndarray
    inertia_slugft2: np.ndarray
    force_b_lbf: np.ndarray
    torque_b_ftlbf: np.ndarray
    f_rkt_b_lbf: np.ndarray
    x_cp_ft: float
    v_rel_ft_s: float
    base_force_lbf: float


def flight_condition(p, d, t, x, u):
    """``FlightCondition`` at time t: what the derivative computes before the equations of motion."""
    e = _evaluate(p, d, t, np.asarray(x, dtype=float), np.asarray(u, dtype=float))
    a = np.array
    inertia = a([[e[18], e[21], e[22]], [e[21], e[19], e[23]], [e[22], e[23], e[20]]])
    return FlightCondition(e[0], e[1], e[2], a(e[3:6]), a(e[6:9]), e[9], e[10], e[11], e[12], e[13], e[14],
                           a(e[15:18]), inertia, a(e[24:27]), a(e[27:30]), a(e[30:33]), e[33], e[34], e[35])
