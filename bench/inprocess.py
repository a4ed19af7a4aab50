"""In-process speed: real-time factor of the full ascent (median of runs), memory, and the cost of one
plant derivative (the hot path) measured in compiled code."""
import json
import resource
import statistics
import sys
import time

import numpy as np
from numba import njit

from aresim import vehicle
from aresim.flight import simulate
from aresim.models.plant import nominal_dispersion, step


@njit(cache=True)
def _many_frames(p, d, x, u, n, dt, n_sub):
    # the derivative as the integrator calls it: inside RK4 frames, from a flight state
    y = x.copy()
    for i in range(n):
        y = step(p, d, 60.0 + i * dt, y, u, dt, n_sub)
    return y


def main(runs=5):
    veh = vehicle.load()
    simulate(veh, 1.0)  # compile / load the cache
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        simulate(veh)
        walls.append(time.perf_counter() - t0)
    wall = statistics.median(walls)
    f = simulate(veh, 60.0)
    x = f.x[-1].copy()
    d, u = nominal_dispersion(), np.zeros(3)
    _many_frames(veh.plant, d, x, u, 2, veh.dt_frame_s, veh.n_sub)
    n = 20_000
    t0 = time.perf_counter()
    _many_frames(veh.plant, d, x, u, n, veh.dt_frame_s, veh.n_sub)
    per_deriv = (time.perf_counter() - t0) / (n * 4 * veh.n_sub)
    n_derivs = 4 * veh.n_sub * round(veh.duration_s / veh.dt_frame_s)
    out = {
        "flight_s": veh.duration_s,
        "wall_median_s": wall,
        "rtf_median": veh.duration_s / wall,
        "deriv_us": per_deriv * 1e6,
        "derivs_per_flight": n_derivs,
        "deriv_share": per_deriv * n_derivs / wall,
        "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
