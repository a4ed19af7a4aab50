"""``aresim montecarlo [CAMPAIGN] --runs N --seed S --out DIR``: a dispersion campaign, batched over all
local cores or on a Dask cluster (``--scheduler tcp://HOST:PORT``); writes DIR/runs.parquet (one row
per run, campaign metadata), DIR/summary.json, DIR/report.txt and DIR/plots/*.png."""
import sys
import time
from pathlib import Path

from aresim.argtypes import INT64_MAX, count, positive, positive_int, seed, threads
from aresim.cli.main import UserError, output_path


def register(sub):
    p = sub.add_parser("montecarlo", help="fly a Monte Carlo dispersion campaign (local cores or a Dask cluster)")
    p.add_argument("campaign", nargs="?", default=None,
                   help="campaign file (TOML; default: the shipped reference campaign, aresim/data/campaign_reference.toml)")
    p.add_argument("--controller", default="paper",
                   help="flight controller: paper (default) or blended (beyond the paper: IU and aft-skirt rate gyros)")
    p.add_argument("--runs", type=positive_int, default=None, help="number of runs (default: the campaign's)")
    p.add_argument("--seed", type=seed, default=None, help="campaign seed (default: the campaign's)")
    p.add_argument("--first", type=count, default=0, help="index of the first run (runs FIRST .. FIRST+N-1; default 0)")
    p.add_argument("--out", default=None, metavar="DIR", help="result folder (default montecarlo/<campaign>-<time>)")
    p.add_argument("--duration", type=positive, default=None, help="seconds of flight (default: the campaign's, else burnout)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="fly on this Dask cluster")
    p.add_argument("--threads", type=threads, default=None, help="local threads (default: one per core)")
    p.add_argument("--chunk", type=positive_int, default=None,
                   help="runs per batch (local default: up to 4; Dask: runs per task, default 8)")
    p.add_argument("--worker-threads", type=threads, default=1,
                   help="threads each Dask task uses (default 1: start workers with --nthreads = cores)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--check", action="store_true", help="exit with status 1 when the campaign fails its requirements")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run, precheck=precheck)


# what a campaign writes in its --out folder (montecarlo.write_results)
RESULT_FILES = ("runs.parquet", "summary.json", "report.txt", "plots/*.png")


def precheck(args):
    """The options and the campaign file, before a cold cache compiles the batch kernel."""
    from aresim.analysis import montecarlo as mc
    from aresim.analysis.campaign import MAX_RUNS

    if args.duration is not None and not (0 < args.duration <= 600):
        raise UserError(f"--duration {args.duration:g} s is longer than any flight (the vehicle data end before 600 s)")
    if args.worker_threads != 1 and args.scheduler is None:
        raise UserError("--worker-threads is per Dask worker: give --scheduler too (local runs take --threads)")
    if args.scheduler is not None:
        try:
            mc.parse_scheduler(args.scheduler)
        except mc.CampaignError as e:
            raise UserError(str(e)) from None
    camp = _with_controller(args)
    runs = camp.default_runs if args.runs is None else args.runs
    if runs > MAX_RUNS:
        raise UserError(f"--runs must be at most {MAX_RUNS:,} in one campaign (its summaries are held in "
                        f"memory); fly more as several with --first, got {runs:,}")
    if args.first + runs - 1 > INT64_MAX:
        raise UserError(f"--first {args.first} with {runs:,} runs: the last index passes 2**63 - 1")
    try:
        veh = camp.load_vehicle()
        args.flight_s = mc.case_duration(camp, veh, args.duration)
    except mc.CampaignError as e:
        raise UserError(str(e)) from None
    args.out_dir = output_path(args.out or Path("montecarlo") / f"{camp.name}-{time.strftime('%Y%m%d-%H%M%S')}",
                               "--out", kind="dir", inputs=((camp.path, "the campaign file"),
                                                            (camp.vehicle_path, "the campaign's vehicle file")),
                               writes=RESULT_FILES)
    _check_result_names(args.out_dir)
    if args.scheduler is not None:  # last: it waits up to mc.CONNECT_TIMEOUT_S for a silent port
        try:
            mc.probe_scheduler(args.scheduler)
        except mc.CampaignError as e:
            raise UserError(str(e)) from None
    args.camp, args.n_runs = camp, runs
    args.campaign_seed = camp.default_seed if args.seed is None else args.seed


def _check_result_names(out_dir):
    """Refuse, before any flight, an --out folder where a result name is taken by something the
    writer cannot replace with a finished file (a folder, a pipe, a device), or whose plots/ is not
    a writable folder: found only when writing, it would cut the result set short."""
    import os
    import stat

    def kind(p):
        try:
            m = os.stat(p).st_mode
        except FileNotFoundError:
            return None if not os.path.islink(p) else "a dangling link"
        except OSError as e:
            return f"unreadable ({e.strerror})"
        if stat.S_ISREG(m):
            return None
        return "a directory" if stat.S_ISDIR(m) else "not a regular file (a pipe or a device)"

    out = Path(out_dir)
    if not out.is_dir():
        return
    for name in ("runs.parquet", "summary.json", "report.txt"):
        for p in (out / name, out / (name + ".part")):
            what = kind(p)
            if what:
                raise UserError(f"--out {out}: {p.name} there is {what}; the campaign writes {name} in its place")
    plots = out / "plots"
    if plots.exists() or plots.is_symlink():
        if not plots.is_dir():
            raise UserError(f"--out {out}: plots there is not a directory; the campaign writes its figures in "
                            f"plots/")
        if not os.access(plots, os.W_OK | os.X_OK):
            raise UserError(f"--out {out}: plots/ there is not writable")
        for p in sorted(plots.iterdir()):
            name = p.name[:-len(".part")] if p.name.endswith(".part") else p.name
            if name.endswith(".png") and name.startswith(("hist_", "scatter_")) and kind(p):
                raise UserError(f"--out {out}: plots/{p.name} there is {kind(p)}; the campaign replaces the "
                                f"figures in plots/")


