"""What the Rerun view logs per second of sim time: a full ascent through the live viewer's logger
(30 messages per topic and sim second, logged one by one as the viewer node does) into an .rrd, with
the entity updates and the rows per entity, the chunks the live batcher would send and the bytes.

    python bench/bench_rerun_log.py [--duration S] [--json F]
"""
import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path


def measure(duration_s=None, hz=30.0):
    from aresim.flight import simulate
    from aresim.messages.types import decode, type_for_key
    from aresim.recording.flight_log import write_flight
    from aresim.recording.reader import read_messages
    from aresim.recording.rerun_log import LIVE_FLUSH_S, LIVE_SERIES_HZ, RerunLogger, start_rerun
    from aresim.vehicle import load
    veh = load()
    duration_s = duration_s or veh.duration_s
    with tempfile.TemporaryDirectory() as d:
        mcap, rrd = Path(d) / "ascent.mcap", Path(d) / "ascent.rrd"
        write_flight(veh, simulate(veh, duration_s), str(mcap), {"command": "bench"})
        viewer = start_rerun(f"save:{rrd}", blueprint=False)
        logger = RerunLogger(viewer.rec, hz=hz, series_hz=LIVE_SERIES_HZ)  # as the live viewer node logs
        logger.setup()
        static = logger.calls
        t0 = time.perf_counter()
        for m in read_messages(mcap):
            if logger.wants(m.topic, m.publish_time / 1e9):
                logger.log(m.topic, decode(type_for_key(m.topic), m.data, m.topic))
        wall = time.perf_counter() - t0
        viewer.close()
        size = rrd.stat().st_size
    per_entity = {k: round(v / duration_s, 2) for k, v in sorted(logger.stats.items()) if v > 1}
    # the live batcher sends one chunk per entity that has rows in a flush
    chunks = sum(min(rate, 1.0 / LIVE_FLUSH_S) for rate in per_entity.values())
    return {"duration_s": duration_s, "updates_per_sim_s": round((logger.calls - static) / duration_s, 1),
            "per_entity_per_sim_s": per_entity, "live_chunks_per_s": round(chunks, 1),
            "rrd_bytes": size, "rrd_bytes_per_sim_s": math.floor(size / duration_s),
            "log_cpu_s_per_sim_s": round(wall / duration_s, 4)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    r = measure(a.duration)
    print(f"Rerun view of a {r['duration_s']:.0f} s ascent: {r['updates_per_sim_s']} entity updates per sim second, "
          f"{r['rrd_bytes_per_sim_s']:,} bytes per sim second ({r['rrd_bytes']:,} B .rrd), "
          f"{r['live_chunks_per_s']} chunks/s to a live viewer, logging {r['log_cpu_s_per_sim_s'] * 1e3:.1f} ms CPU "
          "per sim second")
    for k, v in r["per_entity_per_sim_s"].items():
        print(f"  {k}: {v} per sim s")
    if a.json:
        Path(a.json).write_text(json.dumps(r, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
