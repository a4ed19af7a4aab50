"""Linear models at t = 60 s against eq. 100 of the paper, and analytic against numerical Jacobians."""
import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

from aresim import vehicle
from aresim.analysis import linear


@pytest.fixture(scope="module")
def veh():
    return vehicle.load()


@pytest.fixture(scope="module")
def op60(veh):
    return linear.operating_point(veh, 60.0)


def _pairs(roots):
    """(natural frequency, damping) of the complex roots with positive imaginary part."""
    return sorted((abs(z), -z.real / abs(z)) for z in roots if z.imag > 1e-3)


def test_eq100_bending_poles_rhp_zero_and_gain(veh, op60):
    tf = linear.factored_tf(linear.flex_model(veh, 60.0, op60))
    pairs = _pairs(tf.poles)
    assert len(pairs) == 3
    for (wn, z), w_paper in zip(pairs, (6.0, 14.2, 27.2)):
        assert abs(wn / w_paper - 1) < 0.05
        assert z == pytest.approx(0.005, rel=0.02)
    rhp_real = [z.real for z in tf.zeros if abs(z.imag) < 1e-6 and z.real > 0]
    assert len(rhp_real) == 1 and abs(rhp_real[0] / 3.75 - 1) < 0.05    # ours +3.764
    lhp_real = [z.real for z in tf.zeros if abs(z.imag) < 1e-6 and z.real < -1.0]
    assert len(lhp_real) == 1 and abs(lhp_real[0] / -3.68 - 1) < 0.05   # ours -3.676
    # the complex zero quartet (s^2 -+ 35 s + 512): natural frequency within 5 %, real parts within 5 %
    cz = [z for z in tf.zeros if abs(z.imag) > 1e-6]
    assert len(cz) == 4
    assert all(abs(abs(z) / np.sqrt(512) - 1) < 0.05 for z in cz)
    assert all(abs(abs(z.real) / 17.5 - 1) < 0.05 for z in cz)
    assert tf.relative_degree == 2
    assert tf.gain == pytest.approx(-0.8589, rel=0.05)                 # ours -0.849
    # every residue of eq. 100 is T times a vehicle property: the thrust of the refit, 2.23e6 lbf,
    # within 1 % at 60 s, and the rigid control power (Xg - x_cg) T / Iyy of the paper's 0.551
    assert op60.thrust_lbf == pytest.approx(2.23e6, rel=0.01)
    arm = veh.plant.pm.xg_ft - op60.cg_ft[0]
    assert arm * op60.thrust_lbf / op60.inertia_slugft2[1, 1] == pytest.approx(0.551, rel=0.03)


def test_eq100_aero_poles(veh, op60):
    # the model consistent with the nonlinear simulation (air-relative velocity, Earth-rate term):
    # the rigid-body aerodynamic poles of eq. 100, -0.69 and +0.66 rad/s, within 3 % (x_cp is
    # calibrated to them, docs/linear.md)
    phys = linear.factored_tf(linear.flex_model(veh, 60.0, op60))
    real = sorted(p.real for p in phys.poles if abs(p.imag) < 1e-3)
    assert real[0] == pytest.approx(-0.69, rel=0.03)
    assert real[-1] == pytest.approx(0.66, rel=0.03)
    assert len(real) == 2
    # the paper's equations taken literally (inertial body velocity, no Earth-rate term) put them
    # about 20 % further out with the same data: the velocity the aerodynamics see matters
    lit = linear.factored_tf(linear.flex_model(veh, 60.0, op60, velocity="inertial", coriolis=False))
    real_lit = sorted(p.real for p in lit.poles if abs(p.imag) < 1e-3)
    assert real_lit[0] < real[0] - 0.05 and real_lit[-1] > real[-1] + 0.05


def test_rigid_gain_is_control_power(veh, op60):
    tf = linear.factored_tf(linear.rigid_model(veh, 60.0, op60))
    arm = veh.plant.pm.xg_ft - op60.cg_ft[0]
    assert tf.gain == pytest.approx(arm * op60.thrust_lbf / op60.inertia_slugft2[1, 1], rel=1e-6)
    assert tf.gain > 0  # our sign convention: positive delta_y pitches the nose up (docs/linear.md)


@pytest.mark.parametrize("t_s", [30.0, 60.0, 100.0])
def test_analytic_agrees_with_numeric(veh, t_s):
    op = linear.operating_point(veh, t_s)
    an = linear.flex_model(veh, t_s, op, products=True)
    nu = linear.numeric_model(veh, t_s, op)
    # the speed derivatives eq. 75 drops grow with the operating alpha (0.8 deg at 30 s): dw/du is 2 %
    # of its block there, so the block tolerance is 2 %
    cmp = linear.compare_models(an, nu, op.q_c, block_frac=2e-2)
    for name in ("A", "B", "C"):
        assert cmp[name]["disagree"] == [], (name, cmp[name]["disagree"])
    assert cmp["B"]["n_exact"] == cmp["B"]["n_kept"]
    assert cmp["B"]["max_rel_on_exact"] < 1e-6
    assert cmp["C"]["max_rel_on_exact"] < 1e-6
    # the only numerical entry the analytic model does not keep: drag versus speed (eq. 75 drops it)
    extra = {(r, c) for r, c, _, _ in cmp["A"]["extra"]}
    assert extra <= {("du", "du")}


