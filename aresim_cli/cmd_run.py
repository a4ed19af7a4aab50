"""``aresim run``: fly the ascent in process, record MCAP, optionally draw the paper's figures."""
import sys
import time
from pathlib import Path

from aresim.argtypes import count, positive, seed
from aresim.cli.main import UserError, make_parent, output_path


def register(sub):
    p = sub.add_parser("run", help="fly the reference ascent in process and record it")
    p.add_argument("--duration", type=positive, default=None, help="seconds of flight (default: to burnout)")
    p.add_argument("--out", default=None, help="MCAP file to write (default recordings/run-<time>.mcap)")
    p.add_argument("--plots", default=None, metavar="DIR", help="write Figs. 3-20 as PNG into DIR")
    p.add_argument("--wind", default=None,
                   help="wind profile: design (default: the paper's Figs. 12-19 are flown in it), gust or none (still air)")
    p.add_argument("--vehicle", default=None, help="vehicle data file (TOML; default: the Ares-I reference)")
    p.add_argument("--controller", default=None,
                   help="flight controller: paper (the paper's structure) or blended (beyond the paper: IU and "
                        "aft-skirt rate gyros blended); default the vehicle file's")
    p.add_argument("--no-record", action="store_true", help="fly without writing MCAP")
    p.add_argument("--sensor-noise", action="store_true",
                   help="add the instrument unit's noise and bias of the vehicle file's [sensors] table")
    p.add_argument("--noise-seed", type=seed, default=None, help="seed of the sensor noise (with --sensor-noise; default 1)")
    p.add_argument("--campaign", default=None, metavar="F",
                   help="Monte Carlo campaign file of --case (default: the shipped reference campaign)")
    p.add_argument("--seed", type=seed, default=None, help="campaign seed (default: the campaign's)")
    p.add_argument("--case", type=count, default=None, metavar="K", help="fly run K of the campaign alone")
    p.add_argument("--summary", default=None, metavar="FILE.json", help="write run K's Monte Carlo summary row")
    p.set_defaults(func=run, precheck=precheck)


def precheck(args):
    """The options alone, before any compiled code (a cold cache compiles for half a minute first)."""
    from aresim import vehicle
    from aresim.vehicle import WIND_PROFILES
    campaign = args.campaign is not None or args.case is not None or args.seed is not None or bool(args.summary)
    if args.wind is None and not campaign:  # a campaign run takes the campaign's wind
        args.wind = "design"
    if args.wind is not None and args.wind not in WIND_PROFILES:
        raise UserError(f"--wind must be one of {', '.join(WIND_PROFILES)}, got {args.wind!r}")
    if args.duration is not None and not (0 < args.duration <= 600):
        raise UserError(f"--duration {args.duration:g} s is longer than any flight (the vehicle data end before 600 s)")
    if args.controller is not None and args.controller not in vehicle.CONTROLLERS:
        raise UserError(f"--controller must be one of {', '.join(vehicle.CONTROLLERS)}, got {args.controller!r}")
    if args.no_record and args.out is not None:
        raise UserError("--out names the recording that --no-record leaves out: give one of them")
    if not args.sensor_noise and args.noise_seed is not None:
        raise UserError("--noise-seed seeds the sensor noise: give --sensor-noise too")
    args.noise_seed = 1 if args.noise_seed is None else args.noise_seed
    out = None
    mine = ((args.vehicle, "the vehicle file"), (args.campaign, "the campaign file"))
    if not args.no_record:
        out = output_path(args.out or Path("recordings") / time.strftime("run-%Y%m%d-%H%M%S.mcap"), "--out",
                          inputs=(*mine, (args.plots, "the --plots folder"), (args.summary, "the --summary file")))
    elif args.plots:
        raise UserError("--plots draws from the recording: drop --no-record")
    plots = output_path(args.plots, "--plots", kind="dir", inputs=mine) if args.plots else None
    if args.summary:
        output_path(args.summary, "--summary", inputs=(*mine, (args.plots, "the --plots folder")))
    args.campaign_run, args.out_path, args.plots_path = campaign, out, plots


