"""Closed-loop effect of loop timing: extra command delay and command-message loss.

The flight is ``aresim.flight.simulate``, its one frame loop, with two of its link ``Impairments``:
``extra_delay_frames`` more frames of transport delay, and a seeded loss of command messages (a lost
command leaves the dynamics holding the last one it received, as the real-time node set does). Each case reports the
peak attitude error and peak gimbal angle beside the phase-margin loss that a pure delay costs the
linear loop at its crossover (omega_c * tau).
"""
import math

import numpy as np

from ..flight import impairments, simulate
from ..models import layout as lo

T_FROM_S, T_TO_S = 20.0, 120.0  # after the roll and the pitch-over kick, before the tail-off


def fly_impaired(veh, duration_s, extra_delay_frames=0, loss=0.0, seed=1, d=None):
    """Peak |2 q_e| (deg, pitch and yaw), |gimbal| (deg) and |eta| (in) of a flight with an impaired link.

    The peaks run over the control cycles of frames k with T_FROM_S <= t_k <= T_TO_S (after the roll
    manoeuvre and before the thrust tail-off, where no control authority is left): the pitch and yaw
    loops' own errors from the controller output of frame k, the gimbal and bending from the state
    that frame's integration reaches.
    """
    imp = impairments(extra_delay_frames=extra_delay_frames, loss=loss, seed=seed)
    f = simulate(veh, duration_s, d, impair=imp)
    k = np.flatnonzero((f.t_s[:-1] >= T_FROM_S) & (f.t_s[:-1] <= T_TO_S))
    if k.size == 0:
        return 0.0, 0.0, 0.0
    qe = f.cmd[k][:, [lo.CMD_Q_ERR_PITCH, lo.CMD_Q_ERR_YAW]]
    after = f.x[k + 1]
    att_max = math.degrees(2.0 * float(np.abs(qe).max()))
    gim_max = math.degrees(float(np.abs(after[:, [lo.X_DELTA_Y_RAD, lo.X_DELTA_Z_RAD]]).max()))
    eta_max = float(np.abs(after[:, lo.X_ETA]).max())
    return att_max, gim_max, eta_max


def effect_table(veh, duration_s=128.0, delays_ms=(0, 10, 20, 40, 80), losses=(0.0, 0.01, 0.05, 0.2),
                 t_margin_s=60.0, seed=1):
    """Rows (kind, value, peak attitude error deg, peak gimbal deg, peak eta in, predicted PM loss deg)."""
    from .margins import slice_margins
    m = slice_margins(veh, t_margin_s, axes=("pitch",))[0]
    wc = m.wc_rad_s
    frame_ms = veh.dt_frame_s * 1e3
    rows = []
    for dl in delays_ms:
        frames = int(round(dl / frame_ms))
        att, gim, eta = fly_impaired(veh, duration_s, extra_delay_frames=frames, seed=seed)
        rows.append(("delay_ms", dl, att, gim, eta, math.degrees(wc * frames * veh.dt_frame_s)))
    for ls in losses:
        if ls == 0.0:
            continue
        att, gim, eta = fly_impaired(veh, duration_s, loss=ls, seed=seed)
        # a lost command holds the previous one: on average loss/(1-loss) frames of extra delay
        rows.append(("loss", ls, att, gim, eta, math.degrees(wc * ls / (1.0 - ls) * veh.dt_frame_s)))
    return rows, m
