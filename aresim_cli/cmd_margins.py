"""``aresim margins``: frozen-time stability margins of the pitch and yaw loops over the ascent.

    aresim margins                       # table every 5 s from liftoff to burnout
    aresim margins --step 10 --out DIR   # also DIR/margins.csv, DIR/margins.json, DIR/margins_vs_time.png
    aresim margins --bode-at 60 --out DIR  # Bode and Nichols plots of both loops at t = 60 s
    aresim margins --bode-at max-q --out DIR  # ... at the nominal flight's peak dynamic pressure

Each loop is broken at its gimbal command with the other loops closed; plant (numerical
linearization of the 6-DOF model with actuator), ZOH, 100 Hz PID with bending filters and the 20 ms
command delay are all in it. Targets: rigid-body GM >= 6 dB (low and high), PM >= 30 deg; mode 1
phase-stabilized with >= 30 deg or gain-stabilized by >= 10 dB; modes 2, 3 attenuated by >= 10 dB.
Exit status 0 always after a table (the table says which slices miss), 2 on bad input.
"""
import csv
import json
import math
import sys
from pathlib import Path

from aresim.argtypes import positive, time_or_max_q
from aresim.cli.main import UserError, make_parent, output_path
from aresim.outfile import write_whole

COLS = (("t_s", "t(s)", "{:5.0f}"), ("axis", "axis", "{:>5}"), ("stable", "stab", "{!s:>5}"),
        ("wc_rad_s", "wc", "{:5.2f}"), ("pm_deg", "PM", "{:5.1f}"), ("gm_low_db", "GMlo", "{:5.1f}"),
        ("gm_high_db", "GMhi", "{:5.1f}"))


def register(sub):
    p = sub.add_parser("margins", help="stability margins of the pitch/yaw loops every few seconds of the ascent",
                       description="Frozen-time loop analysis every --step s from liftoff to burnout: rigid-body "
                                   "gain (low and high frequency) and phase margins, bending-mode stabilization.")
    p.add_argument("--step", type=positive, default=5.0, metavar="S", help="time between slices in s (default 5)")
    p.add_argument("--out", default=None, metavar="DIR", help="write margins.csv, margins.json, margins_vs_time.png")
    p.add_argument("--axes", default="pitch,yaw", help="comma-separated loops to analyse (pitch, yaw)")
    p.add_argument("--bode-at", type=time_or_max_q, action="append", default=[], metavar="T",
                   help="also write Bode and Nichols plots at flight time T (s, or max-q: the nominal flight's "
                        "peak dynamic pressure, to the frame) into --out (repeatable)")
    p.add_argument("--vehicle", default=None, metavar="FILE.toml", help="vehicle data file")
    p.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                   help="write the margins as data (one object per slice, axis and controller option) to FILE, "
                        "or to stdout without FILE (the table then goes to stderr)")
    p.add_argument("--controller", default=None,
                   help="analyse only this controller option (paper, blended); default: every option")
    p.set_defaults(func=run, precheck=precheck)


def _fmt(v, f):
    if isinstance(v, float) and not math.isfinite(v):
        return f"{'-' if math.isnan(v) else 'inf':>5}"
    return f.format(v)


def precheck(args):
    """The options alone, before any compiled code."""
    from aresim import vehicle
    if args.step < 0.5:
        raise UserError(f"--step must be at least 0.5 s (each slice is a full loop analysis), got {args.step:g}")
    axes = tuple(a.strip() for a in args.axes.split(","))
    bad = [a for a in axes if a not in ("pitch", "yaw")]
    if bad or not axes or len(set(axes)) != len(axes):
        raise UserError(f"--axes takes pitch and/or yaw, each once, comma-separated, got {args.axes!r}")
    if args.bode_at and not args.out:
        raise UserError("--bode-at writes plots: give --out DIR")
    if args.controller is not None and args.controller not in vehicle.CONTROLLERS:
        raise UserError(f"--controller must be one of {', '.join(vehicle.CONTROLLERS)}, got {args.controller!r}")
    args.axes_list = axes
    mine = ((args.vehicle, "the vehicle file"),)
    args.out_path = output_path(args.out, "--out", kind="dir", inputs=mine, writes=OUT_FILES) if args.out else None
    if args.json not in (None, "-"):
        json_path = output_path(args.json, "--json", inputs=(*mine, (args.out, "the --out folder")))
        if args.out and Path(args.out).resolve() in json_path.resolve().parents:
            raise UserError(f"--json {json_path} is inside the --out folder, whose files margins writes: put it elsewhere")


