"""Benchmark: the lockstep node set over the full ascent, and the raw Zenoh hop of this machine.

    python bench/bench_lockstep.py [--record] [--repeat N] [--duration S]

1. Raw hop: two processes ping-pong a state-sized payload through Zenoh with the node set's session
   configuration (loopback peers, the launch file's transport, reliable, blocking congestion control,
   express), with the CPU wake-up latency bound the launcher holds for a flight; one-way latency is
   half the round trip. Each side's CPU over the round trips (every thread of the process) gives
   Zenoh's CPU for one message, put and received.
2. The flight: ``aresim launch --clock lockstep`` (with ``--record``: recording every message to
   MCAP as ``make run`` does) and its real-time factor (sim seconds / wall seconds from the start of
   the clock to the last node done), with the hop latency the nodes measured in that same run on the
   links where the receiver waits for the message (state -> sensors, imu -> controller,
   control -> dynamics): publish stamp to receipt in the subscriber's main thread.

3. A bare ring of three processes passing three messages on (no aresim code), three times: the
   speed that Zenoh alone allows three stages with three frames in flight.
4. What Zenoh alone costs a frame: that CPU per message times the data messages the flight publishes
   a frame, against the CPU the machine's cores give a frame at 50x real time.

Prints one summary line per run and a final JSON line. The machine's load average is printed too:
on a 2-core machine anything else running costs the flight directly.
"""
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

PING = r'''
import json, os, sys, time
import zenoh
sys.path.insert(0, %(root)r)
from aresim.nodes.common import zenoh_open
role, port, n, ll = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "1"
spec = {"mode": "peer", "lowlatency": ll,
        "listen": ["tcp/127.0.0.1:%%d" %% (port + (role == "pong"))],
        "connect": ["tcp/127.0.0.1:%%d" %% port] if role == "pong" else []}
s = zenoh_open(spec)
kw = dict(congestion_control=zenoh.CongestionControl.BLOCK, reliability=zenoh.Reliability.RELIABLE, express=True)
pub = s.declare_publisher("bench/" + role, **kw)
sub = s.declare_subscriber("bench/" + ("pong" if role == "ping" else "ping"), zenoh.handlers.FifoChannel(64))
payload = b"x" * 255  # an encoded vehicle state (bench/bench_codec.py)
if role == "pong":
    print("ready", flush=True)
    got, cpu0 = 0, None
    while True:
        smp = sub.recv()
        if smp.payload.to_bytes() == b"stop":
            break
        pub.put(smp.payload.to_bytes())
        got += 1
        if got == 200:  # the ping's warm-up is over: from here on, as the ping counts
            cpu0 = time.process_time()
    print(json.dumps({"cpu_us": (time.process_time() - cpu0) / max(got - 200, 1) * 1e6 if cpu0 else None}), flush=True)
else:
    while not pub.matching_status.matching:
        time.sleep(0.01)
    time.sleep(0.2)
    rtt = []
    for i in range(n + 200):
        if i == 200:
            cpu0 = time.process_time()
        t0 = time.perf_counter_ns()
        pub.put(payload)
        sub.recv()
        if i >= 200:
            rtt.append(time.perf_counter_ns() - t0)
        time.sleep(0.0005)
    cpu_us = (time.process_time() - cpu0) / n * 1e6
    pub.put(b"stop")
    time.sleep(0.3)  # let the stop reach the pong before the session goes away with the process
    rtt.sort()
    print(json.dumps({"rtt_p50_us": rtt[len(rtt) // 2] / 1e3, "rtt_p99_us": rtt[int(len(rtt) * 0.99)] / 1e3,
                      "cpu_us": cpu_us}))
os._exit(0)
'''

# A bare ring of three processes with three messages in flight, as the flight's three stages (state ->
# sample -> command -> a later state) keep three frames in flight: what Zenoh alone allows the node set.
RING = r'''
import json, os, sys, time
import zenoh
sys.path.insert(0, %(root)r)
from aresim.nodes.common import zenoh_open
i, port, n, ll = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "1"
eps = ["tcp/127.0.0.1:%%d" %% (port + j) for j in range(3)]
s = zenoh_open({"mode": "peer", "lowlatency": ll, "listen": [eps[i]], "connect": eps[:i]})
kw = dict(congestion_control=zenoh.CongestionControl.BLOCK, reliability=zenoh.Reliability.RELIABLE, express=True)
pub = s.declare_publisher("bench/ring/%%d" %% ((i + 1) %% 3), **kw)
sub = s.declare_subscriber("bench/ring/%%d" %% i, zenoh.handlers.FifoChannel(4096))
while not pub.matching_status.matching:
    time.sleep(0.01)
time.sleep(0.5)
print("ready", flush=True)
sys.stdin.readline()
if i == 0:
    for _ in range(3):
        pub.put(b"x" * 255)
t0, c0 = time.perf_counter(), time.process_time()
for _ in range(n):
    pub.put(sub.recv().payload.to_bytes())
print(json.dumps({"wall_s": time.perf_counter() - t0, "cpu_us": (time.process_time() - c0) / n * 1e6}), flush=True)
time.sleep(0.5)  # the last messages reach the next process before this one goes
os._exit(0)
'''


