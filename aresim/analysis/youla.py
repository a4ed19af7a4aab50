"""What a linear controller on the IU sensors can reach at a frozen-time slice, by the Youla parameter.

Every controller that stabilizes the loop is the data's controller K0 plus a change dK that
stabilizes the closed loop P0 = P (I + K0 P)^-1, and every such dK comes from a stable Q as
dK = Q (I - P0 Q)^-1. The input sensitivity is then affine in Q: S = S0 (I - Q P0). With Q a sum of
fixed stable transfer functions, bounds on |S| on a frequency grid are linear constraints on its
coefficients, so the best achievable balanced disk margin is a linear programme (scipy's HiGHS).

The balanced disk margin alpha = 1 / max |S - 1/2| guarantees gain margins of
(1 + alpha/2)/(1 - alpha/2) both ways and a phase margin of 2 atan(alpha/2) at every crossing at
once; a bending mode is held gain-stabilized by |1 - S| <= tau, which keeps |L| <= tau / (1 - tau).
The answer is a controller that exists, so a lower bound on the best margin: a richer basis for Q
can only find more. It shows that margins a filter family misses are within reach of a controller
that reads the IU attitude and rate of the axis; it cannot show that they are out of reach.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from . import margins as mg

# rows of the nine loop measurements (margins.controller_ss): an axis' attitude error and IU rate
_MEAS = {"pitch": (1, 4), "yaw": (2, 5)}
# the basis of Q: (pole, count) of Laguerre functions; pole 0 is a plain delay line (FIR taps)
BASIS = ((0.0, 12), (0.9, 16), (0.97, 16), (0.995, 12))
_POLYGON = 16  # |x| <= r as 16 half-planes


@dataclass
class Bound:
    """The best balanced disk margin found at one slice and axis, and the loop that reaches it."""
    t_s: float
    axis: str
    gamma_nominal: float     # max |S - 1/2| of the data's controller
    gamma: float             # the best found
    w_rad_s: np.ndarray
    s: np.ndarray            # its input sensitivity on the grid
    loop: np.ndarray         # its negative-feedback loop gain L = 1/S - 1
    theta: np.ndarray        # Q's coefficients (``affine_sensitivity``)

    @property
    def disk_gm_db(self):
        """Gain margin (dB, both ways) that the disk margin guarantees."""
        a = 1.0 / self.gamma
        return 20.0 * math.log10((1 + a / 2) / (1 - a / 2)) if a < 2 else math.inf

    @property
    def disk_pm_deg(self):
        """Phase margin (deg) that the disk margin guarantees at every gain crossover."""
        return math.degrees(2.0 * math.atan(0.5 / self.gamma))


def disk_gamma(gm_db):
    """max |S - 1/2| of a balanced disk margin that guarantees gm_db of gain margin both ways."""
    g = 10.0 ** (gm_db / 20.0)
    return 1.0 / (2.0 * (g - 1.0) / (g + 1.0))


def laguerre_basis(z, basis=None, kautz=()):
    """Columns: 1, then the Laguerre functions of each (pole, count) at the points z (all stable;
    basis None: ``BASIS``), then for each (complex pole, count) of kautz that many pairs of Kautz
    functions: second-order ones, for a Q that must shape a resonance or a crossover, which real
    poles reach only with many functions."""
    cols = [np.ones_like(z)]
    for a, n in BASIS if basis is None else basis:
        if a == 0.0:
            cols += [z ** -(k + 1) for k in range(n)]
            continue
        cur = math.sqrt(1.0 - a * a) / (z - a)
        allpass = (1.0 - a * z) / (z - a)
        for _ in range(n):
            cols.append(cur)
            cur = cur * allpass
    for p, n in kautz:
        den = (1.0 - p / z) * (1.0 - np.conj(p) / z)
        allpass = (np.conj(p) - 1.0 / z) * (p - 1.0 / z) / den
        pair = [(1.0 / z) / den, (1.0 / z ** 2) / den]
        for _ in range(n):
            cols += [f / np.abs(f).max() for f in pair]  # scaled: their peaks differ by orders of magnitude
            pair = [f * allpass for f in pair]
    return np.array(cols).T


# Kautz poles (rad/s, radius per frame, pairs) for ``best_disk(kautz=KAUTZ)``: at the rigid crossover,
# mode 1 and mode 2
KAUTZ = ((1.3, 0.985, 6), (6.0, 0.97, 8), (14.0, 0.9, 6))


def _kautz_poles(kautz, dt_s):
    return tuple((r * np.exp(1j * w * dt_s), n) for w, r, n in kautz)


def _closed_loop(sp):
    """(z, S0, P0) of the data's controller on the slice's grid: the input sensitivity (nw x 3 x 3)
    and the closed loop from the plant input to the nine measurements (nw x 9 x 3)."""
    nd = 1 + sp.veh.delay_frames
    z = np.exp(1j * sp.w * sp.lm.dt_s)
    g = mg.loop_frequency_response(sp.lm, sp.veh.controller, sp.w, nd, plant=sp.p_flex)
    s0u = np.linalg.inv(np.eye(3)[None] - g)     # G closes with positive feedback
    return z, s0u, np.einsum("kij,kjl->kil", (z ** -nd)[:, None, None] * sp.p_flex, s0u)


def sensitivity_terms(sp, axis="pitch", cl=None):
    """(s0, c_att, c_rate) on the slice's frequency grid: the axis' input sensitivity of the controller
    K0 + Q (I - P0 Q)^-1, Q acting on the axis' attitude error and IU rate alone, is
    s0 + c_att Q_att + c_rate Q_rate. cl: ``_closed_loop(sp)`` if already computed."""
    _z, s0u, p0 = _closed_loop(sp) if cl is None else cl
    j = mg.AXES.index(axis)
    s0 = s0u[:, j, j]
    att, rate = _MEAS[axis]
    return s0, -s0 * p0[:, att, j], -s0 * p0[:, rate, j]


def affine_sensitivity(sp, axis="pitch", kautz=(), mix=None, basis=None):
    """(s0, m): the axis' input sensitivity is s0 + m @ theta for the coefficients theta of Q on the
    axis' attitude and rate (``laguerre_basis`` each, with the Kautz poles (rad/s, radius, pairs)),
    on the slice's frequency grid. With mix (``pid_mix``), Q is one function q on the sensors mixed
    so, Q = q (mix_att, mix_rate), and theta holds q's coefficients."""
    s0, c_att, c_rate = sensitivity_terms(sp, axis)
    return s0, _columns(c_att, c_rate, _grid_basis(sp, basis, kautz), mix)


