"""Start the node set of a declarative TOML launch file, fly, stop, report.

The launcher: checks the launch file, opens its own Zenoh session (a peer of the mesh, or the router
of a multi-host run), starts every node as its own OS process (own session and process group, orphan
guard armed in the child), waits until each is alive (liveliness tokens; a ``ready`` line on stdout
for nodes that say so), starts the clock, watches the set until the flight ends, stops every
process and prints a summary. A node that exits, loses its Zenoh session or stops sending its status
heartbeat is named, the rest are stopped and the launch fails (exit 1) within the heartbeat timeout
plus the stop timeout. Ctrl-C stops everything (exit 130). See docs/nodes.md.

The launch file itself is read and checked by ``spec`` before this module starts anything.
"""
import json
import os
import secrets
import shlex
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from .channel_stats import channel_stats
from .ports import free_port_base
from .spec import LaunchError, check_ports, remapped_topic_types

DATA_KEYS = ("ares/vehicle/state", "ares/sensors/imu", "ares/guidance/command", "ares/control/command")


class NodeFailure(RuntimeError):
    """A node died, left the network, stopped answering or stalled; the text names it."""

    def __init__(self, text, node=None):
        super().__init__(text)
        self.node = node


# --- processes -------------------------------------------------------------------------------------------

class Child:
    def __init__(self, spec, index):
        self.spec = spec
        self.name = spec.name
        self.index = index
        self.proc = None
        self.ready_line = threading.Event()
        self.reader = None
        self.pid = None
        self.restarts = 0
        self.restart_entry = None      # its entry in the launch's restart log, while it comes back
        self.restarting_since = None   # monotonic time of the respawn while the node comes back
        self.back_at = None            # monotonic time it came back (heartbeat and tokens count from then)

    @property
    def local(self):
        """A child of the launcher on this machine (directly or through ``ip netns exec``)."""
        return not self.spec.remote

    def alive(self):
        return self.proc is not None and self.proc.poll() is None

    def signal(self, sig):
        if self.alive():
            try:
                os.kill(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def exit_text(self):
        rc = self.proc.returncode
        if rc is None:
            return "running"
        if rc < 0:
            try:
                return f"killed by {signal.Signals(-rc).name}"
            except ValueError:
                return f"killed by signal {-rc}"
        return f"exited with status {rc}"


def _forward(child, stream, out):
    for raw in iter(stream.readline, b""):
        line = raw.decode("utf-8", "replace").rstrip("\n")
        if line.strip() == "ready":
            child.ready_line.set()
            continue
        text = line if line.startswith("[") else f"[{child.name}] {line}"
        try:
            print(text, file=out, flush=True)
        except ValueError:
            break
    stream.close()


# --- the launch ------------------------------------------------------------------------------------------

class Launch:
    def __init__(self, spec, out=sys.stderr, summary_path=None):
        self.spec = spec
        self.out = out
        self.summary_path = summary_path
        self.run_id = secrets.token_hex(4)
        self.children = [Child(n, i + 1) for i, n in enumerate(spec.nodes)]
        self.by_name = {c.name: c for c in self.children}
        self.lock = threading.Lock()
        self.alive = set()
        self.lost = []
        self.status = {}      # name -> (monotonic rx, decoded status)
        self.sink_failure = None
        self.pids = {}        # name -> set of pids seen in status
        self.done = {}        # name -> report
        self.stopping = False
        self.session = None
        self.monitor = {}     # topic -> list of (stamp_ns, frame, rx_ns) in realtime
        self.monitor_rejected = {}
        self._held = []
        self.restart_log = []   # one entry per restart (summary "restarts")
        self.injected = []      # signals sent by the fault plan (summary "faults_injected")
        self.last_state = None  # newest ares/vehicle/state payload (realtime): a restarted dynamics resumes from it
        self.relays = []        # launch/linkem.py processes of link faults

    def say(self, text):
        print(f"aresim launch: {text}", file=self.out, flush=True)

    def key(self, *parts):
        return "/".join(("aresctl", self.run_id) + parts)

    # zenoh
    def endpoints(self):
        """(launcher session spec, {name: node session spec}). ``lowlatency`` applies to the nodes'
        sessions only: a link is low-latency when both ends ask for it, and such a link cannot
        fragment, so the launcher keeps the normal transport for the start message and the nodes'
        reports (a realtime report is larger than one batch)."""
        s = self.spec
        sec = {"security": s.security} if s.security else {}
        if s.router is not None:
            mine = {"mode": "router", "listen": s.router["listen"], "lowlatency": False, **sec}
            nodes = {}
            for c in self.children:
                ns = {"mode": s.zenoh_mode, "connect": c.spec.connect or s.router["connect"],
                      "lowlatency": s.lowlatency, **sec}
                if s.zenoh_mode == "peer":
                    ns["listen"] = []
                nodes[c.name] = ns
            return mine, nodes
        from aresim.launch.security import uses_tls
        scheme = "tls" if s.security and uses_tls(s.security) else "tcp"
        eps = [f"{scheme}/{s.host}:{s.base_port + i}" for i in range(len(self.children) + 1)]
        mine = {"mode": "peer", "listen": [eps[0]], "lowlatency": False, **sec}
        nodes = {c.name: {"mode": "peer", "listen": [eps[c.index]], "connect": c.spec.connect or eps[:c.index],
                          "lowlatency": s.lowlatency, **sec} for c in self.children}
        return mine, nodes

    def hold_cpu_latency(self):
        """Ask the kernel (PM QoS, /dev/cpu_dma_latency) to keep every CPU's wake-up latency under
        cpu_latency_us for as long as the file stays open, as cyclictest does: on this virtual
        machine an idle vCPU otherwise halts and wakes 0.1-0.3 ms late, which every hop pays (in
        realtime the latency, in lockstep the speed: 14.6x -> 23.8x real time measured)."""
        if self.spec.cpu_latency_us < 0:
            return
        import struct
        try:
            self._qos = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
            os.write(self._qos, struct.pack("i", self.spec.cpu_latency_us))
            self.qos_held_us = self.spec.cpu_latency_us
        except OSError as e:
            self._qos = None
            self.say(f"cpu_latency_us: /dev/cpu_dma_latency not writable ({e.strerror}); CPUs may idle deeply")

    def release_cpu_latency(self):
        if getattr(self, "_qos", None) is not None:
            os.close(self._qos)
            self._qos = None

    def announce(self, mine, nodes):
        """Put the run's loopback endpoints in the tools' registry (aresim.nodes.discovery), so that
        ``aresim record``, ``topic``, ``view`` and ``replay`` started with no endpoint find it."""
        from aresim.nodes import discovery
        from aresim.nodes.common import is_loopback_endpoint
        if self.spec.security:  # a secured run: the tools need its credentials, named explicitly
            return
        eps = [ep for spec in [mine, *nodes.values()] for ep in spec.get("listen", [])]
        eps = [ep for ep in eps if ep.startswith("tcp/") and is_loopback_endpoint(ep)]
        if eps:
            discovery.register(eps)

    def open_session(self, mine):
        import zenoh
        from aresim.nodes.common import zenoh_open
        check_ports(self.spec)
        try:
            self.session = zenoh_open(mine)
        except zenoh.ZError as e:
            raise LaunchError(f"cannot open the launcher's Zenoh session: {e}") from None
        ses = self.session
        self._held.append(ses.liveliness().declare_token(self.key("up", "launcher")))
        self._held.append(ses.liveliness().declare_subscriber(self.key("alive", "*"), self._on_alive, history=True))
        self._held.append(ses.declare_subscriber(self.key("done", "*"), self._on_done))
        self._held.append(ses.declare_subscriber("ares/*/status", self._on_status))
        from aresim.launch.graph import published_key
        if any(self.spec.restart_policy(c.spec)[0] == "on-failure" for c in self.children):
            self._held.append(ses.declare_subscriber(published_key(self.spec, "ares/vehicle/state"),
                                                     self._on_state_keep))
        if self.spec.clock == "realtime":
            for k in DATA_KEYS:
                self.monitor[k] = []
                self._held.append(ses.declare_subscriber(published_key(self.spec, k), self._monitor_cb(k)))
        import zenoh as _z
        self._start_pub = ses.declare_publisher(self.key("start"), congestion_control=_z.CongestionControl.BLOCK,
                                                reliability=_z.Reliability.RELIABLE)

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

    # link faults: a delaying relay (launch/linkem.py) on every Zenoh link of the node
    def start_links(self, nodes):
        """Route every link of each link-faulted node through a relay process; rewrites ``nodes``."""
        import tempfile
        s = self.spec
        used = set(range(s.base_port, s.base_port + len(self.children) + 2))
        for name, f in s.faults.items():
            if not {"link_delay_ms", "link_jitter_ms"} & f.keys():
                continue
            pairs = []

            def relay_for(ep):
                scheme, _, addr = ep.partition("/")
                host, _, port = addr.rpartition(":")
                rp = free_port_base(1, host)
                while rp in used:
                    rp = free_port_base(1, host)
                used.add(rp)
                pairs.append((f"{host}:{rp}", f"{host}:{port}"))
                return f"{scheme}/{host}:{rp}"
            me = nodes[name]
            me["connect"] = [relay_for(ep) for ep in me["connect"]]   # the node's own connections
            if me["listen"]:                                          # and every connection to it
                inbound = relay_for(me["listen"][0])
                for other, ns in nodes.items():
                    if other != name:
                        ns["connect"] = [inbound if ep == me["listen"][0] else ep for ep in ns["connect"]]
            stats = tempfile.NamedTemporaryFile(prefix=f"linkem-{name}-", suffix=".json", delete=False)
            stats.close()
            cmd = [sys.executable, "-m", "aresim.launch.linkem", "--delay-ms", repr(f.get("link_delay_ms", 0.0)),
                   "--jitter-ms", repr(f.get("link_jitter_ms", 0.0)), "--seed", str(int(f.get("seed", 1))),
                   "--stats", stats.name]
            for lis, to in pairs:
                cmd += ["--listen", lis, "--to", to]
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    env=dict(os.environ, ARESIM_PARENT_PID=str(os.getpid())), start_new_session=True)
            line = proc.stdout.readline().decode().strip()
            if line != "ready":
                err = proc.stderr.read().decode().strip() if proc.poll() is not None else "no ready line"
                proc.kill()
                raise LaunchError(f"link fault of node '{name}': the relay did not start: {err}")
            self.relays.append((name, proc, stats.name))
            self.say(f"link fault: every Zenoh link of node '{name}' through a relay adding "
                     f"{f.get('link_delay_ms', 0.0):g} +- {f.get('link_jitter_ms', 0.0):g} ms ({len(pairs)} links)")

    def stop_links(self):
        out = {}
        for name, proc, stats in self.relays:
            proc.terminate()
            try:
                proc.wait(5.0)
                out[name] = json.loads(Path(stats).read_text())
            except (subprocess.TimeoutExpired, ValueError, OSError):
                proc.kill()
            Path(stats).unlink(missing_ok=True)
        self.relays = []
        return out

    # processes
    def spawn(self, node_specs):
        self.node_specs = node_specs
        for c in self.children:
            self.spawn_one(c)

    def spawn_one(self, c):
        """Start (or restart) the process of one node."""
        from aresim.launch.faults import node_env
        s = self.spec
        peers = ",".join(["launcher"] + [c.name for c in self.children])
        n = c.spec
        env = {"ARESIM_RUN_ID": self.run_id, "ARESIM_NODE": n.name, "ARESIM_CLOCK": s.clock,
               "ARESIM_PEERS": peers, "ARESIM_ZENOH": json.dumps(self.node_specs[n.name]),
               "ARESIM_STATUS_HZ": str(s.status_rate_hz), "ARESIM_WIND": s.wind,
               "ARESIM_SENSOR_NOISE": "1" if s.sensor_noise else "0", "ARESIM_NOISE_SEED": str(s.noise_seed),
               "ARESIM_LAUNCH_FILE": str(Path(s.path).resolve()), "PYTHONUNBUFFERED": "1"}
        if s.rt_priority and s.clock == "realtime" and not n.sink:
            env["ARESIM_RT_PRIORITY"] = str(s.rt_priority)
        if s.vehicle:
            env["ARESIM_VEHICLE"] = str(Path(s.vehicle).resolve())
        if s.controller:
            env["ARESIM_CONTROLLER"] = s.controller
        if s.faults:  # the whole plan, --fault options included: the recorder and viewer show it
            env["ARESIM_FAULT_PLAN"] = json.dumps(s.faults)
        if n.remap:
            env["ARESIM_REMAP"] = json.dumps(n.remap)
        topics = remapped_topic_types(s)
        if topics:  # every process of the run: which message a remapped topic carries
            env["ARESIM_TOPICS"] = json.dumps(topics)
        env.update(n.env)
        faults = node_env(s.faults, n)
        if faults:
            env["ARESIM_FAULTS"] = faults
        args = list(n.args)
        if n.rate_hz is not None:
            args += ["--rate-hz", repr(n.rate_hz)]
        if n.phase_ms is not None:
            args += ["--phase-ms", repr(n.phase_ms)]
        py = n.python or sys.executable
        if not n.remote:  # our child: it dies with us (PR_SET_PDEATHSIG, armed in the node)
            env["ARESIM_PARENT_PID"] = str(os.getpid())
        if n.prefix:  # a network namespace or another host: the context travels on the command line
            cmd = list(n.prefix) + ["env"] + [f"{k}={v}" for k, v in env.items()] + [py, "-m", n.module] + args
            penv = dict(os.environ)
        else:
            cmd = [py, "-m", n.module] + args
            penv = dict(os.environ)
            penv.update(env)
        try:
            c.proc = subprocess.Popen(cmd, env=penv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, start_new_session=True)
        except OSError as e:
            raise LaunchError(f"cannot start node '{n.name}' ({shlex.join(cmd[:3])}): {e.strerror}") from None
        c.pid = c.proc.pid
        c.reader = threading.Thread(target=_forward, args=(c, c.proc.stdout, self.out), daemon=True)
        c.reader.start()

    def check_health(self, now, started):
        """Raise NodeFailure naming the first node that died, left or stopped answering."""
        for c in self.children:
            if c.proc.poll() is not None:
                raise NodeFailure(f"node '{c.name}' (pid {c.pid}) {c.exit_text()}", c.name)
        with self.lock:
            lost = [(t, n) for t, n in self.lost if n not in self.by_name or self._counts(self.by_name[n], t)]
            status = dict(self.status)
        if lost:
            c = self.by_name.get(lost[0][1])
            if c is not None and c.local:  # it is probably exiting: name the exit, not the symptom
                try:
                    c.proc.wait(0.2)
                    raise NodeFailure(f"node '{c.name}' (pid {c.pid}) {c.exit_text()}", c.name)
                except subprocess.TimeoutExpired:
                    pass
            raise NodeFailure(f"node '{lost[0][1]}' left the Zenoh network (its liveliness token is gone)",
                              lost[0][1])
        if started is not None:
            for c in self.children:
                hb = self._heartbeat(c)
                if hb <= 0 or c.restarting_since is not None:  # no status sent / coming back
                    continue
                last = status.get(c.name, (started, None))[0]
                last = max(last, started, c.back_at or started)
                if now - last > hb:
                    raise NodeFailure(f"node '{c.name}' (pid {c.pid}) stopped answering: no status for "
                                      f"{now - last:.2f} s (heartbeat timeout {hb:g} s)", c.name)

    @staticmethod
    def _counts(c, t):
        """A lost token at time t is a failure of c unless it is the old process of a restart."""
        if c.restarting_since is not None:
            return False
        return c.back_at is None or t > c.back_at

    # restart policy
    def try_restart(self, failure, now):
        """Restart the failed node if its policy says so; False when the failure stands."""
        c = self.by_name.get(failure.node)
        if c is None or c.spec.sink or not c.local or c.restarting_since is not None:
            return False
        policy, most = self.spec.restart_policy(c.spec)
        if policy != "on-failure":
            return False
        if c.restarts >= most:
            self.say(f"node '{c.name}' failed after {c.restarts} restart(s): max_restarts {most} reached")
            return False
        old = c.pid
        c.signal(signal.SIGKILL)  # no SIGCONT first: a frozen node woken would catch up and publish once more
        try:
            c.proc.wait(2.0)
        except subprocess.TimeoutExpired:
            return False
        c.restarts += 1
        flight_s = time.perf_counter() - self.t_start
        self.say(f"restarting node '{c.name}' (restart {c.restarts} of {most}) at {flight_s:.2f} s of flight "
                 f"after: {failure}")
        with self.lock:
            self.alive.discard(c.name)
            self.status.pop(c.name, None)
        c.ready_line.clear()
        c.restarting_since = now
        c.restart_entry = {"node": c.name, "reason": str(failure), "old_pid": old, "at_flight_s": flight_s,
                           "restart": c.restarts}
        self.restart_log.append(c.restart_entry)
        self.spawn_one(c)
        return True

    def poll_restarts(self, now):
        """A restarted node that is alive again gets the start message (with the plant state to resume from)."""
        for c in self.children:
            if c.restarting_since is None:
                continue
            with self.lock:
                up = c.name in self.alive and (c.spec.ready != "stdout" or c.ready_line.is_set())
            if up:
                start = dict(self.start_msg)
                if self.last_state is not None:
                    from aresim.messages.types import MessageError, VEHICLE_STATE, decode
                    try:
                        start["resume"] = {VEHICLE_STATE.key: decode(VEHICLE_STATE, self.last_state)}
                    except MessageError:
                        pass  # resumes from the file's initial state
                self._start_pub.put(json.dumps(start).encode())
                down = now - c.restarting_since
                c.restarting_since, c.back_at = None, now
                c.restart_entry.update({"new_pid": c.pid, "down_s": round(down, 3),
                                        "back_at_flight_s": time.perf_counter() - self.t_start})
                self.say(f"node '{c.name}' is back (pid {c.pid}) after {down:.2f} s")
            elif now - c.restarting_since > self.spec.restart_grace_s:
                raise NodeFailure(f"node '{c.name}' did not come back within {self.spec.restart_grace_s:g} s "
                                  "of its restart")

    def inject(self, flight_s):
        """Send the fault plan's signals that are due."""
        while self.plan and self.plan[0][0] <= flight_s:
            at, name, sig = self.plan.pop(0)
            c = self.by_name[name]
            self.say(f"fault: {sig} to node '{name}' (pid {c.pid}) at {flight_s:.2f} s of flight")
            c.signal(getattr(signal, sig))
            self.injected.append({"node": name, "signal": sig, "at_flight_s": round(flight_s, 4), "pid": c.pid})

    def wait_ready(self):
        t0 = time.monotonic()
        want_tok = {c.name for c in self.children if c.spec.ready == "token"}
        want_out = [c for c in self.children if c.spec.ready == "stdout"]
        last_note = t0
        while True:
            now = time.monotonic()
            self.check_health(now, None)
            with self.lock:
                missing = sorted(want_tok - self.alive)
            missing += [c.name for c in want_out if not c.ready_line.is_set()]
            if not missing:
                return now - t0
            if now - t0 > self.spec.startup_timeout_s:
                raise NodeFailure(f"node(s) not alive after {self.spec.startup_timeout_s:g} s: {', '.join(missing)}")
            if now - last_note > 15.0:
                self.say(f"waiting for {', '.join(missing)} (numba compiles on a first run) ...")
                last_note = now
            time.sleep(0.02)

    def fly(self):
        s = self.spec
        flight = [c for c in self.children if not c.spec.sink]
        from aresim.launch.faults import signal_plan
        self.plan = signal_plan(s.faults)
        t0_ns = time.time_ns() + (round(s.realtime_lead_s * 1e9) if s.clock == "realtime" else 0)
        self.start_msg = {"t0_ns": t0_ns, "duration_s": s.duration_s, "clock": s.clock}
        self._start_pub.put(json.dumps(self.start_msg).encode())
        started = time.monotonic()
        self.t_start = time.perf_counter() + (t0_ns - time.time_ns()) * 1e-9  # realtime: the clock's t0
        last_progress, progress = started, -1
        while True:
            now = time.monotonic()
            self.inject(time.perf_counter() - self.t_start)
            try:
                self.check_health(now, started)
            except NodeFailure as e:
                if not self.try_restart(e, now):
                    raise
                continue
            self.poll_restarts(now)
            with self.lock:
                done = all(c.name in self.done for c in flight)
                prog = sum(m["cycles"] for _t, m in self.status.values())
            if done:
                self.t_end = time.perf_counter()
                return
            if prog != progress:
                progress, last_progress = prog, now
            elif s.clock == "lockstep" and now - last_progress > s.stall_timeout_s:
                with self.lock:
                    frames = {n: m["frame"] for n, (_t, m) in self.status.items()}
                raise NodeFailure(f"lockstep stalled: no progress for {s.stall_timeout_s:g} s; frames {frames}")
            time.sleep(0.01)

    def stop(self, failed):
        """Stop the flight nodes, then the sinks (after a drain when the flight completed). Ctrl-C
        is ignored meanwhile: a second one must not leave processes behind."""
        prev = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            self._stop(failed)
        finally:
            for sig, h in prev.items():
                signal.signal(sig, h)

    def _stop(self, failed):
        self.stopping = True
        s = self.spec
        flight = [c for c in self.children if not c.spec.sink]
        sinks = [c for c in self.children if c.spec.sink]
        first = self.children if failed else flight
        for c in first:
            c.signal(signal.SIGCONT)
            c.signal(signal.SIGTERM)
        try:
            self.session.put(self.key("stop"), b"{}")
        except Exception:  # noqa: BLE001
            pass
        self._reap(first, s.stop_timeout_s)
        if not failed and sinks:
            time.sleep(0.3)  # let the last messages reach the recorder before it stops subscribing
            for c in sinks:
                c.signal(signal.SIGTERM)
            t = time.monotonic()
            while any(c.alive() for c in sinks) and time.monotonic() - t < s.sink_timeout_s:
                frozen = self._frozen(sinks, t)
                if frozen is not None:
                    c, quiet = frozen
                    c.signal(signal.SIGKILL)
                    self.sink_failure = (f"node '{c.name}' (pid {c.pid}) froze while finishing: no status for "
                                         f"{quiet:.2f} s (heartbeat timeout {self._heartbeat(c):g} s); killed")
                    self.say(f"FAILED: {self.sink_failure}")
                time.sleep(0.02)
        self._reap(self.children, 0.0)
        for c in self.children:
            if c.reader is not None:
                c.reader.join(0.5)

    def _heartbeat(self, c):
        hb = c.spec.heartbeat_timeout_s
        return self.spec.heartbeat_timeout_s if hb is None else hb

    def _frozen(self, sinks, since):
        """(sink, seconds quiet) of a live sink that has sent no status for its heartbeat timeout (a
        stopped or hung recorder finishes nothing: waiting the whole sink timeout would only hide it)."""
        now = time.monotonic()
        for c in sinks:
            hb = self._heartbeat(c)
            if hb <= 0 or not c.alive():
                continue
            last = self.status.get(c.name, (since, None))[0]
            if now - last > hb and now - since > hb:
                return c, now - last
        return None

    def _reap(self, children, timeout):
        end = time.monotonic() + timeout
        while any(c.alive() for c in children) and time.monotonic() < end:
            time.sleep(0.01)
        late = [c for c in children if c.alive()]
        for c in late:
            c.signal(signal.SIGKILL)
        if late and timeout > 0:
            self.say(f"killed {', '.join(c.name for c in late)} (still running {timeout:g} s after SIGTERM)")
        for c in children:
            if c.proc is not None:
                try:
                    c.proc.wait(2.0)
                except subprocess.TimeoutExpired:
                    pass

    def close(self):
        """Close the session, bounded in time (a hung close must not hang the launch)."""
        if self.session is None:
            return
        from aresim.nodes.common import close_quietly, run_bounded
        run_bounded(lambda: close_quietly(self.session), 2.0)

    # the whole thing
    def run(self):
        """Returns (exit status, summary dict)."""
        summary = {"clock": self.spec.clock, "launch_file": Path(self.spec.path).name, "run_id": self.run_id}
        self.qos_held_us = None
        mine, nodes = self.endpoints()
        self.open_session(mine)
        self.announce(mine, nodes)
        failed = None
        code = 0
        try:
            self.say(f"{len(self.children)} nodes ({', '.join(c.name for c in self.children)}), clock "
                     f"{self.spec.clock}, Zenoh {'router ' + ','.join(mine['listen']) if self.spec.router else 'peer mesh on ' + self.spec.host}")
            self.hold_cpu_latency()
            self.start_links(nodes)
            self.spawn(nodes)
            t_ready = self.wait_ready()
            summary["startup_s"] = round(t_ready, 3)
            self.say(f"all {len(self.children)} nodes alive after {t_ready:.1f} s; starting the {self.spec.clock} clock")
            time.sleep(self.spec.settle_s)
            self.fly()
        except NodeFailure as e:
            failed = str(e)
            self.t_detect = time.monotonic()
            if hasattr(self, "t_start"):
                summary["failed_at_flight_s"] = time.perf_counter() - self.t_start
            self.say(f"FAILED: {failed}; stopping the node set")
            code = 1
        except KeyboardInterrupt:
            failed = "interrupted"
            self.say("interrupted: stopping the node set")
            code = 130
        finally:
            self.stop(code == 1)  # Ctrl-C: orderly, the recorder keeps everything up to the stop
        if self.sink_failure and code == 0:
            failed, code = self.sink_failure, 1
            summary["failed_at_flight_s"] = None
        left = [c.name for c in self.children if c.alive()]
        self.release_cpu_latency()
        summary["cpu_latency_held_us"] = self.qos_held_us
        links = self.stop_links()
        summary.update(self.summarize(failed))
        if links:
            summary["link_faults"] = links
        summary["left_running"] = left
        self.close()
        if self.summary_path:
            Path(self.summary_path).write_text(json.dumps(summary, indent=1, default=str))
        return code, summary

    # summary
    def summarize(self, failed):
        out = {"failed": failed, "pids": {n: sorted(p) for n, p in self.pids.items()}, "nodes": {},
               "restarts": self.restart_log, "faults_injected": self.injected,
               "faults": self.spec.faults}
        for name, rep in self.done.items():
            out["nodes"][name] = {k: v for k, v in rep.items() if not k.startswith("_")}
        dyn = next((r for r in self.done.values() if "n_frames" in r), None)
        if not failed and dyn is not None:
            wall = self.t_end - self.t_start
            sim = dyn["n_frames"] * dyn["dt_s"]
            out.update({"frames": dyn["n_frames"], "sim_s": sim, "wall_s": wall, "real_time_factor": sim / wall})
            self.say(f"flew {dyn['n_frames']} frames ({sim:.2f} s) in {wall:.2f} s wall: "
                     f"{sim / wall:.2f}x real time ({self.spec.clock})")
        for name, rep in sorted(out["nodes"].items()):
            lat = "; ".join(f"{k.split('/', 1)[1]} latency p50 {v['p50']:.0f} us p99 {v['p99']:.0f} us"
                            for k, v in rep.get("hop_latency_us", {}).items() if v.get("n"))
            extra = ""
            if "wake_late_us" in rep and rep["wake_late_us"].get("n"):
                extra = f", wake late p50 {rep['wake_late_us']['p50']:.0f} us p99 {rep['wake_late_us']['p99']:.0f} us"
            self.say(f"  {name:<10} pid {rep['pid']:>7} cycles {rep['cycles']:>6} overruns {rep['overruns']} "
                     f"rejected {sum(rep['rejected'].values())} stale {rep.get('stale_inputs', 0)} cpu {rep.get('cpu_s', 0):.2f} s{extra}"
                     f"{'; ' + lat if lat else ''}")
        if self.monitor and not failed:
            out["channels"] = channel_stats(self.monitor, self.done, self.monitor_rejected)
            for k, st in out["channels"].items():
                if st.get("n", 0) > 1:
                    self.say(f"  {k:<22} {st['n']:>6} msgs {st['rate_hz']:.3f} Hz (nominal {st['nominal_hz']:g}, "
                             f"{st['rate_error_pct']:+.3f} %), period jitter std {st['jitter_std_us']:.0f} us "
                             f"p99 {st['jitter_p99_us']:.0f} us max {st['jitter_max_us']:.0f} us, "
                             f"missing frames {st['missing_frames']}")
        out["distinct_pids"] = len({p for ps in self.pids.values() for p in ps})
        return out


