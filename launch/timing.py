"""Timing of the node set in real time: the analysis (pure functions on arrays) and the machine's
floor (a raw Zenoh ping-pong and a 100 Hz sleep loop measured during the same run).

What is measured where (see docs/hil.md):

- per node: the wake-up lateness of every tick (period jitter of the node's own loop), the compute
  time of every tick (busy) and the overruns come from the node itself (``nodes.common.Runtime``
  measures them and puts them in its ``done`` report); the achieved rate is the rate of the node's
  publish stamps as an observer sees them;
- per link: the one-way latency from the header's ``stamp_ns`` (wall clock, publisher) to the receipt
  (wall clock, observer: the launcher's session subscribes ``ares/**``), the period jitter of the
  publish stamps, dropped messages from sequence gaps and late (out-of-order) ones; the receiving
  nodes' own hop latencies (from their reports) are given too;
- end to end: imu frame k stamped by the sensors -> control command of frame k (computed from imu k)
  received by the observer (a peer on the same machine standing for the dynamics' subscriber; the
  dynamics' own receipt time of the command is its ``hop_latency_us``, which is added per frame
  as a check).

``python -m launch.timing floor --port P --id ID`` is the floor process (run by ``aresim timing``).
"""
import argparse
import json
import os
import sys
import threading
import time

import numpy as np

NS_MS = 1e-6


def pct(a, qs=(50, 99)):
    """{"p50": .., "p99": .., "max": .., "n": ..} of an array (NaN-free), or n = 0."""
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return {"n": 0, **{f"p{q}": None for q in qs}, "max": None}
    out = {"n": int(a.size)}
    for q in qs:
        out[f"p{q}"] = float(np.percentile(a, q))
    out["max"] = float(a.max())
    return out


def rate_hz(stamps_ns):
    """Achieved rate of a stream of publish stamps (ns): (n - 1) / span."""
    s = np.asarray(stamps_ns, dtype=np.int64)
    if s.size < 2 or s[-1] <= s[0]:
        return 0.0
    return (s.size - 1) / ((s[-1] - s[0]) * 1e-9)


def period_jitter_ms(stamps_ns, nominal_hz):
    """|stamp difference - nominal period| in ms, per consecutive pair (in publish order)."""
    s = np.sort(np.asarray(stamps_ns, dtype=np.int64))
    if s.size < 2:
        return np.empty(0)
    return np.abs(np.diff(s) * NS_MS - 1e3 / nominal_hz)


def latency_ms(stamps_ns, rx_ns):
    """One-way latency (receipt - publish stamp) in ms."""
    return (np.asarray(rx_ns, dtype=np.int64) - np.asarray(stamps_ns, dtype=np.int64)) * NS_MS


def seq_gaps(seq):
    """(dropped, late) of a sequence-number stream in arrival order: dropped = numbers never seen
    between the first and the last one seen; late = arrivals with a number not above one seen before (reordered or duplicated)."""
    q = np.asarray(seq, dtype=np.int64)
    if q.size == 0:
        return 0, 0
    late = int(np.sum(q[1:] <= np.maximum.accumulate(q)[:-1]))
    uniq = np.unique(q)
    dropped = int(uniq[-1] - uniq[0] + 1 - uniq.size)
    return dropped, late


def e2e_ms(imu_frames, imu_stamps_ns, ctl_frames, ctl_rx_ns):
    """End-to-end latency per frame: the control command of frame k (computed from imu k) received,
    minus the stamp of imu k. Frames present in only one stream are skipped. Returns (frames, ms)."""
    fi = np.asarray(imu_frames, dtype=np.int64)
    si = np.asarray(imu_stamps_ns, dtype=np.int64)
    fc = np.asarray(ctl_frames, dtype=np.int64)
    rc = np.asarray(ctl_rx_ns, dtype=np.int64)
    _, ii = np.unique(fi, return_index=True)  # first arrival of each frame
    _, ic = np.unique(fc, return_index=True)
    common, a, b = np.intersect1d(fi[ii], fc[ic], return_indices=True)
    return common, (rc[ic][b] - si[ii][a]) * NS_MS


