"""How far the paper's controller structure can go at a slice: a global search of its filter and gains.

    python bench/paper_structure.py [--times 75] [--maxiter 80] [--sixth nmp]

For each slice (default 75 s, the worst of ``aresim margins``) it searches every knob of the paper's
five bending-filter sections (corners, dampings, the lag's zero and pole, the notches' centres,
depths and widths) and the pitch PD gains, ki = kp / 20 s, by differential evolution
(``gain_design.search_global``), aiming at the issue's floor for this structure (GM 5 dB, PM 27 deg,
mode 1 phase-stabilized by 27 deg, modes 2-3 attenuated 10 dB), and prints the data's design and the
best found with their margins. ``--sixth nmp`` adds a sixth section, a free second-order
non-minimum-phase one (started at 40 rad/s), to the family searched. ``--from-bound N`` searches
another family instead, locally: N/2 general second-order sections (biquads) started from an order-N
rational fitted to the filter that the Youla bound's controller needs (``aresim.analysis.youla``;
``--hf-max-db``, ``--kautz``, ``--filter-only`` and ``--basis-scale`` shape that programme as in
bench/youla_bound.py).
``--schedule`` designs such a filter for every slice of --times: ``--from-bound`` at ``--seed-at``
(default 75 s, the worst), then outwards, each slice from its neighbour's design (so neighbouring sets
are alike and their coefficients interpolate), and prints the vehicle file's tables. docs/linear.md
section 6 quotes it.

    python bench/paper_structure.py --from-bound 10 --schedule --times 0,5,10,...,125
"""
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

from aresim import vehicle  # noqa: E402
from aresim.argtypes import Parser, non_negative, positive_int, time_list  # noqa: E402
from youla_bound import add_programme_options, finite_db  # noqa: E402
from aresim.analysis import gain_design as gd  # noqa: E402
from aresim.analysis import margins as mg  # noqa: E402
from aresim.analysis import youla  # noqa: E402

FLOOR = dict(gm_db=5.0, pm_deg=27.0, gain_stab_db=10.0, phase_stab_deg=27.0)


def describe(m):
    mode1 = m.modes[0]
    rest = ", ".join(f"mode {k + 1} {md['attenuation_db']:.1f} dB" for k, md in enumerate(m.modes[1:], 1))
    m1 = f"mode 1 PM {mode1['pm_deg']:.1f} deg" if mode1["kind"] == "phase" else f"mode 1 {mode1['attenuation_db']:.1f} dB"
    return f"GM {m.gm_low_db:.2f} / {m.gm_high_db:.2f} dB, PM {m.pm_deg:.1f} deg, {m1}, {rest}"


def from_bound(sp, kp, kd, order, hf_max_db=None, kautz=False, filter_only=False, basis_scale=1.0):
    """Biquads fitted to the filter the Youla bound's controller needs after the PID (0.05-35 rad/s,
    weighted where its loop passes near -1), then searched locally (``local_search``). With
    hf_max_db the programme's command is held to that gain above 40 rad/s as well; kautz adds
    ``youla.KAUTZ`` to its basis; filter_only restricts it to a filter after the PID aimed at the
    floor's region (``youla.pid_mix``, ``youla.floor_support``), so that the filter is exact."""
    command_gain = None if hf_max_db is None else (HF_W_RAD_S[0], 10.0 ** (hf_max_db / 20.0))
    basis, kz = youla.scaled_basis(basis_scale)
    b = youla.best_disk(sp, command_gain=command_gain, kautz=kz if kautz else (), basis=basis,
                        mix=youla.pid_mix(sp) if filter_only else None,
                        floor=(FLOOR["gm_db"], FLOOR["pm_deg"]) if filter_only else None)
    f = youla.needed_filter(sp, b)
    sel = (b.w_rad_s >= 0.05) & (b.w_rad_s <= 35.0)
    wt = np.abs(b.loop[sel] / f[sel]) / np.abs(1.0 + b.loop[sel])
    zeros, poles = youla.fit_rational(b.w_rad_s[sel], f[sel], sp.lm.dt_s, order, wt / wt.max() + 0.02)
    start = youla.biquad_sections(zeros, poles)
    for sec in start:  # inside the box a flight filter keeps (gain_design._plausible), or no step is taken
        for k in ("w_num_rad_s", "w_den_rad_s", "w_rad_s"):
            if k in sec:
                sec[k] = min(sec[k], 59.0)
        for k in ("zeta_den", "zeta"):
            if k in sec:
                sec[k] = min(max(sec[k], 0.06), 2.4)
    return local_search(sp, start, kp, kd, FLOOR, hf_max_db=hf_max_db)


