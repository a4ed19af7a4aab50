"""The design-wind ascent's extremes against the last tick interval of the paper's axes (MATLAB ends
an automatic axis at the first tick beyond the data), and the head-wind experiment that reaches the
paper's q, alpha and pitch-gimbal extremes (docs/validation.md section 4)."""
import importlib.util

import pytest

from aresim import vehicle
from test_recorder import ROOT


def _bench(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "bench" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# the ends of each range that reach the paper's last tick interval in the design wind; the others
# are smaller than the paper's (or past its axis), for the reasons docs/validation.md gives
REACHED = {
    "wind body x range (ft/s)": "neither", "wind body y range (ft/s)": "low",
    "wind body z range (ft/s)": "low", "p range (rad/s)": "low, high", "q range (rad/s)": "low",
    "r range (rad/s)": "low", "phi range (deg)": "high", "theta range (deg)": "low, high",
    "psi range (deg)": "low, high", "q1e range": "neither", "q2e range": "low", "q3e range": "low",
    "eta1 range (in)": "neither", "eta2 range (in)": "low", "eta3 range (in)": "neither",
    "alpha range (deg)": "high", "beta range (deg)": "low, high", "pitch gimbal range (deg)": "low",
    "yaw gimbal range (deg)": "low",
}


def test_design_wind_extremes_reach_the_paper_last_tick_intervals(design_wind_flight):
    rows = _bench("figure_bands").evaluate(design_wind_flight)
    got = {label: ends for _fig, label, _text, _band, _in, ends in rows if ends}
    assert got == REACHED


def test_reached_compares_with_the_axis_ends():
    reached = _bench("figure_bands").reached
    assert reached(-0.019, 0.039, -0.02, 0.04, 0.02) == ("low", "high")
    assert reached(0.001, 0.019, -0.02, 0.04, 0.02) == ()
    assert reached(-0.021, 0.041, -0.02, 0.04, 0.02) == ()  # past the axis is not within it


def test_a_head_wind_reaches_the_paper_q_alpha_and_gimbal_extremes():
    ws = _bench("wind_sign")
    base = vehicle.load(wind="design")
    _, (_, low), _, (_, jet) = ws.winds(base)
    s = ws.extremes(base, jet)
    # the mirror of Fig. 12's body-z wind (positive, not negative), 1.5 times as strong
    assert s["wz"].max() == pytest.approx(149, abs=5) and s["wz"].min() > -1
    for name in ("q", "alpha", "dy"):
        assert ws.reach(name, s[name].min(), s[name].max()).split() == ["low", "high"], name
    # the design profile lowered so that body x stays near Fig. 12's band overshoots Fig. 18's alpha
    s = ws.extremes(base, low)
    assert s["wz"].min() < -100 and s["wx"].max() > 20 and s["alpha"].max() > 5
