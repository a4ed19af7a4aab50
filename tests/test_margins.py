"""Loop analysis: python-control margins against an independent sweep, margins at key slices, and the
linear loop against the nonlinear simulation (gimbal doublet at t = 60 s)."""
import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest

from aresim import vehicle
from aresim.analysis import doublet as db
from aresim.analysis import margins as mg


@pytest.fixture(scope="module")
def veh():
    return vehicle.load()


@pytest.fixture(scope="module")
def m60(veh):
    return {m.axis: m for m in mg.slice_margins(veh, 60.0)}


def test_python_control_matches_independent_sweep(veh, m60):
    """Every crossing python-control finds (FRD of the block-wise response) is found by brute force on
    the assembled 56-state loop at the same frequency with the same value."""
    lm = mg.loop_model(veh, 60.0)
    w = mg.frequency_grid(veh)
    ind = mg.independent_sweep(lm, "pitch", w)
    pc = m60["pitch"].crossings
    assert len(ind["w_pc"]) == len(pc["w_pc"]) and len(ind["w_gc"]) == len(pc["w_gc"])
    np.testing.assert_allclose(ind["w_pc"], pc["w_pc"], rtol=2e-3)
    np.testing.assert_allclose(ind["gm_db"], pc["gm_db"], atol=0.05)
    np.testing.assert_allclose(ind["w_gc"], pc["w_gc"], rtol=2e-3)
    np.testing.assert_allclose(ind["pm_deg"], pc["pm_deg"], atol=0.3)
    # and the block-wise response equals the state-space one
    nd = 1 + veh.delay_frames
    lf = mg.broken_loop_response(mg.loop_frequency_response(lm, veh.controller, w, nd), "pitch")
    rel = np.abs(lf - ind["response"]) / np.abs(ind["response"])
    seen = np.abs(ind["response"]) > 1e-6  # at Nyquist |L| ~ 1e-12: both are rounding there
    assert np.median(rel) < 5e-5 and rel[seen].max() < 3e-3  # 2.6e-3 near 0.05 rad/s (slow modes)


def test_margins_at_60s(veh, m60):
    for axis in ("pitch", "yaw"):
        m = m60[axis]
        assert m.stable
        assert 0.5 < m.wc_rad_s < 2.0
        # achieved 4.0 / 4.1 dB and 20.3 deg on the vehicle refitted to eq. 100; the targets (6 dB,
        # 30 deg) are missed at 25-110 s (docs/linear.md explains why)
        assert m.gm_low_db > 3.8 and m.gm_high_db > 3.8 and m.pm_deg > 19.5
        kinds = [md["kind"] for md in m.modes]
        assert kinds == ["phase", "gain", "gain"]
        assert m.modes[0]["pm_deg"] >= 24.5  # phase-stabilized, 25.1 deg (target 30)
        assert m.modes[1]["attenuation_db"] >= 14.0 and m.modes[2]["attenuation_db"] >= 13.5  # 15.5, 14.1 dB


def test_margins_meet_targets_early_flight(veh):
    rows = [mg.table_row(m) for m in mg.slice_margins(veh, 20.0)]
    for r in rows:
        assert r["stable"] and r["meets_targets"], r


@pytest.mark.parametrize("t0_s,tol_early", [(55.0, 0.03), (60.0, 0.05)])
def test_doublet_nonlinear_matches_linear(veh, t0_s, tol_early):
    """1 mrad pitch-command doublet (0.5 s + 0.5 s), closed loop. Tolerance: 3 % of the peak response
    over the first 1.5 s, 10 % over 3 s (the frozen-time model drifts from the time-varying flight:
    thrust, Mach and the gain schedule move during the window). At 60 s the thrust leaves the bottom
    of its max-Q bucket and rises 1.8 % a second, so the first 1.5 s get 5 %."""
    nl = db.nonlinear_doublet(veh, t0_s, 1e-3, 0.5, 3.0)
    lin = db.linear_doublet(veh, t0_s, 1e-3, 0.5, 3.0)
    full = db.compare(nl, lin)
    k = int(1.5 / veh.dt_frame_s) + 1
    early = db.compare(db.DoubletResponse(*(getattr(nl, f)[:k] for f in ("t_s", "q_rad_s", "att_2qe", "eta1_in", "delta_rad"))),
                       db.DoubletResponse(*(getattr(lin, f)[:k] for f in ("t_s", "q_rad_s", "att_2qe", "eta1_in", "delta_rad"))))
    for ch in ("q_rad_s", "att_2qe", "eta1_in", "delta_rad"):
        assert early[ch]["rel"] < tol_early, (ch, early[ch])
        assert full[ch]["rel"] < 0.10, (ch, full[ch])
    assert full["delta_rad"]["peak"] > 1e-3  # the loop did respond


