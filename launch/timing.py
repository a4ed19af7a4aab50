"""Timing of the node set in real time: the analysis (pure functions on arrays) and the machine's
floor (a raw Zenoh ping-pong and a 100 Hz sleep loop measured during the same run).

What is measured where (see docs/hil.md):

- per node: the wake-up lateness of every tick (period jitter of the node's own loop), the compute
  time of every tick (busy) and the overruns come from the node itself (``aresim.nodes.common.Runtime``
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

``python -m aresim.launch.timing floor --port P --id ID`` is the floor process (run by ``aresim timing``).
"""
import json
import os
import sys
import threading
import time

import numpy as np

from aresim.argtypes import Parser, port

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


def e2e_ms(imu_frames, imu_stamps_ns, ctl_frames, ctl_rx_ns, ctl_imu_frames=None):
    """End-to-end latency per sample: the first control command computed from imu sample j
    received, minus the stamp of imu j. ``ctl_imu_frames``: the sample each command used (its
    ``imu_frame``; -1 none); default: command k used sample k. Samples no command used, and
    commands of no sample, are skipped. Returns (imu frames, ms)."""
    fi = np.asarray(imu_frames, dtype=np.int64)
    si = np.asarray(imu_stamps_ns, dtype=np.int64)
    fc = np.asarray(ctl_frames if ctl_imu_frames is None else ctl_imu_frames, dtype=np.int64)
    rc = np.asarray(ctl_rx_ns, dtype=np.int64)
    order = np.argsort(rc, kind="stable")  # the first command to use a sample wins
    fc, rc = fc[order], rc[order]
    keep = fc >= 0
    fc, rc = fc[keep], rc[keep]
    _, ii = np.unique(fi, return_index=True)  # first arrival of each frame
    _, ic = np.unique(fc, return_index=True)
    common, a, b = np.intersect1d(fi[ii], fc[ic], return_indices=True)
    return common, (rc[ic][b] - si[ii][a]) * NS_MS


def sleep_lateness_us(period_s, n, clock=time.monotonic_ns, sleep=time.sleep, stalls=None):
    """Run a sleep loop on absolute deadlines; the lateness of every wake-up (us). ``stalls``, a
    list, gets (deadline ns, lateness ns) of every wake-up later than one period: the machine
    stalled this process (and probably every other) then."""
    period = round(period_s * 1e9)
    t0 = clock() + period
    out = np.empty(n)
    for k in range(n):
        d = t0 + k * period
        now = clock()
        if d > now:
            sleep((d - now) * 1e-9)
        late = clock() - d
        out[k] = late * 1e-3
        if stalls is not None and late > period:
            stalls.append((d, late))
    return out


def in_stalls(deadlines_ns, stalls, period_ns):
    """How many of the deadlines fall in a machine stall: within one period before a stalled
    wake-up's deadline up to one period after that wake-up (monotonic clock, shared by processes)."""
    if not len(deadlines_ns) or not stalls:
        return 0
    st = np.asarray(stalls, dtype=np.int64).reshape(-1, 2)
    lo, hi = st[:, 0] - period_ns, st[:, 0] + st[:, 1] + period_ns
    d = np.asarray(deadlines_ns, dtype=np.int64)
    return int(np.sum(np.any((d[:, None] >= lo[None, :]) & (d[:, None] <= hi[None, :]), axis=1)))


# --- the report -----------------------------------------------------------------------------------------

def _ms(summary_us, key):
    v = summary_us.get(key) if summary_us else None
    return None if v is None else v * 1e-3


def ctl_imu_frames(used, frames):
    """The imu_frame of each control command from a {frame: imu_frame} map (-1 where unknown)."""
    return np.array([used.get(int(f), -1) for f in frames], dtype=np.int64)