def sleep_lateness_us(period_s, n, clock=time.monotonic_ns, sleep=time.sleep):
    """Run a sleep loop on absolute deadlines; the lateness of every wake-up (us)."""
    period = round(period_s * 1e9)
    t0 = clock() + period
    out = np.empty(n)
    for k in range(n):
        d = t0 + k * period
        now = clock()
        if d > now:
            sleep((d - now) * 1e-9)
        out[k] = (clock() - d) * 1e-3
    return out


# --- the report -----------------------------------------------------------------------------------------

def _ms(summary_us, key):
    v = summary_us.get(key) if summary_us else None
    return None if v is None else v * 1e-3


def analyse(streams, reports, duration_s, floor=None, nominal=None):
    """The timing report (the JSON of ``aresim timing``).

    streams: {topic: array (n, 4) int64 of (stamp_ns, frame, seq, rx_ns) in arrival order};
    reports: {node: done report of nodes.common.Runtime}; floor: {"rtt_us": [...], "sleep_late_us": [...]}.
    """
    nominal = dict(nominal or {})
    pub_of = {}
    for name, rep in reports.items():
        for topic in rep.get("published", {}):
            pub_of[topic] = name
            nominal.setdefault(topic, rep.get("rate_hz"))
    links = {}
    for topic, a in sorted(streams.items()):
        a = np.asarray(a, dtype=np.int64).reshape(-1, 4)
        nom = nominal.get(topic)
        lat = pct(latency_ms(a[:, 0], a[:, 3]))
        jit = pct(period_jitter_ms(a[:, 0], nom)) if nom else pct([])
        dropped, late = seq_gaps(a[:, 2])
        pub = pub_of.get(topic)
        sent = reports.get(pub, {}).get("published", {}).get(topic) if pub else None
        recv = {}
        for name, rep in reports.items():
            h = rep.get("hop_latency_us", {}).get(topic)
            if h and h.get("n"):
                recv[name] = {"latency_p50_ms": _ms(h, "p50"), "latency_p99_ms": _ms(h, "p99"),
                              "latency_max_ms": _ms(h, "max"), "n": h["n"]}
        links[topic] = {"n": int(len(a)), "published": sent, "rate_hz": rate_hz(a[:, 0]), "nominal_hz": nom,
                        "latency_p50_ms": lat["p50"], "latency_p99_ms": lat["p99"], "latency_max_ms": lat["max"],
                        "period_jitter_p50_ms": jit["p50"], "period_jitter_p99_ms": jit["p99"],
                        "period_jitter_max_ms": jit["max"], "dropped": dropped, "late": late,
                        "not_received": (sent - len(np.unique(a[:, 2]))) if sent is not None else None,
                        "receivers": recv}
    nodes = {}
    for name, rep in sorted(reports.items()):
        wl = rep.get("wake_late_us", {})
        busy = rep.get("busy_us", {})
        topics = list(rep.get("published", {}))
        topic = topics[0] if topics else None
        rate = links[topic]["rate_hz"] if topic in links else (rep["cycles"] / rep["wall_s"] if rep.get("wall_s") else 0.0)
        nodes[name] = {"rate_hz": rate, "nominal_hz": rep.get("rate_hz"), "cycles": rep.get("cycles"),
                       "jitter_p50_ms": _ms(wl, "p50"), "jitter_p99_ms": _ms(wl, "p99"), "jitter_max_ms": _ms(wl, "max"),
                       "overruns": rep.get("overruns"), "compute_p50_ms": _ms(busy, "p50"),
                       "compute_p99_ms": _ms(busy, "p99"), "compute_max_ms": _ms(busy, "max"),
                       "stale_inputs": rep.get("stale_inputs", 0),
                       "rejected": sum(rep.get("rejected", {}).values()), "cpu_s": rep.get("cpu_s")}
    e2e = {"p50": None, "p99": None, "max": None, "n": 0}
    imu, ctl = streams.get("ares/sensors/imu"), streams.get("ares/control/command")
    if imu is not None and ctl is not None and len(imu) and len(ctl):
        imu = np.asarray(imu, dtype=np.int64).reshape(-1, 4)
        ctl = np.asarray(ctl, dtype=np.int64).reshape(-1, 4)
        _f, ms = e2e_ms(imu[:, 1], imu[:, 0], ctl[:, 1], ctl[:, 3])
        e2e = pct(ms)
    out = {"duration_s": duration_s, "nodes": nodes, "links": links,
           "e2e_latency_ms": {"p50": e2e["p50"], "p99": e2e["p99"], "max": e2e["max"], "n": e2e["n"],
                              "path": "imu stamp (frame k) -> control command of frame k received"}}
    if floor is not None:
        rtt = pct(np.asarray(floor.get("rtt_us", []), dtype=float) * 1e-3)
        sl = pct(np.asarray(floor.get("sleep_late_us", []), dtype=float) * 1e-3)
        out["floor"] = {"zenoh_rtt_p50_ms": rtt["p50"], "zenoh_rtt_p99_ms": rtt["p99"], "zenoh_rtt_max_ms": rtt["max"],
                        "zenoh_rtt_n": rtt["n"], "sleep_late_p50_ms": sl["p50"], "sleep_late_p99_ms": sl["p99"],
                        "sleep_late_max_ms": sl["max"], "sleep_n": sl["n"]}
    return out


