"""The frame schedule of a run, and the in-process simulation that follows it.

Per frame k (t_k = k dt): the vehicle state at t_k is published; the sensors sample it; guidance
updates every ``guidance_every`` frames; the controller computes the command of frame k; the plant
integrates [t_k, t_k+1] with the command of frame k - 1 - delay_frames (one frame of computational
delay, as on a flight computer, plus the actuator's transport delay). The node set follows the same
schedule with the same step functions, which is what makes lockstep runs bit-identical to this one.

``fly_frames`` is the one loop of that schedule. The analyses that study the controller -> dynamics
link fly it with ``Impairments`` (an additive command offset, more transport delay, a seeded loss of
commands); ``impairments()`` is none of them, the nominal flight, bit for bit.
"""
from typing import NamedTuple

import numpy as np
from numba import njit

from .fsw.controller import controller_step
from .fsw.guidance import guidance_step
from .fsw.rng import uniform
from .fsw.sensors import sensor_sample
from .models import layout as lo
from .models.layout import N_CARRY, N_CMD_OUT, N_IMU, N_INPUT, N_OUT, N_STATE
from .models.plant import outputs, step, step_outputs


LOSS_CHANNEL = 61  # noise channel reserved for the link-loss draws


class Impairments(NamedTuple):
    """What the controller -> dynamics link does to the commands (build with ``impairments``)."""
    cmd_offset: np.ndarray   # (n, N_INPUT): added to the command of frame k < n on its way to the link
    extra_delay_frames: int  # frames of transport delay beyond the vehicle's (the caller sizes the fifo)
    loss: float              # probability that a frame's command is lost: the dynamics hold the last one
    loss_seed: int           # seed of the loss draws


def impairments(cmd_offset=None, extra_delay_frames=0, loss=0.0, seed=1):
    """``Impairments`` with the types the compiled loop expects; no arguments: the nominal link."""
    off = np.zeros((0, N_INPUT)) if cmd_offset is None else cmd_offset
    off = np.ascontiguousarray(off, dtype=np.float64).reshape(-1, N_INPUT)
    if extra_delay_frames < 0 or not 0.0 <= loss < 1.0:
        raise ValueError(f"impairments: extra_delay_frames {extra_delay_frames} must be >= 0, loss {loss} in [0, 1)")
    return Impairments(off, int(extra_delay_frames), float(loss), int(seed))


@njit(cache=True)
def command_lost(loss, seed, k):
    """True if the command of frame k is lost on a link that loses a fraction ``loss`` (seeded draw)."""
    return loss > 0.0 and uniform(seed, k, LOSS_CHANNEL) < loss


@njit(cache=True)
def plant_frame(p, d, k, dt, n_sub, x, fifo, cmd_prev):
    """The dynamics step of frame k: integrate [t_k, t_k+1] and return (x_k+1, fifo, u applied).

    cmd_prev is the controller output of frame k - 1 (zeros at k = 0); fifo holds the delay_frames
    commands still in transport (rows, oldest first), so u = output of frame k - 1 - delay_frames.
    Needing only frame k - 1 lets the dynamics integrate frame k while sensors and controller work.
    """
    x1, new, u, _y = _plant_frame(p, d, k, dt, n_sub, x, fifo, cmd_prev, False)
    return x1, new, u


@njit(cache=True)
def _plant_frame(p, d, k, dt, n_sub, x, fifo, cmd_prev, want_outputs):
    """``plant_frame`` and, with want_outputs, the outputs at t_k (``step_outputs``)."""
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
    x1, y = step_outputs(p, d, k * dt, x, u, dt, n_sub) if want_outputs else (step(p, d, k * dt, x, u, dt, n_sub),
                                                                             np.empty(0))
    return x1, new, u, y


@njit(cache=True)
def dynamics_frame(p, d, k, dt, n_sub, x, fifo, cmd_prev):
    """plant_frame of frame k and the outputs at t_k+1 in one call (one numba dispatch, not two):
    returns (x_k+1, fifo, u applied, y_k+1) with the bits of ``fly``. The dynamics node's step."""
    x1, f1, u = plant_frame(p, d, k, dt, n_sub, x, fifo, cmd_prev)
    y1 = outputs(p, d, (k + 1) * dt, x1, u)
    return x1, f1, u, y1


