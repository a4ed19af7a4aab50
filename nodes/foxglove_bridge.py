"""Foxglove bridge node: subscribes ``ares/**`` on Zenoh and serves it live to Foxglove over its
WebSocket protocol (``aresim.recording.foxglove_live``: foxglove-sdk's server, on 127.0.0.1 unless
``--bind`` names another address), with the vehicle transform the recorder would write.

The Zenoh callback decodes the header for the sim time (the log time Foxglove plots against, as in
a recording) and hands the bytes to the server, which queues per client and drops the oldest for a
slow one: a publisher is never blocked.

The launcher starts it as ``python -m aresim.nodes.foxglove_bridge`` (``aresim launch --foxglove``).
"""
import os
import sys
import threading
import time

from aresim.argtypes import Parser, port, positive
from aresim.nodes.common import stop_on_signals

MODULE = "aresim.nodes.foxglove_bridge"
INPUTS, OUTPUTS = ("ares/**",), ()


def bridge_node_args(port_=None, bind=None):
    args = []
    if port_ is not None:
        args += ["--port", str(port_)]
    if bind:
        args += ["--bind", bind]
    return args


class Bridge:
    def __init__(self, session, server, topics=("ares/**",)):
        self.server = server
        self.received = 0
        self.rejected = 0
        self._last_rx = 0.0
        self._stop = threading.Event()
        self._subs = [session.declare_subscriber(t, self._on_sample) for t in topics]

    def _on_sample(self, sample):
        from aresim.messages.types import MessageError, decode, type_for_key
        if self._stop.is_set():
            return
        key = str(sample.key_expr)
        mt = type_for_key(key)
        if mt is None:
            return
        payload = sample.payload.to_bytes()
        try:
            msg = decode(mt, payload, key)
        except MessageError:
            self.rejected += 1
            return
        self.received += 1
        self._last_rx = time.monotonic()
        self.server.publish(key, payload, round(msg["t_s"] * 1e9), state=msg)

    def close(self, quiet_s=0.2, max_s=2.0):
        """Stop forwarding once the stream has been quiet for quiet_s (at most max_s): the stop can
        overtake the flight's last messages, which are still on their way through Zenoh."""
        t_end = time.monotonic() + max_s
        while time.monotonic() < t_end and time.monotonic() - self._last_rx < quiet_s:
            time.sleep(0.02)
        self._stop.set()


def build_parser(p=None):
    from aresim.nodes.recorder import add_zenoh_args
    from aresim.recording.foxglove_live import DEFAULT_PORT, LOOPBACK
    p = p or Parser(prog="python -m aresim.nodes.foxglove_bridge",
                                     description=__doc__.split("\n")[0])
    p.add_argument("--port", type=port, default=DEFAULT_PORT, help=f"WebSocket port (default {DEFAULT_PORT})")
    p.add_argument("--bind", default=LOOPBACK, metavar="ADDRESS",
                   help="address to listen on (default 127.0.0.1; another one serves the stream unauthenticated)")
    p.add_argument("--duration", type=positive, default=None, help="stop after this many seconds (wall)")
    add_zenoh_args(p)
    return p


def run(args):
    from aresim.nodes.recorder import open_session, serve_as_sink
    from aresim.recording.foxglove_live import FoxgloveServer
    from aresim.recording.vehicle_scene import vehicle_numbers
    vehicle = os.environ.get("ARESIM_VEHICLE")  # the run's vehicle file, set by the launcher
    earth = vehicle_numbers(open(vehicle, "rb").read() if vehicle else None)
    stop = threading.Event()
    restore = stop_on_signals(stop)
    # the run's nodes (set by the launcher): their status channels exist before their first status
    peers = [p for p in os.environ.get("ARESIM_PEERS", "").split(",") if p and p != "launcher"]
    server = FoxgloveServer(args.bind, args.port, earth=earth, topics=[f"ares/{p}/status" for p in peers])
    print(f"foxglove: serving {server.url()} (foxglove.sdk.v1)", file=sys.stderr, flush=True)
    session = open_session(args.connect, args.listen)
    bridge = Bridge(session, server)
    try:
        serve_as_sink(session, "foxglove", stop, args.duration, bridge.close)
    finally:
        server.close()
        restore()
    print(f"foxglove: received {bridge.received}, rejected {bridge.rejected}, sent {sum(server.sent.values())}",
          file=sys.stderr)
    return 0


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except (ValueError, RuntimeError, OSError) as e:
        print(f"foxglove: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