def analyse(streams, reports, duration_s, floor=None, nominal=None, ctl_used=None):
    """The timing report (the JSON of ``aresim timing``).

    streams: {topic: array (n, 4) int64 of (stamp_ns, frame, seq, rx_ns) in arrival order};
    reports: {node: done report of aresim.nodes.common.Runtime}; floor: {"rtt_us": [...], "sleep_late_us": [...]}.
    """
    from aresim.messages.from_model import CONDITION_HZ
    from aresim.messages.types import VEHICLE_CONDITION
    # a topic published below its node's rate: the flight condition, every few frames of the dynamics
    nominal = {VEHICLE_CONDITION.key: CONDITION_HZ, **(nominal or {})}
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
    stalls = (floor or {}).get("stalls_mono_ns", [])
    for name, rep in sorted(reports.items()):
        wl = rep.get("wake_late_us", {})
        busy = rep.get("busy_us", {})
        wait = rep.get("input_wait_us")
        topics = list(rep.get("published", {}))
        topic = topics[0] if topics else None
        rate = links[topic]["rate_hz"] if topic in links else (rep["cycles"] / rep["wall_s"] if rep.get("wall_s") else 0.0)
        nodes[name] = {"rate_hz": rate, "nominal_hz": rep.get("rate_hz"), "cycles": rep.get("cycles"),
                       "jitter_p50_ms": _ms(wl, "p50"), "jitter_p99_ms": _ms(wl, "p99"), "jitter_max_ms": _ms(wl, "max"),
                       "overruns": rep.get("overruns"), "compute_p50_ms": _ms(busy, "p50"),
                       "compute_p99_ms": _ms(busy, "p99"), "compute_max_ms": _ms(busy, "max"),
                       "stale_inputs": rep.get("stale_inputs", 0),
                       "rejected": sum(rep.get("rejected", {}).values()), "cpu_s": rep.get("cpu_s"),
                       "sched": rep.get("sched")}
        if rep.get("fc_link"):  # a flight-computer bridge: its UDP link and the computer's compute time
            nodes[name]["fc_link"] = rep["fc_link"]
        if wait:
            nodes[name].update({"input_wait_p50_ms": _ms(wait, "p50"), "input_wait_p99_ms": _ms(wait, "p99")})
        if floor is not None and rep.get("rate_hz"):
            nodes[name]["overruns_in_machine_stalls"] = in_stalls(rep.get("overrun_deadlines_mono_ns", []), stalls,
                                                                  round(1e9 / rep["rate_hz"]))
    e2e = obs = {"p50": None, "p99": None, "max": None, "n": 0}
    unused = 0
    path = "imu stamp (sample j) -> the first control command computed from sample j, received by the observer"
    imu, ctl = streams.get("ares/sensors/imu"), streams.get("ares/control/command")
    if imu is not None and ctl is not None and len(imu) and len(ctl):
        imu = np.asarray(imu, dtype=np.int64).reshape(-1, 4)
        ctl = np.asarray(ctl, dtype=np.int64).reshape(-1, 4)
        used = ctl_imu_frames(ctl_used, ctl[:, 1]) if ctl_used is not None else None
        paired, ms = e2e_ms(imu[:, 1], imu[:, 0], ctl[:, 1], ctl[:, 3], used)
        e2e = obs = pct(ms)
        unused = len(np.unique(imu[:, 1])) - len(paired)
        # the actuator's side: the dynamics node's own receipt of each command, when it reports them
        rx = next((np.asarray(r["control_rx_ns"], dtype=np.int64) for r in reports.values() if r.get("control_rx_ns")),
                  None)
        used_d = next((np.asarray(r["control_imu_frame"], dtype=np.int64) for r in reports.values()
                       if r.get("control_imu_frame")), None)
        if rx is not None:
            frames = np.nonzero(rx)[0]
            paired, ms = e2e_ms(imu[:, 1], imu[:, 0], frames, rx[frames], used_d[frames] if used_d is not None else None)
            e2e = pct(ms)
            unused = len(np.unique(imu[:, 1])) - len(paired)
            path = "imu stamp (sample j) -> the first control command computed from sample j, received by the dynamics node"
    out = {"duration_s": duration_s, "nodes": nodes, "links": links,
           "e2e_latency_ms": {"p50": e2e["p50"], "p99": e2e["p99"], "max": e2e["max"], "n": e2e["n"],
                              "unused_samples": unused, "path": path,
                              "observer_p50": obs["p50"], "observer_p99": obs["p99"]}}
    if floor is not None:
        rtt = pct(np.asarray(floor.get("rtt_us", []), dtype=float) * 1e-3)
        sl = pct(np.asarray(floor.get("sleep_late_us", []), dtype=float) * 1e-3)
        out["floor"] = {"zenoh_rtt_p50_ms": rtt["p50"], "zenoh_rtt_p99_ms": rtt["p99"], "zenoh_rtt_max_ms": rtt["max"],
                        "zenoh_rtt_n": rtt["n"], "sleep_late_p50_ms": sl["p50"], "sleep_late_p99_ms": sl["p99"],
                        "sleep_late_max_ms": sl["max"], "sleep_n": sl["n"], "machine_stalls": len(stalls),
                        "machine_stall_max_ms": max((b for _a, b in stalls), default=0) * 1e-6}
    return out


def _f(v, w=7, d=3):
    return f"{'-':>{w}}" if v is None else f"{v:{w}.{d}f}"