def run(args):
    from aresim.recording.flight_log import write_flight

    from aresim import vehicle
    from aresim.flight import simulate
    campaign, out, plots = args.campaign_run, args.out_path, args.plots_path
    camp = None
    if campaign:
        from aresim.cli.cmd_montecarlo import campaign_case
        camp, seed, veh, d, duration = campaign_case(args)
        args.wind = camp.wind
        named = ((camp.vehicle_path, "the vehicle file the campaign names"),)  # known only now
        for path, option in ((out, "--out"), (args.summary, "--summary")):
            if path is not None:
                output_path(path, option, inputs=named)
        case = f"aresim run: campaign '{camp.name}' ({camp.path}), seed {seed}, case {args.case}"
    else:
        veh = vehicle.load(args.vehicle, wind=args.wind, controller=args.controller)
        duration = veh.duration_s if args.duration is None else vehicle.check_duration(veh, args.duration)
        d = vehicle.sensor_dispersion(veh, args.noise_seed) if args.sensor_noise else None
    t0 = time.perf_counter()
    flight = simulate(veh, duration, d, progress=_progress if sys.stderr.isatty() else None)
    wall = time.perf_counter() - t0
    check_flight(flight)
    if campaign:  # said once the case flies: a case that does not is its one line of error
        say(case)
    say(f"aresim run: {veh.name}, {duration:.1f} s, wind {args.wind}, controller {veh.controller_name}"
        f"{', sensor noise seed %d' % args.noise_seed if d is not None else ''}")
    say(f"aresim run: flew {duration:.1f} s in {wall:.2f} s wall ({duration / wall:.0f}x real time)")
    if out is not None:
        make_parent(out)
        counts = write_flight(veh, flight, str(out), {"command": args.command_line, "duration_s": duration,
                                                      "wind": args.wind, "controller": veh.controller_name,
                                                      "sensor_noise": "1" if args.sensor_noise else "0",
                                                      "noise_seed": args.noise_seed})
        say(f"aresim run: wrote {out} ({sum(counts.values())} messages on {len(counts)} topics)")
    if plots is not None:
        from aresim.recording.plots import plot_recording
        try:
            files = plot_recording(str(out), plots)
        except ValueError as e:
            raise UserError(str(e)) from None
        say(f"aresim run: wrote {len(files)} figures to {plots}")
    _summary(flight)
    if camp is not None:
        from aresim.cli.cmd_montecarlo import finish_case
        finish_case(args, camp, seed, veh, flight, d, duration)
    return 0


def check_flight(flight):
    """UserError when the flight is no flight: its state stops being finite, or the vehicle goes
    below the ground (the model has none), which vehicle or campaign data that no vehicle has do."""
    import numpy as np

    from aresim.models import layout as lo
    n = flight.n_frames + 1
    bad = ~np.isfinite(flight.x[:n]).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise UserError(f"the flight diverged: its state is not finite from t = {flight.t_s[k]:.2f} s (data no "
                        f"vehicle has: check the vehicle or campaign file)")
    alt = flight.y[:n, lo.Y_ALTITUDE_FT]
    under = (alt < -100.0) & (flight.t_s[:n] > 1.0)
    if under.any():
        k = int(np.argmax(under))
        raise UserError(f"the vehicle is below the ground at t = {flight.t_s[k]:.2f} s (altitude {alt[k]:.0f} ft): "
                        f"it does not fly (the model has no ground; check the vehicle or campaign file)")


def say(text):
    print(text, file=sys.stderr)


def _progress(t_s, duration_s):
    width = 30
    done = int(width * t_s / duration_s)
    end = "\n" if t_s >= duration_s else "\r"
    print(f"  [{'#' * done}{'.' * (width - done)}] t = {t_s:6.1f} / {duration_s:.1f} s", file=sys.stderr, end=end)


def _summary(flight):
    import numpy as np

    from aresim.models import layout as lo
    y = {n: flight.y[:, i] for i, n in enumerate(lo.OUTPUT_NAMES)}
    k = flight.n_frames
    print(f"t_end_s={flight.t_s[k]:.2f} altitude_ft={y['altitude_ft'][k]:.0f} v_rel_ft_s={y['v_rel_ft_s'][k]:.1f} "
          f"mach={y['mach'][k]:.3f} qbar_max_psf={y['qbar_psf'].max():.1f} "
          f"gimbal_max_deg={np.degrees(np.abs(flight.x[:, [lo.X_DELTA_Y_RAD, lo.X_DELTA_Z_RAD]]).max()):.3f} "
          f"weight_lbf={y['weight_lbf'][k]:.0f}")
