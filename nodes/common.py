"""What every node process shares: the Zenoh session, the launch protocol, the status heartbeat, the
orphan guard and the two clocks. Messages go through the contract's one codec
(``aresim.messages.types``).

A node is a thin loop around the pure step functions of ``aresim``; this module is the loop.

Launch protocol (keys under ``aresctl/<run id>/``, never recorded: the recorders take ``ares/**``):

- ``up/<name>``     liveliness token, declared as soon as the session is open (connectivity);
- ``alive/<name>``  liveliness token, declared once the node has warmed up (numba compiled), declared
                    its publishers and subscribers, and seen the ``up`` token of every process of the
                    run, so that every link of the mesh exists before the clock starts;
- ``start``         put by the launcher once every node is alive: ``{"t0_ns", "duration_s", "clock"}``;
- ``done/<name>``   put by a node after its last frame, with its report (counts, timing, latency);
- ``stop``          put by the launcher: nodes leave (SIGTERM does the same).

Every node publishes ``ares/<name>/status`` at ``ARESIM_STATUS_HZ`` (10 Hz under the launcher) from
its own thread: the launcher's heartbeat. The launch context comes from the environment
(``ARESIM_*``, set by ``aresim.launch.launcher``), node options from the command line.
"""
import ctypes
import gc
import json
import math
import os
import signal
import sys
import threading
import time

import numpy as np

from aresim.argtypes import check_endpoint
from aresim.messages import from_model
from aresim.messages.types import STATUS, MessageError, decode, encode

CTRL = "aresctl"
CLOCKS = ("lockstep", "realtime")
PR_SET_PDEATHSIG = 1
DEFAULT_STATUS_HZ = 10.0
LOG_INTERVAL_S = 1.0


def say(name, text):
    print(f"[{name}] {text}", file=sys.stderr, flush=True)


# --- signals ------------------------------------------------------------------------------------------

def stop_on_signals(event, signals=(signal.SIGINT, signal.SIGTERM), also=None):
    """Set ``event`` on SIGINT/SIGTERM; returns a function that restores the previous handlers.

    ``Event.set`` takes the event's lock, and a Python signal handler runs in the main thread between
    two bytecodes, possibly while that thread holds the same lock inside ``Event.wait``: set from the
    handler, the event deadlocks the process (seen: a recorder that never left after its launcher's
    death, with two SIGTERMs in a row). So the handler only writes a byte to a pipe, and a thread
    sets the event. The first signal is the one that counts: the handler then ignores the rest, which
    would otherwise interrupt the shutdown it started (a storm of them nests handlers until Python's
    recursion limit). ``also``, if given, is called in the handler (it must take no lock)."""
    r, w = os.pipe()

    def ignore(signum, _frame):  # (not SIG_IGN: a signal already in flight would raise "ignored due to race")
        pass

    def handler(signum, _frame):
        for s in signals:
            signal.signal(s, ignore)
        try:
            os.write(w, b"\0")
        except OSError:
            pass
        if also is not None:
            also()

    def watch():
        while True:
            try:
                if not os.read(r, 64):
                    return
            except OSError:
                return
            event.set()

    threading.Thread(target=watch, name="signals", daemon=True).start()
    old = {s: signal.signal(s, handler) for s in signals}

    def restore():
        for s, h in old.items():
            signal.signal(s, h)
    return restore


# --- orphan guard ------------------------------------------------------------------------------------

def parent_guard(sig=signal.SIGKILL):
    """Die with the launcher: PR_SET_PDEATHSIG, then check the parent did not die before that.

    Uses ARESIM_PARENT_PID (set by the launcher for local children). Returns True when armed.
    """
    want = os.environ.get("ARESIM_PARENT_PID")
    if not want or not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    except (OSError, AttributeError):
        return False
    if os.getppid() != int(want):  # the launcher died before the prctl: we are an orphan already
        os._exit(3)
    return True


# --- Zenoh ----------------------------------------------------------------------------------------------

