"""Closed-loop effect of loop timing: extra command delay and command-message loss.

The flight is the frame schedule of ``aresim.flight`` (the same sensor, guidance, controller and
plant step functions) with two impairments on the controller -> dynamics link: ``extra_delay_frames``
more frames of transport delay, and a seeded loss of command messages (a lost command leaves the
dynamics holding the last one it received, as the real-time node set does). Each case reports the
peak attitude error and peak gimbal angle beside the phase-margin loss that a pure delay costs the
linear loop at its crossover (omega_c * tau).
"""
import math

import numpy as np

from ..flight import plant_frame
from ..fsw.controller import controller_step, initial_state
from ..fsw.guidance import guidance_step
from ..fsw.rng import uniform
from ..fsw.sensors import sensor_sample
from ..models import layout as lo
from ..models.plant import nominal_dispersion

LOSS_CHANNEL = 61  # noise channel reserved for the link-loss draws
T_FROM_S, T_TO_S = 20.0, 120.0  # after the roll and the pitch-over kick, before the tail-off


def fly_impaired(veh, duration_s, extra_delay_frames=0, loss=0.0, seed=1, d=None):
    """Peak |2 q_e| (deg, pitch and yaw), |gimbal| (deg) and |eta| (in) of a flight with an impaired link."""
    d = nominal_dispersion() if d is None else d
    n = int(round(duration_s / veh.dt_frame_s))
    x = veh.x0.copy()
    cs = initial_state(veh.controller)
    fifo = np.zeros((veh.delay_frames + extra_delay_frames, lo.N_INPUT))
    held = np.zeros(lo.N_INPUT)
    qc = np.zeros(4)
    att_max = gim_max = eta_max = 0.0
    for k in range(n):
        t = k * veh.dt_frame_s
        imu = sensor_sample(veh.plant.flex.psi, d, k, x)
        if k % veh.guidance_every == 0:
            qc, _phase = guidance_step(veh.guidance, t)
        cs, out = controller_step(veh.controller, cs, t, imu, qc)
        # the command of frame k - 1 reaches the link now; a lost one leaves the last received
        x, fifo, _u = plant_frame(veh.plant, d, k, veh.dt_frame_s, veh.n_sub, x, fifo, held)
        if loss <= 0.0 or uniform(seed, k, LOSS_CHANNEL) >= loss:
            held = out[lo.CMD_U].copy()
        # after the roll manoeuvre and before the thrust tail-off (no control authority left there):
        # the pitch and yaw loops' own errors
        if T_FROM_S <= t <= T_TO_S:
            att_max = max(att_max, math.degrees(2.0 * max(abs(out[lo.CMD_Q_ERR_PITCH]), abs(out[lo.CMD_Q_ERR_YAW]))))
            gim_max = max(gim_max, math.degrees(max(abs(x[lo.X_DELTA_Y_RAD]), abs(x[lo.X_DELTA_Z_RAD]))))
            eta_max = max(eta_max, float(np.abs(x[lo.X_ETA]).max()))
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
