"""Kinematics: quaternion conventions of eq. 12-15 and 45, Euler angles of eq. 10/13, Table 1."""
import numpy as np
import pytest

from aresim.models import quat as Q
from aresim.models import layout as lo


def rand_q(seed):
    return Q.normalize(np.random.default_rng(seed).normal(size=4))


def test_table1_initial_velocity_is_earth_rotation(veh):
    # eq. 5: v(0) = omega_e x r(0) = (1340.65, -6.41, 0) ft/s
    np.testing.assert_allclose(veh.x0[lo.X_V_ECI_FT_S], [1340.65, -6.41, 0.0], atol=0.006)


def test_table1_quaternion_euler_angles(veh):
    # paper: (phi, theta, psi) = (90, -28.61, -90.28) deg
    np.testing.assert_allclose(np.degrees(Q.euler123(veh.x0[lo.X_Q_BI])), [90.0, -28.61, -90.28], atol=0.015)


def test_liftoff_body_x_is_radial(veh):
    r = veh.x0[lo.X_R_ECI_FT] / np.linalg.norm(veh.x0[lo.X_R_ECI_FT])
    assert Q.dcm(veh.x0[lo.X_Q_BI])[0] @ r == pytest.approx(1.0, abs=2e-5)  # as printed to 4 digits


@pytest.mark.parametrize("seed", range(5))
def test_composition_and_error_quaternion(seed):
    a, b = rand_q(seed), rand_q(seed + 100)
    np.testing.assert_allclose(Q.dcm(Q.qmul(a, b)), Q.dcm(a) @ Q.dcm(b), atol=1e-14)
    # eq. 45: q_e maps the commanded frame to the body frame
    np.testing.assert_allclose(Q.dcm(Q.qerr(b, a)), Q.dcm(a) @ Q.dcm(b).T, atol=1e-14)
    np.testing.assert_allclose(Q.qerr(a, a), [0, 0, 0, 1], atol=1e-15)


@pytest.mark.parametrize("seed", range(5))
def test_euler_round_trip_and_dcm(seed):
    q = rand_q(seed)
    e = Q.euler123(q)
    q2 = Q.from_euler123(*e)
    assert min(np.abs(q2 - q).max(), np.abs(q2 + q).max()) < 1e-13
    c = Q.dcm(q)
    np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-14)
    q3 = Q.from_dcm(c)
    assert min(np.abs(q3 - q).max(), np.abs(q3 + q).max()) < 1e-13


def test_quaternion_kinematics_matches_small_rotation():
    # eq. 12: integrating a constant rate w for dt rotates the frame by w dt
    q = rand_q(7)
    w = np.array([0.01, -0.02, 0.03])
    dt = 1e-4
    q1 = Q.normalize(q + Q.qdot(q, w) * dt)
    np.testing.assert_allclose(q1, Q.qmul(Q.from_rotvec(w * dt), q), atol=1e-11)
