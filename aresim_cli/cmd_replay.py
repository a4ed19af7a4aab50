"""``aresim replay FILE``: republish a recording on Zenoh with its recorded timing, optionally to Rerun."""
import collections
import sys
import threading

from aresim.argtypes import log_rate_hz, non_negative, positive, wait_or_zero_s
from aresim.cli.foxglove_opts import add_foxglove_options, foxglove_endpoint
from aresim.cli.main import UserError, recording_path, rerun_save_path, say_read


def register(sub):
    from aresim.nodes.recorder import add_zenoh_args
    p = sub.add_parser("replay", help="republish an MCAP recording on Zenoh (and/or show it in Rerun)",
                       description="Republish the recorded bytes on their topics, timed by the recorded "
                                   "sim time (publish time) scaled by --rate, or as fast as possible "
                                   "with --max (reliable, blocking: nothing dropped).")
    p.add_argument("file", help="MCAP recording")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--rate", type=positive, default=1.0, help="speed factor on the sim timeline (default 1)")
    g.add_argument("--max", action="store_true", help="as fast as possible, blocking QoS")
    p.add_argument("--start", type=non_negative, default=None, metavar="S", help="first sim time to replay (s)")
    p.add_argument("--end", type=non_negative, default=None, metavar="S", help="last sim time to replay (s)")
    p.add_argument("--loop", action="store_true", help="start again at the end, until SIGINT")
    p.add_argument("--topics", nargs="+", default=None, metavar="PATTERN", help="key expressions to replay")
    p.add_argument("--wait", type=wait_or_zero_s, default=None, metavar="S",
                   help="wait up to S seconds for subscribers before the first message (default 2, at most 3600)")
    p.add_argument("--rerun", default="off", metavar="MODE",
                   help="also log to Rerun: spawn, serve, save:PATH or off (default)")
    p.add_argument("--rerun-hz", type=log_rate_hz, default=None,
                   help="Rerun logging rate per topic (default 30; at 100 or more every message is logged)")
    p.add_argument("--no-publish", action="store_true", help="do not publish on Zenoh (Rerun only)")
    p.add_argument("--progress", action="store_true", help="show the progress line even off a terminal")
    add_foxglove_options(p)
    add_zenoh_args(p)
    p.set_defaults(func=run)


def run(args):
    from aresim.recording.reader import info
    from aresim.recording.replay import replay, selection
    path = recording_path(args.file)
    if not args.max and not 1e-3 <= args.rate <= 1e6:
        raise UserError(f"--rate must be in [0.001, 1e6] (use --max for as fast as possible), got {args.rate:g}")
    for name, v in (("--start", args.start), ("--end", args.end)):
        if v is not None and v > 1e9:  # its nanoseconds must fit the 64-bit log time
            raise UserError(f"{name} must be at most 1e9 s (sim time of the recording), got {v:g}")
    if args.start is not None and args.end is not None and args.end < args.start:
        raise UserError("--end must not be before --start")
    rerun_save_path(args.rerun, inputs=((path, "the recording replayed"),))
    from aresim.nodes.common import check_key_expr
    try:
        for pat in args.topics or ():
            check_key_expr(pat, "--topics")
    except ValueError as e:
        raise UserError(str(e)) from None
    fox = foxglove_endpoint(args)
    if args.no_publish and args.rerun == "off" and fox is None:
        raise UserError("--no-publish leaves nowhere to replay to: add --rerun MODE or --foxglove")
    if args.no_publish and args.wait is not None:
        raise UserError("--wait waits for Zenoh subscribers, and --no-publish publishes nothing: drop one")
    if args.rerun == "off" and args.rerun_hz is not None:
        raise UserError("--rerun-hz is the Rerun logging rate: give --rerun MODE too")
    if args.loop and args.rerun.startswith("save:"):
        raise UserError("--loop replays until SIGINT, and --rerun save:PATH would grow without end: drop one")
    args.wait = 2.0 if args.wait is None else args.wait
    args.rerun_hz = 30.0 if args.rerun_hz is None else args.rerun_hz
    rep = info(path)
    refused = collections.Counter()
    msgs = selection(path, args.topics, args.start, args.end, refused)
    if not msgs:
        if not rep["scan"].messages:
            say_read("replay", path, rep["scan"], rep["complete"])  # the error of a file with nothing readable
        if refused:
            per = ", ".join(f"{t} {k:,}" for t, k in sorted(refused.items()))
            raise UserError(f"{path}: the contract refuses the payload of every message selected ({per})")
        if args.start is None and args.end is None and not args.topics:
            raise UserError(f"{path} holds no message of the contract's data topics to replay")
        raise UserError("no message in the selection (--start/--end/--topics)")
    say_read("replay", path, rep["scan"], rep["complete"], refused)
    logger = None
    viewer = None
    if args.rerun != "off":
        from aresim.recording.rerun_log import (
            RerunLogger,
            parse_mode,
            recorded_run,
            start_rerun,
        )
        try:
            parse_mode(args.rerun)
        except ValueError as e:
            raise UserError(str(e)) from None
        try:
            viewer = start_rerun(args.rerun, app_id="aresim-replay")
        except (RuntimeError, OSError) as e:
            raise UserError(str(e)) from None
        live = parse_mode(args.rerun)[0] != "save"
        logger = RerunLogger(viewer.rec, hz=args.rerun_hz, live=live,
                             **recorded_run(args.file))
        logger.setup()
        if viewer.url:
            print(f"aresim replay: Rerun web viewer at {viewer.url}", file=sys.stderr)
    server = None
    if fox is not None:
        from aresim.recording.foxglove_live import FoxgloveServer
        from aresim.recording.rerun_log import recorded_vehicle
        from aresim.recording.vehicle_scene import vehicle_numbers
        try:
            server = FoxgloveServer(*fox, earth=vehicle_numbers(recorded_vehicle(args.file)))
        except (RuntimeError, OSError, ValueError) as e:
            raise UserError(f"--foxglove: {e}") from None
        print(f"aresim replay: Foxglove at {server.url()}", file=sys.stderr)
    session = None
    if not args.no_publish:
        from aresim.nodes.recorder import open_session
        try:
            session = open_session(args.connect, args.listen)
        except ValueError as e:
            raise UserError(str(e)) from None
    stop = threading.Event()
    from aresim.nodes.common import stop_on_signals
    restore = stop_on_signals(stop)
    try:
        res = replay(path, session, rate=args.rate, max_speed=args.max, start_s=args.start, end_s=args.end,
                     loop=args.loop, topics=args.topics, logger=logger, progress=True if args.progress else False,
                     stop=stop, wait_s=args.wait if session is not None else 0.0, msgs=msgs,
                     sink=None if server is None else
                     (lambda m: server.publish(m.topic, m.data, m.publish_time)))
    finally:
        restore()
        if session is not None:
            session.close()
        if viewer is not None:
            logger.finish()  # the last state's series row
            viewer.close()
        if server is not None:
            server.close()
    if res["published"] == 0 and not stop.is_set():
        raise UserError("no message in the selection (--start/--end/--topics)")
    if res.get("matched") is False:
        print("aresim replay: warning: not every topic had a subscriber when replay started", file=sys.stderr)
    verb = "replayed" if args.no_publish else "published"
    print(f"aresim replay: {verb} {res['published']} messages on {len(res['per_topic'])} topics in "
          f"{res['wall_s']:.2f} s ({res['loops']} pass{'es' if res['loops'] != 1 else ''})", file=sys.stderr)
    return 0
