"""Start the node set of a declarative TOML launch file, fly, stop, report.

The launcher: checks the launch file, opens its own Zenoh session (a peer of the mesh, or the router
of a multi-host run), starts every node as its own OS process (own session and process group, orphan
guard armed in the child), waits until each is alive (liveliness tokens; a ``ready`` line on stdout
for nodes that say so), starts the clock, watches the set until the flight ends, stops every
process and prints a summary. A node that exits, loses its Zenoh session or stops sending its status
heartbeat is named, the rest are stopped and the launch fails (exit 1) within the heartbeat timeout
plus the stop timeout. Ctrl-C stops everything (exit 130). See docs/nodes.md.

The launch file itself is read and checked by ``spec`` before this module starts anything; the
launcher's Zenoh side is ``control``, the processes ``processes``, link faults ``link_relays`` and the
closing summary ``run_summary``.
"""
import json
import os
import secrets
import signal
import subprocess
import sys
import time
from pathlib import Path

from .control import ControlPlane, announce, session_specs
from .link_relays import start_relays, stop_relays
from .processes import Child, NodeFailure, node_command
from .processes import start as start_child
from .run_summary import summarize
from .spec import check_ports


def hold_cpu_latency(us):
    """Ask the kernel (PM QoS, /dev/cpu_dma_latency) to keep every CPU's wake-up latency under ``us``
    for as long as the returned file descriptor stays open, as cyclictest does: on this virtual
    machine an idle vCPU otherwise halts and wakes 0.1-0.3 ms late, which every hop pays (in
    realtime the latency, in lockstep the speed: 14.6x -> 23.8x real time measured). OSError when
    the file is not writable."""
    import struct
    fd = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
    try:
        os.write(fd, struct.pack("i", us))
    except OSError:
        os.close(fd)
        raise
    return fd


