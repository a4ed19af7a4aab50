"""The blended controller (beyond the paper, issue 16 item 3): the aft-skirt mode slopes follow their
stated assumption, the blend weights cancel mode 1, the paper's controller ignores the aft gyros, the
blended loop's margins, and the blended controller flown in the nonlinear simulation and in Monte Carlo."""
import dataclasses
import math
import tomllib

import numpy as np
import pytest

from aresim import vehicle
from aresim.analysis import linear
from aresim.analysis import margins as mg
from aresim.flight import simulate
from aresim.fsw.controller import controller_step, initial_state
from aresim.models import layout as lo


@pytest.fixture(scope="module")
def blended():
    return vehicle.load(controller="blended")


def _beam_slope(bl, xi):
    s = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    return bl * (math.sinh(bl * xi) - math.sin(bl * xi) - s * (math.cosh(bl * xi) + math.cos(bl * xi)))


def test_aft_slopes_are_the_free_free_beam_ratio_of_the_iu_slopes(blended):
    from recording.vehicle_scene import free_free_roots
    raw = tomllib.loads(vehicle.DEFAULT_VEHICLE.read_text())
    length = raw["propulsion"]["gimbal_station_ft"]["value"]
    xi_iu = raw["viewer"]["iu_station_ft"]["value"] / length
    xi_aft = raw["flex"]["aft_station_ft"]["value"] / length
    ratio = [_beam_slope(bl, xi_aft) / _beam_slope(bl, xi_iu) for bl in free_free_roots(3)]
    assert ratio == pytest.approx([-1.3798, 6.8046, 2.1252], abs=1e-4)
    fl = blended.plant.flex
    want = fl.psi * np.array([ratio[i // 2] for i in range(6)])[None, :]
    assert np.allclose(fl.psi_aft, want, rtol=1e-12, atol=0.0)


def test_weights_cancel_mode_1_at_the_blend(blended):
    fl, cp = blended.plant.flex, blended.controller
    for axis, mode in ((1, 0), (2, 1)):  # pitch: mode 1 of the pitch plane; yaw: of the yaw plane
        for w in (cp.blend_rate[0, axis], cp.blend_att[0, axis]):
            blend = fl.psi[axis, mode] + w * (fl.psi_aft[axis, mode] - fl.psi[axis, mode])
            assert abs(blend) < 2e-5 * abs(fl.psi[axis, mode])
        # modes 2 and 3 are not cancelled: the aft skirt sees more of mode 2 than the IU
        m2 = fl.psi[axis, mode + 2] + cp.blend_rate[0, axis] * (fl.psi_aft[axis, mode + 2] - fl.psi[axis, mode + 2])
        assert m2 / fl.psi[axis, mode + 2] == pytest.approx(3.439, abs=1e-3)


def test_paper_controller_ignores_the_aft_gyros(veh):
    cp = veh.controller
    imu = np.zeros(lo.N_IMU)
    imu[lo.IMU_Q_MEAS_BI] = [0.01, -0.02, 0.005, 1.0]
    imu[lo.IMU_OMEGA_MEAS_B_RAD_S] = [1e-3, -2e-3, 3e-3]
    other = imu.copy()
    other[lo.IMU_OMEGA_AFT_MEAS_B_RAD_S] = [0.3, -0.2, 0.1]
    qc = np.array([0.0, 0.0, 0.0, 1.0])
    _, a = controller_step(cp, initial_state(cp), 50.0, imu, qc)
    _, b = controller_step(cp, initial_state(cp), 50.0, other, qc)
    assert np.array_equal(a, b)


def test_loop_model_reads_the_aft_station(blended):
    op = linear.operating_point(blended, 60.0, flight=linear.reference_flight(vehicle.load()))
    c = linear.numeric_output_jacobian(blended, op)
    fl = blended.plant.flex
    assert c.shape == (lo.N_LOOP_MEAS, lo.N_STATE)
    assert np.allclose(c[lo.MEAS_OMEGA_AFT_B_RAD_S][:, lo.X_ETA_DOT], fl.psi_aft, rtol=1e-6, atol=1e-12)
    assert np.allclose(c[lo.MEAS_OMEGA_B_RAD_S][:, lo.X_ETA_DOT], fl.psi, rtol=1e-6, atol=1e-12)


def test_blended_margins_at_slices(blended):
    """All three modes gain-stabilized and every target met, with the margins of docs/linear.md section 9:
    at 40 s on the first filter set, at 62.5 s halfway through the switch to the second (its
    coefficients interpolated), at 90 s on the second."""
    want = {40.0: (7.70, 18.15, 38.50, 10.100, 11.07, True), 62.5: (6.25, 13.70, 31.51, 10.003, 11.16, True),
            90.0: (7.05, 7.04, 35.25, 11.382, 11.40, True)}
    for t_s, (gl, gh, pm, m1, m2, meets) in want.items():
        m = mg.slice_margins(blended, t_s, axes=("pitch",), flight=mg.nominal_flight(blended))[0]
        assert [md["kind"] for md in m.modes] == ["gain"] * 3
        assert m.gm_low_db == pytest.approx(gl, abs=0.02) and m.gm_high_db == pytest.approx(gh, abs=0.02)
        assert m.pm_deg == pytest.approx(pm, abs=0.05)
        assert m.modes[0]["attenuation_db"] == pytest.approx(m1, abs=0.002)
        assert m.modes[1]["attenuation_db"] == pytest.approx(m2, abs=0.02)
        assert mg.table_row(m)["meets_targets"] is meets


def test_a_gain_crossing_beside_a_gain_stabilized_mode_is_held_to_30_deg(blended):
    """meets counts a stray gain crossing (near a gain-stabilized mode, off its peak): none today."""
    m = mg.slice_margins(blended, 40.0, axes=("pitch",))[0]
    assert all(math.isnan(md["stray_pm_deg"]) for md in m.modes) and mg.table_row(m)["meets_targets"]
    for pm, meets in ((12.0, False), (45.0, True)):
        modes = [dict(md) for md in m.modes]
        modes[1]["stray_pm_deg"] = pm
        assert mg.table_row(dataclasses.replace(m, modes=modes))["meets_targets"] is meets


def test_the_cancellation_is_as_good_as_the_aft_slope(blended):
    """docs/linear.md section 9, honest limits: mode 1's aft slopes 1 % large leave its peak short of the
    10 dB target, 5 % large destabilize the loop, 5 % small phase-stabilize mode 1 (every target met)."""
    flight = mg.nominal_flight(blended)
    fl = blended.plant.flex
    want = {1.01: (-6.8, "gain", True, False), 1.05: (2.0, "phase", False, False), 0.95: (1.3, "phase", True, True)}
    for scale, (peak, kind, stable, meets) in want.items():
        aft = np.array(fl.psi_aft, float)
        aft[:, 0:2] *= scale  # mode 1 in both planes
        veh = dataclasses.replace(blended, plant=blended.plant._replace(flex=fl._replace(psi_aft=aft)))
        m = mg.slice_margins(veh, 60.0, axes=("pitch",), flight=flight)[0]
        assert m.modes[0]["peak_db"] == pytest.approx(peak, abs=0.1) and m.modes[0]["kind"] == kind
        assert m.stable is stable and mg.table_row(m)["meets_targets"] is meets


def test_a_blend_that_leaves_some_of_mode_1_phase_stabilizes_it(blended):
    """docs/linear.md section 9: weights of 0.3958 (about 6 % of mode 1 left, the IU's sign) meet every
    target at 40 and 75 s with mode 1 phase-stabilized, and miss the high-frequency gain margin at 90 s."""
    flight = mg.nominal_flight(blended)
    w = np.tile([0.0, 0.3958, 0.3958], (blended.controller.gain_t_s.size, 1))
    veh = dataclasses.replace(blended, controller=blended.controller._replace(blend_rate=w, blend_att=w))
    for t_s, meets in ((40.0, True), (75.0, True), (90.0, False)):
        m = mg.slice_margins(veh, t_s, axes=("pitch",), flight=flight)[0]
        assert m.modes[0]["kind"] == "phase" and mg.table_row(m)["meets_targets"] is meets
        if meets:
            assert m.modes[0]["pm_deg"] >= 30.0
    assert m.gm_high_db == pytest.approx(3.2, abs=0.1)


def test_blended_margins_default_to_the_nominal_flight(blended):
    """Without a flight, a slice of the blended vehicle is linearized on the paper controller's nominal
    flight, as margins_table does: on its own rigid flight (the filter counts on the bending) the loop
    at 80 s linearizes to a zero response, whose margins are NaN."""
    own = mg.slice_margins(blended, 80.0, axes=("pitch",))[0]
    nominal = mg.slice_margins(blended, 80.0, axes=("pitch",), flight=mg.nominal_flight(blended))[0]
    assert own.wc_rad_s == nominal.wc_rad_s and own.pm_deg == nominal.pm_deg
    assert own.pm_deg == pytest.approx(33.35, abs=0.05) and own.stable
    assert mg.loop_model(blended, 80.0).a.tolist() == mg.loop_model(blended, 80.0, op=linear.operating_point(
        blended, 80.0, flight=mg.nominal_flight(blended))).a.tolist()


def test_short_nonlinear_flight_with_the_blended_controller_is_stable():
    veh = vehicle.load(wind="design", controller="blended")
    f = simulate(veh, 40.0)
    eta = f.x[:, lo.X_ETA]
    qe = f.cmd[:f.n_frames, lo.CMD_Q_ERR]
    assert np.all(np.isfinite(f.x))
    # 40 s in the design wind: the bending is the wind's quasi-static load (mode 1 10.17 in, the paper's
    # controller 9.81 in), no mode runs away, and the attitude error is the paper's controller's
    # (1.13 deg) within 0.03 deg
    assert np.abs(eta).max() == pytest.approx(10.17, abs=0.05)
    assert math.degrees(np.abs(2 * qe[:, 1]).max()) == pytest.approx(1.147, abs=0.01)
    gimbal = np.abs(f.x[:, [lo.X_DELTA_Y_RAD, lo.X_DELTA_Z_RAD]]).max()
    assert math.degrees(gimbal) == pytest.approx(1.434, abs=0.01)


def test_montecarlo_flies_the_blended_controller():
    from aresim.analysis import montecarlo as mc
    from aresim.analysis.campaign import load_campaign
    camp = dataclasses.replace(load_campaign(), controller="blended")
    res = mc.run_campaign(camp, runs=3, seed=5, duration_s=4.0, threads=1, progress=False)
    paper = mc.run_campaign(load_campaign(), runs=3, seed=5, duration_s=4.0, threads=1, progress=False)
    assert res.runs.size == 3 and camp.metadata()["controller"] == "blended"
    # a 4 s flight stays below the qbar floor of the alpha metrics: those are not measured (NaN)
    alpha = [mc.SUMMARY_FIELDS.index(f) for f in mc.ALPHA_FIELDS]
    measured = np.delete(res.summaries, alpha, axis=1)
    assert np.all(np.isfinite(measured)) and np.all(np.isnan(res.summaries[:, alpha]))
    assert not np.array_equal(measured, np.delete(paper.summaries, alpha, axis=1))  # a different controller flew


def test_blended_meets_every_target_at_every_slice_and_the_paper_reports_its_worst(blended):
    """The judged table: every 5 s slice, pitch and yaw, of ``aresim margins`` (docs/linear.md
    sections 6 and 9)."""
    rows, _ = mg.margins_table(blended)
    assert len(rows) == 52 and rows[-1]["t_s"] == 125.0
    assert all(r["meets_targets"] for r in rows), [(r["t_s"], r["axis"]) for r in rows if not r["meets_targets"]]
    assert min(min(r["gm_low_db"], r["gm_high_db"]) for r in rows) == pytest.approx(6.08, abs=0.01)
    assert min(r["pm_deg"] for r in rows) == pytest.approx(30.48, abs=0.02)
    paper, _ = mg.margins_table(vehicle.with_controller(blended, "paper"), axes=("pitch",))
    assert sum(r["meets_targets"] for r in paper) == 8
    worst = min(paper, key=lambda r: r["gm_low_db"])
    assert (worst["t_s"], round(worst["gm_low_db"], 2), round(min(r["pm_deg"] for r in paper), 1)) == (75.0, 3.65, 18.2)
