"""Wire-encoding candidates on the real messages of a flight: encode + decode per message and size.

    .venv/bin/python bench/bench_codec.py [--duration S]

Candidates: the contract's protobuf codec (what aresim uses: checks included), stdlib JSON (the
previous encoding; shortest round-trip floats, no checks) and a CDR-like fixed layout (struct, little
endian, what ROS 2 CDR puts on the wire for these messages; no checks). Sizes are the mean over the
flight's messages of each topic, zstd-compressed MCAP size aside.
"""
import json
import struct
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def messages(duration_s):
    from aresim import vehicle
    from aresim.flight import simulate
    from aresim.messages.types import decode, type_for_key
    from aresim.recording.flight_log import flight_messages
    veh = vehicle.load()
    out = {}
    for key, payload, _t, _seq, _state in flight_messages(veh, simulate(veh, duration_s)):
        mt = type_for_key(key)
        out.setdefault(key, (mt, []))[1].append(decode(mt, payload))
    return out


def _cdr(mt):
    """A CDR-like packed struct: counts and doubles; a field of missing equipment is empty, so the
    layout is keyed on the lengths of the repeated fields."""
    strings = [f.name for f in mt.fields if f.kind == "str"]
    structs = {}

    def layout(lengths):
        fmt, i = "<", 0
        for f in mt.fields:
            if f.count:
                fmt += "I" + "d" * lengths[i]
                i += 1
            else:
                fmt += {"f64": "d", "i64": "q"}.get(f.kind, "")
        return struct.Struct(fmt)

    def enc(m):
        vals, lengths = [], []
        for f in mt.fields:
            if f.count:
                v = m[f.name]
                lengths.append(len(v))
                vals.append(len(v))
                vals.extend(v)
            elif f.kind != "str":
                vals.append(m[f.name])
        key = tuple(lengths)
        st = structs.get(key) or structs.setdefault(key, layout(key))
        tail = b"".join(struct.pack("<I", len(m[s]) + 1) + m[s].encode() + b"\0" for s in strings)
        return struct.pack("<B", len(key)) + st.pack(*vals) + tail

    def dec(b):  # every message of a flight has the same lengths: the one layout seen
        (st,) = structs.values()
        return st.unpack_from(b, 1)
    return enc, dec


def measure(fn, items, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for x in items:
            fn(x)
        best = min(best, time.perf_counter() - t)
    return best / len(items) * 1e6


def main(argv=None):
    from aresim.argtypes import Parser, positive
    p = Parser(description=__doc__.split("\n")[0])
    p.add_argument("--duration", type=positive, default=20.0)
    a = p.parse_args(argv)
    from aresim.messages.types import decode, encode
    rows = []
    for key, (mt, msgs) in messages(a.duration).items():
        pb = [encode(mt, m) for m in msgs]
        js = [json.dumps(m, separators=(",", ":")).encode() for m in msgs]
        cenc, cdec = _cdr(mt)
        cd = [cenc(m) for m in msgs]
        rows.append((key, "protobuf (aresim, checked)", measure(lambda m: encode(mt, m), msgs),
                     measure(lambda b: decode(mt, b), pb), sum(map(len, pb)) / len(pb)))
        rows.append((key, "JSON (stdlib, unchecked)", measure(lambda m: json.dumps(m, separators=(",", ":")).encode(), msgs),
                     measure(json.loads, js), sum(map(len, js)) / len(js)))
        rows.append((key, "CDR-like struct (unchecked)", measure(cenc, msgs), measure(cdec, cd), sum(map(len, cd)) / len(cd)))
    print("| topic | encoding | encode (us) | decode (us) | bytes |")
    print("|---|---|---|---|---|")
    for key, name, e, d, n in rows:
        print(f"| {key} | {name} | {e:.1f} | {d:.1f} | {n:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