def test_paper_form_differences_are_the_documented_ones(veh, op60):
    """Diagonal inertia (eq. 68) misses only the product-of-inertia couplings of roll."""
    an = linear.flex_model(veh, 60.0, op60)
    nu = linear.numeric_model(veh, 60.0, op60)
    cmp = linear.compare_models(an, nu, op60.q_c)
    rows = {r for r, _, _, _ in cmp["A"]["disagree"] + cmp["B"]["disagree"]}
    assert rows <= {"dp", "dr"}


def test_numeric_steps_converge(veh, op60):
    """Halving every step changes the numerical A by far less than its entries (step choice check)."""
    a1 = linear.numeric_model(veh, 60.0, op60).a
    old = linear._STEP_AN.copy()
    try:
        linear._STEP_AN[:] = old / 4
        a2 = linear.numeric_model(veh, 60.0, op60).a
    finally:
        linear._STEP_AN[:] = old
    big = np.abs(a1) > 1e-6 * np.abs(a1).max()
    assert np.max(np.abs(a1 - a2)[big] / np.abs(a1)[big]) < 1e-4


def test_cli_linearize_json(tmp_path):
    from aresim.cli.main import main
    buf = io.StringIO()
    png = tmp_path / "pz.png"
    with redirect_stdout(buf):
        rc = main(["linearize", "--time", "60", "--json", "--plot", str(png)])
    assert rc == 0
    obj = json.loads(buf.getvalue())
    for key in ("time_s", "poles", "zeros", "gain", "A", "B", "C", "D"):
        assert key in obj
    assert obj["time_s"] == pytest.approx(60.0)
    assert np.array(obj["A"]).shape == (22, 22)
    assert all(len(p) == 2 for p in obj["poles"])
    assert obj["gain"] == pytest.approx(-0.849, abs=0.005)
    assert obj["relative_degree"] == 2 and obj["zero_transfer"] is False
    assert png.stat().st_size > 10_000


def test_cli_linearize_at_burnout_says_the_transfer_function_is_zero():
    """At 128 s the thrust is 0: the gimbal moves nothing, and no gain, poles, zeros or relative degree
    is made up for a transfer function that is zero; the state matrix is still given."""
    from aresim.cli.main import main
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["linearize", "--time", "128", "--json"]) == 0
    obj = json.loads(buf.getvalue())
    assert obj["zero_transfer"] is True and obj["gain"] == 0.0 and obj["relative_degree"] is None
    assert obj["poles"] == [] and np.array(obj["A"]).shape == (22, 22)
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["linearize", "--time", "128"]) == 0
    assert "2q2e(s)/delta_y(s) = 0: no thrust at t = 128 s" in buf.getvalue() and "relative degree" not in buf.getvalue()


def test_cli_linearize_bad_time():
    from aresim.cli.main import main
    assert main(["linearize", "--time", "400"]) == 2
    assert main(["linearize", "--time", "nan"]) == 2


@pytest.mark.parametrize("t_s", [30.0, 60.0, 100.0, 120.0])
@pytest.mark.parametrize("flex", [True, False])
def test_the_form_of_eq100_is_the_channel_above_its_slow_cluster(veh, t_s, flex):
    """The printed form (gain, dominant zeros and poles) has the channel's relative degree and its
    frequency response from 2 to 30 rad/s: the slow cluster it leaves out holds as many zeros as
    poles (with a fixed radius of 0.05 rad/s, the slow zero at 0.052 stayed in at 60 s and the form
    was s times the channel)."""
    op = linear.operating_point(veh, t_s)
    m = (linear.flex_model if flex else linear.rigid_model)(veh, t_s, op)
    tf = linear.factored_tf(m)
    assert len(tf.poles) - len(tf.zeros) == tf.relative_degree == 2
    assert len(tf.slow_poles) == len(tf.slow_zeros)
    a, b, c = linear.siso(m)
    for w in np.geomspace(2.0, 30.0, 25):
        s = 1j * w
        full = (c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b))[0, 0]
        form = tf.gain * np.prod(s - tf.zeros) / np.prod(s - tf.poles)
        # the cluster's own phase at 2 rad/s is about 2 deg at 60 s (its zeros reach 0.05 rad/s)
        assert abs(abs(form / full) - 1) < 0.01 and abs(np.degrees(np.angle(form / full))) < 3.0, (t_s, w, form, full)