def session_config_dict(spec):
    """The Zenoh configuration (a dict, JSON5-compatible) of a session spec.

    spec: {"mode": "peer"|"client"|"router", "listen": [...], "connect": [...], "lowlatency": bool,
    "gossip": bool, "security": a checked [zenoh.security] table (launch/security.py)}. Multicast scouting is always off: every link is an explicit endpoint.
    """
    mode = spec.get("mode", "peer")
    conf = {
        "mode": mode,
        "scouting": {"multicast": {"enabled": False}, "delay": 0,
                     "gossip": {"enabled": bool(spec.get("gossip", False))}},
        "listen": {"endpoints": list(spec.get("listen", []))},
        "connect": {"endpoints": list(spec.get("connect", [])),
                    "retry": {"period_init_ms": 50, "period_max_ms": 500, "period_increase_factor": 1.5}},
    }
    # peers start in any order: a connect endpoint not yet listening is retried in the background
    # (every 50 ms at first); never set connect.timeout_ms to 0, which disables the retries
    if spec.get("lowlatency", False):
        conf["transport"] = {"unicast": {"lowlatency": True, "qos": {"enabled": False}}}
    if spec.get("security"):  # [zenoh.security] of the launch file: user/password, TLS, mTLS
        from aresim.launch.security import apply_security
        apply_security(conf, spec["security"], {"router": "router", "client": "node"}.get(mode, "peer"))
    return conf


def check_key_expr(pattern, what="topic"):
    """ValueError naming ``what`` when Zenoh refuses a key expression (checked before anything is
    opened, so that a refused pattern leaves no half-made file or session behind)."""
    import zenoh
    try:
        zenoh.KeyExpr(pattern)
    except Exception as e:  # noqa: BLE001  zenoh.ZError
        reason = str(e).split(" at /")[0]
        raise ValueError(f"{what}: {pattern!r} is not a valid Zenoh key expression ({reason})") from None


# Zenoh's receive, accept, network and application runtimes (five worker threads by default) handed
# over to one pool of one thread. Each node has a couple of links and one main thread that waits on
# them; with one worker a sample wakes one thread instead of a second that then looks for work to
# steal, which costs CPU on a 2-core machine running five such processes. The send runtime keeps its
# own thread: a put that blocks on a full queue (blocking congestion control) must be drained while
# a subscriber callback holds the receive worker waiting for a lock the putting thread holds (merged,
# the two wait on each other and a realtime run hangs). The variable is read once, when a process
# opens its first session; a ZENOH_RUNTIME set by the user is kept.
ZENOH_RUNTIME = "(app: (worker_threads: 1), rx: (handover: app), acc: (handover: app), net: (handover: app))"


def zenoh_open(spec):
    os.environ.setdefault("ZENOH_RUNTIME", ZENOH_RUNTIME)
    import zenoh
    return zenoh.open(zenoh.Config.from_json5(json.dumps(session_config_dict(spec))))


class LaunchContext:
    """The run as the launcher describes it in the environment (or a standalone default)."""

    def __init__(self, env=None):
        env = os.environ if env is None else env
        self.launched = "ARESIM_RUN_ID" in env
        self.run_id = env.get("ARESIM_RUN_ID", "standalone")
        self.name = env.get("ARESIM_NODE", "")
        self.clock = env.get("ARESIM_CLOCK", "lockstep")
        self.peers = [p for p in env.get("ARESIM_PEERS", "").split(",") if p]
        spec = env.get("ARESIM_ZENOH")
        self.zenoh = json.loads(spec) if spec else {"mode": "peer", "listen": ["tcp/127.0.0.1:0"]}
        self.status_hz = float(env.get("ARESIM_STATUS_HZ", DEFAULT_STATUS_HZ))
        self.vehicle = env.get("ARESIM_VEHICLE") or None
        self.wind = env.get("ARESIM_WIND", "none")
        self.controller = env.get("ARESIM_CONTROLLER") or None
        self.sensor_noise = env.get("ARESIM_SENSOR_NOISE", "0") == "1"
        self.noise_seed = int(env.get("ARESIM_NOISE_SEED", "1"))
        # the launch file's remaps: this node's (a topic its module names -> its key in the run), and
        # the message type of every remapped key of the run, for whoever receives them
        self.remap = json.loads(env.get("ARESIM_REMAP") or "{}")
        topics = json.loads(env.get("ARESIM_TOPICS") or "{}")
        if topics:
            from aresim.messages.types import use_topics
            use_topics(topics)

    def topic(self, key):
        """The key a topic the node's module names takes in this run."""
        return self.remap.get(key, key)

    def key(self, *parts):
        return "/".join((CTRL, self.run_id) + parts)


