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


def test_the_prediction_uses_a_loop_the_flight_reaches(tmp_path):
    """A flight shorter than 60 s: the predicted phase-margin loss is of the loop at its last instant
    (the 60 s loop's crossover is not one the flight flies), and the JSON says which."""
    import json
    import subprocess
    import sys

    from aresim.analysis.margins import slice_margins
    out = tmp_path / "te.json"
    r = subprocess.run([sys.executable, "-m", "aresim.cli", "timing-effect", "--duration", "25", "--json", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    j = json.loads(out.read_text())
    m = slice_margins(vehicle.load(wind="gust"), 25.0, axes=("pitch",))[0]  # the command's default wind
    assert j["t_margin_s"] == 25.0 and j["wc_rad_s"] == pytest.approx(m.wc_rad_s) and j["pm_deg"] == pytest.approx(m.pm_deg)
    row = next(x for x in j["rows"] if x["kind"] == "delay_ms" and x["value"] == 80)
    assert row["predicted_pm_loss_deg"] == pytest.approx(math.degrees(m.wc_rad_s * 0.08))
    assert "at 25 s" in r.stdout
