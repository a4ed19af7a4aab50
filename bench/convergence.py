"""Integration-step convergence study: the full ascent at RK4 steps of 10, 5, 2.5 and 1.25 ms.

Prints the burnout-state difference of each step from the finest one, which is what chose
sim.integration_step_s in the vehicle data file.
"""
import dataclasses
import json

import numpy as np

from aresim import vehicle
from aresim.flight import simulate
from aresim.models import layout as lo

GIMBALS = [lo.X_DELTA_Y_RAD, lo.X_DELTA_Z_RAD]


def fly_with_substeps(veh, n_sub, duration=None):
    return simulate(dataclasses.replace(veh, n_sub=n_sub), duration)


def state_difference(fa, fb):
    """Largest differences between two final states, by physical group."""
    x0, x1 = fa.x[-1], fb.x[-1]
    return {
        "position_ft": float(np.linalg.norm(x0[lo.X_R_ECI_FT] - x1[lo.X_R_ECI_FT])),
        "velocity_ft_s": float(np.linalg.norm(x0[lo.X_V_ECI_FT_S] - x1[lo.X_V_ECI_FT_S])),
        "attitude_rad": float(2 * np.linalg.norm((x0[lo.X_Q_BI] - x1[lo.X_Q_BI])[:3])),
        "rate_rad_s": float(np.linalg.norm(x0[lo.X_OMEGA_B_RAD_S] - x1[lo.X_OMEGA_B_RAD_S])),
        "eta_in": float(np.abs(x0[lo.X_ETA] - x1[lo.X_ETA]).max()),
        "gimbal_rad": float(np.abs(x0[GIMBALS] - x1[GIMBALS]).max()),
    }


def main():
    veh = vehicle.load(wind="design")
    runs = {n: fly_with_substeps(veh, n) for n in (1, 2, 4, 8)}
    rows = {f"{10 / n:g} ms": state_difference(runs[n], runs[8]) for n in (1, 2, 4)}
    print(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
