"""The best balanced disk margin the Youla programme finds for a controller on the IU attitude and rate.

    python bench/youla_bound.py [--times 60,75,90] [--axis pitch]

For each slice it prints the data's controller's disk figure max |S - 1/2|, the best one the Youla
linear programme finds (``aresim.analysis.youla``: modes 2-3 and everything above 12 rad/s kept
10 dB below 0 dB), the margins that disk guarantees, and the classical margins of the loop that
reaches it. ``--hf-max-db DB`` also bounds the command's response to each sensor above 40 rad/s to
DB relative to the PID gain on that sensor (the roll-off a flight filter must keep); ``--kautz``
adds second-order functions to Q's basis. ``--filter-only`` restricts Q to the paper's structure
(a bending filter after the data's PID, ``youla.pid_mix``), and ``--floor`` aims at the floor's own
region (``youla.floor_support``: scale <= 1 keeps 5 dB and 27 deg) instead of the disk;
``--basis-scale K`` takes K times as many functions per pole. ``--atten-db DB`` changes the 10 dB
held on modes 2-3, and ``--no-rolloff`` drops the bound above 12 rad/s (only modes 2-3 keep theirs):
both loosen the programme beyond the issue's targets, to see how much those constraints cost.
docs/linear.md section 6 quotes it.
"""
import sys
from argparse import ArgumentTypeError
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from aresim import vehicle  # noqa: E402
from aresim.argtypes import Parser, _number, positive, time_list  # noqa: E402
from aresim.analysis import gain_design as gd  # noqa: E402
from aresim.analysis import margins as mg  # noqa: E402
from aresim.analysis import youla  # noqa: E402


def finite_db(text):
    """A gain bound in dB within +-60 dB (a finite number; beyond that it bounds nothing)."""
    v = _number(text)
    if abs(v) > 60.0:
        raise ArgumentTypeError(f"must be within +-60 dB, got {text!r}")
    return v


def basis_scale(text):
    """How many times ``youla.BASIS``'s functions: positive, at most 8 (the programme's matrix grows
    with it, to about 1 GB at 8)."""
    v = positive(text)
    if v > 8.0:
        raise ArgumentTypeError(f"at most 8, got {text!r}")
    return v


def add_programme_options(ap, lead=""):
    """The options that shape the Youla programme, shared with bench/paper_structure.py."""
    ap.add_argument("--kautz", action="store_true",
                    help=lead + "add Kautz functions at the crossover and modes 1-2 to Q's basis (youla.KAUTZ)")
    ap.add_argument("--filter-only", action="store_true",
                    help=lead + "the paper's structure: Q on the data's PID mix of the sensors (a filter after the PID)")
    ap.add_argument("--basis-scale", type=basis_scale, default=1.0, metavar="K",
                    help=lead + "K times as many functions of each pole in Q's basis (youla.scaled_basis)")


def main(argv=None):
    ap = Parser(prog="python bench/youla_bound.py")
    ap.add_argument("--times", type=time_list, default=[60.0, 75.0, 90.0], help="slices (s), comma-separated")
    ap.add_argument("--axis", choices=("pitch", "yaw"), default="pitch")
    ap.add_argument("--hf-max-db", type=finite_db, default=None, metavar="DB",
                    help="above 40 rad/s, the command's response to each sensor at most DB relative to the PID gain on it")
    add_programme_options(ap)
    ap.add_argument("--floor", action="store_true",
                    help="minimise the scale of the floor's region (5 dB, 27 deg; <= 1 meets it) instead of the disk")
    ap.add_argument("--atten-db", type=positive, default=10.0, metavar="DB",
                    help="modes 2-3 (and above 12 rad/s) held DB below 0 dB (default 10)")
    ap.add_argument("--no-rolloff", action="store_true",
                    help="no bound above 12 rad/s outside modes 2-3")
    a = ap.parse_args(argv)
    command_gain = None if a.hf_max_db is None else (40.0, 10.0 ** (a.hf_max_db / 20.0))
    veh = vehicle.load(controller="paper")
    if a.times[-1] > veh.duration_s:
        ap.exit(2, f"{ap.prog}: error: --times reaches past the flight ({veh.duration_s:g} s)\n")
    flight = mg.nominal_flight(veh)
    print(f"floor 5 dB: max |S - 1/2| <= {youla.disk_gamma(5.0):.3f}; target 6 dB: <= {youla.disk_gamma(6.0):.3f}")
    size = "the floor region's scale" if a.floor else "max |S - 1/2|"
    print(f"t (s) | data's controller, {size} | best found | its disk: GM, PM | its loop: GM low / high, PM (rigid crossover)")
    for t in a.times:
        sp = gd.slice_plant(veh, t, flight, 600, 61)
        basis, kautz = youla.scaled_basis(a.basis_scale)
        b = youla.best_disk(sp, a.axis, atten_db=a.atten_db, rolloff_rad_s=np.inf if a.no_rolloff else 12.0,
                            command_gain=command_gain, kautz=kautz if a.kautz else (), basis=basis,
                            mix=youla.pid_mix(sp, a.axis) if a.filter_only else None,
                            floor=(5.0, 27.0) if a.floor else None)
        cr = mg.grid_margins(b.loop, b.w_rad_s)
        wm = [float(veh.plant.flex.omega_rad_s[k]) for k in mg._MODE_W[a.axis]]
        c = mg._classify(cr, b.loop, b.w_rad_s, wm)
        near1 = np.abs(b.w_rad_s / wm[0] - 1.0) < 0.05
        disk = "the floor's region" if a.floor else f"{b.disk_gm_db:4.2f} dB, {b.disk_pm_deg:4.1f} deg"
        print(f"{t:5g} | {b.gamma_nominal:6.3f} | {b.gamma:6.3f} | {disk}"
              f" | {c['gl']:4.2f} / {c['gh']:4.2f} dB, {c['pm']:4.1f} deg ({c['wc']:.2f} rad/s);"
              f" |L| peak at mode 1 {20 * np.log10(np.abs(b.loop[near1]).max()):.1f} dB")


if __name__ == "__main__":
    main()
