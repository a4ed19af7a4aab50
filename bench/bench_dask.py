"""Monte Carlo on Dask: the same campaign on a local cluster of one worker, then of two.

    python bench/bench_dask.py [--runs 160] [--duration 128]

Each cluster is a ``distributed.LocalCluster`` of single-threaded worker processes on loopback; the
workers load numba's cached batch kernel in a warm-up task before the clock starts. Prints both wall
times, the speed-up of two workers over one and whether the results are identical (they must be:
each task draws its runs from (seed, k)), then a JSON line.
"""
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def campaign_on(n_workers, camp, runs, duration_s, seed=5):
    from distributed import Client, LocalCluster

    from aresim.analysis import montecarlo as mc
    with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=40) as cluster, Client(cluster) as client:
        # every worker loads the kernel before the clock (tasks of a warm-up campaign may all go to one)
        client.wait_for_workers(n_workers)
        client.run(mc.warm_up, camp)
        t0 = time.perf_counter()
        res = mc.run_campaign(camp, runs=runs, seed=seed, duration_s=duration_s, scheduler=client,
                              chunk=max(1, runs // (8 * n_workers)), progress=False)
        return res, time.perf_counter() - t0


def main(argv=None):
    from aresim.argtypes import Parser, positive, positive_int
    ap = Parser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=positive_int, default=160)
    ap.add_argument("--duration", type=positive, default=128.0)
    a = ap.parse_args(argv)
    from aresim.analysis.campaign import load_campaign
    camp = load_campaign()
    r1, w1 = campaign_on(1, camp, a.runs, a.duration)
    r2, w2 = campaign_on(2, camp, a.runs, a.duration)
    same = bool(np.array_equal(r1.summaries, r2.summaries) and np.array_equal(r1.dmat, r2.dmat))
    print(f"Dask, {a.runs} runs of {a.duration:g} s: 1 worker {w1:.1f} s ({a.runs / w1:.2f} runs/s), "
          f"2 workers {w2:.1f} s ({a.runs / w2:.2f} runs/s): speed-up {w1 / w2:.2f}x; results identical: {same}")
    print(json.dumps({"runs": a.runs, "duration_s": a.duration, "one_worker_s": w1, "two_workers_s": w2,
                      "speedup": w1 / w2, "identical": same}))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