_held = []  # tokens of sessions opened by open_session, kept alive with the process

from aresim.nodes.faults import from_env as _faults_from_env  # noqa: E402

FAULTS = _faults_from_env()  # injected faults of this process (ARESIM_FAULTS), None when there are none


def open_session(connect=(), listen=(), name=None):
    """A Zenoh session for a process of the node set (the hook ``aresim.nodes.recorder`` looks for).

    Under the launcher the launch context decides the endpoints (the arguments are ignored), the
    orphan guard is armed (SIGTERM, so that a recorder can finish its file), the ``up`` token is
    declared and the call returns once every process of the run is reachable. Standalone: a peer on
    loopback (any other endpoint is refused) with multicast scouting off; it announces where it
    listens in the registry of ``aresim.nodes.discovery`` and, given no endpoint at all, connects to
    every node set and tool announced there.
    """
    ctx = LaunchContext()
    if not ctx.launched:  # gossip on: a tool attached to one peer learns of the others
        from aresim.nodes import discovery
        for ep in list(connect) + list(listen):
            check_endpoint(ep)
        if not connect and not listen:
            connect, listen = discovery.known_endpoints(), [discovery.free_loopback_endpoint()]
        session = zenoh_open({"mode": "peer", "connect": list(connect), "gossip": True,
                              "listen": list(listen) or ["tcp/127.0.0.1:0"]})
        if listen:
            discovery.register(listen)
        return session
    parent_guard(signal.SIGTERM)
    session = zenoh_open(ctx.zenoh)
    me = name or ctx.name
    _held.append(session.liveliness().declare_token(ctx.key("up", me)))
    wait_tokens(session, ctx.key("up"), ctx.peers, timeout_s=120.0)
    _watch_launcher(session, ctx, lambda: os.kill(os.getpid(), signal.SIGTERM))
    return session


def wait_tokens(session, prefix, names, timeout_s, stop=None):
    """Block until a liveliness token ``prefix/<name>`` exists for every name; returns the missing
    names (empty on success) after timeout_s or when the ``stop`` event is set."""
    import zenoh
    seen = set()
    cv = threading.Condition()

    def on_token(sample):
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with cv:
            if sample.kind == zenoh.SampleKind.PUT:
                seen.add(name)
            cv.notify_all()

    sub = session.liveliness().declare_subscriber(prefix + "/*", on_token, history=True)
    end = time.monotonic() + timeout_s
    try:
        with cv:
            while not set(names) <= seen:
                left = end - time.monotonic()
                if left <= 0 or (stop is not None and stop.is_set()):
                    break
                cv.wait(min(left, 0.1))
            return sorted(set(names) - seen)
    finally:
        sub.undeclare()


def _watch_launcher(session, ctx, on_lost):
    """Call on_lost when the launcher's ``up`` token disappears (a remote node's orphan guard)."""
    import zenoh
    if "launcher" not in ctx.peers:
        return None
    seen = threading.Event()

    def on_token(sample):
        if sample.kind == zenoh.SampleKind.PUT:
            seen.set()
        elif seen.is_set():
            on_lost()
    sub = session.liveliness().declare_subscriber(ctx.key("up", "launcher"), on_token, history=True)
    _held.append(sub)
    return sub


# --- statistics -----------------------------------------------------------------------------------------

class Samples:
    """A bounded sample buffer with percentiles (microseconds in, summary out)."""

    def __init__(self, cap=400_000):
        self.a = np.empty(cap)
        self.n = 0
        self.queued = 0  # hop latencies not taken: the message was there before the receiver asked

    def add(self, v):
        if self.n < self.a.shape[0]:
            self.a[self.n] = v
            self.n += 1

    def summary(self, scale=1.0):
        extra = {"queued": self.queued} if self.queued else {}
        if self.n == 0:
            return {"n": 0, **extra}
        a = self.a[:self.n] * scale
        return {"n": int(self.n), "p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
                "max": float(a.max()), "mean": float(a.mean()), **extra}