def _f(v, w=7, d=3):
    return f"{'-':>{w}}" if v is None else f"{v:{w}.{d}f}"


def table(rep):
    """The report as text tables."""
    lines = [f"timing over {rep['duration_s']:g} s (realtime clock)", "",
             f"{'node':<11}{'rate Hz':>9}{'nominal':>9}{'jit p50':>9}{'jit p99':>9}{'jit max':>9}"
             f"{'overruns':>9}{'cmp p99':>9}{'stale':>7}{'rej':>6}   (ms)"]
    for name, n in rep["nodes"].items():
        lines.append(f"{name:<11}{_f(n['rate_hz'], 9)}{_f(n['nominal_hz'], 9, 1)}{_f(n['jitter_p50_ms'], 9)}"
                     f"{_f(n['jitter_p99_ms'], 9)}{_f(n['jitter_max_ms'], 9)}{n['overruns'] or 0:>9}"
                     f"{_f(n['compute_p99_ms'], 9)}{n['stale_inputs']:>7}{n['rejected']:>6}")
    lines += ["", f"{'link':<24}{'msgs':>7}{'lat p50':>9}{'lat p99':>9}{'lat max':>9}{'per p99':>9}"
                  f"{'dropped':>9}{'late':>6}   (ms; observer)"]
    for topic, li in rep["links"].items():
        lines.append(f"{topic:<24}{li['n']:>7}{_f(li['latency_p50_ms'], 9)}{_f(li['latency_p99_ms'], 9)}"
                     f"{_f(li['latency_max_ms'], 9)}{_f(li['period_jitter_p99_ms'], 9)}{li['dropped']:>9}{li['late']:>6}")
        for rn, r in li["receivers"].items():
            lines.append(f"  -> {rn:<19}{r['n']:>7}{_f(r['latency_p50_ms'], 9)}{_f(r['latency_p99_ms'], 9)}"
                         f"{_f(r['latency_max_ms'], 9)}   (the node's own receipt)")
    e = rep["e2e_latency_ms"]
    lines += ["", f"end to end (imu_k stamp -> control_k received, {e['n']} frames): p50 {_f(e['p50'], 0)} ms, "
                  f"p99 {_f(e['p99'], 0)} ms, max {_f(e['max'], 0)} ms"]
    fl = rep.get("floor")
    if fl:
        lines.append(f"floor: zenoh round trip p50 {_f(fl['zenoh_rtt_p50_ms'], 0)} ms p99 {_f(fl['zenoh_rtt_p99_ms'], 0)} ms "
                     f"({fl['zenoh_rtt_n']} pings); 100 Hz sleep wakes late p50 {_f(fl['sleep_late_p50_ms'], 0)} ms "
                     f"p99 {_f(fl['sleep_late_p99_ms'], 0)} ms max {_f(fl['sleep_late_max_ms'], 0)} ms")
    return "\n".join(lines)


