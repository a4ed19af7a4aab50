"""Gain design on the frozen-time loops: the PID gains of one slice that maximize the worst margin excess.

The plant of a slice is linearized once; each candidate controller only changes the controller block
of the loop (``margins.loop_frequency_response`` with the candidate's parameters) and the closed-loop
eigenvalues, so a candidate costs a few tens of milliseconds. The objective is the smallest excess of
any margin over its target (``margins.TARGETS``), with phase counted at ``DEG_PER_DB`` degrees per dB;
an unstable closed loop scores far below any stable one.

    python -m aresim.analysis.gain_design [--ki-ratio R] [--step 5]   # prints a TOML gains table
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from . import linear
from . import margins as mg

DEG_PER_DB = 5.0
ATTEN_WEIGHT = 5.0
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


def candidate(cp, t_s, kp, kd, ki, axes=(1, 2)):
    """``cp`` with constant gains at t_s: kp, kd, ki on the given axes, the other axes as scheduled."""
    row = [float(np.interp(t_s, cp.gain_t_s, cp.kp[:, i])) for i in range(3)]
    rowd = [float(np.interp(t_s, cp.gain_t_s, cp.kd[:, i])) for i in range(3)]
    rowi = [float(np.interp(t_s, cp.gain_t_s, cp.ki[:, i])) for i in range(3)]
    for i in axes:
        row[i], rowd[i] = kp, kd
    rowi[1] = ki  # the integral is on pitch only (eq. 48)
    return cp._replace(gain_t_s=np.array([t_s]), kp=np.array([row]), kd=np.array([rowd]), ki=np.array([rowi]))


def evaluate(sp, cp, axis="pitch"):
    """``AxisMargins`` of one axis with controller ``cp`` on the slice's plant."""
    veh = sp.veh
    nd = 1 + veh.delay_frames
    ad, bd, c_c = sp.lm.info["discrete"]
    a, b, c = mg.assemble_loop(ad, bd, c_c, cp, sp.t_s, nd)
    lm = mg.LoopModel(sp.t_s, sp.lm.dt_s, a, b, c, sp.lm.n_plant, sp.lm.info)
    gf = mg.loop_frequency_response(sp.lm, cp, sp.w, nd, plant=sp.p_flex)
    return mg.axis_margins(veh, lm, sp.lm_rigid, axis, sp.w, gf, rigid=False, crossings=mg.grid_margins)


def excess(m, targets=mg.TARGETS):
    """Smallest margin excess over target (dB; phase at DEG_PER_DB deg per dB).

    A gain-stabilized mode counts only below its target, and then ``ATTEN_WEIGHT`` times: the
    attenuation of modes 2 and 3 is what protects against their frequency uncertainty, so the search
    must not buy rigid-body margin with it.
    """
    if not m.stable:
        return UNSTABLE - m.growth_rate_1_s
    parts = [m.gm_low_db - targets["gm_db"], m.gm_high_db - targets["gm_db"],
             (m.pm_deg - targets["pm_deg"]) / DEG_PER_DB]
    for k, md in enumerate(m.modes):
        if md["kind"] == "gain":
            short = md["attenuation_db"] - targets["gain_stab_db"]
            if short < 0.0:
                parts.append(ATTEN_WEIGHT * short)
        elif k == 0:
            parts.append((md["pm_deg"] - targets["phase_stab_deg"]) / DEG_PER_DB)
        else:
            parts.append(-(md["peak_db"] + targets["gain_stab_db"]))
    parts = [p if math.isfinite(p) else (30.0 if p > 0 else UNSTABLE) for p in parts]
    return float(min(parts))


def design_slice(sp, kp0, kd0, ki_ratio, axis="pitch", floor=(KP_MIN, KD_MIN)):
    """PD gains (rad/rad, rad per rad/s) maximizing ``excess`` from the start (kp0, kd0); ki = ki_ratio kp.

    floor: the smallest kp and kd allowed. The margins alone would let the gains fall where no
    aerodynamic moment needs them (liftoff), but the attitude must still follow the guidance there.

    Returns (kp, kd, ki, excess).
    """
    cp0 = sp.veh.controller

    def cost(v):
        kp, kd = (math.exp(x) for x in v)
        if kp < floor[0] or kd < floor[1]:
            return -UNSTABLE
        return -excess(evaluate(sp, candidate(cp0, sp.t_s, kp, kd, ki_ratio * kp), axis))

    best = None
    for s in (1.0, 1.3, 1.6):  # a few starts: the worst-margin surface has ridges
        r = minimize(cost, [math.log(kp0 * s), math.log(kd0 * s)], method="Nelder-Mead",
                     options=dict(xatol=2e-3, fatol=1e-3, maxiter=120))
        if best is None or r.fun < best.fun:
            best = r
    kp, kd = (math.exp(v) for v in best.x)
    return kp, kd, ki_ratio * kp, -float(best.fun)


# The tunable part of the five-section filter family of the vehicle file: (section, key) per design
# variable, optimized in log space; the notches on modes 2 and 3 keep their centre and depth.
FILTER_KNOBS = ((0, "w_rad_s"), (0, "zeta"), (1, "w_rad_s"), (1, "zeta_num"), (1, "zeta_den"),
                (2, "w_zero_rad_s"), (2, "w_pole_rad_s"), (3, "zeta_den"), (4, "zeta_den"))


def with_filter(cp, sections, dt_s, t_s):
    """``cp`` whose pitch and yaw filters are the continuous ``sections`` at all times."""
    from ..vehicle import _tustin_sos
    tab = np.array([[_tustin_sos(sec, dt_s, "design") for sec in sections]])
    return cp._replace(filter_t_s=np.array([t_s]), sos_pitch=tab, sos_yaw=tab)