class RejectLog:
    """Count rejected messages per topic and print at most one line per topic per second."""

    def __init__(self, name):
        self.name = name
        self.count = {}
        self._last = {}
        self._quiet = {}

    def reject(self, topic, reason):
        self.count[topic] = self.count.get(topic, 0) + 1
        now = time.monotonic()
        if now - self._last.get(topic, -1e9) >= LOG_INTERVAL_S:
            extra = self._quiet.get(topic, 0)
            more = f" ({extra} more since the last report)" if extra else ""
            say(self.name, f"rejected a message on {topic}: {reason}; {self.count[topic]} rejected{more}")
            self._last[topic] = now
            self._quiet[topic] = 0
        else:
            self._quiet[topic] = self._quiet.get(topic, 0) + 1

    @property
    def total(self):
        return sum(self.count.values())


# --- publisher ------------------------------------------------------------------------------------------

class Publisher:
    """A data publisher: sequence numbers, wall stamps, the contract's codec; reliable, blocking congestion
    control and express (no batching) on both clocks. Zenoh's default (drop when a queue stays full
    for 1 ms) loses messages on a loaded machine; in realtime a subscriber that cannot keep up now
    costs the publisher time, which the node counts as an overrun, instead of data."""

    def __init__(self, session, mt, lockstep=True, key=None):
        import zenoh
        self.mt = mt
        self.key = key or mt.key
        self.seq = 0
        self._pub = session.declare_publisher(self.key, congestion_control=zenoh.CongestionControl.BLOCK,
                                              reliability=zenoh.Reliability.RELIABLE, express=True)

    def header(self, t_s, frame):
        h = from_model.header(t_s, frame, self.seq, time.time_ns())
        self.seq += 1
        return h

    def put(self, msg):
        if FAULTS is not None and not FAULTS.before_put():  # injected loss / latency (nodes/faults.py)
            return
        msg["stamp_ns"] = time.time_ns()  # the publish instant: encoding is not part of the hop
        self._pub.put(encode(self.mt, msg, self.key))

    def undeclare(self):
        try:
            self._pub.undeclare()
        except Exception:  # noqa: BLE001
            pass


# --- the node runtime -----------------------------------------------------------------------------------

class Stop(Exception):
    """Raised in the main thread by SIGTERM/SIGINT (and the launcher's stop): leave now."""


class Input:
    """A lockstep input read by the node's main thread: a FIFO subscriber (no callback thread, no
    hand-over), decoded in order; malformed payloads are counted, logged and skipped."""

    def __init__(self, rt, mt, key=None, capacity=4096):
        import zenoh
        self.rt = rt
        self.mt = mt
        self.topic = key or mt.key
        self.lat = rt.latency.setdefault(self.topic, Samples())
        self.ahead = {}
        self.sub = rt.session.declare_subscriber(self.topic, zenoh.handlers.FifoChannel(capacity))
        rt._subs.append(self.sub)

    def next(self):
        """The next well-formed message (blocks). Its hop latency is taken only if it was published
        while this thread waited: one published before (the guidance runs seconds ahead in lockstep)
        waited in the queue, and is counted as queued."""
        while True:
            asked = time.time_ns()
            sample = self.sub.recv()
            rx = time.time_ns()
            try:
                msg = decode(self.mt, sample.payload.to_bytes(), self.topic)
            except MessageError as e:
                self.rt.rejects.reject(self.topic, str(e).split(": ", 1)[-1])
                continue
            if msg["stamp_ns"] >= asked:
                self.lat.add((rx - msg["stamp_ns"]) * 1e-3)
            else:
                self.lat.queued += 1
            return msg

    def frame(self, k):
        """The message of frame k (blocks). Frames before k, or seen twice, are rejected; frames after
        k are held (frame k was lost: the flight stalls, and the launcher says so)."""
        m = self.ahead.pop(k, None)
        if m is not None:
            return m
        while True:
            m = self.next()
            f = m["frame"]
            if f == k:
                return m
            if f < k or f in self.ahead:
                self.rt.rejects.reject(self.topic, f"unexpected frame {f} (waiting for frame {k})")
                continue
            self.ahead[f] = m


