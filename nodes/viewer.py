"""Viewer node: subscribes ``ares/**`` on Zenoh and logs to Rerun (``aresim.recording.rerun_log``).

It never slows the loop: the Zenoh callback keeps at most ``--hz`` messages per topic and second of
sim time (30 by default; a cheap header read, no JSON parse) and appends them to a bounded queue
that drops its oldest entry when full; a logging thread decodes and logs. Publishers are never
blocked.

Modes (``--rerun``): ``serve`` (a web viewer on 127.0.0.1, its URL printed on stderr),
``spawn`` (a native viewer; needs a display), ``save:PATH`` (an .rrd file), ``off``.

The launcher starts it as ``python -m aresim.nodes.viewer`` with ``viewer_node_args(mode)``.
"""
import collections
import os
import sys
import threading
from pathlib import Path

from aresim.argtypes import Parser, port, positive
from aresim.nodes.common import stop_on_signals

MODULE = "aresim.nodes.viewer"
INPUTS, OUTPUTS = ("ares/**",), ()  # the node's graph (launch/graph.py): it shows what there is
DEFAULT_HZ = 30.0
QUEUE_LEN = 512


def viewer_node_args(mode="serve", hz=DEFAULT_HZ, web_port=None, grpc_port=None):
    """Arguments of ``python -m aresim.nodes.viewer`` (the launcher adds its Zenoh endpoint options)."""
    args = ["--rerun", str(mode), "--hz", f"{hz:g}"]
    if web_port:
        args += ["--web-port", str(web_port)]
    if grpc_port:
        args += ["--grpc-port", str(grpc_port)]
    return args


class LiveViewer:
    def __init__(self, session, logger, topics=("ares/**",), hz=DEFAULT_HZ, queue_len=QUEUE_LEN):
        self.logger = logger
        self.topics = logger.TOPICS
        self.period = 1.0 / hz if hz > 0 else 0.0
        self._q = collections.deque(maxlen=queue_len)
        self._slot = {}
        self.received = 0
        self.queued = 0
        self.dropped = 0
        self.logged = 0
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._run, name="rerun-log", daemon=True)
        self._thread.start()
        self._subs = [session.declare_subscriber(t, self._on_sample) for t in topics]

    def _on_sample(self, sample):
        from aresim.messages.types import MessageError, decode, type_for_key
        if self._stop.is_set():  # closing: the subscribers are not undeclared, their samples are dropped
            return
        self.received += 1
        key = str(sample.key_expr)
        mt = type_for_key(key)
        if key not in self.topics or mt is None:
            return
        try:
            msg = decode(mt, sample.payload.to_bytes(), key)
        except MessageError:
            return
        if key not in ("ares/guidance/command", "ares/vehicle/condition") and self.period:
            slot = int(msg["t_s"] // self.period)
            if self._slot.get(key) == slot:
                return
            self._slot[key] = slot
        if len(self._q) == self._q.maxlen:
            self.dropped += 1
        self._q.append((key, msg))
        self.queued += 1
        self._wake.set()

    def _run(self):
        while not self._stop.is_set() or self._q:
            try:
                key, msg = self._q.popleft()
            except IndexError:
                self._wake.wait(0.05)
                self._wake.clear()
                continue
            try:
                self.logger.log(key, msg)
                self.logged += 1
            except Exception as e:  # noqa: BLE001  a viewer problem must not stop the node
                print(f"viewer: rerun log failed: {e}", file=sys.stderr)

    def close(self):
        self._stop.set()  # no undeclare (see nodes/recorder.py Recorder.close): the session takes them
        self._wake.set()
        self._thread.join(timeout=10)


def build_parser(p=None):
    from aresim.nodes.recorder import add_zenoh_args
    p = p or Parser(prog="python -m aresim.nodes.viewer", description=__doc__.split("\n")[0])
    p.add_argument("--rerun", default="serve", metavar="MODE", help="spawn, serve, save:PATH or off (default serve)")
    p.add_argument("--hz", type=positive, default=DEFAULT_HZ, help="messages per topic per second of sim time (30)")
    p.add_argument("--topics", nargs="+", default=["ares/**"], metavar="PATTERN")
    p.add_argument("--duration", type=positive, default=None, help="stop after this many seconds (wall)")
    p.add_argument("--web-port", type=port, default=None, help="web viewer HTTP port (serve; default: free port)")
    p.add_argument("--grpc-port", type=port, default=None, help="Rerun gRPC proxy port (serve/spawn; default: free)")
    p.add_argument("--keep-serving", action="store_true",
                   help="on exit leave the served web viewer running (serve mode)")
    add_zenoh_args(p)
    return p


def launched_faults():
    """The fault plan of the node set this viewer runs in (the launcher's ``$ARESIM_FAULT_PLAN``,
    else its launch file's ``[[fault]]`` tables); {} standalone."""
    from aresim.recording.fault_lane import PLAN_ENV, plan_from_json, plan_from_launch_text
    if os.environ.get(PLAN_ENV):
        return plan_from_json(os.environ[PLAN_ENV])
    launch_file = os.environ.get("ARESIM_LAUNCH_FILE")
    try:
        return plan_from_launch_text(Path(launch_file).read_text()) if launch_file else {}
    except (OSError, UnicodeDecodeError):
        return {}


def run(args):
    from aresim.nodes.recorder import open_session, serve_as_sink
    from aresim.recording.rerun_log import RerunLogger, parse_mode, start_rerun
    live_sink = parse_mode(args.rerun)[0] in ("serve", "spawn")
    stop = threading.Event()
    restore = stop_on_signals(stop)
    session = open_session(args.connect, args.listen)  # first: a refused endpoint leaves no viewer behind
    viewer = start_rerun(args.rerun, app_id="aresim", grpc_port=args.grpc_port, web_port=args.web_port)
    if viewer.url:
        print(f"viewer: Rerun web viewer at {viewer.url}", file=sys.stderr, flush=True)
    vehicle = os.environ.get("ARESIM_VEHICLE")  # the run's vehicle file, set by the launcher
    logger = RerunLogger(viewer.rec, hz=0.0,  # the node rate-limits before the queue
                         vehicle_toml=Path(vehicle).read_bytes() if vehicle else None, faults=launched_faults(),
                         live=live_sink)
    logger.setup()
    live = LiveViewer(session, logger, args.topics, args.hz)
    try:
        serve_as_sink(session, "viewer", stop, args.duration, live.close)
        logger.finish()  # the logging thread is done: the last state's series row
    finally:
        viewer.close(keep_serving=args.keep_serving)
        restore()
    print(f"viewer: received {live.received}, logged {live.logged}, dropped {live.dropped}", file=sys.stderr)
    return {"received": live.received, "logged": live.logged, "dropped": live.dropped, "url": viewer.url}


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        run(args)
    except (ValueError, RuntimeError, OSError) as e:
        print(f"viewer: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
