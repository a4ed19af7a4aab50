"""What the Rerun view logs per second of sim time: a full ascent through the live viewer's logger
(30 messages per topic and sim second, logged one by one as the viewer node does), with the log
calls and rows per entity, and what a live viewer receives: the chunks and bytes of the live
batcher, flushed every ``LIVE_FLUSH_S`` of sim time as a real-time run flushes it; beside it the
.rrd of ``aresim view F.mcap`` (every row).

    python bench/bench_rerun_log.py [--duration S] [--json F]
"""
import json
import math
import sys
import tempfile
import time
from pathlib import Path


def _live_stream(rr):
    """A recording stream whose batcher flushes only when told (by sim time), into memory."""
    never = rr.ChunkBatcherConfig(flush_tick=1e6, flush_num_bytes=1 << 40, flush_num_rows=1 << 40)
    rec = rr.RecordingStream("aresim-bench", batcher_config=never)
    return rec, rec.binary_stream()


class _Tee:
    """The logger's stream: every call to the live stream and to one stream per entity (its bytes)."""

    def __init__(self, rr, rec):
        self.rr, self.rec, self.per, self.t = rr, rec, {}, None

    def set_time(self, timeline, duration):
        self.t = (timeline, duration)
        self.rec.set_time(timeline, duration=duration)

    def log(self, path, *a, **kw):
        self.rec.log(path, *a, **kw)
        if path not in self.per:
            self.per[path] = _live_stream(self.rr)
            self.per[path][1].read(flush=False)  # the stream's header is not the entity's
        rec = self.per[path][0]
        if self.t is not None:
            rec.set_time(self.t[0], duration=self.t[1])
        rec.log(path, *a, **kw)

    def flush(self):
        self.rec.flush()
        for rec, _ in self.per.values():
            rec.flush()

    def entity_bytes(self):
        return {k: len(s.read(flush=False) or b"") for k, (_, s) in self.per.items()}


def measure(duration_s=None, hz=30.0):
    import numpy as np

    from aresim.flight import simulate
    from aresim.messages.types import decode, type_for_key
    from aresim.recording.flight_log import write_flight
    from aresim.recording.reader import read_messages
    from aresim.recording.rerun_log import (LIVE_FLUSH_S, RerunLogger, _import_rerun,
                                            log_mcap_to_rrd)
    from aresim.vehicle import load
    rr = _import_rerun()
    veh = load()
    duration_s = duration_s or veh.duration_s
    with tempfile.TemporaryDirectory() as d:
        mcap, rrd = Path(d) / "ascent.mcap", Path(d) / "ascent.rrd"
        write_flight(veh, simulate(veh, duration_s), str(mcap), {"command": "bench"})
        rec, stream = _live_stream(rr)
        tee = _Tee(rr, rec)
        logger = RerunLogger(tee, hz=hz, live=True)  # as the live viewer node logs
        logger.setup()
        tee.flush()
        setup_bytes = len(stream.read(flush=False) or b"")
        tee.entity_bytes()
        ent_bytes = {}
        static = logger.calls
        flush_bytes, flush_chunks, seen = [], [], dict(logger.stats)
        next_flush = LIVE_FLUSH_S
        cpu = 0.0
        for m in read_messages(mcap):
            t = m.publish_time / 1e9
            while t >= next_flush:  # the batcher's tick: one chunk per entity with rows since the last
                t0 = time.perf_counter()
                tee.flush()
                cpu += time.perf_counter() - t0
                flush_bytes.append(len(stream.read(flush=False) or b""))
                for k, n in tee.entity_bytes().items():
                    ent_bytes[k] = ent_bytes.get(k, 0) + n
                flush_chunks.append(sum(1 for k, v in logger.stats.items() if v != seen.get(k, 0)))
                seen = dict(logger.stats)
                next_flush += LIVE_FLUSH_S
            if logger.wants(m.topic, t):
                t0 = time.perf_counter()
                logger.log(m.topic, decode(type_for_key(m.topic), m.data, m.topic))
                cpu += time.perf_counter() - t0
        tee.flush()
        flush_bytes.append(len(stream.read(flush=False) or b""))
        for k, n in tee.entity_bytes().items():
            ent_bytes[k] = ent_bytes.get(k, 0) + n
        t0 = time.perf_counter()
        log_mcap_to_rrd(mcap, rrd)
        rrd_wall = time.perf_counter() - t0
        size = rrd.stat().st_size
    per_entity = {k: round(v / duration_s, 2) for k, v in sorted(logger.stats.items()) if v > 1}
    fb = np.asarray(flush_bytes, float)
    return {"duration_s": duration_s, "live_calls_per_sim_s": round((logger.calls - static) / duration_s, 1),
            "live_rows_per_entity_per_sim_s": per_entity,
            "live_bytes_per_entity_per_s": {k: math.floor(v / duration_s) for k, v in sorted(ent_bytes.items())
                                            if v / duration_s >= 1},
            "live_chunks_per_s": round(sum(flush_chunks) / (len(flush_chunks) * LIVE_FLUSH_S), 2),
            "live_bytes_per_s": math.floor(fb.sum() / duration_s), "live_setup_bytes": setup_bytes,
            "live_bytes_per_flush_p50": int(np.percentile(fb, 50)), "live_bytes_per_flush_max": int(fb.max()),
            "live_log_cpu_s_per_sim_s": round(cpu / duration_s, 4),
            "view_rrd_bytes": size, "view_rrd_bytes_per_sim_s": math.floor(size / duration_s),
            "view_rrd_wall_s": round(rrd_wall, 2)}


def main(argv=None):
    from aresim.argtypes import Parser, positive
    p = Parser(description=__doc__.split("\n")[0])
    p.add_argument("--duration", type=positive, default=None)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    r = measure(a.duration)
    print(f"Rerun view of a {r['duration_s']:.0f} s ascent, as a live viewer receives it: "
          f"{r['live_calls_per_sim_s']} log calls per sim second, {r['live_chunks_per_s']} chunks/s, "
          f"{r['live_bytes_per_s']:,} bytes/s (per {r['live_bytes_per_flush_p50']:,} B median a flush, "
          f"max {r['live_bytes_per_flush_max']:,} B; {r['live_setup_bytes']:,} B at the start), logging "
          f"{r['live_log_cpu_s_per_sim_s'] * 1e3:.1f} ms CPU per sim second")
    for k, v in r["live_rows_per_entity_per_sim_s"].items():
        print(f"  {k}: {v} rows, {r['live_bytes_per_entity_per_s'].get(k, 0):,} bytes per sim s")
    print(f"`aresim view F.mcap --rrd` (every row): {r['view_rrd_bytes']:,} B, "
          f"{r['view_rrd_bytes_per_sim_s']:,} B per sim second, {r['view_rrd_wall_s']:.2f} s")
    print(json.dumps(r))
    if a.json:
        Path(a.json).write_text(json.dumps(r, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
