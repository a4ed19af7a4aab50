"""Gain design on the frozen-time loops: the PID gains of one slice that maximize the worst margin excess.

The plant of a slice is linearized once; each candidate controller only changes the controller block
of the loop (``margins.loop_frequency_response`` with the candidate's parameters) and the closed-loop
eigenvalues, so a candidate costs a few tens of milliseconds. The objective is the smallest excess of
any margin over its target (``margins.TARGETS``), with phase counted at ``DEG_PER_DB`` degrees per dB;
an unstable closed loop scores far below any stable one.

    python -m aresim.analysis.gain_design [--ki-ratio R] [--step 5]   # prints a TOML gains table
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from . import linear
from . import margins as mg

DEG_PER_DB = 5.0
ATTEN_WEIGHT = 5.0
# how far above 0 dB a design holds mode 1's peak (dB): margin for a residue smaller than modelled
MODE1_PEAK_DB = 3.0
# the aft-skirt slope error a blend weight must survive: mode 1's residue may halve, not vanish
SLOPE_ERROR = 0.10
# the smallest pitch gains of a design (rad/rad, rad per rad/s): the liftoff stiffness that follows the
# guidance's vertical rise and roll with the attitude errors of Fig. 16
KP_MIN, KD_MIN = 0.15, 0.5
UNSTABLE = -100.0


@dataclass
class SlicePlant:
    """What a slice's candidates share: the operating point's loops and the analysis frequencies."""
    veh: object
    t_s: float
    lm: mg.LoopModel
    lm_rigid: mg.LoopModel
    w: np.ndarray
    p_flex: np.ndarray   # plant frequency response (nw x 6 x 3), shared by every candidate


def slice_plant(veh, t_s, flight=None, n_log=1500, n_band=201):
    """Linearize the slice at t_s (s) once (flexible and rigid-plant loops); n_log, n_band: the
    frequency grid (``margins.frequency_grid``), coarser for a search than for a verdict."""
    op = linear.operating_point(veh, t_s, flight=flight)
    lm = mg.loop_model(veh, t_s, op=op)
    lm_r = mg.loop_model(veh, t_s, flex=False, cont=lm.info["cont"])
    w = mg.frequency_grid(veh, n_log=n_log, n_band=n_band)
    return SlicePlant(veh, t_s, lm, lm_r, w, mg.plant_frequency_response(lm, w))


def pd_gains(cp, t_s):
    """(kp, kd) of the pitch loop at t_s (s), as the gain schedule interpolates them."""
    return float(np.interp(t_s, cp.gain_t_s, cp.kp[:, 1])), float(np.interp(t_s, cp.gain_t_s, cp.kd[:, 1]))


def candidate(cp, t_s, kp, kd, ki, axes=(1, 2)):
    """``cp`` with constant gains at t_s: kp, kd, ki on the given axes, the other axes as scheduled."""
    def at(tab):  # the schedule's row at t_s, every axis
        return np.array([[float(np.interp(t_s, cp.gain_t_s, tab[:, i])) for i in range(3)]])
    row, rowd, rowi = at(cp.kp), at(cp.kd), at(cp.ki)
    for i in axes:
        row[0, i], rowd[0, i] = kp, kd
    rowi[0, 1] = ki  # the integral is on pitch only (eq. 48)
    return cp._replace(gain_t_s=np.array([t_s]), kp=row, kd=rowd, ki=rowi,
                       blend_rate=at(cp.blend_rate), blend_att=at(cp.blend_att))


def evaluate(sp, cp, axis="pitch"):
    """``AxisMargins`` of one axis with controller ``cp`` on the slice's plant."""
    veh = sp.veh
    nd = 1 + veh.delay_frames
    ad, bd, c_c = sp.lm.info["discrete"]
    a, b, c = mg.assemble_loop(ad, bd, c_c, cp, sp.t_s, nd)
    lm = mg.LoopModel(sp.t_s, sp.lm.dt_s, a, b, c, sp.lm.n_plant, sp.lm.info)
    gf = mg.loop_frequency_response(sp.lm, cp, sp.w, nd, plant=sp.p_flex)
    return mg.axis_margins(veh, lm, sp.lm_rigid, axis, sp.w, gf, rigid=False, crossings=mg.grid_margins)


