"""Open-loop ascent guidance: the commanded attitude quaternion q_c(t) of Fig. 13.

Phases: vertical rise (hold the liftoff attitude), roll to the launch azimuth (slerp from the liftoff
attitude to the pitch-plane attitude), then a pitch program: the body x axis tilted from the launch
vertical toward downrange by a tabulated angle, in a launch frame frozen in inertial space at t = 0.
Body z lies in the pitch plane pointing up-range at zero tilt (as the liftoff attitude of Table 1
has it for an eastward launch), so the pitch-over is a positive rotation about body y, as in Fig. 14.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..models.quat import from_dcm, slerp

PHASES = ("vertical_rise", "roll", "pitch_program", "hold")


class GuidanceParams(NamedTuple):
    q0: np.ndarray           # liftoff attitude (Table 1), normalized
    up_eci: np.ndarray       # launch vertical, inertial, at t = 0 (body x of q0)
    downrange_eci: np.ndarray
    t_roll_start_s: float
    t_roll_end_s: float
    tilt_t_s: np.ndarray     # pitch program breakpoints
    tilt_rad: np.ndarray
    t_hold_s: float          # after this, hold the last command


@njit(cache=True)
def pitch_plane_attitude(gp, tilt):
    xb = math.cos(tilt) * gp.up_eci + math.sin(tilt) * gp.downrange_eci
    zb = math.sin(tilt) * gp.up_eci - math.cos(tilt) * gp.downrange_eci
    yb = np.empty(3)
    yb[0] = zb[1] * xb[2] - zb[2] * xb[1]
    yb[1] = zb[2] * xb[0] - zb[0] * xb[2]
    yb[2] = zb[0] * xb[1] - zb[1] * xb[0]
    c = np.empty((3, 3))
    c[0, :] = xb
    c[1, :] = yb
    c[2, :] = zb
    return from_dcm(c)


@njit(cache=True)
def guidance_step(gp, t):
    """(q_cmd[4], phase index into PHASES) at time t (s)."""
    if t < gp.t_roll_start_s:
        return gp.q0.copy(), 0
    tt = min(t, gp.t_hold_s)
    tilt = np.interp(tt, gp.tilt_t_s, gp.tilt_rad)
    qp = pitch_plane_attitude(gp, tilt)
    if t < gp.t_roll_end_s:
        u = (t - gp.t_roll_start_s) / (gp.t_roll_end_s - gp.t_roll_start_s)
        # smooth start and stop of the roll manoeuvre
        u = 0.5 - 0.5 * math.cos(math.pi * u)
        return slerp(gp.q0, qp, u), 1
    return qp, 2 if t < gp.t_hold_s else 3
