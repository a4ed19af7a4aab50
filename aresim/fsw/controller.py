"""Ascent flight controller (eq. 45, 47-49) as discrete software at the flight-computer rate.

Quaternion-error PID per axis with gains scheduled on flight time, an integral on pitch only, and a
cascade of discrete bending filters (second-order sections, Tustin from the vehicle data file) on the
pitch and yaw gimbal commands. The filter sections are applied in direct form II transposed; their
coefficients are scheduled on flight time too (a few designed sets, each discrete coefficient
interpolated linearly between them as the gains are), so the states carry over without a switch.

A blended controller (beyond the paper) also reads the aft-skirt rate gyros: per axis, the rate it
feeds back is omega_iu + w_rate (omega_aft - omega_iu), and its attitude error is 2 q_e + w_att s, with
s the leaky integral of omega_aft - omega_iu. The rigid rate is the same at both stations, so the
difference is the bending alone and s is the difference of the bending slopes at the two stations
(above the leak's corner): the weights that cancel a mode's slope at the IU remove it from both
signals. The paper's structure is the same step with both weights zero; it never reads the aft-skirt
gyros, which a vehicle flying it does not carry (their field of the IMU message is empty).
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..models import layout as lo
from ..models.layout import N_CMD_OUT
from ..models.quat import qerr
from ..models.vehicle_models import interp_at, search


class ControllerParams(NamedTuple):
    dt_s: float
    gain_t_s: np.ndarray
    kp: np.ndarray        # (n, 3): roll ft-lbf/rad, pitch and yaw rad/rad
    ki: np.ndarray        # (n, 3)
    kd: np.ndarray        # (n, 3): per rad/s
    filter_t_s: np.ndarray  # (m,) breakpoints of the filter schedule
    sos_pitch: np.ndarray   # (m, ns, 6) discrete b0 b1 b2 a0 a1 a2 (a0 = 1) per breakpoint
    sos_yaw: np.ndarray
    int_limit_rad_s: float
    delta_max_rad: float
    rcs_max_ftlbf: float
    blend_rate: np.ndarray  # (n, 3) weight of the aft-skirt gyros in the fed-back rate (0: the IU's alone)
    blend_att: np.ndarray   # (n, 3) weight of the slope estimate in the attitude error (0: none)
    blend_leak: float       # per-frame factor of the slope estimate's leaky integral, exp(-dt / tau)
    sos_blend: np.ndarray   # (1, nb, 6) sections on the rate difference omega_aft - omega_iu (pitch and yaw alike)


def state_size(cp):
    return lo.controller_state_bounds(cp.sos_pitch.shape[1], cp.sos_yaw.shape[1], cp.sos_blend.shape[1])[2]


def initial_state(cp):
    return np.zeros(state_size(cp))


_BLEND_T = np.zeros(1)  # the rate-difference filter is not scheduled


@njit(cache=True)
def reads_aft_gyros(cp):
    """Whether the controller reads the aft-skirt rate gyros (a blend weight is not zero): the vehicle
    carries them, and the sensors publish them, only then."""
    for j in range(cp.blend_rate.shape[0]):
        for i in (1, 2):
            if cp.blend_rate[j, i] != 0.0 or cp.blend_att[j, i] != 0.0:
                return True
    return False


# inlined: a call would pass the gain tuple's arrays as flattened words, seven times a cycle
@njit(cache=True, inline="always")
def _sos(ft, sos, jf, t, z, x):
    """Run one sample through a cascade of sections; z holds 2 states per section, updated. The
    coefficients are np.interp(t, ft, sos[:, s, c]) on the bracket jf = search(ft, t)."""
    y = x
    for s in range(sos.shape[1]):
        b0 = interp_at(ft, sos[:, s, 0], jf, t)
        b1 = interp_at(ft, sos[:, s, 1], jf, t)
        b2 = interp_at(ft, sos[:, s, 2], jf, t)
        a1 = interp_at(ft, sos[:, s, 4], jf, t)
        a2 = interp_at(ft, sos[:, s, 5], jf, t)
        out = b0 * y + z[2 * s]
        z[2 * s] = b1 * y - a1 * out + z[2 * s + 1]
        z[2 * s + 1] = b2 * y - a2 * out
        y = out
    return y


@njit(cache=True, inline="always")
def _gain(cp, j, t, tab, axis):
    """np.interp(t, cp.gain_t_s, tab[:, axis]) on the bracket j = search(cp.gain_t_s, t)."""
    return interp_at(cp.gain_t_s, tab[:, axis], j, t)


@njit(cache=True)
def controller_step(cp, state, t, imu, q_cmd):
    """One control cycle at time t from the measurement imu = (q_meas[4], omega_meas[3], omega_aft_meas[3]).

    Returns (new_state, out) with out = (delta_y_cmd, delta_z_cmd, t_rcs_cmd, q_err[4], held).
    Non-finite inputs hold the previous command (held = 1), with the identity for q_err (no error was
    measured), and leave the filter states untouched; the aft-skirt rates are inputs only where ``reads_aft_gyros`` (else they may be anything, NaN included).
    """
    new = state.copy()
    out = np.zeros(N_CMD_OUT)
    yaw0, last0, size = lo.controller_state_bounds(cp.sos_pitch.shape[1], cp.sos_yaw.shape[1], cp.sos_blend.shape[1])
    last = new[last0:last0 + lo.N_CS_LAST_CMD]
    ok = True
    blend = reads_aft_gyros(cp)
    n_in = imu.shape[0] if blend else lo.N_IMU_IU
    for i in range(n_in):
        if not math.isfinite(imu[i]):
            ok = False
    for i in range(q_cmd.shape[0]):
        if not math.isfinite(q_cmd[i]):
            ok = False
    if not ok:
        out[lo.CMD_U] = last
        out[lo.CMD_Q_ERR.stop - 1] = 1.0
        out[lo.CMD_HELD] = 1.0
        return new, out
    qe = qerr(q_cmd, imu[lo.IMU_Q_MEAS_BI])
    if qe[3] < 0.0:  # the same rotation, the short way round
        qe = -qe
    e1, e2, e3 = 2.0 * qe[0], 2.0 * qe[1], 2.0 * qe[2]
    p, q, r = imu[lo.IMU_OMEGA_MEAS_B_RAD_S]
    if blend:
        _, q_aft, r_aft = imu[lo.IMU_OMEGA_AFT_MEAS_B_RAD_S]
        # the two stations' rate difference (bending only), filtered; the bending-slope estimates
        # (pitch, yaw) are its leaky integrals, trapezoidal: a rectangle sum leads the slope by half a
        # frame, which at mode 1 is enough to spoil its cancellation
        b0 = last0 + lo.N_CS_LAST_CMD
        nb = cp.sos_blend.shape[1]
        f0 = b0 + lo.N_CS_BLEND
        dq = _sos(_BLEND_T, cp.sos_blend, 0, t, new[f0:f0 + 2 * nb], q_aft - q)
        dr = _sos(_BLEND_T, cp.sos_blend, 0, t, new[f0 + 2 * nb:f0 + 4 * nb], r_aft - r)
        half = 0.5 * cp.dt_s
        s_y = cp.blend_leak * state[b0] + half * (dq + state[b0 + 2])
        s_z = cp.blend_leak * state[b0 + 1] + half * (dr + state[b0 + 3])
        new[b0] = s_y
        new[b0 + 1] = s_z
        new[b0 + 2] = dq
        new[b0 + 3] = dr
        j = search(cp.gain_t_s, t)
        e2 = e2 + _gain(cp, j, t, cp.blend_att, 1) * s_y
        e3 = e3 + _gain(cp, j, t, cp.blend_att, 2) * s_z
        q = q + _gain(cp, j, t, cp.blend_rate, 1) * dq
        r = r + _gain(cp, j, t, cp.blend_rate, 2) * dr
    # eq. 47-49
    j = search(cp.gain_t_s, t)
    ki = _gain(cp, j, t, cp.ki, 1)
    integ = state[lo.CS_INTEGRAL] + e2 * cp.dt_s
    if ki > 0.0:
        lim = cp.int_limit_rad_s
        integ = min(lim, max(-lim, integ))
    new[lo.CS_INTEGRAL] = integ
    t_rcs = -_gain(cp, j, t, cp.kp, 0) * e1 - _gain(cp, j, t, cp.kd, 0) * p
    dy = -_gain(cp, j, t, cp.kp, 1) * e2 - ki * integ - _gain(cp, j, t, cp.kd, 1) * q
    dz = -_gain(cp, j, t, cp.kp, 2) * e3 - _gain(cp, j, t, cp.kd, 2) * r
    # the filter sections update their states in place, in the views of the new state
    jf = search(cp.filter_t_s, t)
    dy = _sos(cp.filter_t_s, cp.sos_pitch, jf, t, new[lo.CS_FILTERS:yaw0], dy)
    dz = _sos(cp.filter_t_s, cp.sos_yaw, jf, t, new[yaw0:last0], dz)
    lim = cp.delta_max_rad
    dy = min(lim, max(-lim, dy))
    dz = min(lim, max(-lim, dz))
    t_rcs = min(cp.rcs_max_ftlbf, max(-cp.rcs_max_ftlbf, t_rcs))
    out[lo.CMD_DELTA_Y_RAD] = dy
    out[lo.CMD_DELTA_Z_RAD] = dz
    out[lo.CMD_T_RCS_FTLBF] = t_rcs
    out[lo.CMD_Q_ERR] = qe
    last[:] = out[lo.CMD_U]
    return new, out