def _grid_basis(sp, basis, kautz):
    """Q's basis on the slice's whole grid (a Kautz function's scale is its peak on the points given,
    so a part of the grid is cut from this, never built on its own)."""
    return laguerre_basis(np.exp(1j * sp.w * sp.lm.dt_s), basis, _kautz_poles(kautz, sp.lm.dt_s))


def _pid_gains(cp, t_s, j):
    """(kp, kd) of axis j at t_s, as the gain schedule interpolates them."""
    return float(np.interp(t_s, cp.gain_t_s, cp.kp[:, j])), float(np.interp(t_s, cp.gain_t_s, cp.kd[:, j]))


def scaled_basis(factor):
    """(basis, kautz): ``BASIS`` and ``KAUTZ`` with factor times as many functions of each pole, for a
    convergence study (the answer can only grow with the basis)."""
    return (tuple((a, int(round(n * factor))) for a, n in BASIS),
            tuple((w, r, int(round(n * factor))) for w, r, n in KAUTZ))


def _columns(c_att, c_rate, b, mix):
    if mix is None:
        return np.hstack([c_att[:, None] * b, c_rate[:, None] * b])
    return (c_att * mix[0] + c_rate * mix[1])[:, None] * b


def pid_mix(sp, axis="pitch", kp_over_kd=None):
    """(mix_att, mix_rate) on the slice's grid: the data's PID's weights on the axis' attitude error
    and IU rate, up to a common factor (K0's row over its rate entry, in which the filter after the
    PID cancels), with the integral where the axis has one. kp_over_kd sets another ratio (ki / kp
    kept).

    Every controller of the paper's structure with these PID weights, F (PID), is K0 + dF (PID) with
    dF = q / (1 - (PID) P0 q) for a stable q, so ``best_disk(mix=pid_mix(sp))`` bounds what a
    bending filter alone can reach: Q = q (PID) is the push-through form of that dF."""
    z = np.exp(1j * sp.w * sp.lm.dt_s)
    k0 = _controller_response(sp.veh.controller, sp.t_s, z)
    j = mg.AXES.index(axis)
    att, rate = _MEAS[axis]
    r = k0[:, j, att] / k0[:, j, rate]
    if kp_over_kd is not None:
        kp, kd = _pid_gains(sp.veh.controller, sp.t_s, j)
        r = r * (kp_over_kd * kd / kp)
    return r, np.ones_like(r)