def run(args):
    from aresim import vehicle
    from aresim.analysis import margins as mg
    axes = args.axes_list
    veh = vehicle.load(args.vehicle)
    options = vehicle.CONTROLLERS if args.controller is None else (args.controller,)
    if "max-q" in args.bode_at:
        t_q = mg.max_q_time(veh)
        args.bode_at = [t_q if t == "max-q" else t for t in args.bode_at]
        (sys.stderr if args.json == "-" else sys.stdout).write(f"max-q: {t_q:g} s (nominal flight)\n")
    args.bode_at = [t + 0.0 for t in args.bode_at]  # -0 is 0, in the file names too
    if args.step > veh.duration_s / 2:
        raise UserError(f"--step must be at most half the flight ({veh.duration_s / 2:g} s) for two slices or more, "
                        f"got {args.step:g}")
    for t in args.bode_at:
        if not 0.0 <= t <= veh.duration_s:
            raise UserError(f"--bode-at {t:g} outside the flight (0 .. {veh.duration_s:g} s)")
    from aresim.cli.cmd_run import check_flight
    flight = mg.nominal_flight(veh)
    check_flight(flight)  # operating points of a vehicle that does not fly are none
    for t in args.bode_at:
        if not mg.has_authority(veh, flight, t):
            raise UserError(f"--bode-at {t:g}: the thrust there is below 5 % of its peak (burnout tail-off, no "
                            f"control authority): no loop to plot")
    out = args.out_path
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    w = (sys.stderr if args.json == "-" else sys.stdout).write
    records = []
    for option in options:
        v = vehicle.with_controller(veh, option)
        rows, skipped = mg.margins_table(v, args.step, axes=axes)
        w(f"controller {option}" + (" (the paper's structure)" if option == "paper" else " (beyond the paper)") + ":\n")
        _table(w, rows, skipped)
        if out is not None:
            _files(out, option, rows, skipped, v, axes, args.bode_at, w)
        records += mg.slice_records(rows, option)
    if args.json is not None:
        text = json.dumps(records, indent=1) + "\n"
        if args.json == "-":
            sys.stdout.write(text)
        else:
            make_parent(args.json)
            write_whole(args.json, text)
            w(f"wrote {args.json} ({len(records)} axis-slices)\n")
    return 0


def _table(w, rows, skipped):
    modes = sorted({k.split("_")[0] for r in rows for k in r if k.startswith("mode")})
    w(" ".join(f"{h:>5}" for _, h, _ in COLS) + "  " + "  ".join(f"{m:>14}" for m in modes) + "   meets\n")
    for r in rows:
        line = " ".join(_fmt(r[k], f) for k, _, f in COLS)
        cells = []
        for m in modes:
            if f"{m}_kind" not in r:
                cells.append(f"{'':>14}")
            elif r[f"{m}_kind"] == "gain":
                cells.append(f"{'gain ' + format(-r[m + '_peak_db'], '5.1f') + 'dB':>14}")
            else:
                cells.append(f"{'phase ' + format(r[m + '_pm_deg'], '5.1f') + 'deg':>14}")
        w(line + "  " + "  ".join(cells) + f"   {'yes' if r['meets_targets'] else 'NO'}\n")
    n_ok = sum(r["meets_targets"] for r in rows)
    w(f"{n_ok} of {len(rows)} axis-slices meet every target (GM >= 6 dB low and high, PM >= 30 deg, "
      f"mode 1 PM >= 30 deg or attenuated >= 10 dB, modes 2-3 >= 10 dB); "
      f"{sum(r['stable'] for r in rows)} closed-loop stable\n")
    if skipped:
        w(f"skipped (thrust below 5 % of peak: burnout tail-off, no control authority): "
          f"{', '.join(f'{t:g}' for t in skipped)} s\n")


# what --out DIR receives (the blended controller's files carry "-blended" before the suffix)
OUT_FILES = ("margins*.csv", "margins*.json", "margins_vs_time*.png", "bode_*s*.png", "nichols_*s*.png")


def _files(out, option, rows, skipped, veh, axes, bode_at, w):
    """DIR/margins.csv, margins.json, margins_vs_time.png (the paper's structure) or margins-<option>.*,
    and the Bode and Nichols plots."""
    from aresim.analysis import margins as mg
    tag = "" if option == "paper" else f"-{option}"
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / f"margins{tag}.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    with open(out / f"margins{tag}.json", "w") as fh:
        json.dump({"controller": option, "targets": mg.TARGETS, "skipped_t_s": skipped,
                   "rows": [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()}
                            for r in rows]}, fh, indent=1)
    mg.plot_margins_vs_time(rows, out / f"margins_vs_time{tag}.png")
    flight = mg.nominal_flight(veh)
    for t in bode_at:
        for ax in axes:
            mg.plot_bode_nichols(veh, t, ax, out / f"bode_{ax}_{t:g}s{tag}.png", out / f"nichols_{ax}_{t:g}s{tag}.png",
                                 flight)
    w(f"wrote {out}/margins{tag}.csv, margins{tag}.json, margins_vs_time{tag}.png"
      + (", Bode/Nichols plots" if bode_at else "") + "\n")