def excess(m, targets=mg.TARGETS, mode1_phase=False):
    """Smallest margin excess over target (dB; phase at DEG_PER_DB deg per dB).

    mode1_phase: mode 1 must be phase-stabilized, its peak ``MODE1_PEAK_DB`` above 0 dB (else it may be
    gain-stabilized, as ``margins`` accepts). A gain-stabilized mode counts only below its target, and
    then ``ATTEN_WEIGHT`` times: the
    attenuation of modes 2 and 3 is what protects against their frequency uncertainty, so the search
    must not buy rigid-body margin with it.
    """
    if not m.stable:
        return UNSTABLE - m.growth_rate_1_s
    parts = [m.gm_low_db - targets["gm_db"], m.gm_high_db - targets["gm_db"],
             (m.pm_deg - targets["pm_deg"]) / DEG_PER_DB]
    for k, md in enumerate(m.modes):
        if k == 0 and mode1_phase:
            # phase-stabilized, its peak MODE1_PEAK_DB clear of 0 dB so that a smaller residue keeps it so
            parts.append(md["peak_db"] - MODE1_PEAK_DB)
            if md["kind"] == "phase":
                parts.append((md["pm_deg"] - targets["phase_stab_deg"]) / DEG_PER_DB)
        elif md["kind"] == "gain":
            short = md["attenuation_db"] - targets["gain_stab_db"]
            if short < 0.0:
                parts.append(ATTEN_WEIGHT * short)
        elif k == 0:
            parts.append((md["pm_deg"] - targets["phase_stab_deg"]) / DEG_PER_DB)
        else:
            parts.append(-(md["peak_db"] + targets["gain_stab_db"]))
    parts = [p if math.isfinite(p) else (30.0 if p > 0 else UNSTABLE) for p in parts]
    return float(min(parts))


def design_slice(sp, kp0, kd0, ki_ratio, axis="pitch", floor=(KP_MIN, KD_MIN), targets=mg.TARGETS, w0=None):
    """PD gains (rad/rad, rad per rad/s) maximizing ``excess`` from the start (kp0, kd0); ki = ki_ratio kp.

    floor: the smallest kp and kd allowed. The margins alone would let the gains fall where no
    aerodynamic moment needs them (liftoff), but the attitude must still follow the guidance there.
    w0: a blended controller's weight (``with_blend``) to design with the gains, from w0; None keeps
    the controller's.

    Returns (kp, kd, ki, w, excess), w None where it was not designed.
    """
    cp0 = sp.veh.controller
    w_cap = blend_cap(sp.veh)
    w0 = None if w0 is None else min(w0, w_cap)

    def cost(v):
        kp, kd = (math.exp(x) for x in v[:2])
        if kp < floor[0] or kd < floor[1] or (w0 is not None and not 0.0 < v[2] <= w_cap):
            return -UNSTABLE
        cp = candidate(cp0, sp.t_s, kp, kd, ki_ratio * kp)
        # a designed weight leaves mode 1 in the blend, to be phase-stabilized (a cancelling one needs no design)
        return -excess(evaluate(sp, cp if w0 is None else with_blend(cp, v[2]), axis), targets, w0 is not None)

    best = None
    for s in (1.0, 1.3, 1.6):  # a few starts: the worst-margin surface has ridges
        v0 = [math.log(kp0 * s), math.log(kd0 * s)] + ([] if w0 is None else [w0])
        opts = dict(xatol=2e-3, fatol=1e-3, maxiter=120)
        if w0 is not None:  # the weight moves mode 1's residue by 2.4 times its own change: small steps
            opts.update(xatol=2e-4, maxiter=240, initial_simplex=np.vstack(
                [v0] + [np.add(v0, d) for d in ([0.05, 0, 0], [0, 0.05, 0], [0, 0, 0.005])]))
        r = minimize(cost, v0, method="Nelder-Mead", options=opts)
        if best is None or r.fun < best.fun:
            best = r
    log_kp, log_kd, *w = best.x
    kp, kd = math.exp(log_kp), math.exp(log_kd)
    return kp, kd, ki_ratio * kp, float(w[0]) if w else None, -float(best.fun)


