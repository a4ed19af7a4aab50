"""Linear models of the Ares-I about a point of the nominal ascent (paper section V-VI).

Three models share one operating point, taken from the nonlinear simulation at flight time t:

* ``rigid_model``: the analytic rigid-body model of eq. 62-95, states
  x = (du, dv, dw, dp, dq, dr, dq1..dq4), inputs u = (dT_rcs, d_delta_y, d_delta_z),
  outputs y = (2q1e, 2q2e, 2q3e, p, q, r), with the commanded attitude q_c equal to the attitude at t
  (so that the error quaternion is zero at the operating point, as the paper linearizes);
* ``flex_model``: the 22-state model of eq. 96-99 (six bending modes driven through Phi at the
  gimbal, sensed through Psi at the instrument unit);
* ``numeric_model``: central-difference Jacobians of the nonlinear ``plant.deriv`` (all 29 states,
  ECI translation included) and of the IU measurement, with a step per state scaled to that state.

All three are continuous time and frozen at t (the mass, thrust and flight condition held), which is
the "frozen-time" assumption of classical launch-vehicle loop analysis.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..models import layout as lo
from ..models import plant as pl
from ..models.quat import dcm, qerr
from ..fsw.sensors import sensor_sample

RIGID_STATES = ("du", "dv", "dw", "dp", "dq", "dr", "dq1", "dq2", "dq3", "dq4")
FLEX_STATES = RIGID_STATES + tuple(f"eta{i}" for i in range(1, 7)) + tuple(f"eta{i}_dot" for i in range(1, 7))
INPUTS = ("dT_rcs", "d_delta_y", "d_delta_z")
OUTPUTS = ("2q1e", "2q2e", "2q3e", "p", "q", "r")
PITCH_MODES = (0, 2, 4)  # columns of Phi/Psi that bend in the pitch plane (paper eq. 100: modes 1, 3, 5)
YAW_MODES = (1, 3, 5)


@dataclass
class OperatingPoint:
    """The nonlinear state at flight time t and everything the analytic model needs from it.

    Attributes hold body-frame quantities of eq. 62-95: u0, v0, w0 (ft/s, inertial velocity in body
    axes, as eq. 62 integrates), p0, q0, r0 (rad/s), q_c (attitude quaternion, scalar last),
    g_eci (ft/s^2), mass (slug), inertia (3x3, slug ft^2), cg (ft, structure frame), thrust (lbf),
    qbar (psf), vm_b (air-relative velocity in body axes, ft/s), the aero slopes at the Mach number.
    """
    t_s: float
    x: np.ndarray          # 29-state nonlinear state
    u: np.ndarray          # input held at t: (delta_y_cmd, delta_z_cmd, t_rcs)
    q_c: np.ndarray
    uvw_b_ft_s: np.ndarray
    pqr_rad_s: np.ndarray
    g_eci_ft_s2: np.ndarray
    mass_slug: float
    inertia_slugft2: np.ndarray
    cg_ft: np.ndarray
    thrust_lbf: float
    qbar_psf: float
    mach: float
    vm_b_ft_s: np.ndarray
    cn_alpha_per_rad: float
    cy_beta_per_rad: float
    cm_p_alpha_per_rad: float
    cm_y_beta_per_rad: float


_FLIGHT_CACHE: dict = {}


def rigid_vehicle(veh):
    """The same vehicle with the bending modes disconnected (Phi = 0), for a rigid operating point.

    The flexible nonlinear flight is the right operating point only when it is stable; the rigid one is
    always defined and differs from the flexible one only by the quasi-static bending deflection.
    """
    fl = veh.plant.flex
    return dataclasses.replace(veh, plant=veh.plant._replace(flex=fl._replace(phi=np.zeros_like(fl.phi))))


def reference_flight(veh, rigid=True, until_s=None):
    """The nominal nonlinear flight used for operating points (cached per vehicle and mode).

    until_s: fly only that far (a single linearization need not fly the whole ascent); a cached
    flight that reaches until_s is reused.
    """
    from ..flight import simulate
    key = (veh.sha256, veh.path, rigid, id(veh.plant.wind), veh.controller_name)
    need = veh.duration_s if until_s is None else min(veh.duration_s, until_s + 2 * veh.dt_frame_s)
    f = _FLIGHT_CACHE.get(key)
    if f is None or f.t_s[-1] < need - 1e-9:
        f = simulate(rigid_vehicle(veh) if rigid else veh, duration_s=need)
        _FLIGHT_CACHE[key] = f
    return f


def operating_point(veh, t_s, flight=None, d=None):
    """Operating point at flight time t_s (s) from a flight (default: the rigid nominal flight).

    The state is the recorded state of the frame nearest to t_s; bending coordinates are set to
    zero (the linear models perturb about the undeformed vehicle, as eq. 96 does).

    Parameters
    ----------
    veh : aresim.vehicle.Vehicle
    t_s : float
        Flight time (s), within the flight.
    flight : aresim.flight.Flight, optional
        Flight to take the state from (default: the cached rigid nominal flight, flown to t_s).
    d : numpy.ndarray, optional
        Dispersion vector (default nominal); scales the aerodynamic slopes as in the plant.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    ValueError
        If t_s lies outside the flight.
    """
    if flight is None:
        flight = reference_flight(veh, until_s=t_s)
    if not (0.0 <= t_s <= flight.t_s[-1]):
        raise ValueError(f"time {t_s} s outside the flight (0 .. {flight.t_s[-1]:.2f} s)")
    k = int(round(t_s / veh.dt_frame_s))
    t = float(flight.t_s[k])
    x = flight.x[k].copy()
    x[lo.X_ETA] = 0.0
    x[lo.X_ETA_DOT] = 0.0
    u = flight.u[k].copy() if k < flight.n_frames else flight.u[k - 1].copy()
    d = pl.nominal_dispersion() if d is None else d
    p = veh.plant
    fc = pl.flight_condition(p, d, t, x, u)
    mach, mass, inertia, thrust, qbar, vm_b = fc.mach, fc.mass_slug, fc.inertia_slugft2, fc.thrust_lbf, fc.qbar_psf, fc.vm_b_ft_s
    cx, cy, cz = fc.cg_ft
    from ..models.earth import gravity_eci
    from ..models.vehicle_models import aero_coeffs
    ca, cn0, cna, cyb, cmp0, cmpa, cmyb, cmrb = aero_coeffs(p.aero, mach)
    q = x[lo.X_Q_BI] / np.linalg.norm(x[lo.X_Q_BI])
    uvw = dcm(q) @ x[lo.X_V_ECI_FT_S]
    return OperatingPoint(t, x, u, q.copy(), uvw, x[lo.X_OMEGA_B_RAD_S].copy(), gravity_eci(p.earth, x[lo.X_R_ECI_FT]),
                          float(mass),
                          np.array(inertia), np.array([cx, cy, cz]), float(thrust), float(qbar), float(mach),
                          np.array(vm_b), float(cna * d[pl.D_CN]), float(cyb * d[pl.D_CN]), float(cmpa * d[pl.D_CN]),
                          float(cmyb * d[pl.D_CN]))


# ---------------------------------------------------------------------------------------------
# numerical linearization of the nonlinear plant

# Perturbation per state: central differences are exact to O(h^2) and lose eps |f| / h to rounding,
# so each step is set by the state's own scale (ECI positions ~2e7 ft, rates ~1e-5 rad/s).
_STEP = np.empty(lo.N_STATE)
_STEP[lo.X_R_ECI_FT] = 1.0       # ft: air density changes over ~2e4 ft
_STEP[lo.X_V_ECI_FT_S] = 1e-2
_STEP[lo.X_Q_BI] = 1e-6
_STEP[lo.X_OMEGA_B_RAD_S] = 1e-6
_STEP[lo.X_ETA] = 1e-3           # in
_STEP[lo.X_ETA_DOT] = 1e-3
_STEP[[lo.X_DELTA_Y_RAD, lo.X_DELTA_Z_RAD]] = 1e-6
_STEP[[lo.X_DELTA_Y_RATE_RAD_S, lo.X_DELTA_Z_RATE_RAD_S]] = 1e-5
_STEP_U = np.empty(lo.N_INPUT)
_STEP_U[lo.U_GIMBALS] = 1e-6     # rad
_STEP_U[lo.U_T_RCS_FTLBF] = 1.0  # ft-lbf


def numeric_jacobians(veh, op, d=None):
    """Central-difference A = df/dx (29x29) and B = df/du (29x3) of ``plant.deriv`` at op.

    The quaternion is perturbed component by component off the unit sphere, as the analytic
    linearization (eq. 65-74) differentiates the same formulas in the four components.
    """
    d = pl.nominal_dispersion() if d is None else d
    p = veh.plant
    x0, u0, t = op.x, op.u, op.t_s
    n, m = x0.size, u0.size
    a = np.empty((n, n))
    b = np.empty((n, m))
    for i in range(n):
        h = _STEP[i]
        xp, xm = x0.copy(), x0.copy()
        xp[i] += h
        xm[i] -= h
        a[:, i] = (pl.deriv(p, d, t, xp, u0) - pl.deriv(p, d, t, xm, u0)) / (2.0 * h)
    for j in range(m):
        h = _STEP_U[j]
        up, um = u0.copy(), u0.copy()
        up[j] += h
        um[j] -= h
        b[:, j] = (pl.deriv(p, d, t, x0, up) - pl.deriv(p, d, t, x0, um)) / (2.0 * h)
    return a, b


def measurement(veh, x, q_c, d=None, aft=False):
    """What the controller feeds back: (2 q_e[0:3] of the IU attitude against q_c, IU rates), and with
    aft the aft-skirt rates after them (``layout.N_LOOP_MEAS``: what a blended controller reads)."""
    d = pl.nominal_dispersion() if d is None else d
    imu = sensor_sample(veh.plant.flex.psi, veh.plant.flex.psi_aft, d, 0, x)
    qe = qerr(q_c, imu[lo.IMU_Q_MEAS_BI])
    if qe[3] < 0:
        qe = -qe
    y = np.empty(lo.N_LOOP_MEAS if aft else lo.N_MEAS)
    y[lo.MEAS_2QE] = 2.0 * qe[0:3]
    y[lo.MEAS_OMEGA_B_RAD_S] = imu[lo.IMU_OMEGA_MEAS_B_RAD_S]
    if aft:
        y[lo.MEAS_OMEGA_AFT_B_RAD_S] = imu[lo.IMU_OMEGA_AFT_MEAS_B_RAD_S]
    return y


def numeric_output_jacobian(veh, op, d=None):
    """C = dy/dx (9x29) of the measurement by central differences (D = 0: no feedthrough): the IU's
    2 q_e and rates, then the aft-skirt rates (``layout.N_LOOP_MEAS``)."""
    n = op.x.size
    c = np.empty((lo.N_LOOP_MEAS, n))
    for i in range(n):
        h = _STEP[i]
        xp, xm = op.x.copy(), op.x.copy()
        xp[i] += h
        xm[i] -= h
        c[:, i] = (measurement(veh, xp, op.q_c, d, True) - measurement(veh, xm, op.q_c, d, True)) / (2.0 * h)
    return c


# ---------------------------------------------------------------------------------------------
# analytic models, eq. 62-99

@dataclass
class StateSpace:
    """A continuous-time linear model with named states, inputs and outputs."""
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple
    t_s: float
    kind: str

    def to_control(self):
        import control
        return control.ss(self.a, self.b, self.c, self.d)


def _velocity_b(op, velocity):
    if velocity == "relative":
        return op.vm_b_ft_s
    if velocity == "inertial":
        return op.uvw_b_ft_s
    raise ValueError("velocity must be 'relative' or 'inertial'")


def rigid_matrices(op, veh, velocity="relative", products=False, coriolis=True):
    """A (10x10), B (10x3), C (6x10) of eq. 83-95 at an operating point.

    Differences from the equations as printed, each forced by the nonlinear model this one must match:

    * lever arms: torques are r x F with r = (cx - X, -cy, cz) in body axes (structure x runs aft,
      C^{B/S} = diag(-1, 1, -1)); the printed eq. 76/81 carry structure-frame components and so flip
      the sign of the (Xg - cx) T pitch/yaw control power (ours is positive: nose-up moment for a
      positive delta_y);
    * velocity: (u0, v0, w0) are the air-relative velocity in body axes (``velocity="relative"``), the
      vector that eq. 75/78-79 differentiate (alpha = w/Vm.xb). The inertial body velocity (option
      "inertial") differs by the Earth's rotation (~1,340 ft/s at KSC), and rotating that vector into
      alpha misplaces the aerodynamic poles;
    * the relative velocity obeys eq. 62 plus the Earth-rate term -C (omega_e x v); ``coriolis=True``
      keeps its linearization (entries of order omega_e = 7.3e-5 rad/s times V), False drops it as
      the paper does;
    * products of inertia are ignored (as eq. 68 says) unless ``products=True``, which keeps the full
      tensor of the nonlinear model in the torque and gyroscopic terms (for the cross-check).
    """
    m = op.mass_slug
    inertia = op.inertia_slugft2
    ixx, iyy, izz = inertia[0, 0], inertia[1, 1], inertia[2, 2]
    u0, v0, w0 = _velocity_b(op, velocity)
    p0, q0, r0 = op.pqr_rad_s
    q1, q2, q3, q4 = op.q_c
    gx, gy, gz = op.g_eci_ft_s2
    cx, cy, cz = op.cg_ft
    T = op.thrust_lbf
    ap = veh.plant.aero
    S, b, xa = ap.s_ref_ft2, ap.b_ref_ft, ap.xa_ft
    xg = veh.plant.pm.xg_ft
    Q = op.qbar_psf
    vm = float(np.linalg.norm(op.vm_b_ft_s))
    vmx = float(op.vm_b_ft_s[0])
    a = np.zeros((lo.N_AN_RIGID, lo.N_AN_RIGID))
    # translational rows, eq. 65-67 (A11, A12, A13 of eq. 85-87)
    with np.errstate(divide="ignore", invalid="ignore"):
        fy_v = op.cy_beta_per_rad * Q * S / vm if vm > 1e-6 else 0.0    # dF_y/dv through beta (eq. 79)
        fz_w = -op.cn_alpha_per_rad * Q * S / vmx if vmx > 1e-6 else 0.0  # dF_z/dw through alpha (eq. 78)
    a[lo.AN_UVW_B_FT_S, lo.AN_UVW_B_FT_S] = [[0.0, r0, -q0], [-r0, fy_v / m, p0], [q0, -p0, fz_w / m]]
    a[lo.AN_UVW_B_FT_S, lo.AN_OMEGA_B_RAD_S] = [[0.0, -w0, v0], [w0, 0.0, -u0], [-v0, u0, 0.0]]
    a[lo.AN_UVW_B_FT_S, lo.AN_Q_BI] = [
        [2 * gy * q2 + 2 * gz * q3, -4 * gx * q2 + 2 * gy * q1 - 2 * gz * q4, -4 * gx * q3 + 2 * gy * q4 + 2 * gz * q1,
         2 * gy * q3 - 2 * gz * q2],
        [2 * gx * q2 - 4 * gy * q1 + 2 * gz * q4, 2 * gx * q1 + 2 * gz * q3, -2 * gx * q4 - 4 * gy * q3 + 2 * gz * q2,
         -2 * gx * q3 + 2 * gz * q1],
        [2 * gx * q3 - 2 * gy * q4 - 4 * gz * q1, 2 * gx * q4 + 2 * gy * q3 - 4 * gz * q2, 2 * gx * q1 + 2 * gy * q2,
         2 * gx * q2 - 2 * gy * q1]]
    if coriolis and velocity == "relative":
        # d/dt of C v_rel carries -C (omega_e x v) (v inertial, ECI): -[we_b x] du and, for an attitude
        # change dtheta = 2 q_e at fixed body velocity, (-[C(we x v) x] + [we_b x][v_b x]) dtheta
        def sk(vv):
            return np.array([[0.0, -vv[2], vv[1]], [vv[2], 0.0, -vv[0]], [-vv[1], vv[0], 0.0]])
        cq = dcm(op.q_c)
        we = np.array([0.0, 0.0, veh.plant.earth.omega_e_rad_s])
        we_b = cq @ we
        a[lo.AN_UVW_B_FT_S, lo.AN_UVW_B_FT_S] -= sk(we_b)
        dtheta_dq = 2.0 * np.array([[q4, q3, -q2, -q1], [-q3, q4, q1, -q2], [q2, -q1, q4, -q3]])
        a[lo.AN_UVW_B_FT_S, lo.AN_Q_BI] += (-sk(cq @ np.cross(we, op.x[lo.X_V_ECI_FT_S])) + sk(we_b) @ sk(op.vm_b_ft_s)) @ dtheta_dq
    # rotational rows, eq. 68-71 (A21, A22): aero torque = r_a x dF + moment-coefficient terms
    arm = np.array([cx - xa, -cy, cz])
    skew = np.array([[0.0, -arm[2], arm[1]], [arm[2], 0.0, -arm[0]], [-arm[1], arm[0], 0.0]])
    dfa = np.array([[0.0, 0.0, 0.0], [0.0, fy_v, 0.0], [0.0, 0.0, fz_w]])  # dF_aero/d(u, v, w)
    dta = skew @ dfa
    with np.errstate(divide="ignore", invalid="ignore"):
        if vm > 1e-6:
            dta[2, 1] += op.cm_y_beta_per_rad * Q * S * b / vm   # yaw moment through beta
        if vmx > 1e-6:
            dta[1, 2] += op.cm_p_alpha_per_rad * Q * S * b / vmx  # pitch moment through alpha
    if products:
        iinv = np.linalg.inv(inertia)
        w = op.pqr_rad_s
        hw = inertia @ w
        sk = lambda v: np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
        gyro = -sk(w) @ inertia + sk(hw)  # d(-w x I w)/dw
    else:
        iinv = np.diag([1.0 / ixx, 1.0 / iyy, 1.0 / izz])
        gyro = np.array([[0.0, (iyy - izz) * r0, (iyy - izz) * q0],
                         [(izz - ixx) * r0, 0.0, (izz - ixx) * p0],
                         [(ixx - iyy) * q0, (ixx - iyy) * p0, 0.0]])
    a[lo.AN_OMEGA_B_RAD_S, lo.AN_UVW_B_FT_S] = iinv @ dta
    a[lo.AN_OMEGA_B_RAD_S, lo.AN_OMEGA_B_RAD_S] = iinv @ gyro
    # quaternion kinematics, eq. 72-75 (A32, A33)
    a[lo.AN_Q_BI, lo.AN_OMEGA_B_RAD_S] = 0.5 * np.array([[q4, -q3, q2], [q3, q4, -q1], [-q2, q1, q4], [-q1, -q2, -q3]])
    a[lo.AN_Q_BI, lo.AN_Q_BI] = 0.5 * np.array([[0.0, r0, -q0, p0], [-r0, 0.0, p0, q0], [q0, -p0, 0.0, r0], [-p0, -q0, -r0, 0.0]])
    # inputs (dT_rcs, d_delta_y, d_delta_z), eq. 91-93 with the lever arm of the gimbal
    bm = np.zeros((lo.N_AN_RIGID, len(INPUTS)))
    bm[lo.AN_UVW_B_FT_S] = [[0.0, 0.0, 0.0], [0.0, 0.0, -T / m], [0.0, T / m, 0.0]]
    bm[lo.AN_OMEGA_B_RAD_S] = iinv @ np.array([[1.0, -cy * T, cz * T], [0.0, (xg - cx) * T, 0.0], [0.0, 0.0, (xg - cx) * T]])
    # outputs (2q1e, 2q2e, 2q3e, p, q, r), eq. 82 and 95
    c = np.zeros((lo.N_MEAS, lo.N_AN_RIGID))
    c[lo.MEAS_2QE, lo.AN_Q_BI] = 2.0 * np.array([[q4, q3, -q2, -q1], [-q3, q4, q1, -q2], [q2, -q1, q4, -q3]])
    c[lo.MEAS_OMEGA_B_RAD_S, lo.AN_OMEGA_B_RAD_S] = np.eye(3)
    return a, bm, c


def rigid_model(veh, t_s, op=None, velocity="relative", products=False, coriolis=True):
    """Analytic rigid-body model of eq. 83-95 at flight time t_s.

    Parameters
    ----------
    veh : aresim.vehicle.Vehicle
    t_s : float
        Flight time (s).
    op : OperatingPoint, optional
        Precomputed operating point (default ``operating_point(veh, t_s)``).
    velocity : {"relative", "inertial"}
        Body velocity of eq. 62: air-relative (consistent with the plant) or inertial (as printed).
    products : bool
        Keep the products of inertia (the paper drops them).
    coriolis : bool
        Keep the Earth-rate term of the relative velocity (only with velocity="relative").

    Returns
    -------
    StateSpace
        10 states ``RIGID_STATES``, inputs ``INPUTS``, outputs ``OUTPUTS``; D = 0.
    """
    op = operating_point(veh, t_s) if op is None else op
    a, b, c = rigid_matrices(op, veh, velocity, products, coriolis)
    return StateSpace(a, b, c, np.zeros((6, 3)), RIGID_STATES, INPUTS, OUTPUTS, op.t_s, "rigid")


def flex_model(veh, t_s, op=None, velocity="relative", products=False, coriolis=True):
    """Analytic flexible model of eq. 96-99 (22 states) at flight time t_s (s).

    The bending coordinates are forced one way by the gimbal force, Phi^T dF_rkt (eq. 50/98), and the
    IU sees the slopes Psi eta on the attitude error and Psi eta_dot on the rates (eq. 99).

    Parameters
    ----------
    veh, t_s, op, velocity, products, coriolis
        As ``rigid_model``.

    Returns
    -------
    StateSpace
        22 states ``FLEX_STATES`` (eta in inches, as the plant), inputs and outputs as ``rigid_model``.
    """
    op = operating_point(veh, t_s) if op is None else op
    a, b, c = rigid_matrices(op, veh, velocity, products, coriolis)
    fl = veh.plant.flex
    om, ze = fl.omega_rad_s, fl.zeta
    n = lo.N_AN_FLEX
    ah = np.zeros((n, n))
    ah[lo.AN_RIGID, lo.AN_RIGID] = a
    ah[lo.AN_ETA, lo.AN_ETA_DOT] = np.eye(om.size)
    ah[lo.AN_ETA_DOT, lo.AN_ETA] = -np.diag(om ** 2)
    ah[lo.AN_ETA_DOT, lo.AN_ETA_DOT] = -np.diag(2.0 * ze * om)
    bh = np.zeros((n, len(INPUTS)))
    bh[lo.AN_RIGID] = b
    bh[lo.AN_ETA_DOT] = fl.phi.T @ (op.mass_slug * b[lo.AN_UVW_B_FT_S])  # Phi^T m B1: the gimbal force per unit input
    ch = np.zeros((lo.N_MEAS, n))
    ch[:, lo.AN_RIGID] = c
    ch[lo.MEAS_2QE, lo.AN_ETA] = fl.psi
    ch[lo.MEAS_OMEGA_B_RAD_S, lo.AN_ETA_DOT] = fl.psi
    return StateSpace(ah, bh, ch, np.zeros((6, 3)), FLEX_STATES, INPUTS, OUTPUTS, op.t_s, "flex")


# ---------------------------------------------------------------------------------------------
# numerical linearization expressed in the analytic model's coordinates

def _wind_eci(veh, op):
    """Wind velocity (ECI) at the operating point, held fixed (the analytic model has no gradient)."""
    v_rel = op.x[lo.X_V_ECI_FT_S] - _earth_rate_velocity(veh, op.x[lo.X_R_ECI_FT])
    return v_rel - dcm(op.q_c).T @ op.vm_b_ft_s


def _earth_rate_velocity(veh, r_eci_ft):
    """omega_e x r (ECI, ft/s): the velocity of the rotating Earth at r."""
    w = veh.plant.earth.omega_e_rad_s
    return np.array([-w * r_eci_ft[1], w * r_eci_ft[0], 0.0])


def _analytic_coords(veh, op, xx, velocity, w_eci):
    """x_an = (body velocity, omega, q, eta, eta_dot) of a nonlinear state xx."""
    v = xx[lo.X_V_ECI_FT_S].copy()
    if velocity == "relative":
        v = v - _earth_rate_velocity(veh, xx[lo.X_R_ECI_FT]) - w_eci
    x_an = np.empty(lo.N_AN_FLEX)
    x_an[lo.AN_UVW_B_FT_S] = dcm(xx[lo.X_Q_BI]) @ v
    x_an[lo.AN_OMEGA_B_RAD_S] = xx[lo.X_OMEGA_B_RAD_S]
    x_an[lo.AN_Q_BI] = xx[lo.X_Q_BI]
    x_an[lo.AN_ETA] = xx[lo.X_ETA]
    x_an[lo.AN_ETA_DOT] = xx[lo.X_ETA_DOT]
    return x_an


def _analytic_rates(veh, op, xx, u, velocity, w_eci, d):
    """d x_an / dt along the nonlinear dynamics at state xx.

    The body velocity is C(q) v_b with v_b = v - omega_e x r - wind (or v); its rate is
    C dv_b/dt + dC/dt v_b with dC/dt = -[omega x] C (C is C^{B/I}), which is exact for a unit q and
    reproduces the kinematic (omega x V) and gravity (d(C g)/dq) terms of eq. 65-67.
    """
    xd = pl.deriv(veh.plant, d, op.t_s, xx, u)
    c = dcm(xx[lo.X_Q_BI])
    v = xx[lo.X_V_ECI_FT_S].copy()
    vd = xd[lo.X_V_ECI_FT_S].copy()
    if velocity == "relative":
        v = v - _earth_rate_velocity(veh, xx[lo.X_R_ECI_FT]) - w_eci
        vd = vd - _earth_rate_velocity(veh, xd[lo.X_R_ECI_FT])
    w = xx[lo.X_OMEGA_B_RAD_S]
    vb = c @ v
    rates = np.empty(lo.N_AN_FLEX)
    rates[lo.AN_UVW_B_FT_S] = c @ vd - np.cross(w, vb)
    rates[lo.AN_OMEGA_B_RAD_S] = xd[lo.X_OMEGA_B_RAD_S]
    rates[lo.AN_Q_BI] = xd[lo.X_Q_BI]
    rates[lo.AN_ETA] = xd[lo.X_ETA]
    rates[lo.AN_ETA_DOT] = xd[lo.X_ETA_DOT]
    return rates


def _embed(op, dx_an, velocity, veh, w_eci):
    """A nonlinear state whose analytic coordinates are x_an(op) + dx_an (positions held)."""
    xx = op.x.copy()
    xx[lo.X_Q_BI] = op.x[lo.X_Q_BI] + dx_an[lo.AN_Q_BI]
    xx[lo.X_OMEGA_B_RAD_S] = op.x[lo.X_OMEGA_B_RAD_S] + dx_an[lo.AN_OMEGA_B_RAD_S]
    xx[lo.X_ETA] = op.x[lo.X_ETA] + dx_an[lo.AN_ETA]
    xx[lo.X_ETA_DOT] = op.x[lo.X_ETA_DOT] + dx_an[lo.AN_ETA_DOT]
    base = _analytic_coords(veh, op, op.x, velocity, w_eci)[lo.AN_UVW_B_FT_S]
    vb = base + dx_an[lo.AN_UVW_B_FT_S]
    v = np.linalg.solve(dcm(xx[lo.X_Q_BI]), vb)  # exact, also for the off-unit-sphere quaternion steps
    if velocity == "relative":
        v = v + _earth_rate_velocity(veh, xx[lo.X_R_ECI_FT]) + w_eci
    xx[lo.X_V_ECI_FT_S] = v
    return xx


# steps in the analytic coordinates: velocities (ft/s), rates (rad/s), quaternion, eta (in), eta_dot
_STEP_AN = np.empty(lo.N_AN_FLEX)
_STEP_AN[lo.AN_UVW_B_FT_S] = 1e-2
_STEP_AN[lo.AN_OMEGA_B_RAD_S] = 1e-6
_STEP_AN[lo.AN_Q_BI] = 1e-6
_STEP_AN[lo.AN_ETA] = 1e-3
_STEP_AN[lo.AN_ETA_DOT] = 1e-3


def numeric_model(veh, t_s, op=None, velocity="relative", flex=True, d=None):
    """Numerical linearization of the nonlinear model in the analytic coordinates (``StateSpace``).

    Each analytic state is perturbed by central differences through an exact embedding into the
    29-state model (positions held: the analytic model has no altitude or gravity-gradient terms), and
    the analytic-coordinate rates are recomputed from ``plant.deriv``; the gimbal columns of B perturb
    the achieved gimbal-angle states (the analytic model has no actuator); C differentiates the IU
    measurement function (``sensors.sensor_sample`` and the error quaternion) the same way.

    Parameters
    ----------
    veh : aresim.vehicle.Vehicle
    t_s : float
        Flight time (s).
    op : OperatingPoint, optional
    velocity : {"relative", "inertial"}
        Which body velocity the coordinates use (as ``rigid_model``).
    flex : bool
        22 states (True) or the 10 rigid ones.
    d : numpy.ndarray, optional
        Dispersion vector.

    Returns
    -------
    StateSpace
    """
    op = operating_point(veh, t_s) if op is None else op
    d = pl.nominal_dispersion() if d is None else d
    w_eci = _wind_eci(veh, op)
    n = lo.N_AN_FLEX
    a = np.empty((n, n))
    c = np.empty((lo.N_MEAS, n))
    for j in range(n):
        h = _STEP_AN[j]
        e = np.zeros(n)
        e[j] = h
        xp = _embed(op, e, velocity, veh, w_eci)
        xm = _embed(op, -e, velocity, veh, w_eci)
        a[:, j] = (_analytic_rates(veh, op, xp, op.u, velocity, w_eci, d)
                   - _analytic_rates(veh, op, xm, op.u, velocity, w_eci, d)) / (2 * h)
        c[:, j] = (measurement(veh, xp, op.q_c, d) - measurement(veh, xm, op.q_c, d)) / (2 * h)
    b = np.empty((n, len(INPUTS)))
    for j, (kind, idx) in enumerate((("u", lo.U_T_RCS_FTLBF), ("x", lo.X_DELTA_Y_RAD), ("x", lo.X_DELTA_Z_RAD))):
        h = 1.0 if kind == "u" else 1e-6
        xp, xm = op.x.copy(), op.x.copy()
        up, um = op.u.copy(), op.u.copy()
        if kind == "u":
            up[idx] += h
            um[idx] -= h
        else:
            xp[idx] += h
            xm[idx] -= h
        b[:, j] = (_analytic_rates(veh, op, xp, up, velocity, w_eci, d)
                   - _analytic_rates(veh, op, xm, um, velocity, w_eci, d)) / (2 * h)
    if not flex:
        rg = lo.AN_RIGID
        return StateSpace(a[rg, rg], b[rg], c[:, rg], np.zeros((6, 3)), RIGID_STATES, INPUTS, OUTPUTS, op.t_s,
                          "numeric-rigid")
    return StateSpace(a, b, c, np.zeros((6, 3)), FLEX_STATES, INPUTS, OUTPUTS, op.t_s, "numeric-flex")


# ---------------------------------------------------------------------------------------------
# transfer function in the form of eq. 100

@dataclass
class FactoredTF:
    """k prod(s - z_i) / prod(s - p_i) of one channel, after cancelling coincident pole-zero pairs.

    ``slow_poles`` / ``slow_zeros``: the cluster near the origin (|s| < ``slow_below_rad_s``) of the
    translational and kinematic modes, kept apart because eq. 100 shows only one factor of each there.
    It holds as many zeros as poles, so that the form without it keeps the channel's relative degree
    and, above the cluster, its frequency response.
    """
    gain: float
    poles: np.ndarray
    zeros: np.ndarray
    cancelled: list
    slow_poles: np.ndarray
    slow_zeros: np.ndarray
    relative_degree: int
    slow_below_rad_s: float = 0.0


def siso(model, output="2q2e", inp="d_delta_y"):
    """(A, b, c) of one channel of a ``StateSpace``."""
    i, j = model.outputs.index(output), model.inputs.index(inp)
    return model.a, model.b[:, [j]], model.c[[i], :]


def slow_cluster_radius(poles, zeros, limit_rad_s=0.5):
    """The radius below which as many zeros as poles lie, at the widest gap (in ratio of moduli)
    between roots below ``limit_rad_s``: the translational cluster of a launch vehicle's attitude
    channel, which the aerodynamic poles (0.3-0.8 rad/s) stay outside of. 0 when no radius balances."""
    roots = sorted([(abs(p), 1) for p in poles] + [(abs(z), -1) for z in zeros])
    best, best_ratio, balance = 0.0, 1.0, 0
    for (m, kind), (m_next, _) in zip(roots, roots[1:]):
        balance += kind
        if m >= limit_rad_s:
            break
        if balance == 0 and m > 0 and m_next / m > best_ratio:
            best, best_ratio = math.sqrt(m * m_next), m_next / m
    return best


def factored_tf(model, output="2q2e", inp="d_delta_y", cancel_rel=2e-3, cancel_abs=2e-4, slow_rad_s=None):
    """Poles, transmission zeros and high-frequency gain of one channel, in the form of eq. 100.

    Zeros are the invariant zeros (generalized eigenvalues of the Rosenbrock pencil, via
    python-control). A pole and a zero closer than cancel_rel |p| + cancel_abs cancel: they are the
    modes this channel neither excites nor sees to working precision (the other plane's bending and
    aerodynamic modes, the quaternion-norm direction). The gain is the leading coefficient
    c A^(r-1) b for relative degree r, which is the -0.8589 of eq. 100 for r = 2.

    Parameters
    ----------
    model : StateSpace
    output, inp : str
        Channel, by name in ``model.outputs`` / ``model.inputs``.
    cancel_rel, cancel_abs : float
        Cancellation distance, relative to |p| and absolute (rad/s).
    slow_rad_s : float, optional
        Poles and zeros below this modulus go to ``slow_poles`` / ``slow_zeros``; default
        ``slow_cluster_radius`` of the channel's roots (as many zeros as poles below it).

    Returns
    -------
    FactoredTF
    """
    a, b, c = siso(model, output, inp)
    poles = list(np.linalg.eigvals(a))
    zeros = [z for z in invariant_zeros(a, b, c) if abs(z) < 1e6]  # drop numerically infinite zeros
    cancelled = []
    for z in sorted(zeros, key=abs):
        if not poles:
            break
        k = int(np.argmin([abs(p - z) for p in poles]))
        if abs(poles[k] - z) < cancel_rel * abs(poles[k]) + cancel_abs:
            cancelled.append((poles.pop(k), z))
    for p, z in cancelled:
        zeros.remove(z)
    r = len(poles) - len(zeros)
    # leading coefficient: c A^(r-1) b (Markov parameter of the relative degree)
    m = b
    for _ in range(max(r - 1, 0)):
        m = a @ m
    gain = float((c @ m)[0, 0])
    poles, zeros = np.array(poles), np.array(zeros)
    if slow_rad_s is None:
        slow_rad_s = slow_cluster_radius(poles, zeros)
    ps, zs = np.abs(poles) < slow_rad_s, np.abs(zeros) < slow_rad_s
    return FactoredTF(gain, np.sort_complex(poles[~ps]), np.sort_complex(zeros[~zs]), cancelled,
                      np.sort_complex(poles[ps]), np.sort_complex(zeros[zs]), r, float(slow_rad_s))


def invariant_zeros(a, b, c, d=None):
    """Finite transmission zeros of (A, B, C, D): generalized eigenvalues of the Rosenbrock pencil
    [[A, B], [C, D]] - s [[I, 0], [0, 0]] (what python-control's ``zeros`` computes, without its
    1.4 s import)."""
    import scipy.linalg as sla
    n, m = b.shape
    p = c.shape[0]
    d = np.zeros((p, m)) if d is None else d
    big = np.block([[a, b], [c, d]])
    e = np.zeros_like(big)
    e[:n, :n] = np.eye(n)
    w = sla.eigvals(big, e)
    return w[np.isfinite(w)]


def factor_string(roots):
    """'(s + 0.69)(s^2 + 0.06s + 36)' style factors of real roots and conjugate pairs."""
    out = []
    done = np.zeros(len(roots), bool)
    for i, z in enumerate(roots):
        if done[i]:
            continue
        done[i] = True
        if abs(z.imag) < 1e-3 * max(1e-3, abs(z)):  # split double roots of the two planes print as real
            out.append(f"(s {'-' if z.real > 0 else '+'} {abs(z.real):.4g})")
        else:
            j = next((k for k in range(len(roots)) if not done[k] and abs(roots[k] - np.conj(z)) < 1e-6 * abs(z)), None)
            if j is not None:
                done[j] = True
            b1, b0 = -2.0 * z.real, abs(z) ** 2
            out.append(f"(s^2 {'-' if b1 < 0 else '+'} {abs(b1):.4g}s + {b0:.4g})")
    return "".join(out)


def compare_models(analytic, numeric, q_c, rel_tol=1e-3, block_frac=1e-2):
    """Entry-by-entry comparison of an analytic and a numerical ``StateSpace`` (same coordinates).

    The quaternion columns are compared on the tangent space of the unit sphere (projected with
    I - q q^T): along q itself the four-parameter models describe a non-physical change of the norm,
    where the analytic gravity terms (2 C g) and the numerical ones (which also rescale the thrust
    through C C^T) differ by construction. An analytic entry "agrees" when it is within rel_tol of the
    numerical one, or within block_frac of the largest entry of its 3x3 (or modal) block, the scale at
    which the terms eq. 75 drops (dynamic pressure and drag versus speed) live.

    Parameters
    ----------
    analytic, numeric : StateSpace
        Same states, inputs and outputs.
    q_c : numpy.ndarray
        Operating-point quaternion (for the tangent projection).
    rel_tol, block_frac : float
        Agreement tolerances described above.

    Returns
    -------
    dict
        Per matrix name ("A", "B", "C"): the projected matrices, ``disagree`` (kept entries outside
        tolerance) and ``extra`` (numerical entries the analytic model does not keep), each a list of
        (row name, column name, analytic, numeric); ``n_kept``, ``n_exact``, ``max_rel_on_exact``.
    """
    n = analytic.a.shape[0]
    proj = np.eye(n)
    proj[lo.AN_Q_BI, lo.AN_Q_BI] -= np.outer(q_c, q_c)
    out = {}
    for name, xa, xn, rows, cols in (("A", analytic.a @ proj, numeric.a @ proj, analytic.states, analytic.states),
                                      ("B", analytic.b, numeric.b, analytic.states, analytic.inputs),
                                      ("C", analytic.c @ proj, numeric.c @ proj, analytic.outputs, analytic.states)):
        scale = np.zeros_like(xa)
        rb = _blocks(xa.shape[0], name == "C")
        cb = _blocks(xa.shape[1], name == "B" and False)
        for r0, r1 in rb:
            for c0, c1 in cb:
                blk = np.abs(np.concatenate([xa[r0:r1, c0:c1].ravel(), xn[r0:r1, c0:c1].ravel()]))
                scale[r0:r1, c0:c1] = blk.max() if blk.size else 0.0
        big = np.abs(xa) > 1e-12 * max(np.abs(xa).max(), 1e-300)
        diff = np.abs(xa - xn)
        # central-difference noise floor (eps / step times the state derivatives), far below physics
        floor = 1e-8 * max(np.abs(xn).max(), 1e-300)
        diff = np.where(diff < floor, 0.0, diff)
        ok = (diff <= rel_tol * np.abs(xa)) | (diff <= block_frac * scale)
        bad = [(rows[i], cols[j], xa[i, j], xn[i, j]) for i, j in np.argwhere(big & ~ok)]
        extra = [(rows[i], cols[j], xa[i, j], xn[i, j]) for i, j in np.argwhere(~big & (diff > block_frac * scale)
                                                                                  & (np.abs(xn) > 0))]
        exact = big & (diff <= rel_tol * np.abs(xa))
        out[name] = dict(analytic=xa, numeric=xn, disagree=bad, extra=extra, n_kept=int(big.sum()),
                         n_exact=int(exact.sum()), max_rel_on_exact=float((diff / np.maximum(np.abs(xa), 1e-300))[exact].max()
                                                                           if exact.any() else 0.0))
    return out


def _blocks(n, outputs=False):
    """Index ranges of the physical blocks: velocities, rates, quaternion, eta, eta_dot (or outputs)."""
    if outputs:
        return [(s.start, s.stop) for s in (lo.MEAS_2QE, lo.MEAS_OMEGA_B_RAD_S)]
    if n == len(INPUTS):
        return [(0, n)]
    return [(s.start, s.stop) for _name, s in lo.AN_FIELDS if s.stop <= n]