def fc_link_lines(rep):
    """The flight-computer links of the report (bridge nodes), as text."""
    lines = []
    for name, n in rep["nodes"].items():
        li = n.get("fc_link")
        if not li:
            continue
        lines += ["", f"flight-computer link of {name} (udp {li['address']}): {li['cycles']} cycles, {li['replies']} replies, "
                      f"lost {li['lost']}, late {li['late']}, duplicate {li['duplicate']}, corrupt {li['corrupt']}; "
                      f"the computer refused {li['fc_rejected']}, saw {li['fc_repeats']} repeats; "
                      f"stale policy {li['link_policy_cycles']} cycles",
                  f"  {'(ms)':<22}{'p50':>9}{'p99':>9}{'max':>9}"]
        for key, what in (("rtt", "round trip"), ("transport", "transport (rtt - cmp)"),
                          ("rtt_jitter", "jitter |d rtt|"), ("fc_compute", "computer's compute")):
            lines.append(f"  {what:<22}{_f(li[f'{key}_p50_ms'], 9)}{_f(li[f'{key}_p99_ms'], 9)}{_f(li[f'{key}_max_ms'], 9)}")
    return lines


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
    short = e['path'].replace('imu stamp (sample j) -> the first control command computed from sample j', 'imu_j stamp -> '
                              'first command of imu_j')
    unused = f", {e['unused_samples']} samples no command used" if e.get("unused_samples") else ""
    lines += ["", f"end to end ({short}, {e['n']} samples{unused}): p50 {_f(e['p50'], 0)} ms, "
                  f"p99 {_f(e['p99'], 0)} ms, max {_f(e['max'], 0)} ms"
                  + (f"; at the observer p50 {_f(e['observer_p50'], 0)} p99 {_f(e['observer_p99'], 0)} ms"
                     if e.get("observer_p50") is not None and e["observer_p50"] != e["p50"] else "")]
    lines += fc_link_lines(rep)
    fl = rep.get("floor")
    over = {n: (v["overruns"], v["overruns_in_machine_stalls"]) for n, v in rep["nodes"].items()
            if v.get("overruns") and "overruns_in_machine_stalls" in v}
    if over:
        lines += ["", f"overruns inside machine stalls (the floor's own 100 Hz loop woke > 1 period late at the same "
                      f"moment: {fl['machine_stalls']} stalls, longest {fl['machine_stall_max_ms']:.1f} ms): "
                  + ", ".join(f"{n} {b} of {a}" for n, (a, b) in over.items())]
    if fl:
        lines.append(f"floor: zenoh round trip p50 {_f(fl['zenoh_rtt_p50_ms'], 0)} ms p99 {_f(fl['zenoh_rtt_p99_ms'], 0)} ms "
                     f"({fl['zenoh_rtt_n']} pings); 100 Hz sleep wakes late p50 {_f(fl['sleep_late_p50_ms'], 0)} ms "
                     f"p99 {_f(fl['sleep_late_p99_ms'], 0)} ms max {_f(fl['sleep_late_max_ms'], 0)} ms"
                     + (f"; CPU time stolen by the host {fl['cpu_steal_pct']:.2f} %" if "cpu_steal_pct" in fl else ""))
        if rep.get("cpu_latency_held_us") is not None:
            lines.append(f"(CPU wake-up latency held at {rep['cpu_latency_held_us']} us for the run: PM QoS)")
    return "\n".join(lines)


# --- the floor: ping-pong and sleep loop, measured during the run ---------------------------------------

class Pinger:
    """Zenoh round trips from this process to the floor process (a thread, every period_s)."""

    def __init__(self, port, run_id, period_s=0.02):
        from aresim.nodes.common import zenoh_open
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