def ring(frames=12800, config=None):
    """The bare ring: each process takes in and passes on ``frames`` messages, one a frame as each
    flight stage does; returns its real-time factor (at 100 frames a sim second) and CPU per message."""
    from aresim.launch.ports import free_port_base
    from aresim.launch.spec import load_spec
    port = free_port_base(3)
    spec = load_spec(config)
    code = RING % {"root": str(ROOT)}
    ll = "1" if spec.lowlatency else "0"
    qos = _hold_cpu_latency(spec.cpu_latency_us)
    procs = []
    try:
        for i in range(3):
            procs.append(subprocess.Popen([sys.executable, "-c", code, str(i), str(port), str(frames), ll],
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True))
        for p in procs:
            if p.stdout.readline().strip() != "ready":  # its publisher matched the next one's subscriber
                raise RuntimeError("a process of the ring did not start")
        for p in procs:
            p.stdin.write("go\n")
            p.stdin.flush()
        res = [json.loads(p.communicate(timeout=300)[0].strip().splitlines()[-1]) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        if qos is not None:
            os.close(qos)
    wall = max(r["wall_s"] for r in res)
    return {"frames": frames, "wall_s": round(wall, 3), "real_time_factor": round(frames / 100.0 / wall, 1),
            "cpu_per_message_us": round(sum(r["cpu_us"] for r in res) / 3, 1)}


def raw_hop(n=3000, config=None):
    from aresim.launch.ports import free_port_base
    from aresim.launch.spec import load_spec
    port = free_port_base(2)
    spec = load_spec(config)
    ll = "1" if spec.lowlatency else "0"
    code = PING % {"root": str(ROOT)}
    qos = _hold_cpu_latency(spec.cpu_latency_us)  # as the launcher holds it for the flight
    try:
        pong = subprocess.Popen([sys.executable, "-c", code, "pong", str(port), str(n), ll], stdout=subprocess.PIPE,
                                text=True)
        pong.stdout.readline()
        out = subprocess.run([sys.executable, "-c", code, "ping", str(port), str(n), ll], capture_output=True,
                             text=True, timeout=120)
        try:
            pong_cpu = json.loads(pong.communicate(timeout=10)[0].strip().splitlines()[-1])["cpu_us"]
        except (subprocess.TimeoutExpired, ValueError, IndexError):  # the stop was lost: no pong figure
            pong.kill()
            pong.wait()
            pong_cpu = None
    finally:
        if qos is not None:
            os.close(qos)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r["one_way_p50_us"] = r["rtt_p50_us"] / 2
    r["one_way_p99_us"] = r["rtt_p99_us"] / 2
    r["cpu_latency_held"] = qos is not None
    # each process puts one message and takes in one per round trip: the mean of the two is the CPU,
    # every thread included, of one message sent and received
    r["cpu_per_message_us"] = (r["cpu_us"] + pong_cpu) / 2 if pong_cpu is not None else None
    return r


def _hold_cpu_latency(us):
    """The launch file's CPU wake-up latency bound, held as the launcher holds it (None: not held)."""
    from aresim.launch.launcher import hold_cpu_latency
    if us < 0:
        return None
    try:
        return hold_cpu_latency(us)
    except OSError:
        return None


def flight(record, duration, config=None):
    with tempfile.TemporaryDirectory() as tmp:
        summ = Path(tmp) / "summary.json"
        cmd = [sys.executable, "-m", "aresim.cli", "launch", "--clock", "lockstep", "--port-base", "auto",
               "--summary", str(summ)]
        if record:
            cmd += ["--record", str(Path(tmp) / "run.mcap")]
        if duration:
            cmd += ["--duration", str(duration)]
        if config:
            cmd += ["--config", str(config)]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
        total = time.perf_counter() - t0
        if p.returncode != 0:
            sys.stderr.write(p.stderr)
            raise SystemExit(f"launch failed with status {p.returncode}")
        s = json.loads(summ.read_text())
    hops = {}
    for node, key in (("sensors", "ares/vehicle/state"), ("controller", "ares/sensors/imu"),
                      ("dynamics", "ares/control/command")):
        h = s["nodes"][node]["hop_latency_us"].get(key, {})
        if h.get("n"):
            hops[f"{key} -> {node}"] = {"p50_us": round(h["p50"], 1), "p99_us": round(h["p99"], 1)}
    cpu = {n: round(r.get("cpu_s", 0.0), 2) for n, r in s["nodes"].items()}
    published = sum(n for r in s["nodes"].values() for k, n in r.get("published", {}).items()
                    if not k.endswith("/status"))
    return {"record": record, "frames": s["frames"], "sim_s": s["sim_s"], "wall_s": round(s["wall_s"], 3),
            "real_time_factor": round(s["real_time_factor"], 2), "startup_s": s.get("startup_s"),
            "launch_total_s": round(total, 2), "hop_in_run": hops, "cpu_s": cpu,
            "data_messages_per_frame": round(published / s["frames"], 3),
            "distinct_pids": s.get("distinct_pids")}


def main():
    from aresim.argtypes import Parser, positive, positive_int
    p = Parser(description=__doc__.split("\n")[0])
    p.add_argument("--record", action="store_true", help="record to MCAP as 'make run' does")
    p.add_argument("--repeat", type=positive_int, default=1)
    p.add_argument("--duration", type=positive, default=None, help="sim seconds (default: the full ascent)")
    p.add_argument("--config", default=None, help="launch file (default launch/reference.toml)")
    a = p.parse_args()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} on {os.cpu_count()} cores")
    hop = raw_hop(config=a.config)
    print(f"raw Zenoh hop (ping-pong, 255 B, this machine): one-way p50 {hop['one_way_p50_us']:.0f} us, "
          f"p99 {hop['one_way_p99_us']:.0f} us (round trip p50 {hop['rtt_p50_us']:.0f} us, p99 {hop['rtt_p99_us']:.0f} us)")
    rings = [ring(config=a.config) for _ in range(3)]
    print("bare Zenoh ring (3 processes, 3 messages in flight, no aresim code), a full ascent's frames: "
          + ", ".join(f"{r['real_time_factor']:.1f}x ({r['cpu_per_message_us']:.0f} us of CPU a message)" for r in rings))
    runs = []
    for i in range(a.repeat):
        r = flight(a.record, a.duration, a.config)
        runs.append(r)
        hops = "; ".join(f"{k} p50 {v['p50_us']:.0f} us p99 {v['p99_us']:.0f} us" for k, v in r["hop_in_run"].items())
        print(f"run {i + 1}: {r['frames']} frames ({r['sim_s']:.0f} s sim) in {r['wall_s']:.2f} s wall = "
              f"{r['real_time_factor']:.1f}x real time{' (recording)' if a.record else ''}; hop in the run: {hops}; "
              f"cpu s {r['cpu_s']}; load {os.getloadavg()[0]:.2f}")
    best = max(runs, key=lambda r: r["real_time_factor"])
    frame_cost = None
    if hop["cpu_per_message_us"] is not None:
        # what Zenoh alone costs a frame, against the CPU that the machine's cores give a frame at 50x
        m = best["data_messages_per_frame"]
        frame_cost = {"cpu_per_message_us": hop["cpu_per_message_us"], "messages_per_frame": m,
                      "zenoh_cpu_per_frame_us": m * hop["cpu_per_message_us"], "cores": os.cpu_count(),
                      "cpu_per_frame_at_50x_us": os.cpu_count() * best["sim_s"] / best["frames"] / 50 * 1e6}
        print(f"Zenoh's CPU per message (a put and its receipt, every thread of both processes"
              f"{', CPU wake-up latency held' if hop['cpu_latency_held'] else ''}): {hop['cpu_per_message_us']:.0f} us; "
              f"the flight publishes {m:.2f} data messages a frame: {frame_cost['zenoh_cpu_per_frame_us']:.0f} us of "
              f"CPU a frame, against {frame_cost['cpu_per_frame_at_50x_us']:.0f} us that {os.cpu_count()} cores give "
              f"a frame at 50x real time")
    print(json.dumps({"raw_hop": hop, "ring": rings, "runs": runs, "frame_cost": frame_cost,
                      "best_real_time_factor": best["real_time_factor"]}))


if __name__ == "__main__":
    main()