# where --hf-max-db bounds the filter's own gain: above the modes, where the guidance's 10 Hz steps
# in the attitude error are
HF_W_RAD_S = np.logspace(np.log10(40.0), np.log10(310.0), 24)


def filter_peak_db(secs, dt_s, w_rad_s=HF_W_RAD_S):
    """Largest gain (dB) of the discrete filter ``secs`` at the frequencies w_rad_s."""
    from aresim.vehicle import _tustin_sos
    z = np.exp(-1j * w_rad_s * dt_s)
    h = np.ones_like(z)
    for sec in secs:
        b0, b1, b2, a0, a1, a2 = _tustin_sos(sec, dt_s, "search")
        h *= (b0 + b1 * z + b2 * z * z) / (a0 + a1 * z + a2 * z * z)
    return float(20.0 * np.log10(np.abs(h).max()))


def local_search(sp, start, kp, kd, targets, ki_ratio=0.05, hf_max_db=None):
    """Every knob of the sections ``start`` and the PD gains (kp >= 0.15, kd >= 0.5 as
    ``gain_design``) by Nelder-Mead, restarted with smaller simplices; a biquad's numerator damping
    may change sign. With hf_max_db, a filter louder than that above 40 rad/s scores by how much louder.
    Returns (sections, kp, kd, excess over targets, candidates evaluated)."""
    keys = ("w_num_rad_s", "zeta_num", "w_den_rad_s", "zeta_den", "w_rad_s", "zeta")

    def unpack(v):
        secs, i = [], 0
        for sec in start:
            new = dict(sec)
            for k in keys:
                if k in sec:
                    new[k] = float(v[i]) if k == "zeta_num" else math.exp(v[i])
                    i += 1
            secs.append(new)
        return secs, math.exp(v[i]), math.exp(v[i + 1])

    def cost(v):
        secs, kp_, kd_ = unpack(v)
        if not (gd._plausible(secs) and all(-2.0 < s.get("zeta_num", 0.0) < 5.0 for s in secs)
                and kp_ >= gd.KP_MIN and kd_ >= gd.KD_MIN):
            return -gd.UNSTABLE
        e = gd.excess(gd.evaluate(sp, gd.filtered_candidate(sp, secs, kp_, kd_, ki_ratio)), targets)
        return -e if hf_max_db is None else -min(e, hf_max_db - filter_peak_db(secs, sp.lm.dt_s))

    v = [sec[k] if k == "zeta_num" else math.log(sec[k]) for sec in start for k in keys if k in sec]
    v += [math.log(kp), math.log(kd)]
    n = 0
    for step in (0.1, 0.04, 0.02):
        r = minimize(cost, v, method="Nelder-Mead", options=dict(maxiter=800, xatol=1e-4, fatol=1e-4,
                                                                 initial_simplex=gd._simplex(v, step)))
        v, n = r.x, n + r.nfev
    secs, kp2, kd2 = unpack(v)
    return secs, kp2, kd2, -float(r.fun), n


def schedule(veh, flight, times, order, hf_max_db=None, **programme):
    """``--schedule``: one design per slice in the order given (the seed, then outwards), each started
    from the nearest one designed on the same side of the seed (or from the bound where that misses
    the floor). programme: ``from_bound``'s kautz, filter_only and basis_scale."""
    cp = veh.controller
    first = designs = None
    for t in times:
        sp = gd.slice_plant(veh, t, flight, 600, 61)
        if designs is None:
            designs = {t: from_bound(sp, *gd.pd_gains(cp, t), order, hf_max_db, **programme)[:4]}
            first = t
        else:
            near = min((u for u in designs if (u - first) * (t - first) > 0 or u == first), key=lambda u: abs(u - t))
            secs, kp, kd, e = designs[near]
            got = local_search(sp, secs, kp, kd, FLOOR, hf_max_db=hf_max_db)[:4]
            if got[3] < 0.0:
                other = from_bound(sp, *gd.pd_gains(cp, t), order, hf_max_db, **programme)[:4]
                got = other if other[3] > got[3] and len(other[0]) == len(secs) else got
            designs[t] = got
        secs, kp, kd, e = designs[t]
        print(f"# {t:6.1f}  kp {kp:.6g}  kd {kd:.6g}  excess over the floor {e:+.3f} dB", flush=True)
    order_t = sorted(designs)
    rows = [(t, designs[t][1], designs[t][2], 0.05 * designs[t][1], designs[t][3]) for t in order_t]
    print("\n".join(gd.toml_lines([designs[t][0] for t in order_t], rows, order_t)))