def _sections(base, v):
    secs = [dict(sec) for sec in base]
    for (i, key), x in zip(FILTER_KNOBS, v):
        secs[i][key] = float(math.exp(x))
    if "w_zero_rad_s" in secs[2]:
        secs[2]["w_rad_s"] = secs[2]["w_zero_rad_s"]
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


def design_schedule(veh, times, ki_ratio, min_thrust_frac=0.05, grid=(600, 61), flight=None):
    """Pitch gains at each time with the vehicle's filters: list of (t, kp, kd, ki, excess).

    Slices without thrust keep the data's gains (excess NaN). flight: the operating points (default
    the vehicle's own nominal flight; a controller still being designed may not fly one yet)."""
    flight = linear.reference_flight(veh) if flight is None else flight
    cp = veh.controller
    out = []
    for t in times:
        kp0 = float(np.interp(t, cp.gain_t_s, cp.kp[:, 1]))
        kd0 = float(np.interp(t, cp.gain_t_s, cp.kd[:, 1]))
        if not mg.has_authority(veh, flight, t, min_thrust_frac):
            out.append((t, kp0, kd0, ki_ratio * kp0, math.nan))
            continue
        sp = slice_plant(veh, t, flight, *grid)
        out.append((t, *design_slice(sp, kp0, kd0, ki_ratio)))
    return out


def design_controller(veh, filter_times, ki_ratio, min_thrust_frac=0.05, grid=(600, 61)):
    """Filter sets at ``filter_times`` (each designed with its slice's gains), then the gains of every
    gain breakpoint with the scheduled filters. Returns (filter_sets, gain_rows, vehicle)."""
    import dataclasses
    from ..vehicle import _tustin_sos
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
        kp0 = float(np.interp(t, cp.gain_t_s, cp.kp[:, 1]))
        kd0 = float(np.interp(t, cp.gain_t_s, cp.kd[:, 1]))
        kp0, kd0, _, _ = design_slice(with_filter_vehicle(sp, prev), kp0, kd0, ki_ratio)
        secs, *_ = design_filter_slice(sp, prev, kp0, kd0, ki_ratio)
        sets.append(secs)
    dt = veh.dt_frame_s
    tab = np.array([[_tustin_sos(sec, dt, "design") for sec in secs] for secs in sets])
    cp2 = cp._replace(filter_t_s=np.asarray(filter_times, float), sos_pitch=tab, sos_yaw=tab)
    veh2 = dataclasses.replace(veh, controller=cp2)
    rows = design_schedule(veh2, [float(t) for t in cp.gain_t_s], ki_ratio, min_thrust_frac, grid)
    kp = cp.kp.copy()
    kd = cp.kd.copy()
    ki = cp.ki.copy()
    for j, (t, kpj, kdj, kij, _) in enumerate(rows):
        kp[j, 1:] = kpj
        kd[j, 1:] = kdj
        ki[j, 1] = kij
    veh3 = dataclasses.replace(veh2, controller=cp2._replace(kp=kp, kd=kd, ki=ki))
    return sets, rows, veh3


def with_filter_vehicle(sp, sections):
    """A ``SlicePlant`` whose vehicle flies the fixed filter ``sections`` (the plant is unchanged)."""
    import dataclasses
    cp = with_filter(sp.veh.controller, sections, sp.veh.dt_frame_s, sp.t_s)
    return dataclasses.replace(sp, veh=dataclasses.replace(sp.veh, controller=cp))


def toml_lines(sets, rows, filter_times):
    """The controller tables of the design, as lines of the vehicle file."""
    def f(xs):
        return "[" + ", ".join(f"{x:.4g}" for x in xs) + "]"

    def sec(d):
        return "{ " + ", ".join(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v:.5g}" for k, v in d.items()) + " }"
    out = ["kp_pitch = " + f([r[1] for r in rows]), "kd_pitch = " + f([r[2] for r in rows]),
           "ki_pitch = " + f([r[3] for r in rows]), "t_s = " + f(filter_times), "value = ["]
    for secs in sets:
        out.append("  [" + ",\n   ".join(sec(d) for d in secs) + "],")
    out.append("]")
    return out


def main(argv=None):
    import argparse
    from .. import vehicle
    ap = argparse.ArgumentParser(prog="python -m aresim.analysis.gain_design")
    ap.add_argument("--ki-ratio", type=float, default=0.05, help="ki / kp (1/s)")
    ap.add_argument("--filter-times", default="", help="breakpoints of the filter sets (s); none: the data's filters")
    ap.add_argument("--vehicle", default=None)
    ap.add_argument("--controller", default="paper", help="the controller option whose gains are designed")
    a = ap.parse_args(argv)
    veh = vehicle.load(a.vehicle, controller=a.controller)
    ft = [float(x) for x in a.filter_times.split(",") if x.strip()]
    if ft:
        sets, rows, _ = design_controller(veh, ft, a.ki_ratio)
    else:
        # the operating points of the paper's flight: the same trajectory, flown whatever the gains being designed
        paper = linear.reference_flight(vehicle.with_controller(veh, "paper"))
        sets, rows = [], design_schedule(veh, [float(t) for t in veh.controller.gain_t_s], a.ki_ratio, flight=paper)
    for t, kp, kd, ki, e in rows:
        print(f"# {t:6.1f}  kp {kp:.4g}  kd {kd:.4g}  ki {ki:.4g}  excess {e:+.2f} dB")
    print("\n".join(toml_lines(sets, rows, ft)))


if __name__ == "__main__":
    main()
