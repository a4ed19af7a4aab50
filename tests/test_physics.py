"""Conservation laws and consistency of the plant: torque-free body, mass flow, thrust, limits."""
import numpy as np
import pytest
from numba import njit

from aresim.models.eom import inertia_matrix, rigid_body_rates
from aresim.models.quat import dcm
from aresim.checkcases import layout as cl
from aresim.models import layout as lo

G0 = 32.174048556430446


@njit(cache=True)
def _torque_free(inertia, w0, q0, h, n):
    y = np.zeros(cl.N_STATE)
    y[cl.X_Q_BI] = q0
    y[cl.X_OMEGA_B_RAD_S] = w0
    z3 = np.zeros(3)

    def f(y):
        out = np.zeros(cl.N_STATE)
        out[cl.X_R_ECI_FT] = y[cl.X_V_ECI_FT_S]
        rigid_body_rates(1.0, inertia, z3, z3, z3, y[cl.X_Q_BI], y[cl.X_OMEGA_B_RAD_S], out)
        return out
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def test_torque_free_body_conserves_momentum_and_energy():
    # the full liftoff inertia tensor of eq. 58, products included, tumbling about all axes
    inertia = inertia_matrix(1.2634e6, 2.8797e8, 2.8798e8, -1.5925e3, 5.5250e4, -1.5263e3)
    w0 = np.array([0.2, 0.01, -0.02])
    q0 = np.array([0.3594, -0.6089, -0.3625, 0.6072])
    q0 /= np.linalg.norm(q0)
    y = _torque_free(inertia, w0, q0, 0.005, 20000)  # 100 s
    h0 = dcm(q0).T @ (inertia @ w0)
    w1, q1 = y[cl.X_OMEGA_B_RAD_S], y[cl.X_Q_BI] / np.linalg.norm(y[cl.X_Q_BI])
    h1 = dcm(q1).T @ (inertia @ w1)
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-9
    e0, e1 = w0 @ inertia @ w0, w1 @ inertia @ w1
    assert abs(e1 - e0) / e0 < 1e-9
    assert abs(np.linalg.norm(y[cl.X_Q_BI]) - 1.0) < 1e-9


def test_mass_flow_is_thrust_over_isp_g0_and_impulse_matches_propellant(veh):
    pm = veh.plant.pm
    raw = veh.raw["propulsion"]
    isp = raw["isp_vacuum_s"]["value"]
    tvac = pm.mdot_slug_s * pm.ve_ft_s + pm.pe_psf * pm.ae_ft2
    np.testing.assert_allclose(pm.mdot_slug_s, tvac / (isp * G0), rtol=1e-12)
    impulse = np.trapezoid(tvac, dx=pm.dtau_s)
    burned = pm.mass_slug[0] - pm.mass_slug[-1]
    assert impulse == pytest.approx(burned * isp * G0, rel=1e-9)
    # the peak vacuum thrust and sea-level Isp of the data file
    assert tvac.max() == pytest.approx(raw["peak_vacuum_thrust_lbf"]["value"], rel=1e-12)
    isp_sl = (tvac.max() - 2116.22 * pm.ae_ft2) / (pm.mdot_slug_s.max() * G0)
    assert 238 < isp_sl < 246  # public: about 242 s at sea level


def test_thrust_back_pressure_eq41(nominal_flight, veh):
    from aresim.models.plant import OUTPUT_NAMES
    from aresim.models.atmosphere import atmos
    i_t, i_h = OUTPUT_NAMES.index("thrust_lbf"), OUTPUT_NAMES.index("altitude_ft")
    pm = veh.plant.pm
    for k in (100, 3000, 6000, 9000):
        t = nominal_flight.t_s[k]
        idx = int(t / pm.dtau_s)
        w = t / pm.dtau_s - idx
        mdot = pm.mdot_slug_s[idx] + w * (pm.mdot_slug_s[idx + 1] - pm.mdot_slug_s[idx])
        pe = pm.pe_psf[idx] + w * (pm.pe_psf[idx + 1] - pm.pe_psf[idx])
        p0 = atmos(veh.plant.atm, nominal_flight.y[k, i_h])[1]
        assert nominal_flight.y[k, i_t] == pytest.approx(mdot * pm.ve_ft_s + (pe - p0) * pm.ae_ft2, rel=1e-12)


def test_pitch_integral_channel_of_eq48(veh):
    """eq. 48's integral: I_k = I_k-1 + dt 2q2e, clamped; delta_y gains -Ki I (filters bypassed here)."""
    from aresim.fsw.controller import controller_step, initial_state
    from aresim.models.quat import from_rotvec
    cp = veh.controller
    ident = np.array([[[1.0, 0, 0, 1.0, 0, 0]]])
    n = cp.gain_t_s.size
    cp = cp._replace(filter_t_s=np.array([0.0]), sos_pitch=ident, sos_yaw=ident, kp=np.zeros((n, 3)), kd=np.zeros((n, 3)),
                     ki=np.tile([0.0, 2.0, 0.0], (n, 1)))
    qc = np.array([0.0, 0.0, 0.0, 1.0])
    imu = np.zeros(lo.N_IMU)
    imu[lo.IMU_Q_MEAS_BI] = from_rotvec(np.array([0.0, 0.01, 0.0]))
    e2 = 2.0 * np.sin(0.005)  # 2 q2e of a 0.01 rad pitch error
    s = initial_state(cp)
    for k in range(3):
        s, out = controller_step(cp, s, 0.0, imu, qc)
        assert s[0] == pytest.approx(e2 * cp.dt_s * (k + 1), rel=1e-9)
        assert out[0] == pytest.approx(-2.0 * s[0], rel=1e-9)
    for _ in range(20000):  # saturates at the anti-windup limit
        s, out = controller_step(cp, s, 0.0, imu, qc)
    assert s[0] == pytest.approx(cp.int_limit_rad_s)