def _within(x0, mx, radius, support=None):
    """Rows (A, b) of A [theta, gamma] <= b for |x0 + mx theta| <= radius, as the polygon around the
    circle (at most 2 % beyond it: the answer is read again exactly); radius None: the disk's own
    gamma, the last variable. support (a function of the direction's angle): x0 + mx theta within
    gamma times the convex region of that support function instead of a disk of radius gamma."""
    rows, rhs = [], []
    n = _POLYGON if support is None else 4 * _POLYGON
    for k in range(n):
        phi = 2.0 * math.pi * k / n
        ph = np.exp(-1j * phi)
        scale = 1.0 if support is None else support(phi)
        col = -scale * np.ones((len(x0), 1)) if radius is None else np.zeros((len(x0), 1))
        rows.append(np.hstack([(mx * ph).real, col]))
        rhs.append((0.0 if radius is None else radius) - (x0 * ph).real)
    return np.vstack(rows), np.concatenate(rhs)


def floor_support(gm_db, pm_deg):
    """Support function of a convex region for S - 1/2 whose points keep gm_db of gain margin both
    ways and pm_deg of phase margin: the hull of the balanced disk of gm_db and the two points
    +-j cot(pm / 2) / 2. A loop L = 1/S - 1 crosses the negative real axis at -x exactly where S is
    the real 1 / (1 - x), and the unit circle at pm from -1 where S = 1/2 -+ j cot(pm / 2) / 2, so
    S inside the hull reaches neither; scaled by gamma <= 1 the floor holds at every frequency."""
    r, a = disk_gamma(gm_db), 0.5 / math.tan(math.radians(pm_deg) / 2.0)
    return lambda phi: max(r, a * abs(math.sin(phi)))


def _controller_response(cp, t_s, z):
    """K0(z) (nw x 3 x 9) of the data's controller, in the negative-feedback sign (u = -K y)."""
    a, b, c, d = mg.controller_ss(cp, t_s)
    eye = np.eye(a.shape[0])
    return -np.array([c @ np.linalg.solve(zk * eye - a, b) + d for zk in z])


def noise_terms(sp, axis="pitch", cl=None):
    """(t0, c_att, c_rate) per sensor (the axis' attitude error, then its IU rate): the command's
    response to that sensor's noise, T = -S K, is t0 + c_att Q_att + c_rate Q_rate, because
    S K = S0 K0 + S0 Q (I - P0 K0). cl: ``_closed_loop(sp)`` if already computed."""
    z, s0u, p0 = _closed_loop(sp) if cl is None else cl
    k0 = _controller_response(sp.veh.controller, sp.t_s, z)
    m = np.eye(p0.shape[1])[None] - np.einsum("kij,kjl->kil", p0, k0)
    j = mg.AXES.index(axis)
    att, rate = _MEAS[axis]
    sk0 = np.einsum("kij,kjl->kil", s0u, k0)
    return [(-sk0[:, j, c], -s0u[:, j, j] * m[:, att, c], -s0u[:, j, j] * m[:, rate, c]) for c in (att, rate)]


