"""Monte Carlo throughput: N dispersed ascents of the reference campaign (default 1,000 to burnout) on
all local cores; prints runs/s and the total against the issue-8 target (1,000 runs in 120 s).

    .venv/bin/python bench/bench_montecarlo.py [--runs N] [--threads T] [--duration S] [--seed S]

The kernel is compiled (or loaded from numba's cache) before the clock starts; that time is printed
separately. A serial sample (--serial N runs on one thread) gives the per-core cost and the scaling.
"""
import json
import os
import sys
import time

from aresim.analysis import montecarlo as mc

TARGET_RUNS, TARGET_S = 1000, 120.0


def main(argv=None):
    from aresim.argtypes import Parser, count, positive, positive_int, seed
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=positive_int, default=TARGET_RUNS)
    ap.add_argument("--threads", type=positive_int, default=None)
    ap.add_argument("--duration", type=positive, default=None, help="seconds of flight (default: burnout)")
    ap.add_argument("--seed", type=seed, default=2008)
    ap.add_argument("--serial", type=count, default=0, help="also fly this many runs on one thread first")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    camp = mc.resolve_campaign(None)
    t0 = time.perf_counter()
    mc.warm_up(camp)
    compile_s = time.perf_counter() - t0
    out = {"campaign": camp.name, "compile_or_cache_s": round(compile_s, 2), "cpus": mc.default_threads(),
           "load_avg_before": os.getloadavg()[0]}
    if a.serial:
        r = mc.run_campaign(camp, runs=a.serial, seed=a.seed, first=10 ** 6, duration_s=a.duration, threads=1,
                            progress=False)
        out["serial_runs_per_s"] = round(a.serial / r.wall_s, 3)
    res = mc.run_campaign(camp, runs=a.runs, seed=a.seed, duration_s=a.duration, threads=a.threads,
                          progress=not a.quiet)
    rate = a.runs / res.wall_s
    out.update({"runs": a.runs, "duration_s": res.duration_s, "threads": a.threads or mc.default_threads(),
                "wall_s": round(res.wall_s, 2), "runs_per_s": round(rate, 3),
                "projected_1000_runs_s": round(TARGET_RUNS / rate, 1),
                "target_1000_runs_s": TARGET_S, "within_target": TARGET_RUNS / rate <= TARGET_S,
                "load_avg_after": os.getloadavg()[0]})
    if a.serial:
        out["thread_scaling"] = round(rate / out["serial_runs_per_s"], 2)
    print(f"{a.runs} runs of {res.duration_s:g} s in {res.wall_s:.1f} s: {rate:.2f} runs/s "
          f"(1,000 runs: {TARGET_RUNS / rate:.0f} s, target {TARGET_S:.0f} s)", file=sys.stderr)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
