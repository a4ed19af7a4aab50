"""Where the bytes of one ascent's MCAP are, and what other layouts and rates would make of them.

    python bench/bench_mcap_size.py [FILE.mcap] [--wind none|design|gust] [--json]

Without a file it flies the reference ascent in the paper's design wind (as ``make run``) and
writes it as ``aresim run --wind design --out`` does. It prints per channel the messages, the bytes
as written (uncompressed) and each channel's payloads alone compressed with zstd level 3 and 19;
the file's chunk, message-index and other bytes; then the file written again with other chunk
sizes and zstd settings (with the compression time) and with message indexes. Without a file it
also writes the flight again with what is recorded changed, one thing at a time, back to the
layout before the recording was made smaller: the flight condition at 10 Hz and at every frame,
the Foxglove transform with every state, a wall stamp per message, the schema with
descriptor.proto; and with the aft-skirt gyros' rates in the IMU samples (the blended controller's
vehicle carries them). Each double of this flight costs about 7.5 bytes compressed: the mantissas of a
smooth trajectory are noise to a byte-oriented compressor.
"""
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import zstandard

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

TRANSFORM = "ares/vehicle/transform"


def fly(wind):
    from aresim import vehicle
    from aresim.flight import simulate
    veh = vehicle.load(wind=wind)
    return veh, simulate(veh, veh.duration_s)


def write(veh, flight, path):
    from aresim.recording.flight_log import write_flight
    write_flight(veh, flight, path, {"command": "bench"})
    return Path(path).stat().st_size


@contextlib.contextmanager
def changed(what):
    """The writer with one of the recording's earlier choices back (for the size alone)."""
    import time as _time

    from aresim.messages import from_model, types
    from aresim.recording import flight_log, foxglove, writer
    saved = []

    def put(obj, name, value):
        saved.append((obj, name, getattr(obj, name)))
        setattr(obj, name, value)
    if what == "condition 10 Hz":
        put(from_model, "CONDITION_HZ", 10.0)
    elif what == "condition every frame":
        put(from_model, "CONDITION_HZ", 100.0)
    elif what == "transform every state":
        put(foxglove, "TRANSFORM_HZ", 1e9)
    elif what == "stamp per message":
        # the flight's messages as if each took the wall clock when made
        put(flight_log, "flight_messages", _stamped(flight_log.flight_messages, _time.time_ns))
    elif what == "aft-skirt gyro rates":
        # the IMU samples with the aft-skirt gyros' rates, as the blended controller's vehicle records them
        from aresim import vehicle
        put(vehicle.Vehicle, "aft_gyros_fitted", True)
    elif what == "schema with descriptor.proto":
        from aresim.messages import aresim_pb2
        put(writer, "_FDS", [types.descriptor_set(aresim_pb2.DESCRIPTOR)])
    try:
        yield
    finally:
        for obj, name, value in reversed(saved):
            setattr(obj, name, value)


def _stamped(messages, clock):
    def each(veh, flight, wall_ns=clock):
        from aresim.messages.types import type_for_key
        for key, payload, t_s, seq, state in messages(veh, flight, wall_ns):
            mt = type_for_key(key)
            m = mt.cls.FromString(payload)
            m.stamp_ns = clock()
            yield key, m.SerializeToString(), t_s, seq, state
    return each


def records(path):
    """(schemas, channels, messages, summary) of a file, messages in file order."""
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        msgs = list(r.iter_messages(log_time_order=False))
    return msgs, summary


def rewrite(msgs, chunk_size=1 << 20, level=None, message_indexes=False):
    """Bytes of the file written again through aresim's writer, and the seconds spent compressing."""
    from aresim.recording import mcap_out
    buf = io.BytesIO()
    w = mcap_out.McapWriter(buf, chunk_size=chunk_size, zstd_level=level, message_indexes=message_indexes)
    spent = [0.0]
    compress = w._zstd.compress

    def timed(data):
        t0 = time.perf_counter()
        out = compress(data)
        spent[0] += time.perf_counter() - t0
        return out
    w._zstd = type("Timed", (), {"compress": staticmethod(timed)})()
    w.start()
    sids, cids = {}, {}
    for sch, ch, m in msgs:
        data = m.data
        if sch.id not in sids:
            sids[sch.id] = w.register_schema(sch.name, sch.encoding, sch.data)
        if ch.id not in cids:
            cids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, sids[sch.id])
        w.add_message(cids[ch.id], m.log_time, data, m.publish_time, m.sequence)
    w.finish()
    return len(buf.getvalue()), spent[0]