def cpu_times():
    """(steal, total) jiffies of all CPUs from /proc/stat, or None: the time a virtual machine's
    host gave to others, which no process inside can win back."""
    try:
        f = [int(v) for v in open("/proc/stat").readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (f[7] if len(f) > 7 else 0), sum(f[:8])


def start_floor(port, run_id, rt_priority=0):
    """The floor process (a child that dies with us), on the nodes' scheduler."""
    import subprocess
    env = dict(os.environ, ARESIM_PARENT_PID=str(os.getpid()), ARESIM_RT_PRIORITY=str(rt_priority))
    env.pop("ARESIM_RUN_ID", None)
    return subprocess.Popen([sys.executable, "-m", "aresim.launch.timing", "floor", "--port", str(port), "--id", run_id],
                            env=env, stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, start_new_session=True)


def floor_main(port, run_id, rate_hz=100.0, max_s=900.0):
    """Echo pings; run a sleep loop from the go to the stop; print {"sleep_late_us": [...]}."""
    from aresim.nodes.common import boost_this_thread, parent_guard, realtime_scheduling, zenoh_open
    parent_guard()
    sched = realtime_scheduling(os.environ.get("ARESIM_RT_PRIORITY"), "floor")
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
    boost_this_thread(sched)  # the sleep loop above the pong thread, as a node's tick loop
    late, stalls = [], []
    period = 1.0 / rate_hz
    end = time.monotonic() + max_s
    while not stop.is_set() and time.monotonic() < end:
        late.extend(sleep_lateness_us(period, 10, stalls=stalls).tolist())
    sys.stdout.write(json.dumps({"sleep_late_us": late, "stalls_mono_ns": stalls}) + "\n")
    sys.stdout.flush()
    del subs
    os._exit(0)


def main(argv=None):
    p = Parser(prog="python -m aresim.launch.timing")
    sub = p.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("floor", help="the floor process of aresim timing")
    f.add_argument("--port", type=port, required=True)
    f.add_argument("--id", required=True)
    a = p.parse_args(argv)
    floor_main(a.port, a.id)


if __name__ == "__main__":
    main()


# --- the run: the launcher with an observer on ares/** and the floor beside it ---------------------------

def peek_header(key, data):
    """(frame, seq, stamp_ns, message) of a data payload, None when it does not meet the contract."""
    from aresim.messages.types import MessageError, parse, type_for_key
    mt = type_for_key(key)
    if mt is None:
        return None
    try:
        m = parse(mt, data, key)
    except MessageError:
        return None
    return m.frame, m.seq, m.stamp_ns, m


def _timing_launch_class():
    from aresim.launch.launcher import Launch

    class TimingLaunch(Launch):
        """The launcher, plus a subscriber on ares/** noting (stamp_ns, frame, seq, receipt ns) of
        every data message, and the floor's pinger started with the clock."""

        def __init__(self, spec, out=sys.stderr):
            super().__init__(spec, out)
            self.streams = {}
            self.ctl_used = {}   # control frame -> the imu frame it was computed from
            self.unparsed = 0
            self.pinger = None

        def open_session(self, mine):
            super().open_session(mine)
            self.ctl.held.append(self.ctl.session.declare_subscriber("ares/**", self._on_data))

        def _on_data(self, sample):
            rx = time.time_ns()
            key = str(sample.key_expr)
            if key.endswith("/status"):
                return
            h = peek_header(key, sample.payload.to_bytes())
            if h is None:
                self.unparsed += 1
                return
            self.streams.setdefault(key, []).append((h[2], h[0], h[1], rx))
            if key == "ares/control/command":
                self.ctl_used.setdefault(h[0], h[3].imu_frame)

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
    from aresim.launch.ports import free_port_base
    spec.clock = "realtime"
    if spec.rt_priority:  # the observer and the pinger measure on the nodes' scheduler too
        from aresim.nodes.common import realtime_scheduling
        realtime_scheduling(spec.rt_priority, "aresim timing")
    launch = _timing_launch_class()(spec, out)
    proc = pinger = None
    prev = signal.getsignal(signal.SIGTERM)

    def on_term(_sig, _frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, on_term)
    cpu0 = cpu1 = None
    code = None
    try:  # the floor inside it too: a Ctrl-C while it starts must stop it (it waits 900 s for its go)
        if floor:
            used = range(spec.base_port, spec.base_port + len(spec.nodes) + 2)
            port = free_port_base(1)
            while port in used:
                port = free_port_base(1)
            proc = start_floor(port, launch.run_id, spec.rt_priority)
            if _read_line(proc.stdout, 120.0, lambda s: s == "ready") is None:
                proc.kill()
                proc = None
                print("aresim timing: the floor process did not start; no floor figures", file=out)
            else:
                pinger = Pinger(port, launch.run_id)
                if not pinger.connected(10.0):
                    print("aresim timing: no round trip to the floor process; no floor figures", file=out)
                launch.pinger = pinger
        cpu0 = cpu_times()
        code, summary = launch.run()
    finally:
        signal.signal(signal.SIGTERM, prev)
        cpu1 = cpu_times()
        fl = None
        if pinger is not None:
            pinger.stop()
        if proc is not None:
            # a run that failed or was interrupted has no figures to wait for: stop the floor now
            line = _read_line(proc.stdout, 10.0, lambda s: s.startswith("{")) if code == 0 else None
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
    rep = analyse(streams, summary["nodes"], duration, fl, ctl_used=launch.ctl_used)
    rep["unparsed_messages"] = launch.unparsed
    rep["startup_s"] = summary.get("startup_s")
    rep["real_time_factor"] = summary.get("real_time_factor")
    if cpu0 and cpu1 and cpu1[1] > cpu0[1] and rep.get("floor"):
        rep["floor"]["cpu_steal_pct"] = 100.0 * (cpu1[0] - cpu0[0]) / (cpu1[1] - cpu0[1])
    if summary.get("link_faults"):
        rep["link_faults"] = summary["link_faults"]
    rep["cpu_latency_held_us"] = summary.get("cpu_latency_held_us")
    rep["load_average"] = list(os.getloadavg())
    rep["cpus"] = os.cpu_count()
    return code, rep, summary
