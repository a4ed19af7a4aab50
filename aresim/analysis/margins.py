"""Frozen-time loop analysis of the ascent flight-control system (issue 3, items 5-6).

The loop is modelled as it runs: the plant (numerical linearization of the nonlinear 29-state model,
actuator included) sampled with a zero-order hold at the 100 Hz frame, the measurement taken at the
start of a frame, the discrete PID of eq. 47-49 with its bending filters (the very Tustin sections the
flight software runs), and 1 + delay_frames frames of delay between command and actuator (one frame
of computation, one of transport). Because every element is discrete, the loop transfer at the sample
instants is exact, ZOH and computational delay included.

Sign convention: the controller already carries the minus of negative feedback (delta = -K y), so the
open-loop transfer around the loop, G(z) = delay * K * P, closes with *positive* feedback; the loop
transfer function handed to margin routines (negative-feedback convention) is L = -G.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.signal as ss

from . import linear
from ..models import layout as lo

AXES = ("roll", "pitch", "yaw")
# the nonlinear model's input of each loop channel (roll, pitch, yaw)
_PLANT_IN = {"roll": lo.U_T_RCS_FTLBF, "pitch": lo.U_DELTA_Y_RAD, "yaw": lo.U_DELTA_Z_RAD}
_MODE_W = {"pitch": (0, 2, 4), "yaw": (1, 3, 5)}


def c2d_zoh(a, b, dt_s):
    """Zero-order-hold discretization (Van Loan block exponential)."""
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = a * dt_s
    blk[:n, n:] = b * dt_s
    e = sla.expm(blk)
    return e[:n, :n], e[:n, n:]


def sos_to_ss(sos):
    """State space (A, B, C, D) of a cascade of discrete second-order sections (rows b0 b1 b2 1 a1 a2)."""
    num, den = np.array([1.0]), np.array([1.0])
    for row in sos:
        num = np.polymul(num, row[0:3])
        den = np.polymul(den, row[3:6])
    a, b, c, d = ss.tf2ss(num, den)
    return a, b, c, d


def sos_at(cp, t_s, axis):
    """The discrete sections (ns x 6) of an axis' bending filter at flight time t_s, interpolated
    coefficient by coefficient as the flight software does."""
    tab = cp.sos_pitch if axis == "pitch" else cp.sos_yaw
    flat = tab.reshape(tab.shape[0], -1)
    return np.array([np.interp(t_s, cp.filter_t_s, flat[:, i]) for i in range(flat.shape[1])]).reshape(tab.shape[1:])


def controller_ss(cp, t_s, axes=AXES):
    """Discrete controller of frame time cp.dt_s at flight time t_s: inputs the nine measurements
    (2q1e, 2q2e, 2q3e, p, q, r at the IU, then p, q, r at the aft skirt: ``layout.N_LOOP_MEAS``),
    outputs the commands of ``axes`` (roll ft-lbf, pitch and yaw rad).

    The integral is the flight software's: I_k = I_(k-1) + dt e_k, used in the same frame. A blended
    controller's slope estimate is too: s_k = leak s_(k-1) + dt (omega_aft - omega_iu)_k, added to
    the attitude error of the same frame; with no attitude blend its state is left out (unobservable).
    """
    dt = cp.dt_s
    ny = lo.N_LOOP_MEAS

    def g(tab, i):
        return float(np.interp(t_s, cp.gain_t_s, tab[:, i]))

    blocks = []
    for ax in axes:
        if ax == "roll":
            d = np.zeros((1, ny))
            d[0, 0], d[0, 3] = -g(cp.kp, 0), -g(cp.kd, 0)
            blocks.append((np.zeros((0, 0)), np.zeros((0, ny)), np.zeros((1, 0)), d))
            continue
        i = 1 if ax == "pitch" else 2
        kp, kd, ki = g(cp.kp, i), g(cp.kd, i), g(cp.ki, i)
        # the fed-back error e and rate r: y -> (e, r). States: the rate-difference filter F, then the
        # slope estimate (leaky integral of F's output)
        diff = np.zeros(ny)
        diff[6 + i], diff[3 + i] = 1.0, -1.0
        w_att, w_rate = g(cp.blend_att, i), g(cp.blend_rate, i)
        dm = np.zeros((2, ny))
        dm[0, i] = 1.0
        dm[1, 3 + i] = 1.0
        if w_att == 0.0 and w_rate == 0.0:
            am, bm, cm = np.zeros((0, 0)), np.zeros((0, ny)), np.zeros((2, 0))
        else:
            ad_, bd_, cd_, dd_ = sos_to_ss(cp.sos_blend[0])
            nfd = ad_.shape[0]
            # F: xf+ = Af xf + Bf d ; u = Cf xf + Df d, with d = diff . y; p = u of the frame before
            # slope: s+ = leak s + dt/2 (u + p) ; e = y_e + w_att s+, r = y_r + w_rate u
            lk, h = cp.blend_leak, 0.5 * dt
            am = np.zeros((nfd + 2, nfd + 2))
            am[:nfd, :nfd] = ad_
            am[nfd, :nfd] = h * cd_[0]
            am[nfd, nfd] = lk
            am[nfd, nfd + 1] = h
            am[nfd + 1, :nfd] = cd_[0]
            bm = np.vstack([bd_ @ diff[None, :], h * dd_[0, 0] * diff[None, :], dd_[0, 0] * diff[None, :]])
            cm = np.zeros((2, nfd + 2))
            cm[0, :nfd] = w_att * h * cd_[0]
            cm[0, nfd] = w_att * lk
            cm[0, nfd + 1] = w_att * h
            cm[1, :nfd] = w_rate * cd_[0]
            dm[0] += w_att * h * dd_[0, 0] * diff
            dm[1] += w_rate * dd_[0, 0] * diff
        # PID part on (e, r): state s (integral before this frame's sample), output v
        if ki > 0.0:
            ap = np.array([[1.0]])
            bp = np.array([[dt, 0.0]])
            cpid = np.array([[-ki]])
            dpid = np.array([[-kp - ki * dt, -kd]])
        else:
            ap, bp, cpid = np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0))
            dpid = np.array([[-kp, -kd]])
        af, bf, cf, df = sos_to_ss(sos_at(cp, t_s, ax))
        # series: y -> (e, r) -> PID -> filter
        nm, na, nf = am.shape[0], ap.shape[0], af.shape[0]
        n = nm + na + nf
        a = np.zeros((n, n))
        a[:nm, :nm] = am
        a[nm:nm + na, :nm] = bp @ cm
        a[nm:nm + na, nm:nm + na] = ap
        a[nm + na:, :nm] = bf @ dpid @ cm
        a[nm + na:, nm:nm + na] = bf @ cpid
        a[nm + na:, nm + na:] = af
        b = np.vstack([bm, bp @ dm, bf @ dpid @ dm])
        c = np.hstack([df @ dpid @ cm, df @ cpid, cf])
        dd = df @ dpid @ dm
        blocks.append((a, b, c, dd))
    n = sum(bk[0].shape[0] for bk in blocks)
    a = np.zeros((n, n))
    b = np.zeros((n, ny))
    c = np.zeros((len(axes), n))
    d = np.zeros((len(axes), ny))
    k = 0
    for j, (aa, bb, cc, dd) in enumerate(blocks):
        m = aa.shape[0]
        a[k:k + m, k:k + m] = aa
        b[k:k + m] = bb
        c[j, k:k + m] = cc
        d[j] = dd
        k += m
    return a, b, c, d


@dataclass
class LoopModel:
    """Discrete open loop around all three channels at one flight time.

    ``a, b, c`` (D = 0) map the plant-input perturbation u (roll, pitch, yaw order) to the command
    the controller sends back (same order), through plant, sensor, controller and delay.
    """
    t_s: float
    dt_s: float
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    n_plant: int
    info: dict = field(default_factory=dict)


def loop_model(veh, t_s, flex=True, op=None, cont=None):
    """Build the three-channel discrete loop at flight time t_s (s).

    Parameters
    ----------
    veh : aresim.vehicle.Vehicle
    t_s : float
        Flight time (s).
    flex : bool
        False removes the bending states (the rigid-plant loop).
    op : aresim.analysis.linear.OperatingPoint, optional
        Operating point (default: the frame of ``nominal_flight`` nearest t_s).
    cont : tuple of numpy.ndarray, optional
        Precomputed continuous (A 29x29, B 29x3, C 6x29) in the nonlinear model's input order
        (delta_y_cmd, delta_z_cmd, t_rcs).

    Returns
    -------
    LoopModel
        ``info["cont"]``: the continuous plant; ``info["discrete"]``: (Ad, Bd, C) with Bd in roll-pitch-yaw
        order.
    """
    if cont is None:
        if op is None:
            op = linear.operating_point(veh, t_s, flight=nominal_flight(veh))
        a_c, b_c = linear.numeric_jacobians(veh, op)
        c_c = linear.numeric_output_jacobian(veh, op)
    else:
        a_c, b_c, c_c = cont
    info = {"cont": (a_c, b_c, c_c)}
    if not flex:
        keep = np.r_[lo.X_RIGID, lo.X_ACTUATORS]
        a_c, b_c, c_c = a_c[np.ix_(keep, keep)], b_c[keep], c_c[:, keep]
    perm = [_PLANT_IN[ax] for ax in AXES]
    b_c = b_c[:, perm]
    dt = veh.dt_frame_s
    ad, bd = c2d_zoh(a_c, b_c, dt)
    info["discrete"] = (ad, bd, c_c)
    a, b, c = assemble_loop(ad, bd, c_c, veh.controller, t_s, 1 + veh.delay_frames)
    n_p = ad.shape[0]
    return LoopModel(t_s, dt, a, b, c, n_p, info)


def assemble_loop(ad, bd, c_c, cp, t_s, nd):
    """Open loop (A, B, C) from the discrete plant (ZOH, inputs in roll-pitch-yaw order), the
    controller ``cp`` at flight time t_s and nd frames of command delay."""
    n_p = ad.shape[0]
    ak, bk, ck, dk = controller_ss(cp, t_s)
    n_k = ak.shape[0]
    n_d = 3 * nd
    n = n_p + n_k + n_d
    a = np.zeros((n, n))
    b = np.zeros((n, 3))
    c = np.zeros((3, n))
    # plant: x+ = Ad x + Bd u (u injected from outside when the loop is open)
    a[:n_p, :n_p] = ad
    b[:n_p] = bd
    # controller: xk+ = Ak xk + Bk C x ; cmd = Ck xk + Dk C x
    a[n_p:n_p + n_k, :n_p] = bk @ c_c
    a[n_p:n_p + n_k, n_p:n_p + n_k] = ak
    # delay line per channel: (cmd_(k-1), ..., cmd_(k-nd)); the plant sees the oldest
    o = n_p + n_k
    dkc = dk @ c_c
    for j in range(3):
        base = o + j * nd
        a[base, :n_p] = dkc[j]
        a[base, n_p:n_p + n_k] = ck[j]
        for i in range(1, nd):
            a[base + i, base + i - 1] = 1.0
        c[j, base + nd - 1] = 1.0
    return a, b, c


def broken_loop(lm, axis, others_closed=True):
    """SISO (A, B, C) of the loop broken at the command of one axis, the other loops closed.

    Returned in the positive-loop sign (G); L = -G is the negative-feedback loop transfer.
    """
    j = AXES.index(axis)
    a = lm.a.copy()
    if others_closed:
        for i in range(3):
            if i != j:
                a += np.outer(lm.b[:, i], lm.c[i])
    return a, lm.b[:, [j]], lm.c[[j], :]


def freq_response(a, b, c, w_rad_s, dt_s):
    """L(e^{j w dt}) = -C (zI - A)^-1 B of a SISO positive loop (negative-feedback loop gain).

    Solved frequency by frequency on the Hessenberg form: the delay line makes A defective (a
    Jordan block at z = 0), so an eigen-decomposition would be ill-conditioned.
    """
    h, q = sla.hessenberg(a, calc_q=True)
    bt = q.T @ b[:, 0]
    ct = c[0] @ q
    z = np.exp(1j * np.atleast_1d(np.asarray(w_rad_s, dtype=float)) * dt_s)
    eye = np.eye(a.shape[0])
    out = np.empty(z.size, dtype=complex)
    for k, zk in enumerate(z):
        out[k] = -ct @ np.linalg.solve(zk * eye - h, bt)
    return out


def closed_loop_poles(lm):
    """Eigenvalues (z-plane) with all three loops closed."""
    return np.linalg.eigvals(lm.a + lm.b @ lm.c)


# ---------------------------------------------------------------------------------------------
# frequency responses by blocks (fast path of the margin table)

def frequency_grid(veh, n_log=1500, band=0.05, n_band=201):
    """Loop-analysis frequencies (rad/s): log-spaced from 0.05 rad/s (above the slow translational
    modes the attitude loop does not own) to just below Nyquist, plus a dense band around each bending
    frequency (the modes have 0.5 % damping: their peaks are 0.06 rad/s wide at 6 rad/s)."""
    nyq = math.pi / veh.dt_frame_s
    parts = [np.logspace(math.log10(0.05), math.log10(0.999 * nyq), n_log)]
    for w in np.unique(veh.plant.flex.omega_rad_s):
        parts.append(np.linspace(w * (1 - band), min(w * (1 + band), 0.999 * nyq), n_band))
    return np.unique(np.concatenate(parts))


def _resolvent_apply(a, b, z):
    """(z I - A)^-1 B for every z, on the Hessenberg form (A may be defective)."""
    h, q = sla.hessenberg(a, calc_q=True)
    bt = q.T @ b
    eye = np.eye(a.shape[0])
    out = np.empty((z.size, a.shape[0], b.shape[1]), dtype=complex)
    for k, zk in enumerate(z):
        out[k] = q @ np.linalg.solve(zk * eye - h, bt)
    return out


def loop_frequency_response(lm, cp, w_rad_s, nd, plant=None):
    """G(e^{jw dt}) (nw x 3 x 3): plant input -> command returned by the controller, all channels.

    Computed by blocks, P (plant, ZOH) then K (controller) then the delay z^-nd, which is the same
    transfer as the assembled state-space loop but an order of magnitude cheaper. ``plant``: P from
    ``plant_frequency_response`` (a design evaluating many controllers on one plant reuses it).
    """
    z = np.exp(1j * np.asarray(w_rad_s) * lm.dt_s)
    p = plant_frequency_response(lm, w_rad_s) if plant is None else plant
    ak, bk, ck, dk = controller_ss(cp, lm.t_s)
    if ak.shape[0]:
        # the controller is small: one batched solve instead of a loop over frequencies
        eye = np.eye(ak.shape[0])
        xk = np.linalg.solve(z[:, None, None] * eye[None] - ak[None], np.broadcast_to(bk, (z.size,) + bk.shape))
        k = np.einsum("ij,kjl->kil", ck, xk) + dk[None]
    else:
        k = np.repeat(dk[None], z.size, axis=0)
    return (z ** -nd)[:, None, None] * np.einsum("kij,kjl->kil", k, p)


def plant_frequency_response(lm, w_rad_s):
    """P(e^{jw dt}) (nw x 9 x 3): plant input (ZOH) -> the nine measurements."""
    ad, bd, c_c = lm.info["discrete"]
    z = np.exp(1j * np.asarray(w_rad_s) * lm.dt_s)
    xp = _resolvent_apply(ad, bd, z)               # (nw, n_p, 3)
    return np.einsum("ij,kjl->kil", c_c, xp)       # (nw, 9, 3)


def broken_loop_response(g, axis, others_closed=True):
    """Negative-feedback loop gain L(jw) with the loop broken at one axis' command.

    G closes with positive feedback (the controller carries the minus); with the other two channels
    closed, the transfer seen from the broken channel is G_jj + G_jo (I - G_oo)^-1 G_oj.
    """
    j = AXES.index(axis)
    if not others_closed:
        return -g[:, j, j]
    o = [i for i in range(3) if i != j]
    goo = g[:, o][:, :, o]
    gjo = g[:, j, o]
    goj = g[:, o, j]
    eye = np.eye(2)
    sol = np.linalg.solve(eye[None] - goo, goj[..., None])[..., 0]
    return -(g[:, j, j] + np.einsum("ki,ki->k", gjo, sol))


# ---------------------------------------------------------------------------------------------
# margins

@dataclass
class AxisMargins:
    """Margins of one axis loop at one flight time (dB and deg; frequencies in rad/s).

    Rigid-body margins are read on the flexible loop below 0.8 x the first bending frequency (where
    the quasi-static bending of mode 1 adds to the rigid gain), and again on the loop with the bending
    states removed (``*_rigid_plant``, the textbook rigid-body definition).
    gm_low_db: gain reduction that destabilizes the aerodynamically unstable vehicle (the phase
    crossover below the rigid crossover); gm_high_db: gain increase to the next phase crossover.
    modes: one dict per bending mode of the axis' plane: w_rad_s, peak_db (max |L| near the mode),
    kind "gain" (peak below 0 dB; attenuation_db = -peak_db) or "phase" (pm_deg = the smallest
    distance from -180 deg at the gain crossovers of the mode's frequency band). stray_pm_deg: of a
    "gain" mode, the smallest such distance at gain crossovers nearer it than any other mode but
    away from its peak (a filter's resonance lifting |L| there); NaN where there are none.
    crossings: every gain margin (dB, + = gain may rise) with its phase-crossover frequency and every
    phase margin with its gain-crossover frequency, as python-control returns them.
    """
    t_s: float
    axis: str
    wc_rad_s: float
    pm_deg: float
    gm_low_db: float
    w_gm_low_rad_s: float
    gm_high_db: float
    w_gm_high_rad_s: float
    pm_rigid_plant_deg: float
    gm_low_rigid_plant_db: float
    gm_high_rigid_plant_db: float
    modes: list
    crossings: dict
    stable: bool
    growth_rate_1_s: float


def _stability_margins(resp, w):
    """All crossings of a frequency response via python-control (FRD, returnall=True)."""
    import control
    frd = control.FRD(resp, w, smooth=False)
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(frd, returnall=True)
    gm_db = 20.0 * np.log10(np.asarray(gm, dtype=float))
    pm = (np.asarray(pm, dtype=float) + 180.0) % 360.0 - 180.0  # python-control: 180 + phase
    return dict(gm_db=gm_db, w_pc=np.asarray(wpc, float), pm_deg=pm, w_gc=np.asarray(wgc, float))


def grid_margins(resp, w):
    """The crossings of ``_stability_margins`` read on the frequency grid itself (linear in log w).

    By hand because python-control refines every crossing on a spline of the FRD, about 0.1 s per
    response: too slow for a design loop that scores thousands of candidates. On the dense grid of
    ``frequency_grid`` the two agree to a few hundredths of a dB and a tenth of a degree; tables and
    reports keep python-control.
    """
    lw = np.log(w)
    mag = np.abs(resp)
    ph = np.angle(resp)
    gm, wpc, pm, wgc = [], [], [], []
    # phase crossovers: Im L changes sign with Re L < 0 (the -180 deg line)
    im = resp.imag
    for i in np.nonzero(np.signbit(im[:-1]) != np.signbit(im[1:]))[0]:
        f = im[i] / (im[i] - im[i + 1])
        re = resp.real[i] + f * (resp.real[i + 1] - resp.real[i])
        if re < 0:
            gm.append(1.0 / -re)
            wpc.append(math.exp(lw[i] + f * (lw[i + 1] - lw[i])))
    lm = np.log(mag)
    for i in np.nonzero(np.signbit(lm[:-1]) != np.signbit(lm[1:]))[0]:
        f = lm[i] / (lm[i] - lm[i + 1])
        d = (ph[i + 1] - ph[i] + math.pi) % (2 * math.pi) - math.pi
        p = ph[i] + f * d
        pm.append((math.degrees(p) + 180.0 + 180.0) % 360.0 - 180.0)
        wgc.append(math.exp(lw[i] + f * (lw[i + 1] - lw[i])))
    return dict(gm_db=20.0 * np.log10(np.asarray(gm, float)), w_pc=np.asarray(wpc, float),
                pm_deg=np.asarray(pm, float), w_gc=np.asarray(wgc, float))


def _crossing_direction(resp, w, wg):
    """+1 where |L| falls through 0 dB at wg (a crossover), -1 where it rises (a resonance lifting)."""
    mag = np.log(np.abs(resp))
    i = int(np.clip(np.searchsorted(w, wg), 1, len(w) - 1))
    return 1 if mag[i] < mag[i - 1] else -1


def _classify(cr, resp, w, w_modes):
    """Split the crossings between the rigid body and the bending modes.

    The rigid crossover wc is the first falling gain crossover. Phase crossovers below wc give the
    low-frequency gain margin, those between wc and 0.8 w1 the high-frequency one. A gain crossover
    above wc belongs to the nearest bending mode (log frequency), except a falling one below 0.8 w1,
    which is still the rigid loop; the rising crossover before mode 1 is mode 1's (its resonance
    lifts |L| back above 0 dB).
    """
    w1 = w_modes[0] if w_modes else math.inf
    # signed: the rigid loop's margin is negative where its phase is past -180 deg at the crossover
    # (the loop is then unstable); a bending mode's crossing is as far from -180 deg either side
    gcs = [(wg, p, _crossing_direction(resp, w, wg)) for wg, p in zip(cr["w_gc"], cr["pm_deg"])]
    falling = [g for g in gcs if g[2] > 0 and g[0] < 0.8 * w1]
    if not falling:
        return dict(wc=math.nan, pm=math.nan, gl=math.nan, wl=math.nan, gh=math.nan, wh=math.nan, modes={})
    wc = min(g[0] for g in falling)
    rigid_pm = [p for wg, p, dr in gcs if wg <= wc or (dr > 0 and wg < 0.8 * w1)]
    low = [(-g, wp) for wp, g in zip(cr["w_pc"], cr["gm_db"]) if wp < wc and g < 0]
    high = [(g, wp) for wp, g in zip(cr["w_pc"], cr["gm_db"]) if wc < wp < 0.8 * w1]
    modes = {k: [] for k in range(len(w_modes))}
    for wg, p, dr in gcs:
        if wg <= wc or (dr > 0 and wg < 0.8 * w1):
            continue
        k = int(np.argmin([abs(math.log(wg / wk)) for wk in w_modes])) if w_modes else None
        if k is not None:
            modes[k].append((abs(p), wg))
    gl, wl = min(low) if low else (math.inf, math.nan)
    gh, wh = min(high) if high else (math.inf, math.nan)
    return dict(wc=wc, pm=min(rigid_pm), gl=gl, wl=wl, gh=gh, wh=wh, modes=modes)


def axis_margins(veh, lm, lm_rigid, axis, w=None, g_flex=None, g_rigid=None, rigid=True, crossings=None):
    """``AxisMargins`` of one axis from the three-channel loops (flexible and rigid plant).

    rigid=False skips the rigid-plant margins (``*_rigid_plant`` are then NaN), as a design loop does;
    crossings: the crossing finder (default python-control's, ``grid_margins`` for a design loop).
    """
    crossings = _stability_margins if crossings is None else crossings
    w = frequency_grid(veh) if w is None else w
    nd = 1 + veh.delay_frames
    cp = veh.controller
    g_flex = loop_frequency_response(lm, cp, w, nd) if g_flex is None else g_flex
    lf = broken_loop_response(g_flex, axis)
    cr = crossings(lf, w)
    if rigid:
        g_rigid = loop_frequency_response(lm_rigid, cp, w, nd) if g_rigid is None else g_rigid
        lr = broken_loop_response(g_rigid, axis)
        crr = _stability_margins(lr, w)
    om = veh.plant.flex.omega_rad_s
    idx = _MODE_W.get(axis, ())
    wm = [float(om[i]) for i in idx]
    c = _classify(cr, lf, w, wm)
    nan = dict(pm=math.nan, gl=math.nan, gh=math.nan)
    cr_r = _classify(crr, lr, w, []) if rigid else nan
    modes = []
    mag = np.abs(lf)
    for k, wk in enumerate(wm):
        sel = (w > 0.95 * wk) & (w < 1.05 * wk)
        peak_db = float(20 * np.log10(mag[sel].max()))
        near = c["modes"].get(k, [])
        pm_k = min(p for p, _ in near) if near else math.nan
        w_pm = min(near)[1] if near else math.nan
        modes.append(dict(mode=idx[k] + 1, w_rad_s=wk, kind="gain" if peak_db < 0 else "phase", peak_db=peak_db,
                          attenuation_db=-peak_db, pm_deg=pm_k if peak_db >= 0 else math.nan,
                          w_pm_rad_s=w_pm if peak_db >= 0 else math.nan,
                          stray_pm_deg=pm_k if peak_db < 0 else math.nan))
    ev = closed_loop_poles(lm)
    with np.errstate(divide="ignore", invalid="ignore"):  # poles at z = 0 (pure delays) map to -inf
        s = np.log(ev.astype(complex)) / lm.dt_s
    fast = np.abs(s) > 0.05  # the slow translational modes are not the attitude loop's
    growth = float(s.real[fast].max()) if fast.any() else -math.inf
    # |z| = 1 to rounding: the z = -1 pole a first-order ("lead") section gets from its second-order
    # Tustin form, cancelled by its zero; it neither grows nor is excited
    stable = growth < 1e-6
    return AxisMargins(lm.t_s, axis, c["wc"], c["pm"], c["gl"], c["wl"], c["gh"], c["wh"], cr_r["pm"], cr_r["gl"],
                       cr_r["gh"], modes, {k: v.tolist() for k, v in cr.items()}, stable, growth)


def slice_margins(veh, t_s, axes=("pitch", "yaw"), flight=None):
    """Margins of the given axes at one flight time (one operating point, one linearization).

    Parameters
    ----------
    veh : aresim.vehicle.Vehicle
    t_s : float
        Flight time (s).
    axes : tuple of str
        Loops to analyse ("pitch", "yaw").
    flight : aresim.flight.Flight, optional
        Flight for the operating point (default ``nominal_flight``: every controller option is
        analysed on the paper controller's rigid nominal flight, as ``margins_table`` does).

    Returns
    -------
    list of AxisMargins
    """
    op = linear.operating_point(veh, t_s, flight=nominal_flight(veh) if flight is None else flight)
    lm = loop_model(veh, t_s, op=op)
    lm_r = loop_model(veh, t_s, flex=False, cont=lm.info["cont"])
    w = frequency_grid(veh)
    nd = 1 + veh.delay_frames
    gf = loop_frequency_response(lm, veh.controller, w, nd)
    gr = loop_frequency_response(lm_r, veh.controller, w, nd)
    return [axis_margins(veh, lm, lm_r, ax, w, gf, gr) for ax in axes]


TARGETS = dict(gm_db=6.0, pm_deg=30.0, gain_stab_db=10.0, phase_stab_deg=30.0)


def table_row(m, targets=TARGETS):
    """Flat dict of one ``AxisMargins`` for the CSV/JSON table, with pass flags against the targets."""
    row = dict(t_s=m.t_s, axis=m.axis, stable=m.stable, growth_rate_1_s=m.growth_rate_1_s, wc_rad_s=m.wc_rad_s,
               pm_deg=m.pm_deg, gm_low_db=m.gm_low_db, w_gm_low_rad_s=m.w_gm_low_rad_s, gm_high_db=m.gm_high_db,
               w_gm_high_rad_s=m.w_gm_high_rad_s, pm_rigid_plant_deg=m.pm_rigid_plant_deg,
               gm_low_rigid_plant_db=m.gm_low_rigid_plant_db, gm_high_rigid_plant_db=m.gm_high_rigid_plant_db)
    ok = m.stable and m.pm_deg >= targets["pm_deg"] and m.gm_low_db >= targets["gm_db"] and m.gm_high_db >= targets["gm_db"]
    for md in m.modes:
        k = md["mode"]
        row[f"mode{k}_w_rad_s"] = md["w_rad_s"]
        row[f"mode{k}_kind"] = md["kind"]
        row[f"mode{k}_peak_db"] = md["peak_db"]
        row[f"mode{k}_pm_deg"] = md["pm_deg"]
        first = md is m.modes[0]
        if first:  # the first mode may be phase-stabilized
            ok &= (md["kind"] == "gain" and md["attenuation_db"] >= targets["gain_stab_db"]) or \
                  (md["kind"] == "phase" and md["pm_deg"] >= targets["phase_stab_deg"])
        else:
            ok &= md["kind"] == "gain" and md["attenuation_db"] >= targets["gain_stab_db"]
        # a gain crossing beside a gain-stabilized mode is held to the phase-stabilization margin
        ok &= not md["stray_pm_deg"] < targets["phase_stab_deg"]
    row["meets_targets"] = bool(ok)
    return {k: (float(v) if isinstance(v, (np.floating, np.integer)) else (bool(v) if isinstance(v, np.bool_) else v))
            for k, v in row.items()}


def slice_records(rows, controller="paper"):
    """The margins as data: one object per slice and axis with fixed keys (``aresim margins --json``).

    Modes 1-3 are the axis' own bending modes in order of frequency; ``vehicle_modes`` gives their
    numbers among the vehicle's (the text table's and ``margins.csv``'s ``modeK``). ``mode1_pm_deg``
    is the phase margin of a phase-stabilized first mode, ``modeK_atten_db`` the attenuation of a
    gain-stabilized mode K (the first mode's too); None where the mode is stabilized the other way,
    or a margin does not exist (infinite). ``stable``: the closed loop's; ``meets``: it is stable and
    every target is met. ``controller`` names the design ("paper": the paper's structure).
    """
    def num(v):
        return float(v) if v is not None and np.isfinite(v) else None

    out = []
    for r in rows:
        # the axis' own bending modes in the order of the analysis (its plane's first, second, third),
        # whatever their index among the vehicle's six
        own = [key[:-len("_kind")] for key in r if key.startswith("mode") and key.endswith("_kind")]
        first = own[0] if own else None
        rec = {"controller": controller, "time_s": float(r["t_s"]), "axis": r["axis"],
               "gm_low_db": num(r["gm_low_db"]), "gm_high_db": num(r["gm_high_db"]), "pm_deg": num(r["pm_deg"]),
               "crossover_rad_s": num(r["wc_rad_s"]),
               "mode1_pm_deg": num(r[f"{first}_pm_deg"]) if first and r[f"{first}_kind"] == "phase" else None,
               "vehicle_modes": [int(m[len("mode"):]) for m in own[:3]], "stable": bool(r["stable"])}
        for k in (1, 2, 3):
            m = own[k - 1] if len(own) >= k else None
            rec[f"mode{k}_atten_db"] = num(-r[f"{m}_peak_db"]) if m and r[f"{m}_kind"] == "gain" else None
        rec["meets"] = bool(r["meets_targets"])
        out.append(rec)
    return out


def nominal_flight(veh):
    """The flight whose states are every controller option's operating points: the rigid nominal flight
    of the paper's controller. Every option flies the same guidance, so the options are compared on
    the same trajectory; and a controller still being designed need not fly one (the blended
    controller's filter counts on the flexible plant: with the bending disconnected it holds the
    vehicle less tightly, docs/linear.md section 9)."""
    import dataclasses
    if veh.controllers is not None and veh.controller_name != "paper":
        veh = dataclasses.replace(veh, controller=veh.controllers["paper"], controller_name="paper")
    return linear.reference_flight(veh)


def max_q_time(veh):
    """Time (s, a frame's) of the peak dynamic pressure of ``nominal_flight``: max-Q."""
    f = nominal_flight(veh)
    return float(f.t_s[int(np.argmax(f.y[:, lo.Y_QBAR_PSF]))])


def has_authority(veh, flight, t_s, min_thrust_frac=0.05):
    """Whether the flight at t_s (s) still has the thrust a margin means something with: at least
    min_thrust_frac of its peak (in the tail-off no gain can hold the unstable vehicle)."""
    thrust = flight.y[:, lo.Y_THRUST_LBF]
    k = int(round(t_s / veh.dt_frame_s))
    return k < flight.n_frames and thrust[k] >= min_thrust_frac * thrust.max()


def margins_table(veh, step_s=5.0, t_end_s=None, axes=("pitch", "yaw"), min_thrust_frac=0.05):
    """Rows of ``table_row`` every step_s from liftoff to burnout.

    Burnout is the last slice whose thrust is at least min_thrust_frac of the peak: in the tail-off
    (the last ~2.5 s of the nominal burn) the gimbal has no authority left and the aerodynamically
    unstable vehicle cannot be stabilized by any gain, so a margin there means nothing.

    Parameters
    ----------
    veh : aresim.vehicle.Vehicle
    step_s : float
        Spacing of the slices (s).
    t_end_s : float, optional
        Last time considered (default: the flight's duration).
    axes : tuple of str
    min_thrust_frac : float
        Slices below this fraction of peak thrust are skipped.

    Returns
    -------
    rows : list of dict
        ``table_row`` of every analysed axis-slice.
    skipped : list of float
        Times (s) skipped for lack of thrust.
    """
    end = veh.duration_s if t_end_s is None else t_end_s
    flight = nominal_flight(veh)
    times = np.arange(0.0, end + 1e-9, step_s)
    rows, skipped = [], []
    for t in times:
        if not has_authority(veh, flight, t, min_thrust_frac):
            skipped.append(float(t))
            continue
        for m in slice_margins(veh, float(t), axes, flight):
            rows.append(table_row(m))
    return rows, skipped


def independent_sweep(lm, axis, w_rad_s):
    """Margins by brute force, for checking python-control: the full state-space loop broken at the
    axis (others closed), its response solved at each frequency, crossings located by linear
    interpolation of log|L| and of Im L. Returns dict like ``_stability_margins``."""
    a, b, c = broken_loop(lm, axis)
    resp = freq_response(a, b, c, w_rad_s, lm.dt_s)
    lm_ = np.log(np.abs(resp))
    gm, wpc, pm, wgc = [], [], [], []
    for i in range(len(w_rad_s) - 1):
        if (lm_[i] > 0) != (lm_[i + 1] > 0):
            f = lm_[i] / (lm_[i] - lm_[i + 1])
            wg = w_rad_s[i] + f * (w_rad_s[i + 1] - w_rad_s[i])
            ph = np.angle(resp[i] + f * (resp[i + 1] - resp[i]), deg=True)
            wgc.append(wg)
            pm.append((ph + 360.0) % 360.0 - 180.0)
        if (resp[i].imag > 0) != (resp[i + 1].imag > 0) and resp[i].real < 0 and resp[i + 1].real < 0:
            f = resp[i].imag / (resp[i].imag - resp[i + 1].imag)
            wpc.append(w_rad_s[i] + f * (w_rad_s[i + 1] - w_rad_s[i]))
            gm.append(-20 * np.log10(abs(resp[i] + f * (resp[i + 1] - resp[i]))))
    return dict(gm_db=np.array(gm), w_pc=np.array(wpc), pm_deg=np.array(pm), w_gc=np.array(wgc), response=resp)


# ---------------------------------------------------------------------------------------------
# plots

def _figure(w_in, h_in):
    from matplotlib.figure import Figure  # object API: no pyplot, no GUI backend
    return Figure(figsize=(w_in, h_in))


def plot_bode_nichols(veh, t_s, axis, bode_path, nichols_path, flight=None):
    """Bode and Nichols plots of one axis loop (broken at its command, other loops closed), flexible
    and rigid plant, with the crossings marked and the -180 deg line for the margins."""
    op = linear.operating_point(veh, t_s, flight=flight)
    lm = loop_model(veh, t_s, op=op)
    lm_r = loop_model(veh, t_s, flex=False, cont=lm.info["cont"])
    w = frequency_grid(veh)
    nd = 1 + veh.delay_frames
    lf = broken_loop_response(loop_frequency_response(lm, veh.controller, w, nd), axis)
    lr = broken_loop_response(loop_frequency_response(lm_r, veh.controller, w, nd), axis)
    m = axis_margins(veh, lm, lm_r, axis, w)
    fig = _figure(7.5, 6.5)
    a1, a2 = fig.subplots(2, 1, sharex=True)
    for resp, lab, st in ((lf, "flexible", "-"), (lr, "rigid plant", "--")):
        a1.semilogx(w, 20 * np.log10(np.abs(resp)), st, lw=1, label=lab)
        ph = np.degrees(np.unwrap(np.angle(resp)))
        ph -= 360.0 * np.round((ph[0] - (-180.0 + 180.0 * np.sign(ph[0] + 180.0) * 0)) / 360.0)
        a2.semilogx(w, ph, st, lw=1, label=lab)
    a1.axhline(0, color="k", lw=0.6)
    for k in (-180, -540, 180):
        a2.axhline(k, color="k", lw=0.6)
    for md in m.modes:
        a1.axvline(md["w_rad_s"], color="0.7", lw=0.6)
    a1.set_ylabel("|L| (dB)")
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("frequency (rad/s)")
    a1.set_title(f"{axis} loop at t = {t_s:.0f} s: PM {m.pm_deg:.1f} deg at {m.wc_rad_s:.2f} rad/s, "
                 f"GM -{m.gm_low_db:.1f}/+{m.gm_high_db:.1f} dB", fontsize=9)
    a1.legend(fontsize=8)
    a1.grid(True, which="both", alpha=0.3)
    a2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(bode_path, dpi=110)
    fig = _figure(6.5, 5.5)
    ax = fig.add_subplot()
    for resp, lab, st in ((lf, "flexible", "-"), (lr, "rigid plant", "--")):
        ph = (np.degrees(np.angle(resp)) + 360.0) % 360.0 - 360.0  # -360..0: -180 in the middle
        mag = 20 * np.log10(np.abs(resp))
        brk = np.where(np.abs(np.diff(ph)) > 180)[0] + 1  # no lines across the wrap
        for seg_p, seg_m in zip(np.split(ph, brk), np.split(mag, brk)):
            ax.plot(seg_p, seg_m, st, lw=1, color="C0" if lab == "flexible" else "C1")
    ax.plot([-180], [0], "r+", ms=14, mew=2)
    ax.set_xlim(-360, 0)
    ax.set_ylim(-40, 40)
    ax.set_xlabel("phase (deg)")
    ax.set_ylabel("|L| (dB)")
    ax.set_title(f"Nichols, {axis} loop at t = {t_s:.0f} s (solid flexible, dashed rigid plant)", fontsize=9)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(nichols_path, dpi=110)
    return m


def plot_margins_vs_time(rows, path, targets=TARGETS):
    """Rigid-body margins and bending-mode stabilization against flight time, one line per axis."""
    fig = _figure(8.0, 8.0)
    axs = fig.subplots(3, 1, sharex=True)
    for axis, mk in (("pitch", "o"), ("yaw", "s")):
        rr = [r for r in rows if r["axis"] == axis]
        if not rr:
            continue
        t = [r["t_s"] for r in rr]
        axs[0].plot(t, [r["gm_low_db"] for r in rr], mk + "-", ms=3, label=f"{axis} GM low")
        axs[0].plot(t, [r["gm_high_db"] for r in rr], mk + "--", ms=3, label=f"{axis} GM high")
        axs[1].plot(t, [r["pm_deg"] for r in rr], mk + "-", ms=3, label=f"{axis} PM rigid")
        m1 = [k for k in rr[0] if k.endswith("_pm_deg") and k.startswith("mode")][0]
        axs[1].plot(t, [r[m1] for r in rr], mk + ":", ms=3, label=f"{axis} PM {m1.split('_')[0]} (phase-stab.)")
        for key in [k for k in rr[0] if k.endswith("_peak_db")][1:]:
            axs[2].plot(t, [-r[key] for r in rr], mk + "-", ms=3, label=f"{axis} {key.split('_')[0]} attenuation")
    axs[0].axhline(targets["gm_db"], color="r", lw=0.8)
    axs[1].axhline(targets["pm_deg"], color="r", lw=0.8)
    axs[2].axhline(targets["gain_stab_db"], color="r", lw=0.8)
    axs[0].set_ylabel("gain margin (dB)")
    axs[1].set_ylabel("phase margin (deg)")
    axs[2].set_ylabel("attenuation (dB)")
    axs[2].set_xlabel("flight time (s)")
    for a in axs:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, ncol=2)
    axs[0].set_title("Frozen-time margins (targets in red)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