def blend_cap(veh, axis=1):
    """The largest blend weight a design may take: with it mode 1's residue in the blend,
    1 + w (rho - 1) of its IU slope (rho = Psi_aft / Psi_iu), halves when rho is ``SLOPE_ERROR``
    larger in size. Nearer the cancelling weight 1 / (1 - rho), a small slope error would cancel
    mode 1 or turn its sign."""
    rho = float(veh.plant.flex.psi_aft[axis, axis - 1] / veh.plant.flex.psi[axis, axis - 1])
    rho_err = rho * (1.0 + SLOPE_ERROR)
    return 0.5 / (0.5 * (rho - 1.0) + (1.0 - rho_err))


def blend_weight(cp, t_s, axis=1):
    """The blend weight of the pitch (axis 1) rate at t_s, as the schedule interpolates it."""
    return float(np.interp(t_s, cp.gain_t_s, cp.blend_rate[:, axis]))


def weight_between(t_s, t0_s, t1_s, weights):
    """A blend weight linear in time from weights[0] at t0_s to weights[1] at t1_s (the first where they meet)."""
    return weights[0] + (weights[1] - weights[0]) * (t_s - t0_s) / (t1_s - t0_s or 1.0)


def with_blend(cp, w):
    """``cp`` of one gain breakpoint (``candidate``) with blend weight w on pitch and yaw, rate and attitude
    alike: the fraction of the aft-minus-IU difference, where mode 1 cancels at Psi_iu / (Psi_iu - Psi_aft)."""
    row = np.array([[0.0, w, w]])
    return cp._replace(blend_rate=row, blend_att=row.copy())


# The tunable part of the five-section filter family of the vehicle file: (section, key) per design
# variable, optimized in log space; the notches on modes 2 and 3 keep their centre and depth.
FILTER_KNOBS = ((0, "w_rad_s"), (0, "zeta"), (1, "w_rad_s"), (1, "zeta_num"), (1, "zeta_den"),
                (2, "w_zero_rad_s"), (2, "w_pole_rad_s"), (3, "zeta_den"), (4, "zeta_den"))


def with_filter(cp, sections, dt_s, t_s):
    """``cp`` whose pitch and yaw filters are the continuous ``sections`` at all times."""
    return with_filter_schedule(cp, [t_s], [sections], dt_s)


def filtered_candidate(sp, sections, kp, kd, ki_ratio):
    """The slice's controller with constant gains kp, kd, ki = ki_ratio kp and the filter ``sections``."""
    cp = candidate(sp.veh.controller, sp.t_s, kp, kd, ki_ratio * kp)
    return with_filter(cp, sections, sp.veh.dt_frame_s, sp.t_s)


def with_filter_schedule(cp, filter_times, sets, dt_s):
    """``cp`` whose pitch and yaw filters are the continuous section lists ``sets`` at ``filter_times``
    (s; the flight software interpolates the discrete coefficients between them)."""
    from ..vehicle import _tustin_sos
    tab = np.array([[_tustin_sos(sec, dt_s, "design") for sec in secs] for secs in sets])
    return cp._replace(filter_t_s=np.asarray(filter_times, float), sos_pitch=tab, sos_yaw=tab)


def with_gain_rows(cp, rows):
    """``cp`` with the pitch and yaw gains (and blend weights, where designed) of ``design_schedule`` rows,
    one per gain breakpoint."""
    kp, kd, ki, wr, wa = cp.kp.copy(), cp.kd.copy(), cp.ki.copy(), cp.blend_rate.copy(), cp.blend_att.copy()
    for j, (_t, kpj, kdj, kij, w, _e) in enumerate(rows):
        kp[j, 1:], kd[j, 1:], ki[j, 1] = kpj, kdj, kij
        if w is not None:
            wr[j, 1:], wa[j, 1:] = w, w
    return cp._replace(kp=kp, kd=kd, ki=ki, blend_rate=wr, blend_att=wa)