# --- the floor: ping-pong and sleep loop, measured during the run ---------------------------------------

class Pinger:
    """Zenoh round trips from this process to the floor process (a thread, every period_s)."""

    def __init__(self, port, run_id, period_s=0.02):
        from nodes.common import zenoh_open
        self.session = zenoh_open({"mode": "peer", "listen": [], "connect": [f"tcp/127.0.0.1:{port}"],
                                   "lowlatency": True})
        self.key = f"aresfloor/{run_id}"
        self.period_s = period_s
        self.rtt_us = []
        self._ev = threading.Event()
        self._want = -1
        self._stop = threading.Event()
        self._sub = self.session.declare_subscriber(self.key + "/pong", self._on_pong)
        self._pub = self.session.declare_publisher(self.key + "/ping", express=True)
        self.thread = None

    def _on_pong(self, sample):
        if int.from_bytes(sample.payload.to_bytes()[:8], "little") == self._want:
            self._ev.set()

    def connected(self, timeout_s=10.0):
        """Wait until a ping comes back."""
        end = time.monotonic() + timeout_s
        i = 0
        while time.monotonic() < end:
            if self._ping(1_000_000_000 + i, 0.2) is not None:
                return True
            i += 1
        return False

    def _ping(self, i, timeout):
        self._want = i
        self._ev.clear()
        t = time.perf_counter_ns()
        self._pub.put(i.to_bytes(8, "little") + bytes(900))  # about a vehicle/state message
        if self._ev.wait(timeout):
            return (time.perf_counter_ns() - t) * 1e-3
        return None

    def start(self):
        self.session.put(self.key + "/go", b"")

        def loop():
            i = 0
            while not self._stop.is_set():
                r = self._ping(i, 0.5)
                if r is not None:
                    self.rtt_us.append(r)
                i += 1
                self._stop.wait(self.period_s)
        self.thread = threading.Thread(target=loop, name="ping", daemon=True)
        self.thread.start()

    def stop(self):
        self._stop.set()
        if self.thread is not None:
            self.thread.join(2.0)
        self.session.put(self.key + "/stop", b"")


def start_floor(port, run_id):
    """The floor process (a child that dies with us)."""
    import subprocess
    env = dict(os.environ, ARESIM_PARENT_PID=str(os.getpid()))
    env.pop("ARESIM_RUN_ID", None)
    return subprocess.Popen([sys.executable, "-m", "launch.timing", "floor", "--port", str(port), "--id", run_id],
                            env=env, stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, start_new_session=True)


def floor_main(port, run_id, rate_hz=100.0, max_s=900.0):
    """Echo pings; run a sleep loop from the go to the stop; print {"sleep_late_us": [...]}."""
    from nodes.common import parent_guard, zenoh_open
    parent_guard()
    s = zenoh_open({"mode": "peer", "listen": [f"tcp/127.0.0.1:{port}"], "lowlatency": True})
    key = f"aresfloor/{run_id}"
    pong = s.declare_publisher(key + "/pong", express=True)
    go, stop = threading.Event(), threading.Event()

    def on_ping(sample):
        pong.put(sample.payload.to_bytes())
    subs = [s.declare_subscriber(key + "/ping", on_ping), s.declare_subscriber(key + "/go", lambda _s: go.set()),
            s.declare_subscriber(key + "/stop", lambda _s: stop.set())]
    print("ready", flush=True)
    go.wait(max_s)
    late = []
    period = 1.0 / rate_hz
    end = time.monotonic() + max_s
    while not stop.is_set() and time.monotonic() < end:
        late.extend(sleep_lateness_us(period, 10).tolist())
    sys.stdout.write(json.dumps({"sleep_late_us": late}) + "\n")
    sys.stdout.flush()
    del subs
    os._exit(0)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m launch.timing")
    sub = p.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("floor", help="the floor process of aresim timing")
    f.add_argument("--port", type=int, required=True)
    f.add_argument("--id", required=True)
    a = p.parse_args(argv)
    floor_main(a.port, a.id)


if __name__ == "__main__":
    main()