def run_launch(spec, out=sys.stderr, summary_path=None):
    """Run a checked LaunchSpec; returns (exit status, summary)."""
    launch = Launch(spec, out, summary_path=None)
    prev = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}

    def on_term(_sig, _frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    # a shell starts a background command with SIGINT ignored, and Python then installs no handler:
    # `kill -INT` must stop a launch started with & as Ctrl-C stops one in the foreground
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        code, summary = launch.run()
    finally:
        for sig, h in prev.items():
            signal.signal(sig, h)
    rec = next((c for c in launch.children if c.spec.sink and "--out" in c.spec.args), None)
    if rec is not None:
        from aresim.launch.recording_report import recording_report
        path = rec.spec.args[rec.spec.args.index("--out") + 1]
        pub, restarted = {}, set()
        for name, r in summary["nodes"].items():
            pub.update(r.get("published", {}))
            if any(e.get("node") == name for e in summary.get("restarts", []) if isinstance(e, dict)):
                restarted.update(r.get("published", {}))
        lines, summary["recording"] = recording_report(path, pub, restarted)
        for line in lines:
            launch.say(line)
    if summary_path:
        Path(summary_path).parent.mkdir(parents=True, exist_ok=True)
        Path(summary_path).write_text(json.dumps(summary, indent=1, default=str))
    return code, summary
