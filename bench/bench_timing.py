"""Benchmark: the real-time timing of the node set (``aresim timing``), repeated.

    python bench/bench_timing.py [--duration S] [--repeat N] [--json FILE] [--load N] [--rt-priority P]
                                 [--config launch/hil.toml]

Each repeat flies the node set on the realtime clock for --duration seconds (default 30) with the
observer and the floor (raw Zenoh round trip, 100 Hz sleep-loop lateness in a separate process,
measured during the same run), prints the table and one summary line; the last line is a JSON
object with every repeat's report. The machine's load average is printed with every run: on a
2-core machine other jobs show directly in the jitter and the floor. ``--load N`` runs N busy
loops (ordinary priority) beside the node set for the whole run: what SCHED_FIFO (``--rt-priority``,
default the launch file's 10; 0 = off) buys on a loaded machine. ``--config`` flies another launch
file (``launch/hil.toml``: the C flight computer on its UDP link; the summary adds the link).
"""
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


BUSY = "import time\nend = time.monotonic() + {s}\nwhile time.monotonic() < end:\n    pass\n"


def one(duration, load=0, rt_priority=None, config=None):
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "t.json"
        cmd = [sys.executable, "-m", "aresim.cli", "timing", "--duration", f"{duration:g}", "--json", str(out)]
        if config:
            cmd += ["--config", config]
        if rt_priority is not None:
            cmd += ["--rt-priority", str(rt_priority)]
        hogs = [subprocess.Popen([sys.executable, "-c", BUSY.format(s=duration + 120)]) for _ in range(load)]
        try:
            p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        finally:
            for h in hogs:
                h.kill()
                h.wait()
        if p.returncode != 0 or not out.exists():
            print(p.stderr[-3000:], file=sys.stderr)
            raise SystemExit(f"aresim timing failed ({p.returncode})")
        print(p.stdout)
        return json.loads(out.read_text())


def line(r):
    n = r["nodes"]
    jit = max(v["jitter_p99_ms"] for v in n.values())
    cmp_ = max(v["compute_p99_ms"] for v in n.values())
    ovr = sum(v["overruns"] for v in n.values())
    lat = max(v["latency_p99_ms"] for v in r["links"].values())
    drop = sum(v["dropped"] for v in r["links"].values())
    e, f = r["e2e_latency_ms"], r["floor"]
    link = next((v["fc_link"] for v in n.values() if v.get("fc_link")), None)
    fc = (f"; flight-computer link rtt p50 {link['rtt_p50_ms']:.3f} p99 {link['rtt_p99_ms']:.3f} ms, computer's "
          f"compute p99 {link['fc_compute_p99_ms'] * 1e3:.0f} us, lost {link['lost']}") if link else ""
    return (f"{r['duration_s']:g} s, load {r['load_average'][0]:.2f}, {r.get('busy_loops', 0)} busy loops, "
            f"{next(iter(n.values())).get('sched')}: node jitter p99 max {jit:.3f} ms, compute p99 max "
            f"{cmp_:.3f} ms, overruns {ovr}, link latency p99 max {lat:.3f} ms, dropped {drop}, e2e p50 {e['p50']:.3f} "
            f"p99 {e['p99']:.3f} ms; floor: zenoh rtt p50 {f['zenoh_rtt_p50_ms']:.3f} p99 {f['zenoh_rtt_p99_ms']:.3f} ms, "
            f"sleep late p99 {f['sleep_late_p99_ms']:.3f} ms{fc}")


def main():
    from aresim.argtypes import Parser, count, positive, positive_int, rt_priority
    ap = Parser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=positive, default=30.0)
    ap.add_argument("--repeat", type=positive_int, default=1)
    ap.add_argument("--json", default=None)
    ap.add_argument("--load", type=count, default=0, help="busy loops beside the node set")
    ap.add_argument("--rt-priority", type=rt_priority, default=None, help="SCHED_FIFO priority (0 = off)")
    ap.add_argument("--config", default=None, help="launch file (default launch/reference.toml)")
    a = ap.parse_args()
    reps = []
    for i in range(a.repeat):
        r = one(a.duration, a.load, a.rt_priority, a.config)
        r["busy_loops"] = a.load
        reps.append(r)
        print(f"run {i + 1}: {line(r)}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(reps, indent=1))
    print(json.dumps({"cpus": os.cpu_count(), "runs": reps}))


if __name__ == "__main__":
    main()
