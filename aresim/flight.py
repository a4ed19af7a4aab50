"""The frame schedule of a run, and the in-process simulation that follows it.

Per frame k (t_k = k dt): the vehicle state at t_k is published; the sensors sample it; guidance
updates every ``guidance_every`` frames; the controller computes the command of frame k; the plant
integrates [t_k, t_k+1] with the command of frame k - 1 - delay_frames (one frame of computational
delay, as on a flight computer, plus the actuator's transport delay). The node set follows the same
schedule with the same step functions, which is what makes lockstep runs bit-identical to this one.
"""
import numpy as np
from numba import njit

from .fsw.controller import N_CMD_OUT, controller_step
from .fsw.guidance import guidance_step
from .fsw.sensors import N_IMU, sensor_sample
from .models.plant import N_OUT, N_STATE, outputs, step


@njit(cache=True)
def plant_frame(p, d, k, dt, n_sub, x, fifo, cmd_prev):
    """The dynamics step of frame k: integrate [t_k, t_k+1] and return (x_k+1, fifo, u applied).

    cmd_prev is the controller output of frame k - 1 (zeros at k = 0); fifo holds the delay_frames
    commands still in transport (rows, oldest first), so u = output of frame k - 1 - delay_frames.
    Needing only frame k - 1 lets the dynamics integrate frame k while sensors and controller work.
    """
    nf = fifo.shape[0]
    if nf == 0:
        u = cmd_prev.copy()
        new = fifo
    else:
        u = fifo[0].copy()
        new = np.empty_like(fifo)
        for i in range(nf - 1):
            new[i] = fifo[i + 1]
        new[nf - 1] = cmd_prev
    return step(p, d, k * dt, x, u, dt, n_sub), new, u


@njit(cache=True)
def fly(p, gp, cp, d, x0, cs0, n_frames, dt, n_sub, g_every, n_delay,
        rec_t, rec_x, rec_y, rec_imu, rec_qc, rec_phase, rec_cmd, rec_u):
    """Fly n_frames frames from x0, writing frame k's records at row k (n_frames + 1 rows of state)."""
    x = x0.copy()
    cs = cs0.copy()
    fifo = np.zeros((n_delay, 3))
    u = np.zeros(3)
    cmd_prev = np.zeros(3)
    qc = np.zeros(4)
    phase = 0
    for k in range(n_frames + 1):
        t = k * dt
        rec_t[k] = t
        rec_x[k] = x
        rec_y[k] = outputs(p, d, t, x, u)
        if k == n_frames:
            break
        imu = sensor_sample(p.flex.psi, d, k, x)
        if k % g_every == 0:
            qc, phase = guidance_step(gp, t)
        cs, out = controller_step(cp, cs, t, imu, qc)
        rec_imu[k] = imu
        rec_qc[k] = qc
        rec_phase[k] = phase
        rec_cmd[k] = out
        x, fifo, u = plant_frame(p, d, k, dt, n_sub, x, fifo, cmd_prev)
        cmd_prev = out[0:3].copy()
        rec_u[k] = u
    return x


class Flight:
    """Recorded arrays of one flight: row k is frame k (``t_s[k] = k dt``)."""

    def __init__(self, n):
        self.t_s = np.zeros(n + 1)
        self.x = np.zeros((n + 1, N_STATE))
        self.y = np.zeros((n + 1, N_OUT))
        self.imu = np.zeros((n + 1, N_IMU))
        self.q_cmd = np.zeros((n + 1, 4))
        self.phase = np.zeros(n + 1, dtype=np.int64)
        self.cmd = np.zeros((n + 1, N_CMD_OUT))
        self.u = np.zeros((n + 1, 3))
        self.n_frames = n


def simulate(veh, duration_s=None, d=None):
    """Fly the vehicle in process; returns a ``Flight``. Deterministic: same inputs, same bits."""
    from .fsw.controller import initial_state
    from .models.plant import nominal_dispersion

    duration = veh.duration_s if duration_s is None else float(duration_s)
    n = int(round(duration / veh.dt_frame_s))
    d = nominal_dispersion() if d is None else np.asarray(d, dtype=float)
    f = Flight(n)
    fly(veh.plant, veh.guidance, veh.controller, d, veh.x0, initial_state(veh.controller), n, veh.dt_frame_s,
        veh.n_sub, veh.guidance_every, veh.delay_frames, f.t_s, f.x, f.y, f.imu, f.q_cmd, f.phase, f.cmd, f.u)
    # row n holds only the final state: no control cycle runs at the last frame
    return f
