"""Publish malformed payloads on every topic of a running node set (run by tests/test_fuzz.py):

    python tests/fuzz_inject.py BASE_PORT N_PORTS COUNT SECONDS SEED

Kinds, in turn: random bytes, a valid message cut short, a field sent with the wrong wire type,
oversized (> 64 KiB, an unknown field), NaN / Inf in a number or an array, a missing field, an array
of the wrong length, a string too long. Every payload is invalid for its topic; its frame is -1
(never newer than a real one). Prints one JSON line {"sent": {topic: n}, "oversized": {topic: n},
"kinds": {kind: n}} at the end.

``FUZZ_KINDS=random,truncated,...`` restricts the kinds; ``FUZZ_DUMP=1`` prints the (length, kind)
of every payload on ares/vehicle/state first.

Finding: on Zenoh's low-latency transport (reference.toml) a payload over 64 KiB is sometimes not
delivered (and now and then a neighbouring one with it); without the oversized kind every payload
arrives.
"""
import json
import math
import os
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aresim.messages.types import ALL, STATUS  # noqa: E402
from aresim.nodes.common import zenoh_open  # noqa: E402

NODES = ("dynamics", "sensors", "guidance", "controller")


def valid(mt, node=None):
    m = {}
    for f in mt.fields:
        if f.count:
            m[f.name] = [0.25] * f.count
        elif f.kind == "f64":
            m[f.name] = 0.5
        elif f.kind == "i64":
            m[f.name] = 1
        else:
            m[f.name] = node or "x"
    m["frame"] = -1
    m["stamp_ns"] = time.time_ns()
    if "q_meas_bi" in m:
        m["q_meas_bi"] = [0.0, 0.0, 0.0, 1.0]
    return m


def raw(mt, m):
    """Wire bytes of a dict without the contract's checks (what a foreign publisher can send)."""
    pb = mt.cls()
    for k, v in m.items():
        if isinstance(v, list):
            getattr(pb, k).extend(v)
        else:
            setattr(pb, k, v)
    return pb.SerializeToString()


def _varint(n):
    out = bytearray()
    while True:
        b, n = n & 0x7F, n >> 7
        out.append(b | (0x80 if n else 0))
        if not n:
            return bytes(out)


def mutate(rng, mt, kind, node=None):
    m = valid(mt, node)
    fields = [f for f in mt.fields if f.name != "frame"]
    f = rng.choice(fields)
    number = mt.cls.DESCRIPTOR.fields_by_name[f.name].number
    if kind == "random":
        return rng.randbytes(rng.randint(0, 2000))
    if kind == "truncated":
        b = raw(mt, m)
        return b[:rng.randint(0, len(b) - 1)]
    if kind == "wrong_type":  # the field again, as a varint where a double or a length-delimited value goes
        del m[f.name]
        wire = 0 if f.kind != "i64" else 5
        value = _varint(7) if wire == 0 else b"\x00\x00\x80\x3f"
        return raw(mt, m) + _varint(number << 3 | wire) + value
    if kind == "oversized":
        pad = rng.randbytes(65536 + rng.randint(1, 50_000))
        return raw(mt, m) + _varint(999 << 3 | 2) + _varint(len(pad)) + pad
    if kind == "nonfinite":
        f = rng.choice([x for x in fields if x.kind.startswith("f64")])
        bad = rng.choice([math.nan, math.inf, -math.inf])
        m[f.name] = [bad] + [0.0] * (f.count - 1) if f.count else bad
        return raw(mt, m)
    if kind == "missing":
        del m[f.name]
        return raw(mt, m)
    if kind == "length":
        arrays = [x for x in fields if x.count] or [f]
        f = rng.choice(arrays)
        if not f.count:  # a message without arrays: drop a field instead
            del m[f.name]
        else:
            m[f.name] = [0.0] * rng.choice([0, f.count - 1, f.count + 1, 3 * f.count])
        return raw(mt, m)
    if kind == "long_string":
        strings = [x for x in fields if x.kind == "str"]
        if not strings:  # a message without strings: a field cut in its middle
            b = raw(mt, m)
            return b[:-1]
        m[rng.choice(strings).name] = "x" * rng.randint(65, 400)
        return raw(mt, m)
    raise ValueError(kind)


KINDS = ("random", "truncated", "wrong_type", "oversized", "nonfinite", "missing", "length", "long_string")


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
