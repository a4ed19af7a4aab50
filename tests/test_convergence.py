"""The integration step: halving it changes the burnout state by less than the stated tolerance.

Tolerances (docs/validation.md): position 1e-4 ft, velocity 1e-5 ft/s, attitude 1e-9 rad,
rates 1e-9 rad/s, bending 1e-6 in, gimbal 1e-7 rad, for the 5 ms step against 2.5 ms, design wind.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from convergence import fly_with_substeps, state_difference  # noqa: E402

from aresim import vehicle  # noqa: E402

TOL = {"position_ft": 1e-4, "velocity_ft_s": 1e-5, "attitude_rad": 1e-9, "rate_rad_s": 1e-9,
       "eta_in": 1e-6, "gimbal_rad": 1e-7}


def test_halving_the_step_changes_burnout_state_within_tolerance():
    veh = vehicle.load(wind="design")
    assert veh.n_sub == 2  # the data file's 5 ms step in 10 ms frames
    diff = state_difference(fly_with_substeps(veh, 2), fly_with_substeps(veh, 4))
    for key, tol in TOL.items():
        assert diff[key] < tol, (key, diff[key])
    # and the study is sensitive: a 10 ms step is measurably (if harmlessly) different
    coarse = state_difference(fly_with_substeps(veh, 1), fly_with_substeps(veh, 4))
    assert coarse["eta_in"] > 5 * diff["eta_in"]  # position sits at its round-off floor already