class Runtime:
    """Session, protocol, heartbeat and clocks of one node process.

    The node logic (an object) provides: ``name``, ``rate_hz``, ``phase_s``, ``warmup()``,
    ``setup(rt)`` (declare publishers and inputs), ``configure(duration_s)`` (sets ``n_ticks``, the
    realtime ticks), ``tick(k)`` (realtime), ``finished`` (bool), ``report()`` (dict) and, in lockstep,
    either ``run_lockstep()`` (a loop in the main thread over ``Input`` s) or ``begin_lockstep()`` for a
    node driven by its callbacks. Callback handlers run in Zenoh threads under ``rt.lock``.
    """

    def __init__(self, logic, phase_s=0.0):
        self.logic = logic
        self.ctx = LaunchContext()
        self.name = self.ctx.name or logic.name
        self.clock = self.ctx.clock
        if self.clock not in CLOCKS:
            raise SystemExit(f"[{self.name}] unknown clock {self.clock!r}")
        self.lockstep = self.clock == "lockstep"
        self.phase_s = float(phase_s)
        self.lock = threading.RLock()
        self.rejects = RejectLog(self.name)
        self.latency = {}          # topic -> Samples of publish stamp -> receipt (us)
        self.cycles = 0
        self.overruns = 0
        self.t_s = 0.0
        self.frame = 0
        self.stop = threading.Event()
        self.progress = threading.Event()  # set by callback-driven logic when it has finished
        self.fatal = None
        self.started = False
        self._started_at = None    # (wall, process CPU) when the start message came
        self.pending = []
        self._subs = []
        self._pubs = []
        self._tokens = []
        self.session = None
        self._start = None
        self._start_ev = threading.Event()

    # setup
    @staticmethod
    def _raise_stop():
        raise Stop()  # in the main thread, where signal handlers run: leave whatever it was doing

    def open(self):
        parent_guard(signal.SIGKILL)
        self.rt_sched = realtime_scheduling(os.environ.get("ARESIM_RT_PRIORITY"), self.name)
        stop_on_signals(self.stop, also=self._raise_stop)
        self.session = zenoh_open(self.ctx.zenoh)
        self._tokens.append(self.session.liveliness().declare_token(self.ctx.key("up", self.name)))
        self._status_pub = self.session.declare_publisher(f"ares/{self.name}/status")
        self._status_seq = 0
        self._ctrl_subs = [
            self.session.declare_subscriber(self.ctx.key("start"), self._on_start),
            self.session.declare_subscriber(self.ctx.key("stop"), lambda s: self._kill_self()),
        ]
        _watch_launcher(self.session, self.ctx, self._kill_self)

    def _kill_self(self):
        self.stop.set()
        os.kill(os.getpid(), signal.SIGTERM)  # the handler raises Stop in the main thread

    def publisher(self, mt, key=None):
        p = Publisher(self.session, mt, self.lockstep, self.ctx.topic(key or mt.key))
        self._pubs.append(p)
        return p

    def input(self, mt, key=None):
        """A lockstep input read in the main thread (see ``Input``)."""
        return Input(self, mt, self.ctx.topic(key or mt.key))

    def consume(self, mt, handler):
        """An input of the node on either clock: lockstep, an ``Input`` read frame by frame in the
        main thread (returned); realtime, a subscription calling handler(msg) (returns None)."""
        if self.lockstep:
            return self.input(mt)
        self.subscribe(mt, handler)
        return None

    def subscribe(self, mt, handler, key=None):
        """Decode every sample of mt's key and call handler(msg) under the lock (in a Zenoh callback
        thread); malformed payloads are counted and logged (rate-limited), never raised."""
        import zenoh
        topic = self.ctx.topic(key or mt.key)
        wild = "*" in topic
        lat = self.latency.setdefault(topic, Samples())
        lock = self.lock
        rejects = self.rejects

        def on_sample(sample):
            rx = time.time_ns()
            where = str(sample.key_expr) if wild else topic
            try:
                msg = decode(mt, sample.payload.to_bytes(), where)
            except MessageError as e:
                with lock:
                    rejects.reject(where, str(e).split(": ", 1)[-1])
                return
            lat.add((rx - msg["stamp_ns"]) * 1e-3)
            msg["_rx_ns"] = rx
            with lock:
                if self.fatal is not None:
                    return
                if not self.started:  # data can overtake the start message (another link)
                    self.pending.append((handler, msg))
                    return
                try:
                    handler(msg)
                except MessageError as e:
                    rejects.reject(where, str(e).split(": ", 1)[-1])
                except Exception as e:  # noqa: BLE001  a bug: report and leave with an error
                    import traceback
                    traceback.print_exc()
                    self.fatal = e
                    self._kill_self()

        self._subs.append(self.session.declare_subscriber(topic, zenoh.handlers.Callback(on_sample)))

    def _on_start(self, sample):
        """Configure the logic, begin a callback-driven lockstep node, replay the inputs that came
        before the start message."""
        try:
            start = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        with self.lock:
            if self.started:
                return
            self._started_at = (time.perf_counter(), time.process_time())
            try:
                self.logic.configure(start.get("duration_s"))
                if start.get("resume") and hasattr(self.logic, "resume"):  # a restart in mid-flight
                    self.logic.resume(start["resume"])
                self._start = start
                self.started = True
                if self.lockstep and not hasattr(self.logic, "run_lockstep"):
                    self.logic.begin_lockstep()
                for handler, msg in self.pending:
                    handler(msg)
            except Exception as e:  # noqa: BLE001
                import traceback
                traceback.print_exc()
                self.fatal = e
                self.stop.set()
            self.pending = []
        self._start_ev.set()

    # status
    def _status_loop(self):
        period = 1.0 / max(self.ctx.status_hz, 1.0)
        nxt = time.monotonic()
        while not self.stop.is_set():
            self.publish_status()
            nxt += period
            self.stop.wait(max(0.0, nxt - time.monotonic()))

    def publish_status(self):
        msg = from_model.header(self.t_s, self.frame, self._status_seq, time.time_ns())
        msg.update({"node": self.name, "pid": os.getpid(), "rate_hz": float(self.logic.rate_hz),
                    "cycles": int(self.cycles), "overruns": int(self.overruns), "rejected": int(self.rejects.total)})
        self._status_seq += 1
        try:
            self._status_pub.put(encode(STATUS, msg))
        except Exception:  # noqa: BLE001  best effort
            pass

    # the run
    def run(self):
        """Warm up, join, fly on the launcher's clock, report, leave. Returns the exit status."""
        t = time.perf_counter()
        self.logic.warmup()
        warm = time.perf_counter() - t
        self.open()
        self.logic.setup(self)
        threading.Thread(target=self._status_loop, name="status", daemon=True).start()
        missing = wait_tokens(self.session, self.ctx.key("up"), self.ctx.peers, 300.0, self.stop)
        if missing:
            say(self.name, f"peers never came up: {', '.join(missing)}")
            return 1
        self._tokens.append(self.session.liveliness().declare_token(self.ctx.key("alive", self.name)))
        if self.ctx.launched:
            say(self.name, f"alive (pid {os.getpid()}, warm-up {warm:.1f} s, clock {self.clock})")
        while not self._start_ev.wait(0.1):
            pass
        if self.fatal is not None:
            return 1
        # what exists now (modules, numba, the vehicle) lives as long as the process: keep the
        # cyclic collector off it, and let it run rarely (the per-frame garbage has no cycles)
        gc.collect()
        gc.freeze()
        # from the start message on: a callback-driven lockstep node (guidance) publishes from its handler
        t_wall, cpu0 = self._started_at or (time.perf_counter(), time.process_time())
        tcpu0 = time.thread_time()
        prof = None
        if os.environ.get("ARESIM_PROFILE"):  # a directory: <node>.prof (cProfile of the flight)
            import cProfile
            prof = cProfile.Profile()
            prof.enable()
        if self.lockstep and hasattr(self.logic, "run_lockstep"):
            self.logic.run_lockstep()
        elif self.lockstep:
            while not (self.logic.finished or self.fatal is not None):
                self.progress.wait(0.05)
        else:
            boost_this_thread(self.rt_sched)
            self._realtime(int(self._start["t0_ns"]))
        wall = time.perf_counter() - t_wall
        cpu = time.process_time() - cpu0
        main_cpu = time.thread_time() - tcpu0
        if prof is not None:
            prof.disable()
            prof.dump_stats(os.path.join(os.environ["ARESIM_PROFILE"], f"{self.name}.prof"))
        if self.fatal is not None or not self.logic.finished:
            return 1
        rep = {"node": self.name, "pid": os.getpid(), "clock": self.clock, "wall_s": wall,
               "rate_hz": float(self.logic.rate_hz), "cpu_s": cpu, "main_thread_cpu_s": main_cpu,
               "cycles": self.cycles, "overruns": self.overruns, "rejected": dict(self.rejects.count),
               "published": {p.key: p.seq for p in self._pubs}, "netns": _netns(),
               "hop_latency_us": {k: v.summary() for k, v in self.latency.items()}}
        if not self.lockstep:
            rep["first_tick"] = self.first_tick
            rep["sched"] = self.rt_sched
            rep["overrun_deadlines_mono_ns"] = self.overrun_deadlines
            rep["wake_late_us"] = self.wake_late_us
            rep["busy_us"] = self.busy_us
            if self.input_wait_us is not None:
                rep["input_wait_us"] = self.input_wait_us
        rep.update(self.logic.report())
        self.publish_status()
        self.session.put(self.ctx.key("done", self.name), json.dumps(rep).encode())
        while True:  # until the launcher stops us (Stop)
            time.sleep(1.0)

    def _realtime(self, t0_ns):
        """Absolute deadlines t0 + k / rate + phase on the monotonic clock: no drift."""
        period_ns = round(1e9 / self.logic.rate_hz)
        mono0 = time.monotonic_ns() + (t0_ns - time.time_ns()) + round(self.phase_s * 1e9)
        late = Samples()
        busy = Samples()
        waited = Samples()
        # a node may wait (outside the lock, bounded) for the input of the frame it is about to compute
        await_inputs = getattr(self.logic, "await_inputs", None)
        n = self.logic.n_ticks
        # ticks already in the past (a node restarted in mid-flight): join at the next one
        k = max(0, -(-(time.monotonic_ns() - mono0) // period_ns))
        self.first_tick = k
        self.overrun_deadlines = []  # monotonic ns (one clock for every process: the timing report matches them)
        while k < n:
            deadline = mono0 + k * period_ns
            now = time.monotonic_ns()
            if deadline > now:
                time.sleep((deadline - now) * 1e-9)
            woke = time.monotonic_ns()
            late.add((woke - deadline) * 1e-3)
            if await_inputs is not None:
                await_inputs(k, deadline + period_ns)
                got = time.monotonic_ns()
                waited.add((got - woke) * 1e-3)
                woke = got  # compute time counts from the input's arrival
            with self.lock:
                if self.fatal is not None:
                    return
                self.logic.tick(k)
                if FAULTS is not None:
                    FAULTS.compute()  # injected compute time (nodes/faults.py)
            done = time.monotonic_ns()
            busy.add((done - woke) * 1e-3)
            if done > deadline + period_ns:  # missed the next deadline
                self.overruns += 1
                if len(self.overrun_deadlines) < 10_000:
                    self.overrun_deadlines.append(deadline)
                behind = (done - deadline) // period_ns
                if behind > 10:  # far behind (a stopped process): skip ahead, counted
                    self.overruns += int(behind) - 1
                    k += int(behind)
                    continue
            k += 1
        self.logic.finished = k >= n
        self.wake_late_us = late.summary()
        self.busy_us = busy.summary()
        self.input_wait_us = waited.summary() if await_inputs is not None else None

    def leave(self, code):
        """Close the session (bounded in time) and exit the process with code."""
        self.stop.set()
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        sys.stdout.flush()
        sys.stderr.flush()

        if self.session is not None:
            run_bounded(lambda: close_quietly(self.session), 1.0)
        os._exit(code)


def realtime_scheduling(priority, name):
    """SCHED_FIFO at ``priority`` for this process and the threads it starts from now on (Zenoh's
    among them), memory locked, as on a HIL rig: the node's ticks and receipts then preempt the
    ordinary processes of the machine. Returns what was obtained; a refusal is said, not fatal."""
    if not priority or int(priority) <= 0:
        return "SCHED_OTHER"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except (OSError, AttributeError) as e:
        say(name, f"SCHED_FIFO priority {priority} refused ({e}); running on the ordinary scheduler")
        return "SCHED_OTHER"
    import ctypes
    libc = ctypes.CDLL(None, use_errno=True)
    locked = libc.mlockall(3) == 0  # MCL_CURRENT | MCL_FUTURE: no page fault in the loop
    return f"SCHED_FIFO {int(priority)}" + (" mlockall" if locked else "")


def boost_this_thread(sched):
    """Under SCHED_FIFO, raise the calling thread (the tick loop) one priority above the process's
    other threads (Zenoh's, which inherited the process's): at equal FIFO priority a busy Zenoh
    thread would hold the core the tick is due on until it blocked."""
    if not sched.startswith("SCHED_FIFO"):
        return
    prio = int(sched.split()[1]) + 1
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))  # Linux: the calling thread
    except OSError:
        pass