def main(argv=None):
    ap = Parser(prog="python bench/paper_structure.py")
    ap.add_argument("--times", type=time_list, default=[75.0], help="slices (s), comma-separated")
    ap.add_argument("--maxiter", type=positive_int, default=80, help="generations of the search")
    ap.add_argument("--sixth", choices=("none", "nmp"), default="none",
                    help="search with a sixth, non-minimum-phase section as well")
    ap.add_argument("--from-bound", type=positive_int, default=None, metavar="N",
                    help="search biquads started from an order-N fit to the Youla bound's filter instead")
    ap.add_argument("--hf-max-db", type=finite_db, default=None, metavar="DB",
                    help="with --from-bound: bound the filter's own gain above 40 rad/s (dB)")
    add_programme_options(ap, "with --from-bound: ")  # --filter-only also aims at the floor's region
    ap.add_argument("--schedule", action="store_true",
                    help="with --from-bound: design the slices in turn, each from the last (print TOML tables)")
    ap.add_argument("--seed-at", type=non_negative, default=75.0, metavar="T",
                    help="with --schedule: the slice designed first (s, one of --times)")
    a = ap.parse_args(argv)
    programme = dict(kautz=a.kautz, filter_only=a.filter_only, basis_scale=a.basis_scale)
    veh = vehicle.load(controller="paper")
    cp = veh.controller
    flight = mg.nominal_flight(veh)
    base = [dict(sec) for sec in veh.filters["pitch"][0]]
    if a.sixth == "nmp":
        base.append({"kind": "nmp", "w_rad_s": 40.0, "zeta_num": 0.5, "zeta_den": 0.6})
    if a.times[-1] > veh.duration_s:
        ap.exit(2, f"{ap.prog}: error: --times reaches past the flight ({veh.duration_s:g} s)\n")
    if a.schedule:
        if not a.from_bound:
            ap.exit(2, f"{ap.prog}: error: --schedule needs --from-bound\n")
        if a.seed_at not in a.times:
            ap.exit(2, f"{ap.prog}: error: --seed-at {a.seed_at:g} is not one of --times\n")
        walk = [a.seed_at] + [t for t in a.times if t > a.seed_at] + [t for t in reversed(a.times) if t < a.seed_at]
        return schedule(veh, flight, walk, a.from_bound, a.hf_max_db, **programme)
    for t in a.times:
        sp = gd.slice_plant(veh, t, flight, 600, 61)
        kp, kd = gd.pd_gains(cp, t)
        data = gd.evaluate(sp, gd.candidate(cp, t, kp, kd, 0.05 * kp))  # the data's five sections
        t0 = time.perf_counter()
        if a.from_bound:
            secs, kp2, kd2, e, n = from_bound(sp, kp, kd, a.from_bound, a.hf_max_db, **programme)
        else:
            secs, kp2, kd2, e, n = gd.search_global(sp, base, kp, kd, 0.05, FLOOR, maxiter=a.maxiter)
        best = gd.evaluate(sp, gd.filtered_candidate(sp, secs, kp2, kd2, 0.05))
        print(f"t = {t:g} s, {n} candidates in {time.perf_counter() - t0:.0f} s")
        print(f"  the data's design: {describe(data)}; excess over the floor {gd.excess(data, FLOOR):+.2f} dB")
        print(f"  best found:        {describe(best)}; excess over the floor {e:+.2f} dB")
        print(f"  its gains kp {kp2:.3f}, kd {kd2:.3f}; the filter's largest gain above 40 rad/s "
              f"{filter_peak_db(secs, sp.lm.dt_s):+.1f} dB (the data's {filter_peak_db(base, sp.lm.dt_s):+.1f} dB); sections:")
        for sec in secs:
            print("    " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in sec.items()))
        print(f"  floor met: {'yes' if e >= 0.0 and math.isfinite(e) else 'no'}")


if __name__ == "__main__":
    main()
