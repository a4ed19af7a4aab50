"""How far the paper's controller structure can go at a slice: a global search of its filter and gains.

    python bench/paper_structure.py [--times 75] [--maxiter 80] [--sixth nmp]

For each slice (default 75 s, the worst of ``aresim margins``) it searches every knob of the paper's
five bending-filter sections (corners, dampings, the lag's zero and pole, the notches' centres,
depths and widths) and the pitch PD gains, ki = kp / 20 s, by differential evolution
(``gain_design.search_global``), aiming at the issue's floor for this structure (GM 5 dB, PM 27 deg,
mode 1 phase-stabilized by 27 deg, modes 2-3 attenuated 10 dB), and prints the data's design and the
best found with their margins. ``--sixth nmp`` adds a sixth section, a free second-order
non-minimum-phase one (started at 40 rad/s), to the family searched. docs/linear.md section 6 quotes
it.
"""
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aresim import vehicle  # noqa: E402
from aresim.argtypes import Parser, positive_int, time_list  # noqa: E402
from aresim.analysis import gain_design as gd  # noqa: E402
from aresim.analysis import margins as mg  # noqa: E402

FLOOR = dict(gm_db=5.0, pm_deg=27.0, gain_stab_db=10.0, phase_stab_deg=27.0)


def describe(m):
    mode1 = m.modes[0]
    rest = ", ".join(f"mode {k + 1} {md['attenuation_db']:.1f} dB" for k, md in enumerate(m.modes[1:], 1))
    m1 = f"mode 1 PM {mode1['pm_deg']:.1f} deg" if mode1["kind"] == "phase" else f"mode 1 {mode1['attenuation_db']:.1f} dB"
    return f"GM {m.gm_low_db:.2f} / {m.gm_high_db:.2f} dB, PM {m.pm_deg:.1f} deg, {m1}, {rest}"


def main(argv=None):
    ap = Parser(prog="python bench/paper_structure.py")
    ap.add_argument("--times", type=time_list, default=[75.0], help="slices (s), comma-separated")
    ap.add_argument("--maxiter", type=positive_int, default=80, help="generations of the search")
    ap.add_argument("--sixth", choices=("none", "nmp"), default="none",
                    help="search with a sixth, non-minimum-phase section as well")
    a = ap.parse_args(argv)
    veh = vehicle.load(controller="paper")
    cp = veh.controller
    flight = mg.nominal_flight(veh)
    base = [dict(sec) for sec in veh.filters["pitch"][0]]
    if a.sixth == "nmp":
        base.append({"kind": "nmp", "w_rad_s": 40.0, "zeta_num": 0.5, "zeta_den": 0.6})
    if a.times[-1] > veh.duration_s:
        ap.exit(2, f"{ap.prog}: error: --times reaches past the flight ({veh.duration_s:g} s)\n")
    for t in a.times:
        sp = gd.slice_plant(veh, t, flight, 600, 61)
        kp, kd = gd.pd_gains(cp, t)
        data = gd.evaluate(sp, gd.candidate(cp, t, kp, kd, 0.05 * kp))  # the data's five sections
        t0 = time.perf_counter()
        secs, kp2, kd2, e, n = gd.search_global(sp, base, kp, kd, 0.05, FLOOR, maxiter=a.maxiter)
        best = gd.evaluate(sp, gd.filtered_candidate(sp, secs, kp2, kd2, 0.05))
        print(f"t = {t:g} s, {n} candidates in {time.perf_counter() - t0:.0f} s")
        print(f"  the data's design: {describe(data)}; excess over the floor {gd.excess(data, FLOOR):+.2f} dB")
        print(f"  best found:        {describe(best)}; excess over the floor {e:+.2f} dB")
        print(f"  its gains kp {kp2:.3f}, kd {kd2:.3f}; sections:")
        for sec in secs:
            print("    " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in sec.items()))
        print(f"  floor met: {'yes' if e >= 0.0 and math.isfinite(e) else 'no'}")


if __name__ == "__main__":
    main()