@njit(cache=True)
def fly_frames(p, gp, cp, d, imp, k0, k1, n_frames, dt, n_sub, g_every, cs, fifo, carry,
               rec_t, rec_x, rec_y, rec_imu, rec_qc, rec_phase, rec_cmd, rec_u):
    """Fly frames k0 .. k1 - 1 from the state in rec_x[k0], writing frame k's records at row k.

    The run's other state travels in place between calls: cs (controller), fifo (commands in
    transport: delay_frames + imp.extra_delay_frames rows) and carry (``layout.CARRY_FIELDS``), so a
    flight cut into chunks gives the same bits as one call. Row n_frames receives the final state only.
    imp (``Impairments``) acts on the command between the controller, whose output rec_cmd records,
    and the link: the offset is added, then a lost command leaves the one received before in place.
    """
    x = rec_x[k0].copy()
    cmd_prev = carry[lo.CARRY_CMD_PREV].copy()
    qc = carry[lo.CARRY_Q_CMD].copy()
    u = carry[lo.CARRY_U].copy()
    phase = int(carry[lo.CARRY_PHASE])
    for k in range(k0, k1 + 1):
        t = k * dt
        rec_t[k] = t
        rec_x[k] = x
        if k == k1:
            rec_y[k] = outputs(p, d, t, x, u)
            break
        imu = sensor_sample(p.flex.psi, p.flex.psi_aft, d, k, x)
        if k % g_every == 0:
            qc, phase = guidance_step(gp, t)
        cs_new, out = controller_step(cp, cs, t, imu, qc)
        cs[:] = cs_new
        rec_imu[k] = imu
        rec_qc[k] = qc
        rec_phase[k] = phase
        rec_cmd[k] = out
        # the outputs at t_k come with the step (they do not depend on the input it applies)
        x, fifo_new, u, y_k = _plant_frame(p, d, k, dt, n_sub, x, fifo, cmd_prev, True)
        rec_y[k] = y_k
        fifo[:] = fifo_new
        if not command_lost(imp.loss, imp.loss_seed, k):
            cmd_prev = out[lo.CMD_U].copy()
            if k < imp.cmd_offset.shape[0]:
                cmd_prev += imp.cmd_offset[k]
        rec_u[k] = u
    carry[lo.CARRY_CMD_PREV] = cmd_prev
    carry[lo.CARRY_Q_CMD] = qc
    carry[lo.CARRY_U] = u
    carry[lo.CARRY_PHASE] = phase
    return x


@njit(cache=True)
def fly(p, gp, cp, d, x0, cs0, n_frames, dt, n_sub, g_every, n_delay,
        rec_t, rec_x, rec_y, rec_imu, rec_qc, rec_phase, rec_cmd, rec_u):
    """Fly n_frames frames from x0 in one call (n_frames + 1 rows of state)."""
    rec_x[0] = x0
    cs = cs0.copy()
    fifo = np.zeros((n_delay, N_INPUT))
    carry = np.zeros(N_CARRY)
    nominal = Impairments(np.zeros((0, N_INPUT)), 0, 0.0, 0)
    return fly_frames(p, gp, cp, d, nominal, 0, n_frames, n_frames, dt, n_sub, g_every, cs, fifo, carry,
                      rec_t, rec_x, rec_y, rec_imu, rec_qc, rec_phase, rec_cmd, rec_u)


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
        self.u = np.zeros((n + 1, N_INPUT))
        self.n_frames = n


def frames_of(veh, duration_s=None):
    """Frame count of a run of duration_s (the vehicle file's duration when None)."""
    duration = veh.duration_s if duration_s is None else float(duration_s)
    return int(round(duration / veh.dt_frame_s))


def simulate(veh, duration_s=None, d=None, progress=None, chunk_s=8.0, impair=None):
    """Fly the vehicle in process; returns a ``Flight``. Deterministic: same inputs, same bits.

    progress, if given, is called as progress(t_s, duration_s) after each chunk of flight; impair
    (``impairments(...)``, default none) impairs the controller -> dynamics link.
    """
    from .fsw.controller import initial_state
    from .models.plant import nominal_dispersion

    duration = veh.duration_s if duration_s is None else float(duration_s)
    n = frames_of(veh, duration)
    d = nominal_dispersion() if d is None else np.asarray(d, dtype=float)
    imp = impairments() if impair is None else impair
    f = Flight(n)
    f.x[0] = veh.x0
    cs = initial_state(veh.controller)
    fifo = np.zeros((veh.delay_frames + imp.extra_delay_frames, N_INPUT))
    carry = np.zeros(N_CARRY)
    step_frames = max(1, int(round(chunk_s / veh.dt_frame_s))) if progress else n
    k = 0
    while True:
        k1 = min(n, k + step_frames)
        fly_frames(veh.plant, veh.guidance, veh.controller, d, imp, k, k1, n, veh.dt_frame_s, veh.n_sub,
                   veh.guidance_every, cs, fifo, carry, f.t_s, f.x, f.y, f.imu, f.q_cmd, f.phase, f.cmd, f.u)
        if progress:
            progress(k1 * veh.dt_frame_s, duration)
        if k1 >= n:
            break
        k = k1
    return f
