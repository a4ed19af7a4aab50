"""The launcher's side of the launch protocol on Zenoh: the sessions of the run, and what the
launcher hears (liveliness tokens, status heartbeats, the nodes' final reports, in realtime every
data message's stamps) and says (start, stop) on ``aresctl/<run id>/...``."""
import json
import threading
import time

DATA_KEYS = ("ares/vehicle/state", "ares/sensors/imu", "ares/guidance/command", "ares/control/command")


def session_specs(spec, children):
    """(the launcher's session spec, {node name: its session spec}) of a checked LaunchSpec.
    ``lowlatency`` applies to the nodes' sessions only: a link is low-latency when both ends ask for
    it, and such a link cannot fragment, so the launcher keeps the normal transport for the start
    message and the nodes' reports (a realtime report is larger than one batch)."""
    s = spec
    sec = {"security": s.security} if s.security else {}
    if s.router is not None:
        mine = {"mode": "router", "listen": s.router["listen"], "lowlatency": False, **sec}
        nodes = {}
        for c in children:
            ns = {"mode": s.zenoh_mode, "connect": c.spec.connect or s.router["connect"],
                  "lowlatency": s.lowlatency, **sec}
            if s.zenoh_mode == "peer":
                ns["listen"] = []
            nodes[c.name] = ns
        return mine, nodes
    from aresim.launch.security import uses_tls
    scheme = "tls" if s.security and uses_tls(s.security) else "tcp"
    eps = [f"{scheme}/{s.host}:{s.base_port + i}" for i in range(len(children) + 1)]
    mine = {"mode": "peer", "listen": [eps[0]], "lowlatency": False, **sec}
    nodes = {c.name: {"mode": "peer", "listen": [eps[c.index]], "connect": c.spec.connect or eps[:c.index],
                      "lowlatency": s.lowlatency, **sec} for c in children}
    return mine, nodes


def announce(spec, mine, nodes):
    """Put the run's loopback endpoints in the tools' registry (aresim.nodes.discovery), so that
    ``aresim record``, ``topic``, ``view`` and ``replay`` started with no endpoint find it."""
    from aresim.nodes import discovery
    from aresim.argtypes import is_loopback_endpoint
    if spec.security:  # a secured run: the tools need its credentials, named explicitly
        return
    eps = [ep for s in [mine, *nodes.values()] for ep in s.get("listen", [])]
    eps = [ep for ep in eps if ep.startswith("tcp/") and is_loopback_endpoint(ep)]
    if eps:
        discovery.register(eps)


class ControlPlane:
    """The launcher's Zenoh session and what it has heard, guarded by ``lock`` (Zenoh's threads
    write, the launcher's loop reads)."""

    def __init__(self, run_id):
        self.run_id = run_id
        self.lock = threading.Lock()
        self.alive = set()
        self.lost = []           # (monotonic time, node) of every token that went while not stopping
        self.status = {}         # name -> (monotonic rx, decoded status)
        self.pids = {}           # name -> set of pids seen in status
        self.done = {}           # name -> final report
        self.monitor = {}        # topic -> list of (stamp_ns, frame, rx_ns) in realtime
        self.monitor_rejected = {}
        self.last_state = None   # newest ares/vehicle/state payload, kept when a node may restart
        self.stopping = False
        self.session = None
        self.held = []

    def key(self, *parts):
        return "/".join(("aresctl", self.run_id) + parts)

    def open(self, spec, mine, keep_state=False):
        """Open the session ``mine`` and subscribe; ``keep_state``: keep the newest vehicle state
        (a restarted dynamics resumes from it)."""
        import zenoh
        from aresim.launch.graph import published_key
        from aresim.launch.spec import LaunchError
        from aresim.nodes.common import zenoh_open
        try:
            self.session = zenoh_open(mine)
        except zenoh.ZError as e:
            raise LaunchError(f"cannot open the launcher's Zenoh session: {e}") from None
        ses = self.session
        self.held.append(ses.liveliness().declare_token(self.key("up", "launcher")))
        self.held.append(ses.liveliness().declare_subscriber(self.key("alive", "*"), self._on_alive, history=True))
        self.held.append(ses.declare_subscriber(self.key("done", "*"), self._on_done))
        self.held.append(ses.declare_subscriber("ares/*/status", self._on_status))
        if keep_state:
            self.held.append(ses.declare_subscriber(published_key(spec, "ares/vehicle/state"), self._on_state_keep))
        if spec.clock == "realtime":
            for k in DATA_KEYS:
                self.monitor[k] = []
                self.held.append(ses.declare_subscriber(published_key(spec, k), self._monitor_cb(k)))
        self._start_pub = ses.declare_publisher(self.key("start"), congestion_control=zenoh.CongestionControl.BLOCK,
                                                reliability=zenoh.Reliability.RELIABLE)

    def say_start(self, msg):
        self._start_pub.put(json.dumps(msg).encode())

    def say_stop(self):
        self.stopping = True
        try:
            self.session.put(self.key("stop"), b"{}")
        except Exception:  # noqa: BLE001  a broken session cannot stop what SIGTERM stops anyway
            pass

    def forget(self, name):
        """A node that is being restarted: its old token and status no longer count."""
        with self.lock:
            self.alive.discard(name)
            self.status.pop(name, None)

    def close(self):
        """Close the session, bounded in time (a hung close must not hang the launch)."""
        if self.session is None:
            return
        from aresim.nodes.common import close_quietly, run_bounded
        run_bounded(lambda: close_quietly(self.session), 2.0)

    def _on_alive(self, sample):
        import zenoh
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self.lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
            elif name in self.alive:
                self.alive.discard(name)
                if not self.stopping:
                    self.lost.append((time.monotonic(), name))

    def _on_state_keep(self, sample):
        self.last_state = sample.payload.to_bytes()

    def _on_done(self, sample):
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        try:
            rep = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        with self.lock:
            self.done[name] = rep
            self.done[name]["_rx"] = time.monotonic()

    def _on_status(self, sample):
        from aresim.messages.types import STATUS, MessageError, decode
        key = str(sample.key_expr)
        try:
            m = decode(STATUS, sample.payload.to_bytes(), key)
        except MessageError:
            return
        name = key.split("/")[1]
        with self.lock:
            self.status[name] = (time.monotonic(), m)
            self.pids.setdefault(name, set()).add(m["pid"])

    def _monitor_cb(self, key):
        """Realtime: note (publish stamp, frame, receipt) of every well-formed message of a channel."""
        from aresim.messages.types import MessageError, parse, type_for_key
        buf = self.monitor[key]
        mt = type_for_key(key)

        def cb(sample):
            rx = time.time_ns()
            try:
                m = parse(mt, sample.payload.to_bytes(), key)
            except MessageError:
                self.monitor_rejected[key] = self.monitor_rejected.get(key, 0) + 1
                return
            buf.append((m.stamp_ns, m.frame, rx))
        return cb
