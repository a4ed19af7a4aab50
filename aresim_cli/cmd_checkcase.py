"""``aresim checkcase``: fly the NESC atmospheric check-cases 1-10 and compare them with the references.

    aresim checkcase 6                      # writes checkcase_06.csv (NESC columns), prints the check
    aresim checkcase 6 --out case6.csv
    aresim checkcase --all --plots DIR      # every case, a PNG overlay each, a summary table

Exit status: 0 when every case flown lies inside its tolerance band, 1 when one does not, 2 on bad
input. The reference folder is ``../shared/reference/nesc`` beside the repository, or ``$ARESIM_NESC_DIR``.
"""
import sys
from pathlib import Path

from aresim.cli.main import UserError, make_parent, output_path

GROUP_UNITS = (("altitude", "ft"), ("position", "ft"), ("velocity", "ft/s"), ("euler", "deg"), ("rates", "deg/s"))


def register(sub):
    p = sub.add_parser("checkcase", help="fly NESC check-case N (1-10), or --all, and compare with the reference sims",
                       description="Fly NESC atmospheric check-case N (1-10) on the aresim 6-DOF core, write its "
                                   "time history in the NESC CSV columns and compare it with the reference sims.")
    p.add_argument("case", nargs="?", default=None, metavar="N", help="check-case number, 1 to 10")
    p.add_argument("--all", action="store_true", help="fly all ten cases")
    p.add_argument("--out", default=None, metavar="FILE.csv", help="CSV to write for case N (default checkcase_NN.csv)")
    p.add_argument("--out-dir", default=None, metavar="DIR",
                   help="with --all: write checkcase_NN.csv for every case into DIR")
    p.add_argument("--plots", default=None, metavar="DIR",
                   help="write overlay PNGs per case into DIR (histories, and differences from the sims' median)")
    p.add_argument("--damping-rates", default=None, choices=("inertial", "earth"),
                   help="body rates fed to the brick's rate damping (case 3; default from cases.toml)")
    p.set_defaults(func=run)


def _case_numbers(args):
    if args.all and args.case is not None:
        raise UserError("give a case number N or --all, not both")
    if args.all:
        if args.out:
            raise UserError("--out names one CSV: with --all use --out-dir DIR")
        return list(range(1, 11))
    if args.case is None:
        raise UserError("give a case number N (1 to 10) or --all")
    try:
        n = int(args.case)
    except ValueError:
        raise UserError(f"check-case number must be an integer 1 to 10, got {args.case!r}") from None
    if not 1 <= n <= 10:
        raise UserError(f"check-case number must be 1 to 10, got {n}")
    if args.out_dir:
        raise UserError("--out-dir goes with --all; for one case use --out FILE.csv")
    if args.damping_rates is not None and n != 3:
        raise UserError(f"--damping-rates sets the rate damping of case 3 (the tumbling brick); case {n} has none")
    return [n]


def _fmt(dev):
    return "0" if dev == 0.0 else f"{dev:.2g}"


def run(args):
    numbers = _case_numbers(args)
    from aresim.checkcases.reference import available
    from aresim.checkcases.validate import evaluate, write_csv

    have_ref, where = available()
    if not have_ref:  # only when ARESIM_NESC_DIR names a folder without the data: the package ships them
        raise UserError(str(where))
    outs = ((args.out, "the --out table"), (args.plots, "the --plots folder"), (args.out_dir, "the --out-dir folder"))
    writes = {"--plots": ("checkcase_[0-9][0-9].png", "checkcase_[0-9][0-9]_dev.png"),
              "--out-dir": ("checkcase_[0-9][0-9].csv",)}
    dirs = [output_path(d, o, kind="dir", inputs=[(other, w) for other, w in outs if other is not d], writes=writes[o])
            for d, o in ((args.plots, "--plots"), (args.out_dir, "--out-dir")) if d]
    if args.out:
        output_path(args.out, "--out", inputs=outs[1:])
    for given, option in ((args.out, "--out"), (args.plots, "--plots"), (args.out_dir, "--out-dir")):
        # the reference sims are what ours is judged against: nothing of ours goes among them
        if given and (Path(where).resolve() == Path(given).resolve()
                      or Path(where).resolve() in Path(given).resolve().parents):
            raise UserError(f"{option} {given} is inside the NESC reference data ({where}): writing there would "
                            f"change what the check-cases are compared with")
    for d in dirs:
        d.mkdir(parents=True, exist_ok=True)
    rows = []
    all_passed = True
    for n in numbers:
        try:
            res = evaluate(n, damping_rates=args.damping_rates)
        except (FileNotFoundError, ValueError) as e:  # a reference folder or CSV missing or malformed
            raise UserError(str(e)) from None
        out = (Path(args.out) if args.out else Path(f"checkcase_{n:02d}.csv")) if not args.all else (
            Path(args.out_dir) / f"checkcase_{n:02d}.csv" if args.out_dir else None)
        if out is not None:
            try:
                write_csv(make_parent(out), res.rec)
            except OSError as e:
                raise UserError(f"cannot write {out}: {e.strerror}") from None
            print(f"aresim checkcase: wrote {out} ({res.rec.shape[0]} rows)", file=sys.stderr)
        if args.plots:
            from aresim.checkcases.plots import plot_case
            for png in plot_case(res, args.plots):
                print(f"aresim checkcase: wrote {png}", file=sys.stderr)
        all_passed &= res.passed
        rows.append(res)
    _table(rows)
    return 0 if all_passed else 1


def _table(results):
    head = "case  " + "  ".join(f"{g} ({u})".rjust(16) for g, u in GROUP_UNITS) + "  run (s)  full  core"
    print("largest deviation outside the envelope of the reference sims (0 = inside)")
    print(head)
    for r in results:
        s = r.summary("full")
        ok_full = all(x.passed for x in r.full.values())
        ok_core = all(x.passed for x in r.core.values())
        cells = "  ".join(_fmt(s[g][0]).rjust(16) if s[g][0] is not None else "-".rjust(16) for g, _ in GROUP_UNITS)
        print(f"{r.setup.number:>4}  {cells}  {r.run_time_s:7.3f}  {'pass' if ok_full else 'FAIL'}  "
              f"{'pass' if ok_core else 'FAIL'}")
        for res in (r.full, r.core):
            for c in res.values():
                if not c.passed:
                    print(f"      {c.column}: {c.max_dev:.3g} outside at t = {c.t_max_dev_s:.1f} s "
                          f"(margin {c.margin_at_max:.3g}; sims {' '.join(c.sims)})")