def test_cli_margins(tmp_path):
    from aresim.cli.main import main
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["margins", "--step", "60", "--axes", "pitch", "--controller", "paper", "--out", str(tmp_path),
                   "--bode-at", "max-q"])
    assert rc == 0
    # max-Q of the nominal flight: 583 psf at 77 s (Fig. 7's peak is in the same 70-80 s)
    t_q = float(buf.getvalue().split("max-q: ")[1].split(" s")[0])
    assert 75.0 < t_q < 79.0
    for kind in ("bode", "nichols"):
        assert (tmp_path / f"{kind}_pitch_{t_q:g}s.png").stat().st_size > 10_000
    rows = json.loads((tmp_path / "margins.json").read_text())["rows"]
    assert [r["t_s"] for r in rows] == [0.0, 60.0, 120.0]
    assert (tmp_path / "margins.csv").read_text().count("\n") == 4
    assert (tmp_path / "margins_vs_time.png").stat().st_size > 10_000
    assert all(r["stable"] for r in rows)


def test_cli_margins_bad_input():
    from aresim.cli.main import main
    assert main(["margins", "--step", "0"]) == 2
    assert main(["margins", "--axes", "roll"]) == 2
    assert main(["margins", "--bode-at", "soon", "--out", "/tmp"]) == 2
    assert main(["margins", "--bode-at", "128", "--out", "/tmp", "--step", "60"]) == 2  # burnout: no loop to plot


def test_cli_margins_json_is_one_object_per_slice_and_axis(tmp_path, capsys):
    """``--json F``: fixed keys, the paper's structure named, null where a margin does not apply, and
    the same numbers as the table."""
    import json

    from aresim import vehicle
    from aresim.analysis.margins import margins_table
    from aresim.cli.main import main
    f = tmp_path / "m.json"
    assert main(["margins", "--step", "60", "--json", str(f)]) == 0
    every = json.loads(f.read_text())
    keys = ["controller", "time_s", "axis", "gm_low_db", "gm_high_db", "pm_deg", "crossover_rad_s", "mode1_pm_deg",
            "vehicle_modes", "stable", "mode1_atten_db", "mode2_atten_db", "mode3_atten_db", "meets"]
    assert every and all(list(r) == keys for r in every)
    # every controller option, the paper's structure first
    assert [r["controller"] for r in every] == ["paper"] * 6 + ["blended"] * 6
    recs = every[:6]
    assert [(r["time_s"], r["axis"]) for r in recs] == [(t, a) for t in (0.0, 60.0, 120.0) for a in ("pitch", "yaw")]
    # the blended controller meets every target (docs/linear.md section 9); the paper's structure
    # only at 0 and 120 s
    assert all(r["meets"] for r in every[6:])
    assert [r["meets"] for r in recs] == [True, True, False, False, True, True]
    rows, _ = margins_table(vehicle.load(), 60.0)
    for r, row in zip(recs, rows):
        assert r["pm_deg"] == row["pm_deg"] and r["crossover_rad_s"] == row["wc_rad_s"] and r["meets"] == row["meets_targets"]
        assert r["gm_low_db"] is None or math.isfinite(r["gm_low_db"])
        assert r["mode1_pm_deg"] is not None and r["mode2_atten_db"] > 10.0 and r["mode3_atten_db"] > 10.0
        assert r["mode1_atten_db"] is None and r["stable"] is row["stable"] is True
        # the axis' modes 1-3 by their numbers among the vehicle's: pitch bends in modes 1, 3 and 5
        if r["axis"] == "pitch":
            assert r["vehicle_modes"] == [1, 3, 5] and r["mode2_atten_db"] == -row["mode3_peak_db"]
    for r in every[6:]:  # the blended controller gain-stabilizes mode 1: its attenuation, not a margin
        assert r["mode1_pm_deg"] is None and r["mode1_atten_db"] >= 10.0
    capsys.readouterr()
    assert main(["margins", "--step", "60", "--json"]) == 0  # no FILE: the data on stdout, the table on stderr
    out = capsys.readouterr()
    assert json.loads(out.out) == every and "axis-slices meet every target" in out.err


def test_a_loop_past_minus_180_deg_at_crossover_has_a_negative_phase_margin():
    """The blended controller with a twentieth of its rate gain: the closed loop at 60 s is unstable and
    its rigid phase margin is negative (the phase is past -180 deg at the crossover), not its size."""
    import dataclasses
    veh = vehicle.load(controller="blended")
    cp = veh.controller
    weak = dataclasses.replace(veh, controller=cp._replace(kd=np.asarray(cp.kd) * 0.05))
    for m in mg.slice_margins(weak, 60.0):
        assert not m.stable and m.pm_deg < -10.0, (m.axis, m.pm_deg)
        assert not mg.table_row(m)["meets_targets"]
