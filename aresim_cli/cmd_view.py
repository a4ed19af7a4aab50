"""``aresim view``: Rerun views of aresim data.

    aresim view                         live: the viewer node on Zenoh (``--rerun serve`` by default)
    aresim view RUN.mcap --rrd RUN.rrd  write the Rerun view of a recording to an .rrd file
    aresim view RUN.mcap                serve the Rerun view of a recording (web viewer on 127.0.0.1)
"""
import argparse
import sys
import threading

from aresim.argtypes import log_rate_hz, port, positive
from aresim.cli.main import UserError, output_path, recording_path, rerun_save_path, say_read


def register(sub):
    from aresim.nodes.recorder import add_zenoh_args
    p = sub.add_parser("view", help="Rerun view: live from Zenoh, or of an MCAP recording",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", nargs="?", default=None, help="MCAP recording (omit for the live viewer)")
    p.add_argument("--rrd", default=None, metavar="PATH", help="write an .rrd file instead of serving")
    p.add_argument("--rerun", default="serve", metavar="MODE", help="spawn, serve or save:PATH (default serve)")
    p.add_argument("--hz", type=log_rate_hz, default=30.0,
                   help="logging rate per topic, per second of sim time (at 100 or more every message is logged)")
    p.add_argument("--duration", type=positive, default=None, help="live: stop after this many seconds")
    p.add_argument("--web-port", type=port, default=None)
    p.add_argument("--grpc-port", type=port, default=None)
    add_zenoh_args(p)
    p.set_defaults(func=run)


def run(args):
    from aresim.recording.rerun_log import parse_mode
    try:
        kind, target = parse_mode(args.rerun)
    except ValueError as e:
        raise UserError(str(e)) from None
    if args.file is None:
        if args.rrd:
            raise UserError("--rrd needs a recording (aresim view RUN.mcap --rrd RUN.rrd)")
        rerun_save_path(args.rerun)  # checked now, not after the flight it was to keep
        from aresim.nodes.viewer import run as live
        args.topics = ["ares/**"]
        args.keep_serving = False
        try:
            res = live(args)
        except (RuntimeError, OSError, ValueError) as e:
            raise UserError(str(e)) from None
        if not res["received"]:  # an empty view (or file of one) would pass for a flight shown
            kept = ""
            if kind == "save":
                from pathlib import Path
                Path(target).unlink(missing_ok=True)
                kept = f"; {target} not kept"
            raise UserError(f"no message heard{' at ' + ', '.join(args.connect) if args.connect else ''}: is a node "
                            f"set running? (aresim topic list shows what is published){kept}")
        return 0
    path = recording_path(args.file)
    if args.duration is not None:
        raise UserError("--duration is for the live viewer; a recording is shown whole")
    if kind == "off":
        raise UserError("--rerun off shows nothing")
    if args.connect or args.listen:
        raise UserError("--connect and --listen are for the live viewer; a recording is read from its file")
    if args.rrd and (args.rerun != "serve" or args.web_port is not None or args.grpc_port is not None):
        raise UserError("--rrd writes a file and serves nothing: drop --rerun, --web-port and --grpc-port "
                        "(or use --rerun save:PATH alone)")
    if kind == "save" and (args.web_port is not None or args.grpc_port is not None):
        raise UserError("--rerun save:PATH writes a file and serves nothing: drop --web-port and --grpc-port")
    mine = ((path, "the recording shown"),)
    out = output_path(args.rrd, "--rrd", inputs=mine) if args.rrd else rerun_save_path(args.rerun, inputs=mine)
    from aresim.recording.reader import info
    rep = info(path)
    from aresim.messages.types import ALL
    data = {mt.name for mt in ALL}
    if rep["scan"].messages and not any(rep["schemas"][t] in data and rep["encodings"][t] == "protobuf"
                                        for t in rep["counts"]):
        raise UserError(f"{path} holds no message of the contract's data topics to show")
    from aresim.recording.rerun_log import log_mcap_to_rrd
    if out is not None:
        if not rep["scan"].messages:
            say_read("view", path, rep["scan"], rep["complete"])  # the error of a file with nothing readable
        n, refused = log_mcap_to_rrd(path, out, hz=args.hz)
        if n == 0 and refused:
            out.unlink(missing_ok=True)
            per = ", ".join(f"{t} {k:,}" for t, k in sorted(refused.items()))
            raise UserError(f"{path}: the contract refuses the payload of every message the view draws ({per}); "
                            f"nothing written")
        if n == 0:  # data schemas on topics the view does not draw (a remapped run): nothing to show
            out.unlink(missing_ok=True)
            raise UserError(f"{path}: no message on a topic the view draws (ares/vehicle/state, ares/sensors/imu, ...); "
                            f"nothing written")
        say_read("view", path, rep["scan"], rep["complete"], refused)
        print(f"aresim view: wrote {out} ({n} messages logged)", file=sys.stderr)
        return 0
    from aresim.recording.rerun_log import RerunLogger, log_recording, recorded_run, start_rerun
    try:
        viewer = start_rerun(args.rerun, app_id="aresim", grpc_port=args.grpc_port, web_port=args.web_port)
    except (RuntimeError, OSError) as e:
        raise UserError(str(e)) from None
    try:
        # columns of ~2 s: arrive in time order
        logger = RerunLogger(viewer.rec, hz=args.hz, batch=140, **recorded_run(path))
        logger.setup()
        refused = log_recording(logger, path)
        say_read("view", path, rep["scan"], rep["complete"], refused)
        viewer.rec.flush()
        if viewer.url:
            print(f"aresim view: {path} at {viewer.url} (Ctrl-C to stop)", file=sys.stderr, flush=True)
        stop = threading.Event()
        from aresim.nodes.common import stop_on_signals
        restore = stop_on_signals(stop)
        try:
            while not stop.wait(0.2):
                if viewer.proc is not None and viewer.proc.poll() is not None:
                    break
        finally:
            restore()
    finally:
        viewer.close()
    return 0
