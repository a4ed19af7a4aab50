"""`make bench`: every benchmark of the project, then one markdown table of the headline figures.

Each benchmark runs as its own process (as a user would run it); their full output streams through,
and the table at the end is what the README's benchmark table copies. On a 2-core machine anything
else running costs these figures directly: the load average is printed with the table.
"""
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable


def run(args, timeout=1800):
    print(f"\n$ {' '.join(args)}", flush=True)
    t0 = time.perf_counter()
    p = subprocess.run([PY, *args] if args[0].endswith(".py") or args[0] == "-m" else args, cwd=ROOT,
                       capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - t0
    sys.stdout.write(p.stdout[-6000:])
    if p.returncode != 0:
        sys.stdout.write(p.stderr[-3000:])
    return p, wall


def last_json(text):
    for line in reversed(text.strip().splitlines()):
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                pass
    return {}


def main():
    rows = []
    load0 = os.getloadavg()[0]

    p, _ = run(["bench/inprocess.py", "5"])
    r = last_json(p.stdout)
    if r:
        rows.append(("in-process full ascent (128 s), real-time factor, median of 5",
                     f"{r['rtf_median']:.0f}x ({r['wall_median_s']:.2f} s wall)"))
        rows.append(("plant derivative inside RK4 (the hot path)", f"{r['deriv_us']:.2f} us per call, "
                     f"{r['derivs_per_flight']} calls per flight"))
        rows.append(("in-process peak memory (max RSS)", f"{r['max_rss_mb']:.0f} MB"))

    import tempfile
    with tempfile.TemporaryDirectory() as d:
        walls = []
        for _ in range(3):  # warm: the first run may load the numba cache from disk
            out = Path(d) / "run.mcap"
            p, wall = run(["-m", "aresim.cli", "run", "--out", str(out)])
            walls.append(wall)
        rows.append(("`aresim run --out F.mcap`, whole warm command (128 s flight, recorded), best of 3",
                     f"{min(walls):.2f} s ({128.0 / min(walls):.0f}x real time); the file {out.stat().st_size / 1e6:.1f} MB"))

    p, _ = run(["bench/bench_lockstep.py"])
    r = last_json(p.stdout)
    if r:
        hop = r["raw_hop"]
        rows.append(("lockstep node set, full ascent, real-time factor", f"{r['best_real_time_factor']:.1f}x"))
        rows.append(("raw Zenoh hop measured in the same run (one-way p50 / p99)",
                     f"{hop['one_way_p50_us']:.0f} / {hop['one_way_p99_us']:.0f} us"))
        if r.get("ring"):
            rows.append(("bare Zenoh ring (3 processes, 3 messages in flight, no aresim code), 3 runs",
                         ", ".join(f"{x['real_time_factor']:.1f}x" for x in r["ring"])
                         + f" ({min(x['cpu_per_message_us'] for x in r['ring']):.0f}-"
                           f"{max(x['cpu_per_message_us'] for x in r['ring']):.0f} us of CPU a message)"))
        fc = r.get("frame_cost")
        if fc:
            rows.append(("Zenoh's CPU per message (put and receipt, both processes) and a lockstep frame's",
                         f"{fc['cpu_per_message_us']:.0f} us; {fc['messages_per_frame']:.2f} messages a frame: "
                         f"{fc['zenoh_cpu_per_frame_us']:.0f} us a frame ({fc['cores']} cores give "
                         f"{fc['cpu_per_frame_at_50x_us']:.0f} us at 50x)"))

    p, _ = run(["bench/bench_montecarlo.py", "--runs", "1000"], timeout=3600)
    r = last_json(p.stdout)
    if r:
        rows.append(("Monte Carlo, 1,000 dispersed ascents to burnout, 2 threads",
                     f"{r['wall_s']:.0f} s ({r['runs_per_s']:.2f} runs/s; target 120 s)"))

    p, _ = run(["bench/bench_dask.py"], timeout=1200)
    r = last_json(p.stdout)
    if r:
        rows.append(("Monte Carlo on Dask (LocalCluster), 160 ascents: 1 worker / 2 workers, speed-up",
                     f"{r['one_worker_s']:.1f} / {r['two_workers_s']:.1f} s, {r['speedup']:.2f}x"
                     f"{'' if r['identical'] else ' (results DIFFER)'}"))

    p, _ = run(["bench/vs_jsbsim.py", "--rounds", "5"], timeout=1200)
    r = last_json(p.stdout)
    if r:
        rows.append(("JSBSim's J246 ascent and aresim's, alternately (`bench/vs_jsbsim.py`): real-time factors, ratio",
                     f"{r['jsbsim_rtf']:.0f}x / {r['aresim_rtf']:.0f}x, aresim / JSBSim = {r['ratio']:.2f}"))

    p, _ = run(["bench/bench_recorder.py"])
    m = re.search(r"recorder throughput limit: ([\d,]+) msg/s", p.stdout)
    if m:
        rows.append(("recorder throughput limit", f"{m.group(1)} msg/s (the node set needs 320)"))

    p, _ = run(["bench/bench_rerun_log.py"])
    r = last_json(p.stdout)
    if r:
        rows.append(("what a live Rerun viewer receives of a real-time ascent (`bench/bench_rerun_log.py`): log calls, "
                     "chunks and bytes per second",
                     f"{r['live_calls_per_sim_s']:.0f} calls/s, {r['live_chunks_per_s']:.1f} chunks/s, "
                     f"{r['live_bytes_per_s'] / 1e3:.1f} kB/s; `aresim view F.mcap` .rrd {r['view_rrd_bytes'] / 1e6:.2f} MB"))

    p, _ = run(["bench/bench_mcap_size.py", "--json"])
    r = last_json(p.stdout)
    if r:
        ch, v = r["channels"], r["variants"]
        rows.append(("one ascent's MCAP (`aresim run --wind design --out`), where the bytes are "
                     "(`bench/bench_mcap_size.py`)",
                     f"{r['file_bytes'] / 1e6:.2f} MB (target 5.0): vehicle state "
                     f"{ch['ares/vehicle/state']['zstd3'] / 1e6:.2f} MB compressed; with message indexes "
                     f"{v['with message indexes']['bytes'] / 1e6:.2f} MB, the condition at 10 Hz "
                     f"{v['condition 10 Hz']['bytes'] / 1e6:.2f} MB"))

    for label, args in (("real-time 60 s (`aresim timing --duration 60`)", ["--duration", "60"]),
                        ("real-time 60 s through the C flight computer (`--config launch/hil.toml`)",
                         ["--duration", "60", "--config", "launch/hil.toml"]),
                        ("real-time 20 s beside 2 busy loops, SCHED_FIFO 10", ["--duration", "20", "--load", "2"]),
                        ("real-time 20 s beside 2 busy loops, ordinary scheduler",
                         ["--duration", "20", "--load", "2", "--rt-priority", "0"])):
        p, _ = run(["bench/bench_timing.py", *args])
        r = last_json(p.stdout)
        reps = r.get("runs") or []
        if not reps:
            continue
        t = reps[-1]
        jit = max(v["jitter_p99_ms"] for v in t["nodes"].values())
        over = sum(v["overruns"] for v in t["nodes"].values())
        stall = sum(v.get("overruns_in_machine_stalls", 0) for v in t["nodes"].values())
        e, f = t["e2e_latency_ms"], t["floor"]
        rows.append((f"{label}: worst node jitter p99; overruns (in machine stalls); sensor-to-actuator p50 / p99",
                     f"{jit:.2f} ms; {over} ({stall}); {e['p50']:.2f} / {e['p99']:.2f} ms"))
        link = next((v["fc_link"] for v in t["nodes"].values() if v.get("fc_link")), None)
        if link:
            rows.append((f"{label}: link round trip p50 / p99, the C computer's compute p99, cycles lost",
                         f"{link['rtt_p50_ms']:.2f} / {link['rtt_p99_ms']:.2f} ms, {link['fc_compute_p99_ms'] * 1e3:.0f} us, "
                         f"{link['lost']}"))
        rows.append((f"{label}: machine floor, Zenoh RTT p50 / p99, sleep lateness p99, host steal",
                     f"{f['zenoh_rtt_p50_ms']:.2f} / {f['zenoh_rtt_p99_ms']:.2f} ms, {f['sleep_late_p99_ms']:.2f} ms, "
                     f"{f.get('cpu_steal_pct', 0):.1f} %"))

    p, wall = run([str(ROOT / ".venv/bin/aresim") if (ROOT / ".venv/bin/aresim").exists() else "aresim",
                   "linearize", "--time", "60"])
    rows.append(("`aresim linearize --time 60` (whole command)", f"{wall:.2f} s"))

    p, wall = run(["-m", "aresim.cli", "checkcase", "--all"])
    rows.append(("`aresim checkcase --all` (ten NESC cases, whole command)", f"{wall:.1f} s"))

    print(f"\n## Benchmarks (load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after, "
          f"{os.cpu_count()} cores)\n")
    print("| what | figure |\n|---|---|")
    for what, fig in rows:
        print(f"| {what} | {fig} |")


if __name__ == "__main__":
    main()
