"""Closed-loop effect of loop timing (issue #6 item 4): the impaired flight is the same flight."""
import math

import numpy as np
import pytest

from aresim import vehicle
from aresim.analysis.timing_effect import T_FROM_S, fly_impaired
from aresim.flight import simulate
from aresim.models import layout as lo


@pytest.fixture(scope="module")
def gust():
    return vehicle.load(wind="gust")


def test_unimpaired_link_is_the_in_process_flight(gust):
    att, gim, eta = fly_impaired(gust, 70.0)
    f = simulate(gust, 70.0)
    k0 = int(round(T_FROM_S / gust.dt_frame_s))
    # frame k's controller output and the state after frame k's integration, as fly_impaired sees them
    qe = f.cmd[k0:-1, [lo.CMD_Q_ERR_PITCH, lo.CMD_Q_ERR_YAW]]
    assert att == math.degrees(2.0 * np.abs(qe).max())
    assert gim == math.degrees(np.abs(f.x[k0 + 1:, [lo.X_DELTA_Y_RAD, lo.X_DELTA_Z_RAD]]).max())
    assert eta == np.abs(f.x[k0 + 1:, lo.X_ETA]).max()


def test_delay_and_loss_raise_the_gust_response(gust):
    base = fly_impaired(gust, 70.0)
    slow = fly_impaired(gust, 70.0, extra_delay_frames=8)
    lossy = fly_impaired(gust, 70.0, loss=0.2, seed=3)
    assert slow[1] > base[1] * 1.05 and slow[2] > base[2] * 1.05  # +80 ms: gimbal and bending grow
    assert lossy[1] >= base[1] and lossy != base
