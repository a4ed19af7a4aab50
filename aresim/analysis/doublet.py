"""Consistency of the linear loop model with the nonlinear simulation (issue 3, item 7).

A small gimbal-command doublet is added to the controller's pitch (or yaw) command at flight time t0
in the closed-loop nonlinear simulation, and the same doublet is fed to the discrete closed-loop
linear model of ``margins.loop_model`` at t0. The nonlinear response is the difference between the
run with the doublet and the same run without it (the nominal ascent itself is not a perturbation);
both runs are ``aresim.flight.simulate``'s frame loop, the doublet entering as its command offset.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..flight import impairments, simulate
from ..models import layout as lo
from . import linear
from . import margins as mg


def doublet_signal(t_s, t0_s, amp_rad, half_s):
    """+amp for half_s from t0, then -amp for half_s, zero elsewhere (rad)."""
    t = np.asarray(t_s, dtype=float)
    return np.where((t >= t0_s) & (t < t0_s + half_s), amp_rad,
                    np.where((t >= t0_s + half_s) & (t < t0_s + 2 * half_s), -amp_rad, 0.0))


@dataclass
class DoubletResponse:
    """Perturbation histories after the doublet start, row k at t0 + k dt."""
    t_s: np.ndarray
    q_rad_s: np.ndarray        # body pitch (or yaw) rate
    att_2qe: np.ndarray        # measured 2 q_e of the axis (IU, bending included)
    eta1_in: np.ndarray        # first bending coordinate of the axis' plane
    delta_rad: np.ndarray      # achieved gimbal angle


# per axis: the command the doublet enters, then where the response is read: the body rate and the
# gimbal angle in the plant state, the 2 q_e component (roll, pitch, yaw order) and the first bending
# mode of the axis' plane
_AX = {"pitch": dict(cmd=lo.U_DELTA_Y_RAD, rate=lo.X_Q_RAD_S, qe=mg.AXES.index("pitch"),
                     eta=lo.X_ETA.start + linear.PITCH_MODES[0], act=lo.X_DELTA_Y_RAD),
       "yaw": dict(cmd=lo.U_DELTA_Z_RAD, rate=lo.X_R_RAD_S, qe=mg.AXES.index("yaw"),
                   eta=lo.X_ETA.start + linear.YAW_MODES[0], act=lo.X_DELTA_Z_RAD)}


def _fly(veh, n_frames, cmd_offset):
    """The flight of n_frames frames with cmd_offset (n_frames x plant input) added to the commands;
    returns the states (n_frames + 1 rows) and the measured 2 q_e (the last row repeats the one before:
    no control cycle runs at the final state)."""
    f = simulate(veh, n_frames * veh.dt_frame_s, impair=impairments(cmd_offset=cmd_offset))
    qe = 2.0 * f.cmd[:, lo.CMD_Q_ERR][:, 0:3]
    qe[n_frames] = qe[n_frames - 1]
    return f.x, qe


def nonlinear_doublet(veh, t0_s=60.0, amp_rad=1e-3, half_s=0.5, window_s=3.0, axis="pitch"):
    """Closed-loop nonlinear response to a command doublet (difference of two flights).

    Parameters
    ----------
    veh : aresim.vehicle.Vehicle
        Flown as it is (bending included).
    t0_s : float
        Doublet start (s), on a frame.
    amp_rad, half_s : float
        Doublet amplitude (rad, added to the controller's command) and half-period (s).
    window_s : float
        Length of the response returned (s).
    axis : {"pitch", "yaw"}

    Returns
    -------
    DoubletResponse
    """
    dt = veh.dt_frame_s
    k0 = int(round(t0_s / dt))
    n = k0 + int(round(window_s / dt))
    ax = _AX[axis]
    offset = np.zeros((n, lo.N_INPUT))
    offset[:, ax["cmd"]] = doublet_signal(np.arange(n) * dt, t0_s, amp_rad, half_s)
    x1, e1 = _fly(veh, n, offset)
    x0, e0 = _fly(veh, n, np.zeros_like(offset))
    dx, de = (x1 - x0)[k0:], (e1 - e0)[k0:]
    t = np.arange(dx.shape[0]) * dt
    return DoubletResponse(t, dx[:, ax["rate"]], de[:, ax["qe"]], dx[:, ax["eta"]], dx[:, ax["act"]])


def linear_doublet(veh, t0_s=60.0, amp_rad=1e-3, half_s=0.5, window_s=3.0, axis="pitch"):
    """The same doublet through the discrete closed-loop linear model at t0 (three loops closed).

    Parameters and return as ``nonlinear_doublet``; the command enters the delay line exactly where the
    flight software's command of that frame does.
    """
    lm = mg.loop_model(veh, t0_s)
    ad, bd, c_c = lm.info["discrete"]
    a_cl = lm.a + lm.b @ lm.c
    n_p = ad.shape[0]
    nd = 1 + veh.delay_frames
    j = mg.AXES.index(axis)
    n_k = lm.a.shape[0] - n_p - 3 * nd
    e = np.zeros(lm.a.shape[0])
    e[n_p + n_k + j * nd] = 1.0  # the command of this frame, entering the delay line
    dt = veh.dt_frame_s
    m = int(round(window_s / dt)) + 1
    x = np.zeros(lm.a.shape[0])
    ax = _AX[axis]
    out = np.zeros((m, 4))
    for k in range(m):
        xp = x[:n_p]
        out[k] = (xp[ax["rate"]], c_c[ax["qe"]] @ xp, xp[ax["eta"]], xp[ax["act"]])
        x = a_cl @ x + e * float(doublet_signal(t0_s + k * dt, t0_s, amp_rad, half_s))
    t = np.arange(m) * dt
    return DoubletResponse(t, out[:, 0], out[:, 1], out[:, 2], out[:, 3])


def compare(nl, lin):
    """Largest difference of each channel relative to the channel's peak linear response."""
    res = {}
    for name in ("q_rad_s", "att_2qe", "eta1_in", "delta_rad"):
        a, b = getattr(nl, name), getattr(lin, name)
        m = min(a.size, b.size)
        peak = float(np.abs(b[:m]).max())
        res[name] = dict(peak=peak, max_abs_diff=float(np.abs(a[:m] - b[:m]).max()),
                         rel=float(np.abs(a[:m] - b[:m]).max() / peak) if peak > 0 else float("nan"))
    return res
