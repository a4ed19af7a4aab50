"""The Ares-I plant: derivative, fixed-step RK4 frame integration and outputs.

State x (``N_STATE`` floats: ECI position and velocity, attitude, body rates, bending and TVC actuator
states), input u (``N_INPUT``: the gimbal commands as they reach the actuator, the RCS roll torque
command) and outputs y (``OUTPUT_NAMES``) are laid out as ``aresim.models.layout`` names them.
Dispersions d (``N_DISP`` floats, see ``DISP_NAMES``) perturb the nominal vehicle;
``nominal_dispersion()`` leaves it untouched.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from . import layout as lo
from .atmosphere import AtmosTable, atmos
from .earth import EarthParams, geodetic_xyz, gravity_xyz, ned_to_eci_xyz
from .eom import rigid_body_core
from .quat import dcm, euler123
from .layout import N_INPUT, N_OUT, N_STATE, OUTPUT_NAMES  # noqa: F401 (the plant's sizes, re-exported)
from .vehicle_models import (P_CG_X, P_CG_Y, P_CG_Z, P_IXX, P_IXY, P_IXZ, P_IYY, P_IYZ, P_IZZ, P_MASS, P_MDOT, P_PE,
                             AeroParams, FlexParams, PropMassParams, aero_coeffs, bracket, lerp, tau_index, x_cp_ft)
from .wind import WindParams, wind_ned_xyz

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


def _vector(*fields):
    """A read-only attribute: the named fields as one array."""
    return property(lambda self: np.array([getattr(self, f) for f in fields]))


class FlightCondition(NamedTuple):
    """The shared intermediate quantities of the plant at one instant: scalars, vectors as component
    triples (body axes unless named otherwise; cg in the structure frame). The properties give the
    vectors as arrays, for analysis tools."""
    altitude_ft: float
    latitude_rad: float
    longitude_rad: float
    vm_b_x_ft_s: float
    vm_b_y_ft_s: float
    vm_b_z_ft_s: float
    wind_b_x_ft_s: float
    wind_b_y_ft_s: float
    wind_b_z_ft_s: float
    alpha_rad: float
    beta_rad: float
    mach: float
    qbar_psf: float
    thrust_lbf: float
    mass_slug: float
    cg_x_ft: float
    cg_y_ft: float
    cg_z_ft: float
    ixx_slugft2: float
    iyy_slugft2: float
    izz_slugft2: float
    ixy_slugft2: float
    ixz_slugft2: float
    iyz_slugft2: float
    force_b_x_lbf: float      # aerodynamic plus rocket force
    force_b_y_lbf: float
    force_b_z_lbf: float
    torque_b_x_ftlbf: float   # about the cg, RCS included
    torque_b_y_ftlbf: float
    torque_b_z_ftlbf: float
    f_rkt_b_x_lbf: float      # rocket force at the gimbal
    f_rkt_b_y_lbf: float
    f_rkt_b_z_lbf: float
    x_cp_ft: float
    v_rel_ft_s: float
    base_force_lbf: float
    c_bi: np.ndarray          # C^{B/I}

    vm_b_ft_s = _vector("vm_b_x_ft_s", "vm_b_y_ft_s", "vm_b_z_ft_s")
    wind_b_ft_s = _vector("wind_b_x_ft_s", "wind_b_y_ft_s", "wind_b_z_ft_s")
    cg_ft = _vector("cg_x_ft", "cg_y_ft", "cg_z_ft")
    force_b_lbf = _vector("force_b_x_lbf", "force_b_y_lbf", "force_b_z_lbf")
    torque_b_ftlbf = _vector("torque_b_x_ftlbf", "torque_b_y_ftlbf", "torque_b_z_ftlbf")
    f_rkt_b_lbf = _vector("f_rkt_b_x_lbf", "f_rkt_b_y_lbf", "f_rkt_b_z_lbf")

    @property
    def inertia_slugft2(self):
        return np.array([[self.ixx_slugft2, self.ixy_slugft2, self.ixz_slugft2],
                         [self.ixy_slugft2, self.iyy_slugft2, self.iyz_slugft2],
                         [self.ixz_slugft2, self.iyz_slugft2, self.izz_slugft2]])


# The hot path's functions are inlined where they are called: numba passes a tuple argument as its
# flattened fields, a few hundred words for PlantParams, which cost more per call than the arithmetic.
@njit(cache=True, inline="always")
def _evaluate(p, d, t, x, u):
    """Everything the derivative and the outputs share: forces, torques and flight condition.

    Written on scalars (vectors as component triples): this runs four times per RK4 substep, and
    small temporary arrays cost more here than the arithmetic. Returns a ``FlightCondition``.
    """
    ep = p.earth
    c = dcm(x[lo.X_Q_BI])
    r = x[lo.X_R_ECI_FT]
    v = x[lo.X_V_ECI_FT_S]
    # flight condition
    th = ep.theta_g0_rad + ep.omega_e_rad_s * t
    ct, st = math.cos(th), math.sin(th)
    lat, lon, h = geodetic_xyz(ep, ct * r[0] + st * r[1], -st * r[0] + ct * r[1], r[2])
    rho, p0, a = atmos(p.atm, h)
    wn, we, wd = wind_ned_xyz(p.wind, h, d[D_WIND], d[D_WDIR], d[D_GUST])
    wx, wy, wz = ned_to_eci_xyz(ep, lat, lon, t, wn, we, wd)
    # Earth-relative velocity (eq. 23), then the air-stream velocity in body axes (eq. 24)
    vrx = v[0] + ep.omega_e_rad_s * r[1]
    vry = v[1] - ep.omega_e_rad_s * r[0]
    vrz = v[2]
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
    a, b, m0 = pm.table[i], pm.table[i + 1], pm.table[0, P_MASS]
    mdot = (a[P_MDOT] + wt * (b[P_MDOT] - a[P_MDOT])) * ts * d[D_BURN]
    pe = (a[P_PE] + wt * (b[P_PE] - a[P_PE])) * ts * d[D_BURN]
    mass = m0 - (m0 - (a[P_MASS] + wt * (b[P_MASS] - a[P_MASS]))) * ts + d[D_MASS]
    cx = a[P_CG_X] + wt * (b[P_CG_X] - a[P_CG_X])
    cy = a[P_CG_Y] + wt * (b[P_CG_Y] - a[P_CG_Y]) + d[D_CGY]
    cz = a[P_CG_Z] + wt * (b[P_CG_Z] - a[P_CG_Z]) + d[D_CGZ]
    ixx = a[P_IXX] + wt * (b[P_IXX] - a[P_IXX])
    iyy = a[P_IYY] + wt * (b[P_IYY] - a[P_IYY])
    izz = a[P_IZZ] + wt * (b[P_IZZ] - a[P_IZZ])
    ixy = a[P_IXY] + wt * (b[P_IXY] - a[P_IXY])
    ixz = a[P_IXZ] + wt * (b[P_IXZ] - a[P_IXZ])
    iyz = a[P_IYZ] + wt * (b[P_IYZ] - a[P_IYZ])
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
    dy = min(pm.delta_max_rad, max(-pm.delta_max_rad, x[lo.X_DELTA_Y_RAD])) + d[D_MISY]
    dz = min(pm.delta_max_rad, max(-pm.delta_max_rad, x[lo.X_DELTA_Z_RAD])) + d[D_MISZ]
    frx, fry, frz = thrust, -thrust * dz, thrust * dy
    rgx, rgy, rgz = cx - pm.xg_ft, -cy, cz
    tx += rgy * frz - rgz * fry
    ty += rgz * frx - rgx * frz
    tz += rgx * fry - rgy * frx
    tx += min(pm.rcs_max_ftlbf, max(-pm.rcs_max_ftlbf, u[lo.U_T_RCS_FTLBF]))  # eq. 44
    xcp = x_cp_ft(ap, cn0, cna, cmp0, cmpa, alpha)
    return FlightCondition(h, lat, lon, vmx, vmy, vmz, wbx, wby, wbz, alpha, beta, mach, qbar, thrust, mass, cx, cy, cz,
                           ixx, iyy, izz, ixy, ixz, iyz, fax + frx, fay + fry, faz + frz, tx, ty, tz, frx, fry, frz,
                           xcp, math.sqrt(vrx * vrx + vry * vry + vrz * vrz), fbase, c)


@njit(cache=True, inline="always")
def deriv(p, d, t, x, u):
    """dx/dt of the plant at time t (s) with input u held."""
    return _rates(p, d, x, u, _evaluate(p, d, t, x, u))


@njit(cache=True, inline="always")
def _rates(p, d, x, u, e):
    """dx/dt from the state, the input and the flight condition e of that state."""
    xd = np.empty(N_STATE)
    _rates_into(p, d, x, u, e, xd)
    return xd


@njit(cache=True, inline="always")
def _rates_into(p, d, x, u, e, xd):
    """``_rates`` written into xd (every element)."""
    r = x[lo.X_R_ECI_FT]
    xd[lo.X_R_ECI_FT] = x[lo.X_V_ECI_FT_S]
    gx, gy, gz = gravity_xyz(p.earth, r[0], r[1], r[2])
    rigid_body_core(e.c_bi, e.mass_slug, e.ixx_slugft2, e.iyy_slugft2, e.izz_slugft2, e.ixy_slugft2, e.ixz_slugft2,
                    e.iyz_slugft2, e.force_b_x_lbf, e.force_b_y_lbf, e.force_b_z_lbf, e.torque_b_x_ftlbf,
                    e.torque_b_y_ftlbf, e.torque_b_z_ftlbf, gx, gy, gz, x[lo.X_Q_BI], x[lo.X_OMEGA_B_RAD_S], xd)
    # bending, eq. 50: one-way forcing by the rocket force at the gimbal
    fl = p.flex
    eta, eta_dot = x[lo.X_ETA], x[lo.X_ETA_DOT]
    eta_d, eta_dd = xd[lo.X_ETA], xd[lo.X_ETA_DOT]
    for k in range(eta.shape[0]):
        modal = fl.phi[0, k] * e.f_rkt_b_x_lbf + fl.phi[1, k] * e.f_rkt_b_y_lbf + fl.phi[2, k] * e.f_rkt_b_z_lbf
        om = fl.omega_rad_s[k] * d[D_BF]
        ze = fl.zeta[k] * d[D_BD]
        eta_d[k] = eta_dot[k]
        eta_dd[k] = modal - 2.0 * ze * om * eta_dot[k] - om * om * eta[k]
    # TVC actuators: second order with rate and position limits
    ac = p.act
    wn = ac.wn_rad_s * d[D_AWN]
    ze = ac.zeta * d[D_AZ]
    lim = p.pm.delta_max_rad
    for ia, ir, iu in lo.ACTUATORS:
        cmd = min(lim, max(-lim, u[iu]))
        rate = min(ac.rate_max_rad_s, max(-ac.rate_max_rad_s, x[ir]))
        acc = wn * wn * (cmd - x[ia]) - 2.0 * ze * wn * x[ir]
        if (x[ir] >= ac.rate_max_rad_s and acc > 0.0) or (x[ir] <= -ac.rate_max_rad_s and acc < 0.0):
            acc = 0.0
        if (x[ia] >= lim and rate > 0.0) or (x[ia] <= -lim and rate < 0.0):
            rate = 0.0
            if acc * x[ia] > 0.0:
                acc = 0.0
        xd[ia] = rate
        xd[ir] = acc


@njit(cache=True)
def _project(p, x):
    """Keep the actuator inside its rate and position limits after each step."""
    lim = p.pm.delta_max_rad
    rmax = p.act.rate_max_rad_s
    for ia, ir, _iu in lo.ACTUATORS:
        x[ir] = min(rmax, max(-rmax, x[ir]))
        if x[ia] > lim:
            x[ia] = lim
            x[ir] = min(0.0, x[ir])
        elif x[ia] < -lim:
            x[ia] = -lim
            x[ir] = max(0.0, x[ir])


@njit(cache=True)
def step(p, d, t, x, u, dt, n_sub):
    """Integrate the plant over one frame [t, t + dt] with u held, by n_sub RK4 substeps."""
    return _rk4(p, d, t, x, u, dt, n_sub, False)[0]


@njit(cache=True)
def step_outputs(p, d, t, x, u, dt, n_sub):
    """``step`` and the outputs at the frame's start, (x(t + dt), outputs(p, d, t, x, u)): the outputs
    come from the first stage's flight condition, which does not depend on u, so a frame loop that
    records both pays for one evaluation fewer per frame."""
    return _rk4(p, d, t, x, u, dt, n_sub, True)


@njit(cache=True)
def _rk4(p, d, t, x, u, dt, n_sub, want_outputs):
    """The RK4 substeps of ``step``; with want_outputs, also the outputs of the first stage.

    The stage sums are written out element by element into one work array: the array expressions
    would allocate a dozen temporaries per substep, a measurable share of the hot path.
    """
    h = dt / n_sub
    y = x.copy()
    ys = np.empty(N_STATE)
    kk = np.empty(N_STATE)   # the stage's slope
    acc = np.empty(N_STATE)  # k1 + 2 k2 + 2 k3 + k4, summed left to right as that expression is
    y0 = np.empty(N_OUT if want_outputs else 0)
    for k in range(n_sub):
        tk = t + k * h
        e = _evaluate(p, d, tk, y, u)
        if k == 0 and want_outputs:
            y0 = _outputs_of(e, y)
        _rates_into(p, d, y, u, e, acc)
        for i in range(N_STATE):
            ys[i] = y[i] + 0.5 * h * acc[i]
        _rates_into(p, d, ys, u, _evaluate(p, d, tk + 0.5 * h, ys, u), kk)
        for i in range(N_STATE):
            ys[i] = y[i] + 0.5 * h * kk[i]
            acc[i] = acc[i] + 2.0 * kk[i]
        _rates_into(p, d, ys, u, _evaluate(p, d, tk + 0.5 * h, ys, u), kk)
        for i in range(N_STATE):
            ys[i] = y[i] + h * kk[i]
            acc[i] = acc[i] + 2.0 * kk[i]
        _rates_into(p, d, ys, u, _evaluate(p, d, tk + h, ys, u), kk)
        for i in range(N_STATE):
            y[i] = y[i] + (h / 6.0) * (acc[i] + kk[i])
        _project(p, y)
    return y, y0


@njit(cache=True)
def outputs(p, d, t, x, u):
    """The derived quantities published with the state (``OUTPUT_NAMES``)."""
    return _outputs_of(_evaluate(p, d, t, x, u), x)


@njit(cache=True)
def _outputs_of(e, x):
    """``outputs`` from the flight condition e of the state x (none of them depends on the input)."""
    eul = euler123(x[lo.X_Q_BI])
    y = np.empty(N_OUT)
    y[lo.Y_ALTITUDE_FT] = e.altitude_ft
    y[lo.Y_V_REL_FT_S] = e.v_rel_ft_s
    y[lo.Y_MACH] = e.mach
    y[lo.Y_QBAR_PSF] = e.qbar_psf
    y[lo.Y_ALPHA_RAD] = e.alpha_rad
    y[lo.Y_BETA_RAD] = e.beta_rad
    y[lo.Y_THRUST_LBF] = e.thrust_lbf
    y[lo.Y_X_CP_FT] = e.x_cp_ft
    y[lo.Y_WIND_B_X_FT_S] = e.wind_b_x_ft_s
    y[lo.Y_WIND_B_Y_FT_S] = e.wind_b_y_ft_s
    y[lo.Y_WIND_B_Z_FT_S] = e.wind_b_z_ft_s
    y[lo.Y_EULER_PHI_DEG] = math.degrees(eul[0])
    y[lo.Y_EULER_THETA_DEG] = math.degrees(eul[1])
    y[lo.Y_EULER_PSI_DEG] = math.degrees(eul[2])
    y[lo.Y_MASS_SLUG] = e.mass_slug
    y[lo.Y_CG_X_FT] = e.cg_x_ft
    y[lo.Y_CG_Y_FT] = e.cg_y_ft
    y[lo.Y_CG_Z_FT] = e.cg_z_ft
    y[lo.Y_LATITUDE_DEG] = math.degrees(e.latitude_rad)
    y[lo.Y_LONGITUDE_DEG] = math.degrees(e.longitude_rad)
    y[lo.Y_BASE_FORCE_LBF] = e.base_force_lbf
    y[lo.Y_IXX_SLUGFT2] = e.ixx_slugft2
    y[lo.Y_IYY_SLUGFT2] = e.iyy_slugft2
    y[lo.Y_IZZ_SLUGFT2] = e.izz_slugft2
    y[lo.Y_IXY_SLUGFT2] = e.ixy_slugft2
    y[lo.Y_IXZ_SLUGFT2] = e.ixz_slugft2
    y[lo.Y_IYZ_SLUGFT2] = e.iyz_slugft2
    y[lo.Y_VM_B_X_FT_S] = e.vm_b_x_ft_s
    y[lo.Y_VM_B_Y_FT_S] = e.vm_b_y_ft_s
    y[lo.Y_VM_B_Z_FT_S] = e.vm_b_z_ft_s
    y[lo.Y_WEIGHT_LBF] = e.mass_slug * G0_FT_S2
    return y


def flight_condition(p, d, t, x, u):
    """``FlightCondition`` at time t: what the derivative computes before the equations of motion."""
    return _evaluate(p, d, t, np.asarray(x, dtype=float), np.asarray(u, dtype=float))