def section_knobs(sections):
    """(section, key) of every tunable number of ``sections``: corner frequencies, dampings, a lead's
    zero and pole (its ``w_rad_s`` follows the zero)."""
    keys = ("w_rad_s", "zeta", "zeta_num", "zeta_den", "w_zero_rad_s", "w_pole_rad_s", "w_num_rad_s", "w_den_rad_s")
    return tuple((i, k) for i, sec in enumerate(sections) for k in keys
                 if k in sec and not (k == "w_rad_s" and "w_zero_rad_s" in sec))


def margin_targets(margin_db):
    """``margins.TARGETS`` raised by margin_db (phase by DEG_PER_DB per dB): what a search aims at so that
    the verdict, read on a finer frequency grid than the search's, still meets the targets."""
    t = dict(mg.TARGETS)
    for k in ("gm_db", "gain_stab_db"):
        t[k] += margin_db
    for k in ("pm_deg", "phase_stab_deg"):
        t[k] += DEG_PER_DB * margin_db
    return t


def _plausible(secs, zeta_min=0.05):
    """Sections a flight filter can have: dampings in (0.05, 2.5), a lowpass damped by more than
    zeta_min (its peak is in the loop unshaped, where a notch's poles sit over its zeros), a notch
    shallower in its numerator, corners below 60 rad/s (a fifth of the 100 Hz frame's Nyquist
    frequency)."""
    for sec in secs:
        for k in ("zeta", "zeta_den"):
            if k in sec and not 0.05 < sec[k] < 2.5:
                return False
        if sec.get("kind") == "lowpass2" and not sec["zeta"] > zeta_min:
            return False
        if sec.get("kind") != "biquad" and "zeta_num" in sec and not 0.0 <= sec["zeta_num"] < sec["zeta_den"]:
            return False
        corners = ("w_rad_s", "w_zero_rad_s", "w_pole_rad_s", "w_num_rad_s", "w_den_rad_s")
        if any(not sec[k] > 0.0 for k in corners if k in sec):
            return False
        if any(sec[k] >= 60.0 for k in corners if k in sec):
            return False
    return True


def design_filter_joint(plants, sections, gains, ki_ratio, targets=mg.TARGETS, maxiter=600, zeta_min=0.05,
                        weights=None):
    """One filter set for several slices together: every knob of ``sections`` (``section_knobs``) and one
    scale on all the slices' kp and one on their kd, maximizing the smallest ``excess`` over the slices.

    plants: ``SlicePlant`` per slice; gains: (kp, kd) per slice, the starting point the scales multiply.
    weights: None, or the blend weights (``with_blend``) at the first and the last slice to design as
    well, linear in time between them.
    Returns (sections, kp scale, kd scale, the two weights or None, excess).
    """
    knobs = section_knobs(sections)
    nw = 0 if weights is None else 2
    v0 = [math.log(sections[i][k]) for i, k in knobs] + [0.0, 0.0] + ([] if weights is None else list(weights))
    t0, t1 = plants[0].t_s, plants[-1].t_s
    w_cap = blend_cap(plants[0].veh)
    if weights is not None:
        v0[-2:] = [min(w, w_cap) for w in weights]

    def worst(v):
        secs = _sections(sections, v[:len(knobs)], knobs)
        if not _plausible(secs, zeta_min) or not all(0.0 < w <= w_cap for w in v[len(v) - nw:]):
            return UNSTABLE
        sp_, sd = math.exp(v[len(knobs)]), math.exp(v[len(knobs) + 1])
        out = math.inf
        for sp, (kp, kd) in zip(plants, gains):
            if sp_ * kp < KP_MIN or sd * kd < KD_MIN:
                return UNSTABLE
            cp = filtered_candidate(sp, secs, sp_ * kp, sd * kd, ki_ratio)
            if nw:
                cp = with_blend(cp, weight_between(sp.t_s, t0, t1, v[-2:]))
            out = min(out, excess(evaluate(sp, cp), targets, nw > 0))
            if out < -5.0:  # hopeless already: spare the other slices
                break
        return out

    r = None
    for step in (0.15, 0.06, 0.03):
        start = v0 if r is None else r.x
        simplex = _simplex(start, step)
        if nw:  # the weights' steps a tenth of the others: see design_slice
            simplex[len(start) - nw + 1:, len(start) - nw:] = np.asarray(start)[-nw:] + 0.1 * step * np.eye(nw)
        r = minimize(lambda v: -worst(v), start, method="Nelder-Mead",
                     options=dict(xatol=1e-3, fatol=1e-4, maxiter=maxiter, initial_simplex=simplex))
    v = r.x
    w = None if weights is None else (float(v[-2]), float(v[-1]))
    return (_sections(sections, v[:len(knobs)], knobs), math.exp(v[len(knobs)]), math.exp(v[len(knobs) + 1]), w,
            -float(r.fun))


