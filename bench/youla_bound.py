"""The best balanced disk margin the Youla programme finds for a controller on the IU attitude and rate.

    python bench/youla_bound.py [--times 60,75,90] [--axis pitch]

For each slice it prints the data's controller's disk figure max |S - 1/2|, the best one the Youla
linear programme finds (``aresim.analysis.youla``: modes 2-3 and everything above 12 rad/s kept
10 dB below 0 dB), the margins that disk guarantees, and the classical margins of the loop that
reaches it. ``--hf-max-db DB`` also bounds the command's response to each sensor above 40 rad/s to
DB relative to the PID gain on that sensor (the roll-off a flight filter must keep); ``--kautz``
adds second-order functions to Q's basis. docs/linear.md section 6 quotes it.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from aresim import vehicle  # noqa: E402
from aresim.argtypes import Parser, _number, time_list  # noqa: E402
from aresim.analysis import gain_design as gd  # noqa: E402
from aresim.analysis import margins as mg  # noqa: E402
from aresim.analysis import youla  # noqa: E402


def main(argv=None):
    ap = Parser(prog="python bench/youla_bound.py")
    ap.add_argument("--times", type=time_list, default=[60.0, 75.0, 90.0], help="slices (s), comma-separated")
    ap.add_argument("--axis", choices=("pitch", "yaw"), default="pitch")
    ap.add_argument("--hf-max-db", type=_number, default=None, metavar="DB",
                    help="above 40 rad/s, the command's response to each sensor at most DB relative to the PID gain on it")
    ap.add_argument("--kautz", action="store_true",
                    help="add Kautz functions at the crossover and modes 1-2 to Q's basis (youla.KAUTZ)")
    a = ap.parse_args(argv)
    if a.hf_max_db is not None and abs(a.hf_max_db) > 60.0:
        ap.exit(2, f"{ap.prog}: error: argument --hf-max-db: must be within +-60 dB, got {a.hf_max_db:g}\n")
    command_gain = None if a.hf_max_db is None else (40.0, 10.0 ** (a.hf_max_db / 20.0))
    veh = vehicle.load(controller="paper")
    if a.times[-1] > veh.duration_s:
        ap.exit(2, f"{ap.prog}: error: --times reaches past the flight ({veh.duration_s:g} s)\n")
    flight = mg.nominal_flight(veh)
    print(f"floor 5 dB: max |S - 1/2| <= {youla.disk_gamma(5.0):.3f}; target 6 dB: <= {youla.disk_gamma(6.0):.3f}")
    print("t (s) | data's controller | best found | its disk: GM, PM | its loop: GM low / high, PM (rigid crossover)")
    for t in a.times:
        sp = gd.slice_plant(veh, t, flight, 600, 61)
        b = youla.best_disk(sp, a.axis, command_gain=command_gain, kautz=youla.KAUTZ if a.kautz else ())
        cr = mg.grid_margins(b.loop, b.w_rad_s)
        wm = [float(veh.plant.flex.omega_rad_s[k]) for k in mg._MODE_W[a.axis]]
        c = mg._classify(cr, b.loop, b.w_rad_s, wm)
        near1 = np.abs(b.w_rad_s / wm[0] - 1.0) < 0.05
        print(f"{t:5g} | {b.gamma_nominal:6.3f} | {b.gamma:6.3f} | {b.disk_gm_db:4.2f} dB, {b.disk_pm_deg:4.1f} deg"
              f" | {c['gl']:4.2f} / {c['gh']:4.2f} dB, {c['pm']:4.1f} deg ({c['wc']:.2f} rad/s);"
              f" |L| peak at mode 1 {20 * np.log10(np.abs(b.loop[near1]).max()):.1f} dB")


if __name__ == "__main__":
    main()