# --- the run: the launcher with an observer on ares/** and the floor beside it ---------------------------

_HDR = (b'"frame":', b'"seq":', b'"stamp_ns":')


def peek_header(data):
    """(frame, seq, stamp_ns) of an encoded message without parsing it; None when malformed."""
    from nodes.common import peek_frame
    out = []
    for pat in _HDR:
        v = peek_frame(data, pat)
        if v is None:
            return None
        out.append(v)
    return tuple(out)


def _timing_launch_class():
    from launch.launcher import Launch

    class TimingLaunch(Launch):
        """The launcher, plus a subscriber on ares/** noting (stamp_ns, frame, seq, receipt ns) of
        every data message, and the floor's pinger started with the clock."""

        def __init__(self, spec, out=sys.stderr):
            super().__init__(spec, out)
            self.streams = {}
            self.unparsed = 0
            self.pinger = None

        def open_session(self, mine):
            super().open_session(mine)
            self._held.append(self.session.declare_subscriber("ares/**", self._on_data))

        def _on_data(self, sample):
            rx = time.time_ns()
            key = str(sample.key_expr)
            if key.endswith("/status"):
                return
            h = peek_header(sample.payload.to_bytes())
            if h is None:
                self.unparsed += 1
                return
            self.streams.setdefault(key, []).append((h[2], h[0], h[1], rx))

        def fly(self):
            if self.pinger is not None:
                self.pinger.start()
            return super().fly()

    return TimingLaunch


def _read_line(stream, timeout_s, want=None):
    box = []

    def rd():
        for line in iter(stream.readline, b""):
            line = line.decode("utf-8", "replace").strip()
            if want is None or want(line):
                box.append(line)
                return
    t = threading.Thread(target=rd, daemon=True)
    t.start()
    t.join(timeout_s)
    return box[0] if box else None


def run_timing(spec, out=sys.stderr, floor=True):
    """Fly the checked realtime LaunchSpec with the observer (and the floor); returns
    (exit status, timing report or None, launcher summary)."""
    import signal
    from launch.launcher import free_port_base
    spec.clock = "realtime"
    launch = _timing_launch_class()(spec, out)
    proc = pinger = None
    if floor:
        used = range(spec.base_port, spec.base_port + len(spec.nodes) + 2)
        port = free_port_base(1)
        while port in used:
            port = free_port_base(1)
        proc = start_floor(port, launch.run_id)
        if _read_line(proc.stdout, 120.0, lambda s: s == "ready") is None:
            proc.kill()
            proc = None
            print("aresim timing: the floor process did not start; no floor figures", file=out)
        else:
            pinger = Pinger(port, launch.run_id)
            if not pinger.connected(10.0):
                print("aresim timing: no round trip to the floor process; no floor figures", file=out)
            launch.pinger = pinger
    prev = signal.getsignal(signal.SIGTERM)

    def on_term(_sig, _frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, on_term)
    try:
        code, summary = launch.run()
    finally:
        signal.signal(signal.SIGTERM, prev)
        fl = None
        if pinger is not None:
            pinger.stop()
        if proc is not None:
            line = _read_line(proc.stdout, 10.0, lambda s: s.startswith("{"))
            if proc.poll() is None:
                proc.kill()
            proc.wait(5)
            if line:
                fl = json.loads(line)
                fl["rtt_us"] = pinger.rtt_us if pinger is not None else []
        if pinger is not None:
            try:
                pinger.session.close()
            except Exception:  # noqa: BLE001
                pass
    if code != 0:
        return code, None, summary
    streams = {k: np.array(v, dtype=np.int64).reshape(-1, 4) for k, v in launch.streams.items()}
    duration = summary.get("sim_s", spec.duration_s)
    rep = analyse(streams, summary["nodes"], duration, fl)
    rep["unparsed_messages"] = launch.unparsed
    rep["startup_s"] = summary.get("startup_s")
    rep["real_time_factor"] = summary.get("real_time_factor")
    rep["load_average"] = list(os.getloadavg())
    rep["cpus"] = os.cpu_count()
    return code, rep, summary