# the box of a global search, per knob key (the corner frequencies: any key not listed)
SEARCH_BOX = {"zeta": (0.05, 2.4), "zeta_den": (0.05, 2.4), "zeta_num": (0.003, 1.0), "w": (0.5, 59.0),
              "kp": (0.3, 5.0), "kd": (0.3, 8.0)}


def search_global(sp, sections, kp0, kd0, ki_ratio, targets=mg.TARGETS, maxiter=80, popsize=10, seed=1):
    """Every knob of ``sections`` and the PD gains of one slice by differential evolution over
    ``SEARCH_BOX`` (log space), started from the given design (which is one of the population, so the
    result is never worse than it): evidence for what the structure can reach, where the local searches
    may stop on a ridge. Returns (sections, kp, kd, excess, candidates evaluated)."""
    from scipy.optimize import differential_evolution
    knobs = section_knobs(sections)
    x0 = [math.log(sections[i][k]) for i, k in knobs] + [math.log(kp0), math.log(kd0)]
    box = [SEARCH_BOX.get(k, SEARCH_BOX["w"]) for _, k in knobs] + [SEARCH_BOX["kp"], SEARCH_BOX["kd"]]
    # the start inside the box, or differential_evolution refuses it
    x0 = [min(max(x, math.log(lo)), math.log(hi)) for x, (lo, hi) in zip(x0, box)]
    count = [0]

    def cost(v):
        count[0] += 1
        secs = _sections(sections, v[:-2], knobs)
        if not _plausible(secs):
            return -UNSTABLE
        kp, kd = math.exp(v[-2]), math.exp(v[-1])
        return -excess(evaluate(sp, filtered_candidate(sp, secs, kp, kd, ki_ratio)), targets)

    r = differential_evolution(cost, [(math.log(lo), math.log(hi)) for lo, hi in box], x0=x0, popsize=popsize,
                               maxiter=maxiter, polish=False, seed=seed, tol=1e-6)
    *v, log_kp, log_kd = r.x
    return _sections(sections, v, knobs), math.exp(log_kp), math.exp(log_kd), -float(r.fun), count[0]


def _sections(base, v, knobs=FILTER_KNOBS):
    secs = [dict(sec) for sec in base]
    for (i, key), x in zip(knobs, v):
        secs[i][key] = float(math.exp(x))
    for sec in secs:
        if "w_zero_rad_s" in sec:
            sec["w_rad_s"] = sec["w_zero_rad_s"]
    return secs


