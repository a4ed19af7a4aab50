"""The gain design: its fast crossing finder against python-control's, and a search that recovers a
detuned slice."""
import numpy as np
import pytest

from aresim import vehicle
from aresim.analysis import gain_design as gd
from aresim.analysis import margins as mg


@pytest.fixture(scope="module")
def veh():
    return vehicle.load()


@pytest.fixture(scope="module")
def sp60(veh):
    return gd.slice_plant(veh, 60.0)


def _gains(veh, t):
    cp = veh.controller
    return (float(np.interp(t, cp.gain_t_s, cp.kp[:, 1])), float(np.interp(t, cp.gain_t_s, cp.kd[:, 1])),
            float(np.interp(t, cp.gain_t_s, cp.ki[:, 1])))


def test_grid_crossings_match_python_control(veh, sp60):
    lf = mg.broken_loop_response(mg.loop_frequency_response(sp60.lm, veh.controller, sp60.w, 1 + veh.delay_frames,
                                                            plant=sp60.p_flex), "pitch")
    pc, grid = mg._stability_margins(lf, sp60.w), mg.grid_margins(lf, sp60.w)
    for key in pc:
        assert len(pc[key]) == len(grid[key]), key
    np.testing.assert_allclose(np.sort(grid["gm_db"]), np.sort(pc["gm_db"]), atol=0.01)
    np.testing.assert_allclose(np.sort(grid["w_pc"]), np.sort(pc["w_pc"]), rtol=1e-4)
    np.testing.assert_allclose(np.sort(grid["pm_deg"]), np.sort(pc["pm_deg"]), atol=0.01)


def test_design_evaluation_equals_the_margin_table(veh, sp60):
    """The design's candidate path (reused plant response, constant gains) gives the table's margins."""
    kp, kd, ki = _gains(veh, 60.0)
    m = gd.evaluate(sp60, gd.candidate(veh.controller, 60.0, kp, kd, ki))
    ref = {x.axis: x for x in mg.slice_margins(veh, 60.0, axes=("pitch",))}["pitch"]
    assert m.stable == ref.stable
    assert m.gm_low_db == pytest.approx(ref.gm_low_db, abs=0.02)
    assert m.gm_high_db == pytest.approx(ref.gm_high_db, abs=0.02)
    assert m.pm_deg == pytest.approx(ref.pm_deg, abs=0.05)
    assert [md["kind"] for md in m.modes] == [md["kind"] for md in ref.modes]


def test_search_recovers_a_detuned_slice(veh, sp60):
    kp, kd, ki = _gains(veh, 60.0)
    ratio = ki / kp
    data = gd.excess(gd.evaluate(sp60, gd.candidate(veh.controller, 60.0, kp, kd, ki)))
    detuned = gd.excess(gd.evaluate(sp60, gd.candidate(veh.controller, 60.0, 0.6 * kp, 1.6 * kd, 0.6 * ki)))
    assert detuned < data - 1.0
    kp2, kd2, ki2, e = gd.design_slice(sp60, 0.6 * kp, 1.6 * kd, ratio)
    assert e > data - 0.1
    assert ki2 == pytest.approx(ratio * kp2)
