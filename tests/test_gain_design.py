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
    """(kp, kd, ki) of the pitch loop at t as the schedule interpolates them."""
    cp = veh.controller
    return (*gd.pd_gains(cp, t), float(np.interp(t, cp.gain_t_s, cp.ki[:, 1])))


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
    kp2, kd2, ki2, _, e = gd.design_slice(sp60, 0.6 * kp, 1.6 * kd, ratio)
    assert e > data - 0.1
    assert ki2 == pytest.approx(ratio * kp2)


def test_section_knobs_name_every_tunable_number(veh):
    """Every corner, damping and lag zero and pole of the paper's five sections; a lead's w follows its zero."""
    knobs = gd.section_knobs(veh.filters["pitch"][0])
    assert len(knobs) == 13 and (2, "w_rad_s") not in knobs and (2, "w_zero_rad_s") in knobs
    moved = gd._sections(veh.filters["pitch"][0], [0.0] * len(knobs), knobs)
    assert all(sec[k] == 1.0 for sec in moved for k in sec if k != "kind")


def test_margin_targets_raise_every_target():
    t = gd.margin_targets(0.2)
    assert t["gm_db"] == mg.TARGETS["gm_db"] + 0.2 and t["gain_stab_db"] == mg.TARGETS["gain_stab_db"] + 0.2
    assert t["pm_deg"] == pytest.approx(mg.TARGETS["pm_deg"] + 0.2 * gd.DEG_PER_DB)


def test_searches_never_lose_their_start(veh, sp60):
    """The joint and the global search start from the data's design and return one at least as good."""
    kp, kd, ki = _gains(veh, 60.0)
    base = veh.filters["pitch"][0]
    start = gd.excess(gd.evaluate(sp60, gd.candidate(veh.controller, 60.0, kp, kd, ki)))
    secs, s_kp, s_kd, _, e = gd.design_filter_joint([sp60], base, [(kp, kd)], ki / kp, maxiter=40)
    assert e >= start - 1e-4  # the knobs go through log and exp
    got = gd.excess(gd.evaluate(sp60, gd.with_filter(gd.candidate(veh.controller, 60.0, s_kp * kp, s_kd * kd,
                                                                   s_kp * ki), secs, veh.dt_frame_s, 60.0)))
    assert got == pytest.approx(e, abs=1e-9)
    secs, kp2, kd2, e2, n = gd.search_global(sp60, base, kp, kd, ki / kp, maxiter=1, popsize=2)
    assert e2 >= start - 1e-4 and n >= 2 * 15


@pytest.mark.parametrize("args,needle", [
    (["--second-set", "abc"], "argument --second-set: not a number"),
    (["--ki-ratio", "nan"], "argument --ki-ratio: must be a finite number"),
    (["--second-set", "70,65"], "times must increase"),
    (["--second-set", "65,70", "--switch-from", "70"], "--switch-from must lie before"),
    (["--second-set", "65,200"], "reaches past the flight"),
    (["--controller", "pid"], "controller option must be one of"),
    (["--vehicle", "/nonexistent.toml"], "cannot read vehicle file"),
    (["--second-set", "90,95", "--start-set", "7"], "--start-set 7: the vehicle has"),
    (["--second-set", "90,95", "--start-set", "-1"], "argument --start-set: must be in [0, 2**63)"),
])
def test_design_command_refuses_bad_input_in_one_line(args, needle, capsys):
    with pytest.raises(SystemExit) as e:
        gd.main(args)
    err = capsys.readouterr().err
    assert e.value.code == 2 and needle in err and err.count("\n") == 1, err


def test_blend_cap_halves_mode_1_under_the_slope_error():
    """At the largest weight a design may take, mode 1's residue in the blend halves when the aft-skirt
    slope is SLOPE_ERROR larger than modelled; the cancelling weight lies beyond it."""
    blended = vehicle.load(controller="blended")
    fl = blended.plant.flex
    for axis in (1, 2):
        rho = fl.psi_aft[axis, axis - 1] / fl.psi[axis, axis - 1]
        w = gd.blend_cap(blended, axis)
        residue = 1.0 + w * (rho - 1.0)
        assert 1.0 + w * (rho * (1.0 + gd.SLOPE_ERROR) - 1.0) == pytest.approx(0.5 * residue, rel=1e-12)
        assert w == pytest.approx(0.3765, abs=1e-4) and w < 1.0 / (1.0 - rho)


def test_a_new_set_keeps_the_schedule_before_its_switch(monkeypatch):
    """design_second_set flies the vehicle's own sets up to the switch and the new set after it (the
    searches are stubbed: this checks the schedule, not a design)."""
    blended = vehicle.load(controller="blended")
    assert blended.controller.filter_t_s.tolist() == [60.0, 65.0]
    new = [dict(sec) for sec in blended.filters["pitch"][0]]
    new[0]["w_rad_s"] = 5.0
    monkeypatch.setattr(gd, "slice_plant", lambda veh, t, flight, *grid: None)
    monkeypatch.setattr(gd, "design_filter_joint", lambda plants, start, gains, *a, weights=None, **k:
                        (new, 1.0, 1.0, weights, 0.0))
    monkeypatch.setattr(gd, "design_schedule", lambda veh, times, *a, **k:
                        [(t, *gd.pd_gains(veh.controller, t), 0.0, None, 0.0) for t in times])
    ft, sets, rows, veh2 = gd.design_second_set(blended, [85.0, 90.0], 0.05, 80.0, start_set=0)
    assert ft == [60.0, 65.0, 80.0, 85.0]
    assert sets[:3] == [blended.filters["pitch"][k] for k in (0, 1, 1)] and sets[3] is new
    assert veh2.controller.sos_pitch.shape[0] == 4


# the phase-stabilizing filter of docs/linear.md section 9 (honest limits): designed, not flown
PHASE_SET = [{"kind": "lowpass2", "w_rad_s": 4.1913, "zeta": 0.21571},
             {"kind": "notch", "w_rad_s": 14.175, "zeta_num": 0.0035525, "zeta_den": 1.1286},
             {"kind": "notch", "w_rad_s": 28.848, "zeta_num": 0.096032, "zeta_den": 0.63881},
             {"kind": "lead", "w_rad_s": 2.7708, "w_zero_rad_s": 2.7708, "w_pole_rad_s": 8.1313}]


def test_a_designed_blend_weight_phase_stabilizes_mode_1():
    """With a weight designed with the gains (capped at blend_cap), the blend leaves mode 1 with the IU's
    sign and the slice meets every target with mode 1 phase-stabilized (60 s, the filter above)."""
    import dataclasses
    blended = vehicle.load(controller="blended")
    flight = mg.nominal_flight(blended)
    sp = gd.slice_plant(blended, 60.0, flight)
    cp = gd.with_filter(blended.controller, PHASE_SET, blended.dt_frame_s, 60.0)
    sp = dataclasses.replace(sp, veh=dataclasses.replace(blended, controller=cp))
    kp, kd, ki, w, e = gd.design_slice(sp, *gd.pd_gains(blended.controller, 60.0), 0.05, w0=0.35)
    assert w == pytest.approx(gd.blend_cap(blended), abs=1e-3) and e > 2.0
    m = gd.evaluate(sp, gd.with_blend(gd.candidate(cp, 60.0, kp, kd, ki), w))
    assert m.modes[0]["kind"] == "phase" and m.modes[0]["pm_deg"] > 40.0 and m.modes[0]["peak_db"] > 20.0
    assert mg.table_row(m)["meets_targets"] and m.gm_low_db > 8.0 and m.pm_deg > 40.0