def design_filter_slice(sp, sections, kp0, kd0, ki_ratio, maxiter=900, axis="pitch"):
    """Filter knobs (``FILTER_KNOBS``) and PD gains of one slice together, maximizing ``excess``.

    Returns (sections, kp, kd, ki, excess).
    """
    cp0 = sp.veh.controller
    dt = sp.veh.dt_frame_s
    v0 = [math.log(sections[i][k]) for i, k in FILTER_KNOBS] + [math.log(kp0), math.log(kd0)]

    def cost(v):
        secs = _sections(sections, v[:-2])
        if not (0.4 < secs[0]["zeta"] < 2.0 and secs[1]["zeta_num"] < secs[1]["zeta_den"] < 1.5
                and secs[0]["w_rad_s"] < 60.0 and secs[2]["w_pole_rad_s"] < 60.0 and secs[2]["w_zero_rad_s"] < 60.0
                and all(secs[i]["zeta_num"] < secs[i]["zeta_den"] < 1.5 for i in (3, 4))):
            return -UNSTABLE
        kp, kd = math.exp(v[-2]), math.exp(v[-1])
        cp = with_filter(candidate(cp0, sp.t_s, kp, kd, ki_ratio * kp), secs, dt, sp.t_s)
        return -excess(evaluate(sp, cp, axis))

    r = None
    for step in (0.15, 0.06, 0.03):  # restarts with a fresh, smaller simplex: Nelder-Mead stalls on ridges
        start = v0 if r is None else r.x
        r = minimize(cost, start, method="Nelder-Mead", options=dict(xatol=1e-3, fatol=1e-3, maxiter=maxiter,
                                                                     initial_simplex=_simplex(start, step)))
    *knobs, log_kp, log_kd = r.x
    kp, kd = math.exp(log_kp), math.exp(log_kd)
    return _sections(sections, knobs), kp, kd, ki_ratio * kp, -float(r.fun)


def _simplex(v0, step):
    v0 = np.asarray(v0, float)
    return np.vstack([v0] + [v0 + step * np.eye(v0.size)[i] for i in range(v0.size)])


def design_schedule(veh, times, ki_ratio, min_thrust_frac=0.05, grid=(600, 61), flight=None, targets=mg.TARGETS,
                    blend=False):
    """Pitch gains at each time with the vehicle's filters: list of (t, kp, kd, ki, w, excess).

    Slices without thrust keep the data's gains (excess NaN). flight: the operating points (default
    the vehicle's own nominal flight; a controller still being designed may not fly one yet). blend:
    design the blend weight w with the gains (from the vehicle's); else w is None."""
    flight = linear.reference_flight(veh) if flight is None else flight
    cp = veh.controller
    out = []
    for t in times:
        kp0, kd0 = pd_gains(cp, t)
        w0 = blend_weight(cp, t) if blend else None
        if not mg.has_authority(veh, flight, t, min_thrust_frac):
            out.append((t, kp0, kd0, ki_ratio * kp0, w0, math.nan))
            continue
        sp = slice_plant(veh, t, flight, *grid)
        out.append((t, *design_slice(sp, kp0, kd0, ki_ratio, targets=targets, w0=w0)))
    return out


def design_controller(veh, filter_times, ki_ratio, min_thrust_frac=0.05, grid=(600, 61)):
    """Filter sets at ``filter_times`` (each designed with its slice's gains), then the gains of every
    gain breakpoint with the scheduled filters. Returns (filter_sets, gain_rows, vehicle)."""
    flight = linear.reference_flight(veh)
    cp = veh.controller
    base = veh.filters["pitch"][0]
    sets = []
    for t in filter_times:
        if not mg.has_authority(veh, flight, t, min_thrust_frac):
            sets.append(sets[-1] if sets else base)
            continue
        sp = slice_plant(veh, t, flight, *grid)
        prev = base  # from the data's filter: each set is then at least as good as it on its own slice
        kp0, kd0, *_ = design_slice(with_filter_vehicle(sp, prev), *pd_gains(cp, t), ki_ratio)
        secs, *_ = design_filter_slice(sp, prev, kp0, kd0, ki_ratio)
        sets.append(secs)
    cp2 = with_filter_schedule(cp, filter_times, sets, veh.dt_frame_s)
    veh2 = dataclasses.replace(veh, controller=cp2)
    rows = design_schedule(veh2, [float(t) for t in cp.gain_t_s], ki_ratio, min_thrust_frac, grid)
    return sets, rows, dataclasses.replace(veh2, controller=with_gain_rows(cp2, rows))


