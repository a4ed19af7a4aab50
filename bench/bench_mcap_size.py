"""Where the bytes of one ascent's MCAP are, and what the candidate layouts would make of them.

    python bench/bench_mcap_size.py [FILE.mcap] [--json]

Without a file it flies the reference ascent and writes it as ``aresim run --out`` does. It prints
per channel the messages, the bytes as written (uncompressed) and each channel's payloads alone
compressed with zstd level 3 and 19; the file's chunk, message-index and other bytes; then the whole
file written again with other chunk sizes and zstd levels (with the compression time), without the
message indexes, with the Foxglove transform at 25 Hz, and with the vehicle state cut to the plant
state (the flight condition, 31 of its 61 doubles, recomputable from the state): the last two change
what is recorded and are here for their size only. Each double of this flight costs about 7.5 bytes
compressed: the mantissas of a smooth trajectory are noise to a byte-oriented compressor.
"""
import argparse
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


def reference_file(d):
    from aresim import vehicle
    from aresim.flight import simulate
    from aresim.recording.flight_log import write_flight
    veh = vehicle.load()
    path = Path(d) / "ascent.mcap"
    write_flight(veh, simulate(veh, veh.duration_s), path, {"command": "bench"})
    return path


def records(path):
    """(schemas, channels, messages, summary) of a file, messages in file order."""
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        msgs = list(r.iter_messages(log_time_order=False))
    return msgs, summary


def flight_condition_cut(data):
    """A vehicle state without the fields after the plant state (size only: not a contract message)."""
    from aresim.messages.from_model import VEHICLE_OUTPUT_FIELDS
    from aresim.messages.types import VEHICLE_STATE
    m = VEHICLE_STATE.cls.FromString(data)
    for name, _ix in VEHICLE_OUTPUT_FIELDS:
        m.ClearField(name)
    return m.SerializeToString()


def rewrite(msgs, chunk_size=1 << 20, level=3, transform_every=1, cut_state=False):
    """Bytes of the file written again through aresim's writer, and the seconds spent compressing."""
    from aresim.recording import mcap_out
    buf = io.BytesIO()
    w = mcap_out.McapWriter(buf, chunk_size=chunk_size, zstd_level=level)
    spent = [0.0]
    compress = w._zstd.compress

    def timed(data):
        t0 = time.perf_counter()
        out = compress(data)
        spent[0] += time.perf_counter() - t0
        return out
    w._zstd = type("Timed", (), {"compress": staticmethod(timed)})()
    w.start()
    sids, cids, n_tf = {}, {}, 0
    for sch, ch, m in msgs:
        data = m.data
        if ch.topic == TRANSFORM:
            n_tf += 1
            if (n_tf - 1) % transform_every:
                continue
        if cut_state and ch.topic == "ares/vehicle/state":
            data = flight_condition_cut(data)
        if sch.id not in sids:
            sids[sch.id] = w.register_schema(sch.name, sch.encoding, sch.data)
        if ch.id not in cids:
            cids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, sids[sch.id])
        w.add_message(cids[ch.id], m.log_time, data, m.publish_time, m.sequence)
    w.finish()
    return len(buf.getvalue()), spent[0], sum(c.message_index_length for c in _summary(buf).chunk_indexes)


def _summary(buf):
    from mcap.reader import make_reader
    buf.seek(0)
    return make_reader(buf).get_summary()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("file", nargs="?", help="an MCAP recording (default: the reference ascent, written now)")
    p.add_argument("--json", action="store_true", help="one JSON line at the end")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        path = Path(args.file) if args.file else reference_file(d)
        size = path.stat().st_size
        msgs, summary = records(path)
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
    for label, kw in (("as aresim writes it (1 MiB chunks, zstd 3)", {}),
                      ("256 KiB chunks (the recorder node's)", {"chunk_size": 256 << 10}),
                      ("16 MiB chunks", {"chunk_size": 16 << 20}),
                      ("zstd 9", {"level": 9}), ("zstd 19", {"level": 19}),
                      ("16 MiB chunks, zstd 19", {"chunk_size": 16 << 20, "level": 19}),
                      ("transform at 25 Hz (what is recorded changes)", {"transform_every": 4}),
                      ("vehicle state cut to the plant state (what is recorded changes)", {"cut_state": True}),
                      ("both, zstd 19, 16 MiB chunks, no message indexes",
                       {"transform_every": 4, "cut_state": True, "level": 19, "chunk_size": 16 << 20,
                        "no_index": True})):
        no_index = kw.pop("no_index", False)
        n, spent, idx = rewrite(msgs, **kw)
        if no_index:
            n -= idx
        variants[label] = {"bytes": n, "compress_s": round(spent, 3)}
        print(f"  {label:72s} {n / 1e6:6.2f} MB  (compressing {spent:.2f} s)")
        if not kw and not no_index:
            print(f"  {'  less its message indexes (' + format(idx, ',') + ' bytes)':72s} {(n - idx) / 1e6:6.2f} MB")
    if args.json:
        print(json.dumps({"file_bytes": size, "channels": channels, "chunk_bytes": chunks, "message_index_bytes": index,
                          "variants": variants}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
