"""The integration step: the reference flight's scheme against a 0.5 ms reference.

The data file's step is the cheapest whose burnout position stays within 1 ft and whose peak bending
coordinate stays within 0.1 % of a 0.5 ms flight (docs/validation.md); this keeps it there, in the
design wind (gimbal and bending busier than in still air), and checks that the study can see the
step at all.
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from convergence import fly_with_substeps, state_difference  # noqa: E402

from aresim import vehicle  # noqa: E402
from aresim.models import layout as lo  # noqa: E402

POSITION_FT = 1.0
PEAK_ETA_REL = 1e-3


def peak_eta(f):
    return float(np.abs(f.x[:, lo.X_ETA]).max())


def test_the_data_files_step_is_within_1_ft_and_0_1_percent_of_a_half_millisecond_flight():
    veh = vehicle.load(wind="design")
    assert veh.n_sub == 1  # the data file's 10 ms step: one RK4 step a 10 ms frame
    fine = fly_with_substeps(veh, 20)
    ours = fly_with_substeps(veh, veh.n_sub)
    diff = state_difference(ours, fine)
    assert diff["position_ft"] < POSITION_FT, diff
    assert abs(peak_eta(ours) / peak_eta(fine) - 1.0) < PEAK_ETA_REL
    # the study sees the step: halving it brings the flight closer to the reference
    half = state_difference(fly_with_substeps(veh, 2), fine)
    assert half["eta_in"] < diff["eta_in"] and half["gimbal_rad"] < diff["gimbal_rad"], (half, diff)