def design_second_set(veh, times, ki_ratio, switch_from_s, targets=mg.TARGETS, grid=(600, 61), zeta_min=0.05,
                      start_set=None, blend=False):
    """A new filter set designed on the slices ``times`` together (``design_filter_joint``, from the
    vehicle's set at times[0], or its set number ``start_set``), flown from times[0] on; the vehicle's
    schedule up to switch_from_s before, the coefficients interpolated between the two times. Then the
    gains of every breakpoint with this schedule (``design_schedule``). blend: the blend weights are
    designed too, with the new set (linear over its slices) and then at every breakpoint. Operating
    points: ``margins.nominal_flight``.

    Returns (filter_times, sets, gain rows, vehicle flying the design).
    """
    if not switch_from_s < times[0]:
        raise ValueError("the switch must start before the first slice of the new set")
    flight = mg.nominal_flight(veh)
    cp = veh.controller
    ft = cp.filter_t_s

    def set_number(t):
        return int(np.clip(np.searchsorted(ft, t, side="right") - 1, 0, len(ft) - 1))
    plants = [slice_plant(veh, t, flight, *grid) for t in times]
    gains = [pd_gains(cp, t) for t in times]
    start = veh.filters["pitch"][set_number(times[0]) if start_set is None else start_set]
    w = (blend_weight(cp, times[0]), blend_weight(cp, times[-1])) if blend else None
    new, s_kp, s_kd, w, _ = design_filter_joint(plants, start, gains, ki_ratio, targets, zeta_min=zeta_min, weights=w)
    keep = [k for k, t in enumerate(ft) if t < switch_from_s]
    filter_times = [float(ft[k]) for k in keep] + [float(switch_from_s), float(times[0])]
    sets = [veh.filters["pitch"][k] for k in keep] + [veh.filters["pitch"][set_number(switch_from_s)], new]
    cp2 = with_filter_schedule(cp, filter_times, sets, veh.dt_frame_s)
    # the breakpoints of the new set start from the joint design's gains and weights
    rows = [(t, *pd_gains(cp, t), float(np.interp(t, cp.gain_t_s, cp.ki[:, 1])), None, math.nan) for t in cp.gain_t_s]
    breakpoint_of = {float(t): j for j, t in enumerate(cp.gain_t_s)}
    for t, (kp, kd) in zip(times, gains):
        if t in breakpoint_of:
            ww = None if w is None else weight_between(t, times[0], times[-1], w)
            rows[breakpoint_of[t]] = (t, s_kp * kp, s_kd * kd, ki_ratio * s_kp * kp, ww, math.nan)
    cp2 = with_gain_rows(cp2, rows)
    veh2 = dataclasses.replace(veh, controller=cp2)
    rows = design_schedule(veh2, [float(t) for t in cp.gain_t_s], ki_ratio, flight=flight, targets=targets,
                           blend=blend)
    return filter_times, sets, rows, dataclasses.replace(veh2, controller=with_gain_rows(cp2, rows))


def with_filter_vehicle(sp, sections):
    """A ``SlicePlant`` whose vehicle flies the fixed filter ``sections`` (the plant is unchanged)."""
    cp = with_filter(sp.veh.controller, sections, sp.veh.dt_frame_s, sp.t_s)
    return dataclasses.replace(sp, veh=dataclasses.replace(sp.veh, controller=cp))


def toml_lines(sets, rows, filter_times):
    """The controller tables of the design, as lines of the vehicle file."""
    def f(xs):
        return "[" + ", ".join(f"{x:.4g}" for x in xs) + "]"

    def sec(d):
        return "{ " + ", ".join(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v:.5g}" for k, v in d.items()) + " }"
    out = ["kp_pitch = " + f([r[1] for r in rows]), "kd_pitch = " + f([r[2] for r in rows]),
           "ki_pitch = " + f([r[3] for r in rows])]
    if any(r[4] is not None for r in rows):
        out += [f"{k} = " + f([r[4] for r in rows]) for k in ("blend_rate_pitch", "blend_att_pitch")]
    out += ["t_s = " + f(filter_times), "value = ["]
    for secs in sets:
        out.append("  [" + ",\n   ".join(sec(d) for d in secs) + "],")
    out.append("]")
    return out