def best_disk(sp, axis="pitch", atten_db=10.0, rolloff_rad_s=12.0, command_gain=None, kautz=(), mix=None,
              floor=None, basis=None):
    """The controller on the axis' IU attitude and rate with the best balanced disk margin.

    Parameters
    ----------
    sp : aresim.analysis.gain_design.SlicePlant
    axis : str
        "pitch" or "yaw".
    atten_db : float
        Modes 2 and 3 of the axis (within 5 % of their frequencies), and every frequency above
        ``rolloff_rad_s``, are held gain-stabilized by at least this much.
    rolloff_rad_s : float
        Above this the loop must roll off (a flight controller does not act where the model ends).
    command_gain : tuple, optional
        (w_min_rad_s, factor): above w_min the command's response to each sensor's noise is at most
        factor times the slice's PID gain on that sensor (kp on the attitude, kd on the rate), as a
        filter of gain ``factor`` there would give.
    kautz : tuple, optional
        (w_rad_s, radius, pairs) of Kautz functions added to Q's basis (``KAUTZ``).
    mix : tuple, optional
        (mix_att, mix_rate) on the grid (``pid_mix``): Q acts on the sensors mixed so, as a filter
        after a PID does; None: on each sensor freely.
    floor : tuple, optional
        (gm_db, pm_deg): minimise the scale of ``floor_support``'s region instead of the disk's
        radius (gamma <= 1: the loop keeps that gain and phase margin at every crossing).
    basis : tuple, optional
        (pole, count) of Q's Laguerre functions (None: ``BASIS``; ``scaled_basis``).

    Returns
    -------
    Bound
    """
    cl = _closed_loop(sp)
    s0, c_att, c_rate = sensitivity_terms(sp, axis, cl)
    full = _grid_basis(sp, basis, kautz)
    m = _columns(c_att, c_rate, full, mix)
    w = sp.w
    n = m.shape[1]
    support = None if floor is None else floor_support(*floor)
    a1, b1 = _within(s0 - 0.5, m, None, support)
    eps = 10.0 ** (-atten_db / 20.0)
    tau = eps / (1.0 + eps)
    om = sp.veh.plant.flex.omega_rad_s
    sel = w > rolloff_rad_s
    for k in mg._MODE_W[axis][1:]:
        sel |= (w > 0.95 * om[k]) & (w < 1.05 * om[k])
    a2, b2 = _within(1.0 - s0[sel], -m[sel], tau)
    rows, rhs = [a1, a2], [b1, b2]
    if command_gain is not None:
        w_min, factor = command_gain
        hi = w > w_min
        gains = _pid_gains(sp.veh.controller, sp.t_s, mg.AXES.index(axis))
        for (t0, n_att, n_rate), gain in zip(noise_terms(sp, axis, cl), gains):
            mx = _columns(n_att[hi], n_rate[hi], full[hi], None if mix is None else (mix[0][hi], mix[1][hi]))
            a3, b3 = _within(t0[hi], mx, factor * gain)
            rows.append(a3)
            rhs.append(b3)
    cost = np.zeros(n + 1)
    cost[-1] = 1.0
    res = linprog(cost, A_ub=np.vstack(rows), b_ub=np.concatenate(rhs),
                  bounds=[(-1e4, 1e4)] * n + [(0.0, None)], method="highs")
    if res.status != 0:
        raise RuntimeError(f"the linear programme at {sp.t_s:g} s found no controller: {res.message}")
    theta = res.x[:n]
    s = s0 + m @ theta
    return Bound(sp.t_s, axis, _size(s0 - 0.5, support), _size(s - 0.5, support), w, s, 1.0 / s - 1.0, theta)


def _size(x, support):
    """max |x|, or with a support function the smallest scale of its region holding every x."""
    if support is None:
        return float(np.max(np.abs(x)))
    phis = np.linspace(0.0, 2.0 * math.pi, 4 * _POLYGON * 16, endpoint=False)
    return float(max(np.max((x * np.exp(-1j * p)).real) / support(p) for p in phis))