def run_bounded(fn, timeout_s):
    """Call fn() in a daemon thread and wait at most timeout_s for it: a Zenoh undeclare or close
    that hangs (undeclare waits for callbacks in flight) must not hang the process. True when done."""
    t = threading.Thread(target=fn, daemon=True)
    t.start()
    t.join(timeout_s)
    return not t.is_alive()


def close_quietly(session):
    try:
        session.close()
    except Exception:  # noqa: BLE001
        pass


def undeclare_all(handles):
    """Undeclare Zenoh subscribers / publishers, best effort (the session may be closing)."""
    for h in handles:
        if h is None:
            continue
        try:
            h.undeclare()
        except Exception:  # noqa: BLE001
            pass


def _netns():
    try:
        return os.readlink("/proc/self/ns/net")
    except OSError:
        return ""


def direct(fn):
    """The compiled entry point of a numba function with exactly one compiled signature: calling it
    skips the dispatcher's typing of the arguments, ~20 us a call for the parameter NamedTuples. The
    same machine code runs, so the bits are the same. The function itself when that is not possible."""
    try:
        ov = list(fn.overloads.values())
    except AttributeError:
        return fn
    return ov[0].entry_point if len(ov) == 1 else fn


def run_node(logic):
    """Entry point of a node module: run ``logic`` under the launch context; never returns."""
    rt = Runtime(logic, getattr(logic, "phase_s", 0.0))
    code = 1
    try:
        code = rt.run()
    except Stop:
        code = 1 if rt.fatal is not None else 0
    except KeyboardInterrupt:
        code = 0
    except MessageError as e:  # its own output broke the contract: a state gone non-finite (data that diverge)
        say(logic.name, f"stopped: it made a message the contract refuses ({e}); a state that is not finite is a "
                        f"flight that diverged: check the vehicle data")
        code = 1
    except Exception:  # noqa: BLE001
        import traceback
        traceback.print_exc()
        code = 1
    rt.leave(code)


def load_vehicle(ctx, vehicle=None, wind=None):
    """(vehicle, dispersion vector) of the run: the launch context's file, wind, controller option and
    sensor noise."""
    from aresim import vehicle as vmod
    from aresim.models.plant import nominal_dispersion
    veh = vmod.load(vehicle or ctx.vehicle, wind=wind or ctx.wind, controller=ctx.controller)
    if ctx.sensor_noise:
        from aresim.vehicle import sensor_dispersion
        d = sensor_dispersion(veh, ctx.noise_seed)
    else:
        d = nominal_dispersion()
    return veh, d


def check_rate(name, rate_hz, nominal_hz):
    if rate_hz is not None and not math.isclose(float(rate_hz), nominal_hz, rel_tol=1e-9):
        raise SystemExit(f"[{name}] rate_hz {rate_hz} does not match the vehicle data file's {nominal_hz:g} Hz")