def main(argv=None):
    from .. import vehicle
    from ..argtypes import Parser, count, non_negative, positive, time_list
    ap = Parser(prog="python -m aresim.analysis.gain_design")
    ap.add_argument("--ki-ratio", type=non_negative, default=0.05, help="ki / kp (1/s)")
    ap.add_argument("--filter-times", type=time_list, default=[],
                    help="breakpoints of the filter sets (s); none: the data's filters")
    ap.add_argument("--vehicle", default=None)
    ap.add_argument("--controller", default="paper", help="the controller option whose gains are designed")
    ap.add_argument("--second-set", type=time_list, default=[], metavar="T0,T1,...",
                    help="design a second filter set on these slices together (s), flown from the first of them")
    ap.add_argument("--switch-from", type=non_negative, default=None, metavar="T",
                    help="with --second-set: the last time (s) of the vehicle's set (default 5 s before)")
    ap.add_argument("--margin-db", type=non_negative, default=0.0,
                    help="aim this far above every target (phase at 5 deg per dB): the search's frequency grid "
                         "is coarser than the verdict's")
    ap.add_argument("--zeta-min", type=positive, default=0.05,
                    help="with --second-set: the smallest damping of a lowpass section")
    ap.add_argument("--start-set", type=count, default=None, metavar="K",
                    help="with --second-set: start the new set from the vehicle's set K (default: the one flying "
                         "at the first slice)")
    ap.add_argument("--blend", action="store_true",
                    help="design the blended controller's blend weights with the gains (and with the new set)")
    a = ap.parse_args(argv)
    try:
        veh = vehicle.load(a.vehicle, controller=a.controller)
    except (vehicle.VehicleDataError, OSError) as e:
        ap.exit(2, f"{ap.prog}: error: {e}\n")
    tg = margin_targets(a.margin_db)
    ft, second = a.filter_times, a.second_set
    if second:
        switch = second[0] - 5.0 if a.switch_from is None else a.switch_from
        if not 0.0 <= switch < second[0]:
            ap.exit(2, f"{ap.prog}: error: --switch-from must lie before the first --second-set time "
                       f"({second[0]:g} s), got {switch:g}\n")
        if second[-1] > veh.duration_s:
            ap.exit(2, f"{ap.prog}: error: --second-set reaches past the flight ({veh.duration_s:g} s)\n")
        if a.start_set is not None and a.start_set >= veh.controller.filter_t_s.size:
            ap.exit(2, f"{ap.prog}: error: --start-set {a.start_set}: the vehicle has "
                       f"{veh.controller.filter_t_s.size} filter sets\n")
        ft, sets, rows, _ = design_second_set(veh, second, a.ki_ratio, switch, tg, zeta_min=a.zeta_min,
                                              start_set=a.start_set, blend=a.blend)
    elif ft:
        sets, rows, _ = design_controller(veh, ft, a.ki_ratio)
    else:
        # the operating points of the paper's flight: the same trajectory, flown whatever the gains being designed
        paper = linear.reference_flight(vehicle.with_controller(veh, "paper"))
        sets, rows = [], design_schedule(veh, [float(t) for t in veh.controller.gain_t_s], a.ki_ratio, flight=paper,
                                         targets=tg, blend=a.blend)
    for t, kp, kd, ki, w, e in rows:
        blend = "" if w is None else f"  w {w:.4f}"
        print(f"# {t:6.1f}  kp {kp:.4g}  kd {kd:.4g}  ki {ki:.4g}{blend}  excess {e:+.2f} dB")
    print("\n".join(toml_lines(sets, rows, ft)))


if __name__ == "__main__":
    main()