def run(args):
    from aresim.analysis import montecarlo as mc
    camp, runs, seed, duration, out = args.camp, args.n_runs, args.campaign_seed, args.flight_s, args.out_dir
    try:
        where = args.scheduler or f"{args.threads or mc.default_threads()} local thread(s)"
        print(f"aresim montecarlo: campaign '{camp.name}' ({camp.path}), {len(camp.dispersions)} dispersions, "
              f"seed {seed}, runs {args.first}..{args.first + runs - 1}, {duration:g} s flights, on {where}",
              file=sys.stderr)
        if args.scheduler is None:
            t0 = time.perf_counter()
            mc.warm_up(camp)
            print(f"aresim montecarlo: compiled / loaded the batch kernel in {time.perf_counter() - t0:.1f} s",
                  file=sys.stderr)
        try:
            res = mc.run_campaign(camp, runs=runs, seed=seed, first=args.first, duration_s=duration,
                                  scheduler=args.scheduler, threads=args.threads, chunk=args.chunk,
                                  worker_threads=args.worker_threads, progress=not args.quiet)
        except OSError as e:
            if args.scheduler is None:
                raise
            raise UserError(f"cannot reach the Dask scheduler {args.scheduler}: {e}") from None
        st, files = mc.write_results(res, out, plots=not args.no_plots,
                                     extra_meta={"command": args.command_line})
    except mc.CampaignError as e:
        raise UserError(str(e)) from None
    print(mc.report_text(st), end="")
    print(f"aresim montecarlo: {res.runs.size} runs in {res.wall_s:.1f} s ({res.runs.size / res.wall_s:.2f} runs/s); "
          f"wrote {out}/runs.parquet, summary.json, report.txt"
          + (f" and {len(files) - 3} figures in {out}/plots" if not args.no_plots else ""), file=sys.stderr)
    if args.check and not st["campaign_pass"]:
        return 1
    return 0


def _with_controller(args):
    """The campaign of the command line with its --controller option."""
    import dataclasses

    from aresim.analysis import montecarlo as mc
    from aresim.vehicle import CONTROLLERS
    option = args.controller or "paper"
    if option not in CONTROLLERS:
        raise UserError(f"--controller must be one of {', '.join(CONTROLLERS)}, got {option!r}")
    try:
        return dataclasses.replace(mc.resolve_campaign(args.campaign), controller=option)
    except mc.CampaignError as e:
        raise UserError(str(e)) from None


# ------------------------------------------------------------------ single runs: used by ``aresim run``

def campaign_case(args):
    """``aresim run [--campaign F] --case K [--seed S]``: (campaign, seed, vehicle, d, duration) of run K.

    The campaign sets the vehicle, the wind and the sensors; --duration overrides its duration as it
    does for ``aresim montecarlo`` (use the same value in both to compare rows).
    """
    from aresim.analysis import montecarlo as mc
    if args.case is None:
        raise UserError("--campaign, --seed and --summary fly one run of a campaign: give --case K")
    if args.vehicle is not None or getattr(args, "wind", None) is not None or getattr(args, "sensor_noise", False):
        raise UserError("the campaign sets the vehicle, wind and sensors: drop --vehicle, --wind and --sensor-noise")
    camp = _with_controller(args)
    try:
        seed = camp.default_seed if args.seed is None else args.seed
        veh, d = mc.case_dispersion(camp, seed, args.case)
    except mc.CampaignError as e:
        raise UserError(str(e)) from None
    duration = mc.case_duration(camp, veh, args.duration)
    args.noise_seed = int(d[mc.DISP_NAMES.index("noise_seed")])  # for aresim run's banner
    return camp, seed, veh, d, duration


def finish_case(args, camp, seed, veh, flight, d, duration):
    """Summary row of the run just flown (the batch's row for the same case); --summary writes it."""
    from aresim.analysis import montecarlo as mc
    row = mc.summary_row(veh, flight, d, args.case, camp)
    print(f"case {args.case}: " + " ".join(f"{r.metric}={row[r.metric]:.4g}" for r in camp.requirements)
          + f" pass={row['pass']}" + (f" failed={row['failed']}" if row["failed"] else ""))
    if any(row[f] != row[f] for f in mc.ALPHA_FIELDS):  # NaN: not measured
        print(f"case {args.case}: no frame reached qbar >= {camp.alpha_qbar_min_psf:g} psf "
              f"(the campaign's alpha_qbar_min_psf): alpha and beta not measured", file=sys.stderr)
    if args.summary:
        mc.write_case_summary(args.summary, row, camp, seed, duration)
        print(f"aresim run: wrote the summary row to {args.summary}", file=sys.stderr)
    return row