def needed_filter(sp, bound, axis="pitch"):
    """The bending filter F that, after the data's PID gains of the slice, gives the bound's loop:
    F = L / L_pid on the grid, with L_pid the loop with the PID alone (the other axes as the data)."""
    veh = sp.veh
    cp = veh.controller
    nd = 1 + veh.delay_frames
    ident = np.zeros_like(cp.sos_pitch[:, :1, :])
    ident[..., 0] = ident[..., 3] = 1.0
    bare = cp._replace(sos_pitch=ident, sos_yaw=ident)
    g = mg.loop_frequency_response(sp.lm, cp, sp.w, nd, plant=sp.p_flex)
    j = mg.AXES.index(axis)
    g[:, j, :] = mg.loop_frequency_response(sp.lm, bare, sp.w, nd, plant=sp.p_flex)[:, j, :]
    return bound.loop / mg.broken_loop_response(g, axis)


def fit_rational(w_rad_s, f, dt_s, order=10, weight=None, iterations=30):
    """Zeros and poles (rad/s, continuous, in Tustin-warped frequency) of a stable rational of the given
    order fitted to the response f, by Sanathanan-Koerner iteration: a linear least-squares fit of
    N - f D, reweighted by the last 1 / |D| so that the fit becomes one of N / D. Poles in the right
    half plane are mirrored at every step. By hand because neither scipy nor python-control fits a
    rational to a frequency response."""
    s = 2j / dt_s * np.tan(np.asarray(w_rad_s) * dt_s / 2.0) / 10.0  # scaled by 10 rad/s for conditioning
    wt = np.ones(len(s)) if weight is None else np.asarray(weight, float)
    den = np.ones_like(s)
    for _ in range(iterations):
        v = np.vander(s, order + 1, increasing=True)
        a = np.hstack([v, -f[:, None] * v[:, 1:]]) * (wt / np.abs(den))[:, None]
        b = f * wt / np.abs(den)
        coef, *_ = np.linalg.lstsq(np.vstack([a.real, a.imag]), np.concatenate([b.real, b.imag]), rcond=None)
        num_c, den_tail = np.split(coef, [order + 1])
        den_c = np.r_[1.0, den_tail]
        r = np.roots(den_c[::-1])
        r = np.where(r.real > 0, -np.conj(r), r)
        den_c = np.real(np.poly(r))[::-1] / np.real(np.prod(-r))
        den = np.polyval(den_c[::-1], s)
    return np.roots(num_c[::-1]) * 10.0, np.roots(den_c[::-1]) * 10.0


def _quadratics(roots):
    """(w, zeta) of the real second-order factors of roots: conjugate pairs, then reals two by two
    (a lone real root is left out)."""
    out = [(abs(r), -r.real / abs(r)) for r in roots if r.imag > 1e-9]
    re = sorted((r.real for r in roots if abs(r.imag) <= 1e-9), key=abs)
    while len(re) >= 2:
        a, b = re.pop(0), re.pop(0)
        if a * b > 0:
            w = math.sqrt(a * b)
            out.append((w, -(a + b) / (2.0 * w)))
    return sorted(out)


def biquad_sections(zeros, poles, w_band=(0.2, 250.0), zeta_min=0.06):
    """Filter sections (vehicle-file tables) of a fitted rational: the zeros' and poles' second-order
    factors within w_band (rad/s) paired by frequency into biquads, a pole pair left over as a lowpass2.
    Roots outside the band (a dipole near zero frequency, a corner beyond Nyquist) are left out and
    poles damped by at least zeta_min: a start for a search."""
    inside = [r for r in zeros if w_band[0] < abs(r) < w_band[1]]
    qz = _quadratics(inside)
    qp = [(w, max(z, zeta_min)) for w, z in _quadratics([r for r in poles if w_band[0] < abs(r) < w_band[1]])]
    secs = []
    for k, (wd, zd) in enumerate(qp):
        if k < len(qz):
            wn, zn = qz[k]
            secs.append({"kind": "biquad", "w_num_rad_s": wn, "zeta_num": zn, "w_den_rad_s": wd, "zeta_den": zd})
        else:
            secs.append({"kind": "lowpass2", "w_rad_s": wd, "zeta": zd})
    return secs
