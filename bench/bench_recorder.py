"""Recorder throughput: how many messages per second ``aresim.nodes.recorder`` takes in and writes.

    python bench/bench_recorder.py [--messages N]          # the benchmark (prints msg/s)
    python bench/bench_recorder.py publish --connect EP ... # the synthetic publisher it (and tests) use

The benchmark starts the recorder as a subprocess listening on loopback, and a publisher that sends
N pre-encoded messages (the node set's mix: vehicle state, IMU and control at 100 Hz, guidance at
10 Hz, by proportion) as fast as Zenoh takes them, on reliable blocking publishers so that none is
dropped. The recorder's statistics (metadata ``aresim.recorder``) give its end-to-end rate: messages
written over the time from the first receive to the last write. It also times the writing path alone
(payload check + MCAP write + 0.05 s flushes) in process.

The publisher mode, at ``--rates`` (default the node set's: 100/100/100/10 Hz plus 1 Hz status of
five nodes) or ``--blast N``, writes a JSON report of what it sent: (topic, seq, stamp_ns) per message.
"""
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

DEFAULT_RATES = {"ares/vehicle/state": 100.0, "ares/vehicle/condition": 5.0, "ares/sensors/imu": 100.0,
                 "ares/control/command": 100.0, "ares/guidance/command": 10.0}
STATUS_NODES = ("dynamics", "sensors", "guidance", "control", "clock")


def _sample(mt, t_s, frame, seq, stamp):
    """A plausible message of a type (values vary with t so that compression is realistic)."""
    import math
    msg = {"t_s": t_s, "frame": frame, "seq": seq, "stamp_ns": stamp}
    for f in mt.body:
        name, kind = f.name, f.kind
        if kind == "f64":
            msg[name] = math.sin(0.37 * t_s + len(name)) * 1.234567891e3
        elif kind == "i64":
            msg[name] = 0
        elif kind == "str":
            msg[name] = "pitch_program" if name == "phase" else "node"
        else:
            msg[name] = [math.cos(0.11 * t_s * (i + 1) + len(name)) * 0.7071067811865476 for i in range(f.count)]
    return msg


def _encode(key, t_s, frame, seq):
    from aresim.messages.types import STATUS, encode, type_for_key
    mt = type_for_key(key)
    msg = _sample(mt, t_s, frame, seq, time.time_ns())
    if mt is STATUS:
        msg.update({"node": key.split("/")[1], "pid": os.getpid(), "rate_hz": 1.0, "cycles": frame,
                    "overruns": 0, "rejected": 0})
    return encode(mt, msg)