class Launch:
    def __init__(self, spec, out=sys.stderr, summary_path=None):
        self.spec = spec
        self.out = out
        self.summary_path = summary_path
        self.run_id = secrets.token_hex(4)
        self.children = [Child(n, i + 1) for i, n in enumerate(spec.nodes)]
        self.by_name = {c.name: c for c in self.children}
        self.ctl = ControlPlane(self.run_id)  # the session, and what the launcher hears on it
        self.sink_failure = None
        self.restart_log = []   # one entry per restart (summary "restarts")
        self.injected = []      # signals sent by the fault plan (summary "faults_injected")
        self.relays = []        # launch/linkem.py processes of link faults

    def say(self, text):
        print(f"aresim launch: {text}", file=self.out, flush=True)

    def endpoints(self):
        """(launcher session spec, {name: node session spec}): ``control.session_specs``."""
        return session_specs(self.spec, self.children)

    def hold_cpu_latency(self):
        """``hold_cpu_latency`` of the launch file's cpu_latency_us, for the run (-1: not asked)."""
        if self.spec.cpu_latency_us < 0:
            return
        try:
            self._qos = hold_cpu_latency(self.spec.cpu_latency_us)
            self.qos_held_us = self.spec.cpu_latency_us
        except OSError as e:
            self._qos = None
            self.say(f"cpu_latency_us: /dev/cpu_dma_latency not writable ({e.strerror}); CPUs may idle deeply")

    def release_cpu_latency(self):
        if getattr(self, "_qos", None) is not None:
            os.close(self._qos)
            self._qos = None

    def open_session(self, mine):
        check_ports(self.spec)
        keep = any(self.spec.restart_policy(c.spec)[0] == "on-failure" for c in self.children)
        self.ctl.open(self.spec, mine, keep_state=keep)

    # processes
    def spawn(self, node_specs):
        self.node_specs = node_specs
        for c in self.children:
            self.spawn_one(c)

    def spawn_one(self, c):
        """Start (or restart) the process of one node."""
        cmd, env = node_command(self.spec, self.run_id, [x.name for x in self.children], c.spec,
                                self.node_specs[c.name])
        start_child(c, cmd, env, self.out)

    def check_health(self, now, started):
        """Raise NodeFailure naming the first node that died, left or stopped answering."""
        for c in self.children:
            if c.proc.poll() is not None:
                raise NodeFailure(f"node '{c.name}' (pid {c.pid}) {c.exit_text()}", c.name)
        with self.ctl.lock:
            lost = [(t, n) for t, n in self.ctl.lost if n not in self.by_name or self._counts(self.by_name[n], t)]
            status = dict(self.ctl.status)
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
        self.ctl.forget(c.name)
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
            with self.ctl.lock:
                up = c.name in self.ctl.alive and (c.spec.ready != "stdout" or c.ready_line.is_set())
            if up:
                start = dict(self.start_msg)
                if self.ctl.last_state is not None:
                    from aresim.messages.types import MessageError, VEHICLE_STATE, decode
                    try:
                        start["resume"] = {VEHICLE_STATE.key: decode(VEHICLE_STATE, self.ctl.last_state)}
                    except MessageError:
                        pass  # resumes from the file's initial state
                self.ctl.say_start(start)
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
            with self.ctl.lock:
                missing = sorted(want_tok - self.ctl.alive)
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
        self.ctl.say_start(self.start_msg)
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
            with self.ctl.lock:
                done = all(c.name in self.ctl.done for c in flight)
                prog = sum(m["cycles"] for _t, m in self.ctl.status.values())
            if done:
                self.t_end = time.perf_counter()
                return
            if prog != progress:
                progress, last_progress = prog, now
            elif s.clock == "lockstep" and now - last_progress > s.stall_timeout_s:
                with self.ctl.lock:
                    frames = {n: m["frame"] for n, (_t, m) in self.ctl.status.items()}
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
        self.ctl.stopping = True
        s = self.spec
        flight = [c for c in self.children if not c.spec.sink]
        sinks = [c for c in self.children if c.spec.sink]
        first = self.children if failed else flight
        for c in first:
            c.signal(signal.SIGCONT)
            c.signal(signal.SIGTERM)
        self.ctl.say_stop()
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
            last = self.ctl.status.get(c.name, (since, None))[0]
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

    # the whole thing
    def run(self):
        """Returns (exit status, summary dict)."""
        summary = {"clock": self.spec.clock, "launch_file": Path(self.spec.path).name, "run_id": self.run_id}
        self.qos_held_us = None
        mine, nodes = self.endpoints()
        self.open_session(mine)
        announce(self.spec, mine, nodes)
        failed = None
        code = 0
        aborted = False
        try:
            self.say(f"{len(self.children)} nodes ({', '.join(c.name for c in self.children)}), clock "
                     f"{self.spec.clock}, Zenoh {'router ' + ','.join(mine['listen']) if self.spec.router else 'peer mesh on ' + self.spec.host}")
            self.hold_cpu_latency()
            self.relays = start_relays(self.spec, len(self.children), nodes, self.say)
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
        except BaseException:  # a node that cannot start (LaunchError): nothing of the run may stay
            aborted = True
            raise
        finally:
            self.stop(code == 1)  # Ctrl-C: orderly, the recorder keeps everything up to the stop
            if aborted:  # the session's threads would keep this process alive after the error
                self.release_cpu_latency()
                stop_relays(self.relays)
                self.ctl.close()
        if self.sink_failure and code == 0:
            failed, code = self.sink_failure, 1
            summary["failed_at_flight_s"] = None
        left = [c.name for c in self.children if c.alive()]
        self.release_cpu_latency()
        summary["cpu_latency_held_us"] = self.qos_held_us
        links = stop_relays(self.relays)
        wall = self.t_end - self.t_start if hasattr(self, "t_end") else None
        summary.update(summarize(self.spec, self.ctl, failed, wall, self.restart_log, self.injected, self.say))
        if links:
            summary["link_faults"] = links
        summary["left_running"] = left
        self.ctl.close()
        if self.summary_path:
            Path(self.summary_path).write_text(json.dumps(summary, indent=1, default=str))
        return code, summary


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