def main(argv=None):
    from aresim.argtypes import Parser
    p = Parser(description=__doc__.split("\n")[0])
    p.add_argument("file", nargs="?", help="an MCAP recording (default: the reference ascent, written now)")
    p.add_argument("--wind", default="design", choices=("none", "design", "gust"),
                   help="the flight's wind without a file (default: the paper's design wind, as make run)")
    p.add_argument("--json", action="store_true", help="one JSON line at the end")
    args = p.parse_args(argv)
    recorded = {}
    with tempfile.TemporaryDirectory() as d:
        if args.file:
            path = Path(args.file)
        else:
            veh, flight = fly(args.wind)
            path = Path(d) / "ascent.mcap"
            write(veh, flight, path)
            for what in ("condition 10 Hz", "condition every frame", "transform every state", "stamp per message",
                         "aft-skirt gyro rates", "schema with descriptor.proto"):
                with changed(what):
                    recorded[what] = write(veh, flight, Path(d) / "changed.mcap")
        try:
            size = path.stat().st_size
            msgs, summary = records(path)
            if summary is None:
                raise ValueError("no summary (torn, damaged or not MCAP)")
        except Exception as e:  # noqa: BLE001  the mcap reader raises several kinds for a damaged file
            p.exit(2, f"{p.prog}: error: {path}: {e.strerror if isinstance(e, OSError) and e.strerror else e}\n")
    by = {}
    for _sch, ch, m in msgs:
        by.setdefault(ch.topic, []).append(m.data)
    z3, z19 = zstandard.ZstdCompressor(level=3), zstandard.ZstdCompressor(level=19)
    print(f"{path.name}: {size:,} bytes, {len(msgs):,} messages, {len(summary.chunk_indexes)} chunks")
    print(f"{'channel':26s} {'messages':>9s} {'bytes':>11s} {'zstd 3':>11s} {'zstd 19':>11s}")
    channels = {}
    for topic, ds in sorted(by.items()):
        raw = b"".join(ds)
        channels[topic] = {"messages": len(ds), "bytes": len(raw), "zstd3": len(z3.compress(raw)),
                           "zstd19": len(z19.compress(raw))}
        c = channels[topic]
        print(f"{topic:26s} {c['messages']:9,d} {c['bytes']:11,d} {c['zstd3']:11,d} {c['zstd19']:11,d}")
    chunks = sum(c.compressed_size for c in summary.chunk_indexes)
    index = sum(c.message_index_length for c in summary.chunk_indexes)
    print(f"file: chunks {chunks:,} (compressed from {sum(c.uncompressed_size for c in summary.chunk_indexes):,}), "
          f"message indexes {index:,}, the rest {size - chunks - index:,}")
    variants = {}
    for label, kw in (("as aresim writes it (1 MiB chunks, zstd level 1 with 4-byte matches)", {}),
                      ("256 KiB chunks (the recorder node's)", {"chunk_size": 256 << 10}),
                      ("16 MiB chunks", {"chunk_size": 16 << 20}),
                      ("zstd level 3 (the default parameters)", {"level": 3}),
                      ("zstd level 9", {"level": 9}), ("zstd level 19", {"level": 19}),
                      ("with message indexes", {"message_indexes": True})):
        n, spent = rewrite(msgs, **kw)
        variants[label] = {"bytes": n, "compress_s": round(spent, 3)}
        print(f"  {label:72s} {n / 1e6:6.2f} MB  (compressing {spent:.2f} s)")
    if recorded:
        print("the flight written with one thing recorded as before (what is recorded changes):")
        for label, n in recorded.items():
            variants[label] = {"bytes": n}
            print(f"  {label:72s} {n / 1e6:6.2f} MB  ({(n - size) / 1e6:+.2f} MB)")
    if args.json:
        print(json.dumps({"file_bytes": size, "channels": channels, "chunk_bytes": chunks, "message_index_bytes": index,
                          "variants": variants}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