def publish(connect, rates=None, duration=5.0, blast=0, report=None, status=True, wait_s=5.0):
    """Publish synthetic messages; returns the list of (topic, seq, stamp_ns) sent."""
    import zenoh

    from aresim.messages.types import decode, type_for_key
    from aresim.nodes.recorder import open_session
    rates = dict(DEFAULT_RATES if rates is None else rates)
    keys = list(rates) + ([f"ares/{n}/status" for n in STATUS_NODES] if status else [])
    for k in keys[len(rates):]:
        rates[k] = 1.0
    session = open_session(connect=connect)
    sent = []
    try:
        cc = zenoh.CongestionControl.BLOCK if blast else zenoh.CongestionControl.DROP
        pubs = {k: session.declare_publisher(k, congestion_control=cc, reliability=zenoh.Reliability.RELIABLE)
                for k in keys}
        t_end = time.monotonic() + wait_s
        while time.monotonic() < t_end and not all(p.matching_status.matching for p in pubs.values()):
            time.sleep(0.01)
        seq = {k: 0 for k in keys}
        if blast:
            total = sum(rates.values())
            plan = []
            acc = {k: 0.0 for k in keys}
            while len(plan) < blast:   # interleave topics by rate
                for k in keys:
                    acc[k] += rates[k] / total
                    if acc[k] >= 1.0 and len(plan) < blast:
                        acc[k] -= 1.0
                        plan.append(k)
            # encoded beforehand, each stamped as it is made: the send loop is one put per message, so
            # that the publisher outruns the recorder and the recorder's own limit shows
            payloads = []
            for i, k in enumerate(plan):
                data = _encode(k, i * 0.001, i, seq[k])
                payloads.append((k, seq[k], data, decode(type_for_key(k), data)["stamp_ns"]))
                seq[k] += 1
            for k, s, data, stamp in payloads:
                pubs[k].put(data)
                sent.append((k, s, stamp))
        else:
            t0 = time.monotonic()
            period = {k: 1.0 / rates[k] for k in keys}
            nxt = {k: t0 for k in keys}
            frame = 0
            while True:
                now = time.monotonic()
                if now - t0 >= duration:
                    break
                k = min(nxt, key=nxt.get)
                if nxt[k] > now:
                    time.sleep(nxt[k] - now)
                    continue
                t_s = nxt[k] - t0
                frame = int(round(t_s * 100))
                data = _encode(k, t_s, frame, seq[k])
                stamp = decode(type_for_key(k), data)["stamp_ns"]
                pubs[k].put(data)
                sent.append((k, seq[k], stamp))
                seq[k] += 1
                nxt[k] += period[k]
        time.sleep(0.3)
        for p in pubs.values():
            p.undeclare()
    finally:
        session.close()
    if report:
        Path(report).write_text(json.dumps({"sent": sent}))
    return sent


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_recorder(out, port, extra=()):
    """The recorder as a subprocess listening on 127.0.0.1:port; returns once it subscribes."""
    cmd = [sys.executable, "-m", "aresim.nodes.recorder", "--out", str(out), "--listen", f"tcp/127.0.0.1:{port}",
           "--name", "bench_recorder", "--quiet", *extra]
    p = subprocess.Popen(cmd, cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()
    if line.strip() != "ready":
        p.kill()
        raise RuntimeError(f"recorder did not start: {line!r} {p.stderr.read()}")
    return p


def recorder_stats(path):
    from aresim.recording.reader import info
    meta = info(path)["metadata"]["aresim.recorder"]
    return {k: json.loads(v) for k, v in meta.items()}


def bench_writer(n=20000):
    """Writing path alone (check + MCAP write with the transforms + 0.05 s flushes), in process: msg/s."""
    from aresim.messages.types import parse, type_for_key
    from aresim.recording.writer import McapRecorder
    keys = ["ares/vehicle/state", "ares/sensors/imu", "ares/control/command"] * 10 + ["ares/guidance/command"]
    msgs = [(keys[i % len(keys)], _encode(keys[i % len(keys)], i * 0.001, i, i)) for i in range(n)]
    with tempfile.TemporaryDirectory() as d:
        # as the recorder node writes: the Foxglove transform of every state too
        rec = McapRecorder(os.path.join(d, "w.mcap"), chunk_size=256 * 1024, flush_new_channels=True,
                           earth={"omega_e_rad_s": 7.2921159e-5, "re_ft": 20925646.0, "flattening": 1 / 298.257})
        t0 = time.perf_counter()
        last = t0
        for i, (k, data) in enumerate(msgs):
            m = parse(type_for_key(k), data, k)
            rec.write(k, data, time.time_ns(), round(m.t_s * 1e9), m.seq, m if k == "ares/vehicle/state" else None)
            now = time.perf_counter()
            if now - last >= 0.05:
                rec.flush()
                last = now
        rec.close()
        return n / (time.perf_counter() - t0)


def bench(n=60000):
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "bench.mcap"
        port = free_port()
        rec = start_recorder(out, port, ["--no-status"])
        try:
            t0 = time.perf_counter()
            sent = publish([f"tcp/127.0.0.1:{port}"], blast=n, status=False)
            t_pub = time.perf_counter() - t0
            # wait for the recorder to drain, then stop it
            time.sleep(0.5)
            deadline = time.monotonic() + 120
            last_size = -1
            while time.monotonic() < deadline:
                size = out.stat().st_size
                if size == last_size:
                    break
                last_size = size
                time.sleep(0.5)
        finally:
            rec.send_signal(2)
            rec.wait(timeout=60)
        st = recorder_stats(out)
    span = (st["last_write_ns"] - st["first_rx_ns"]) / 1e9
    rate = st["written"] / span if span > 0 else float("nan")
    capacity = st["received"] / st["busy_s"] if st["busy_s"] > 0 else float("nan")
    return {"capacity": capacity, "busy_s": st["busy_s"], "sent": len(sent), "written": st["written"], "missed_by_seq": sum(st["missed_by_seq"].values()),
            "publish_rate": len(sent) / t_pub, "recorder_rate": rate, "span_s": span}


def main(argv=None):
    from aresim.argtypes import Parser, count, positive, positive_int
    p = Parser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd")
    pp = sub.add_parser("publish", help="synthetic publisher")
    pp.add_argument("--connect", action="append", required=True)
    pp.add_argument("--duration", type=positive, default=5.0)
    pp.add_argument("--blast", type=count, default=0, help="send N messages as fast as possible (blocking QoS)")
    pp.add_argument("--report", default=None, help="JSON file of what was sent")
    pp.add_argument("--no-status", action="store_true")
    p.add_argument("--messages", type=positive_int, default=60000, help="messages of the end-to-end run")
    args = p.parse_args(argv)
    if args.cmd == "publish":
        sent = publish(args.connect, duration=args.duration, blast=args.blast, report=args.report,
                       status=not args.no_status)
        print(f"published {len(sent)}", file=sys.stderr)
        return 0
    w = bench_writer()
    print(f"writing path alone (payload check + MCAP zstd with the transforms, 0.05 s flushes): {w:,.0f} msg/s")
    r = bench(args.messages)
    print(f"end to end: {r['sent']} sent at {r['publish_rate']:,.0f} msg/s (blocking), {r['written']} written, "
          f"{r['missed_by_seq']} missed by seq; recorder kept up at {r['recorder_rate']:,.0f} msg/s over "
          f"{r['span_s']:.2f} s, its writer busy {r['busy_s']:.2f} s")
    need = sum(DEFAULT_RATES.values()) + len(STATUS_NODES)
    print(f"recorder throughput limit: {r['capacity']:,.0f} msg/s (messages over writer busy time, under load; "
          f"the node set at default rates needs {need:.0f} msg/s: margin x{r['capacity'] / need:.0f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
