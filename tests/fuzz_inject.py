"""Publish malformed payloads on every topic of a running node set (run by tests/test_fuzz.py):

    python tests/fuzz_inject.py BASE_PORT N_PORTS COUNT SECONDS SEED

Kinds, in turn: random bytes, truncated JSON of a valid message, wrong types (string, bool, null,
float frame, short array, nested object), oversized (> 64 KiB), NaN / Inf / 1e999 inside otherwise
valid JSON, missing fields, a JSON array. Every payload is invalid for its topic; its frame is -1
(never newer than a real one), so that a node that parses only part of a message (the controller
reads two fields of the state) is not disturbed by one it may accept. Prints one JSON line
{"sent": {topic: n}, "oversized": {topic: n}, "kinds": {kind: n}} at the end.

``FUZZ_KINDS=random,truncated,...`` restricts the kinds; ``FUZZ_DUMP=1`` prints the (length, kind)
of every payload on ares/vehicle/state first.

Finding: on Zenoh's low-latency transport (reference.toml) a payload over 64 KiB is sometimes not
delivered (and now and then a neighbouring one with it); without the oversized kind every payload
arrives.
"""
import json
import os
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from messages.types import ALL, STATUS  # noqa: E402
from nodes.common import zenoh_open  # noqa: E402

NODES = ("dynamics", "sensors", "guidance", "controller")


def valid(mt, node=None):
    m = {}
    for name, kind, _u, _d in mt.all_fields:
        if kind == "f64":
            m[name] = 0.5
        elif kind == "i64":
            m[name] = 1
        elif kind == "str":
            m[name] = node or "x"
        else:
            m[name] = [0.25] * int(kind[4:-1])
    m["frame"] = -1
    m["stamp_ns"] = time.time_ns()
    if "q_meas_bi" in m:
        m["q_meas_bi"] = [0.0, 0.0, 0.0, 1.0]
    return m


def mutate(rng, mt, kind, node=None):
    m = valid(mt, node)
    fields = [f for f in mt.all_fields if f[0] != "frame"]
    name, fk, _u, _d = rng.choice(fields)
    if kind == "random":
        return rng.randbytes(rng.randint(0, 2000))
    if kind == "truncated":
        b = json.dumps(m).encode()
        return b[:rng.randint(0, len(b) - 1)]
    if kind == "wrong_type":
        bad = {"f64": ["abc", True, None, [1.0], {"a": 1}], "i64": ["1", 1.5, False, None],
               "str": [1, None, ["a"], "x" * 300]}.get(fk, [[1.0], "abc", [True] * 3, [None] * 3, 5.0])
        if fk.startswith("f64["):
            n = int(fk[4:-1])
            bad = [[0.0] * (n - 1), [0.0] * (n + 1), ["a"] * n, [True] * n, 5.0]
        m[name] = rng.choice(bad)
        if rng.random() < 0.2:
            m["frame"] = -1.0  # a float frame
        return json.dumps(m).encode()
    if kind == "oversized":
        m["pad"] = "x" * (65536 + rng.randint(1, 50_000))
        return json.dumps(m).encode()
    if kind == "nonfinite":
        bad = rng.choice(["NaN", "Infinity", "-Infinity", "1e999"])
        fs = [f for f in fields if f[1].startswith("f64")]
        name, fk, _u, _d = rng.choice(fs)
        m[name] = "@@" if fk == "f64" else ["@@"] + [0.0] * (int(fk[4:-1]) - 1)
        return json.dumps(m).replace('"@@"', bad).encode()
    if kind == "missing":
        del m[name]
        return json.dumps(m).encode()
    if kind == "array":
        return json.dumps(list(m.values())).encode()
    raise ValueError(kind)


KINDS = ("random", "truncated", "wrong_type", "oversized", "nonfinite", "missing", "array")


def main():
    base, n, count, seconds, seed = (int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]),
                                     int(sys.argv[5]))
    import zenoh
    rng = random.Random(seed)
    s = zenoh_open({"mode": "peer", "listen": [], "lowlatency": True,
                    "connect": [f"tcp/127.0.0.1:{base + i}" for i in range(n)]})
    end = time.monotonic() + 20.0  # connected to every process of the mesh, then their declarations
    while len(list(s.info.peers_zid())) < n and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(1.0)
    topics = [(mt.key, mt, None) for mt in ALL] + [(f"ares/{nd}/status", STATUS, nd) for nd in NODES]
    pubs = {k: s.declare_publisher(k, congestion_control=zenoh.CongestionControl.BLOCK,
                                   reliability=zenoh.Reliability.RELIABLE) for k, _m, _n in topics}
    sent = {k: 0 for k, _m, _n in topics}
    oversized = {k: 0 for k, _m, _n in topics}
    kinds_used = [k for k in KINDS if k in os.environ.get("FUZZ_KINDS", ",".join(KINDS)).split(",")]
    kinds = {k: 0 for k in kinds_used}
    dump = [] if os.environ.get("FUZZ_DUMP") else None
    t0 = time.monotonic()
    for i in range(count):
        key, mt, node = topics[i % len(topics)]
        kind = kinds_used[(i // len(topics)) % len(kinds_used)]
        payload = mutate(rng, mt, kind, node)
        pubs[key].put(payload)
        if dump is not None and key == "ares/vehicle/state":
            dump.append((len(payload), kind))
        sent[key] += 1
        kinds[kind] += 1
        if kind == "oversized":
            oversized[key] += 1
        ahead = t0 + seconds * (i + 1) / count - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
    time.sleep(0.5)
    if dump is not None:
        print(json.dumps(dump), flush=True)
    print(json.dumps({"sent": sent, "oversized": oversized, "kinds": kinds, "seconds": time.monotonic() - t0}), flush=True)
    s.close()


if __name__ == "__main__":
    main()
