"""Integration-step convergence study: the full ascent at RK4 steps of 10, 5, 2.5 and 1.25 ms.

Prints the burnout-state difference of each step from the finest one, which is what chose
sim.integration_step_s in the vehicle data file.
"""
import dataclasses
import json

import numpy as np

from aresim import vehicle
from aresim.flight import simulate


def fly_with_substeps(veh, n_sub, duration=None):
    return simulate(dataclasses.replace(veh, n_sub=n_sub), duration)


def state_difference(a, b):
    """Largest differences between two final states, by physical group."""
    xa, xb = a.x[-1], b.x[-1]
    return {
        "position_ft": float(np.linalg.norm(xa[0:3] - xb[0:3])),
        "velocity_ft_s": float(np.linalg.norm(xa[3:6] - xb[3:6])),
        "attitude_rad": float(2 * np.linalg.norm(xa[6:9] - xb[6:9])),
        "rate_rad_s": float(np.linalg.norm(xa[10:13] - xb[10:13])),
        "eta_in": float(np.abs(xa[13:19] - xb[13:19]).max()),
        "gimbal_rad": float(np.abs(xa[[25, 27]] - xb[[25, 27]]).max()),
    }


def main():
    veh = vehicle.load(wind="design")
    runs = {n: fly_with_substeps(veh, n) for n in (1, 2, 4, 8)}
    rows = {f"{10 / n:g} ms": state_difference(runs[n], runs[8]) for n in (1, 2, 4)}
    print(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
