"""The Youla bound (aresim.analysis.youla): its algebra against a second controller, and what it finds
at the worst slice of the paper's structure."""
import math

import numpy as np
import pytest

from aresim import vehicle
from aresim.analysis import gain_design as gd
from aresim.analysis import margins as mg
from aresim.analysis import youla


@pytest.fixture(scope="module")
def sp75():
    veh = vehicle.load(controller="paper")
    return gd.slice_plant(veh, 75.0, mg.nominal_flight(veh), 600, 61)


def _pitch_row(cp, t_s, w, dt):
    """The pitch command's response to the nine measurements (the controller carries the minus)."""
    a, b, c, d = mg.controller_ss(cp, t_s, axes=("pitch",))
    z = np.exp(1j * w * dt)
    eye = np.eye(a.shape[0])
    return np.array([(c @ np.linalg.solve(zk * eye - a, b) + d)[0] for zk in z])


def test_sensitivity_of_another_controller_is_the_affine_form_at_its_q(sp75):
    """A second controller (pitch kp x 1.2, kd x 0.8) is K0 + dK; its Q = dK (I + P0 dK)^-1 put into
    s0 + c_att Q_att + c_rate Q_rate must give its own sensitivity 1 / (1 + L) at every frequency."""
    cp = sp75.veh.controller
    kp, kd = gd.pd_gains(cp, 75.0)
    cp1 = gd.candidate(cp, 75.0, 1.2 * kp, 0.8 * kd, 0.05 * 1.2 * kp, axes=(1,))
    w, dt = sp75.w, sp75.lm.dt_s
    nd = 1 + sp75.veh.delay_frames
    dk = -(_pitch_row(cp1, 75.0, w, dt) - _pitch_row(cp, 75.0, w, dt))   # negative-feedback convention
    assert np.abs(dk[:, [0, 2, 3, 5, 6, 7, 8]]).max() == 0.0  # the pitch loop reads its attitude and rate only
    s0, c_att, c_rate = youla.sensitivity_terms(sp75)
    g = mg.loop_frequency_response(sp75.lm, cp, w, nd, plant=sp75.p_flex)
    z = np.exp(1j * w * dt)
    p0 = np.einsum("kij,kjl->kil", (z ** -nd)[:, None, None] * sp75.p_flex, np.linalg.inv(np.eye(3)[None] - g))
    q = dk / (1.0 + np.einsum("ki,ki->k", dk, p0[:, :, 1]))[:, None]   # Sherman-Morrison: dK is one row
    s1 = 1.0 / (1.0 + mg.broken_loop_response(mg.loop_frequency_response(sp75.lm, cp1, w, nd, plant=sp75.p_flex),
                                              "pitch"))
    assert np.abs(s0 + c_att * q[:, 1] + c_rate * q[:, 4] - s1).max() < 1e-6 * np.abs(s1).max()  # rounding near the lightly damped modes
    assert np.abs(s1 - s0).max() > 0.1  # the second controller is not the first
    # and the command's response to each sensor's noise, T = -(I + K Pa)^-1 K, is affine the same way
    k1 = youla._controller_response(cp1, 75.0, z)
    pa = (z ** -nd)[:, None, None] * sp75.p_flex
    t1 = np.linalg.solve(np.eye(3)[None] + np.einsum("kij,kjl->kil", k1, pa), k1)
    for (t0, a_att, a_rate), col in zip(youla.noise_terms(sp75), (1, 4)):
        want = -t1[:, 1, col]
        assert np.abs(t0 + a_att * q[:, 1] + a_rate * q[:, 4] - want).max() < 1e-6 * np.abs(want).max()


def test_best_disk_margin_at_the_worst_slice(sp75):
    """At 75 s the data's controller has max |S - 1/2| = 3.13 (a 2.9 dB disk); the programme finds a
    controller on the same sensors with 1.80 (4.9 dB, 31 deg), modes 2-3 and all above 12 rad/s held
    10 dB down, whose own margins read on its loop clear the floor of 5 dB and 27 deg."""
    b = youla.best_disk(sp75)
    assert b.gamma_nominal == pytest.approx(3.126, abs=0.01)
    assert b.gamma == pytest.approx(1.803, abs=0.02)
    assert b.disk_gm_db == pytest.approx(4.93, abs=0.1) and b.disk_pm_deg == pytest.approx(31.0, abs=0.5)
    assert youla.disk_gamma(5.0) == pytest.approx(1.785, abs=1e-3)
    veh = sp75.veh
    wm = [float(veh.plant.flex.omega_rad_s[k]) for k in mg._MODE_W["pitch"]]
    c = mg._classify(mg.grid_margins(b.loop, b.w_rad_s), b.loop, b.w_rad_s, wm)
    assert c["gl"] >= 5.0 and c["gh"] >= 5.0 and c["pm"] >= 27.0
    for wk in wm[1:]:
        band = np.abs(b.w_rad_s / wk - 1.0) < 0.05
        assert 20 * math.log10(np.abs(b.loop[band]).max()) <= -10.0 + 0.2


def test_a_known_filter_is_fitted_back_to_its_sections():
    """An order-6 filter of three biquads (a notch, a lag and a lowpass-like pair), sampled through
    the same Tustin map as the flight software, is fitted back to its own zeros and poles."""
    dt = 0.01
    truth = [{"kind": "biquad", "w_num_rad_s": 6.0, "zeta_num": 0.05, "w_den_rad_s": 7.0, "zeta_den": 0.4},
             {"kind": "biquad", "w_num_rad_s": 3.0, "zeta_num": 0.8, "w_den_rad_s": 1.5, "zeta_den": 0.7},
             {"kind": "biquad", "w_num_rad_s": 40.0, "zeta_num": 0.3, "w_den_rad_s": 20.0, "zeta_den": 0.5}]
    w = np.logspace(-1, 2, 400)
    num, den = vehicle.continuous_filter(truth)
    s = 2j / dt * np.tan(w * dt / 2)  # the fit works in Tustin-warped frequency
    zeros, poles = youla.fit_rational(w, np.polyval(num, s) / np.polyval(den, s), dt, order=6)
    got = youla.biquad_sections(zeros, poles)
    assert len(got) == 3
    for g, t in zip(got, sorted(truth, key=lambda x: x["w_den_rad_s"])):
        for k in ("w_num_rad_s", "zeta_num", "w_den_rad_s", "zeta_den"):
            assert g[k] == pytest.approx(t[k], rel=1e-6), k


def test_command_gain_bound_holds_and_costs_margin(sp75):
    """With the command's response to each sensor above 40 rad/s held to the PID's own gain, the
    programme's controller keeps that bound (to the polygon's 2 %) and reaches less: 4.61 dB of disk
    against 4.95 dB without it."""
    cp = sp75.veh.controller
    b = youla.best_disk(sp75, command_gain=(40.0, 1.0))
    assert b.disk_gm_db == pytest.approx(4.61, abs=0.05)
    assert b.disk_gm_db < youla.best_disk(sp75).disk_gm_db - 0.2
    theta = b.theta
    hi = sp75.w > 40.0
    basis = youla.laguerre_basis(np.exp(1j * sp75.w[hi] * sp75.lm.dt_s))
    kp, kd = gd.pd_gains(cp, 75.0)
    for (t0, c_att, c_rate), gain in zip(youla.noise_terms(sp75), (kp, kd)):
        t = t0[hi] + np.hstack([c_att[hi, None] * basis, c_rate[hi, None] * basis]) @ theta
        assert np.abs(t).max() <= 1.02 * gain


def test_with_kautz_functions_a_bounded_command_reaches_more(sp75):
    """Kautz functions at the crossover and modes 1-2 let Q shape what real poles shape poorly: with the
    command's response above 40 rad/s held to the PID's gain, the programme reaches a disk of 4.77 dB
    at 75 s (4.61 dB with the Laguerre functions alone), its loop 4.88 / 4.91 dB and 30.6 deg, and the
    bound holds on Q as it is on the whole grid (a Kautz function's scale is its peak on the points it
    is built on, so a basis built on the points above 40 rad/s alone would be another Q)."""
    b = youla.best_disk(sp75, command_gain=(40.0, 1.0), kautz=youla.KAUTZ)
    assert b.disk_gm_db == pytest.approx(4.77, abs=0.05)
    wm = [float(sp75.veh.plant.flex.omega_rad_s[k]) for k in mg._MODE_W["pitch"]]
    c = mg._classify(mg.grid_margins(b.loop, b.w_rad_s), b.loop, b.w_rad_s, wm)
    assert c["gl"] == pytest.approx(4.88, abs=0.05) and c["gh"] == pytest.approx(4.91, abs=0.05)
    assert c["pm"] == pytest.approx(30.6, abs=0.5)
    hi = sp75.w > 40.0
    z = np.exp(1j * sp75.w * sp75.lm.dt_s)
    basis = youla.laguerre_basis(z, kautz=youla._kautz_poles(youla.KAUTZ, sp75.lm.dt_s))[hi]
    kp, kd = gd.pd_gains(sp75.veh.controller, 75.0)
    for (t0, c_att, c_rate), gain in zip(youla.noise_terms(sp75), (kp, kd)):
        t = t0[hi] + np.hstack([c_att[hi, None] * basis, c_rate[hi, None] * basis]) @ b.theta
        assert np.abs(t).max() <= 1.02 * gain
    # and the filter the loop needs after the PID stays within the PID's gain there too (|S| ~ 1)
    assert 20 * np.log10(np.abs(youla.needed_filter(sp75, b)[hi]).max()) < 1.5


def test_a_filter_change_is_q_on_the_pid_mix(sp75):
    """Another filter after the same PID (the data's sections and one more biquad) is K0 + dK whose Q
    is proportional to ``pid_mix`` at every frequency, the push-through form that restricts the
    programme to the paper's structure; a PD change is not (its Q mixes the sensors otherwise)."""
    cp = sp75.veh.controller
    kp, kd = gd.pd_gains(cp, 75.0)
    w, dt = sp75.w, sp75.lm.dt_s
    nd = 1 + sp75.veh.delay_frames
    z = np.exp(1j * w * dt)
    g = mg.loop_frequency_response(sp75.lm, cp, w, nd, plant=sp75.p_flex)
    p0 = np.einsum("kij,kjl->kil", (z ** -nd)[:, None, None] * sp75.p_flex, np.linalg.inv(np.eye(3)[None] - g))
    base = gd.candidate(cp, 75.0, kp, kd, float(np.interp(75.0, cp.gain_t_s, cp.ki[:, 1])), axes=(1,))
    extra = {"kind": "biquad", "w_num_rad_s": 9.0, "zeta_num": 0.1, "w_den_rad_s": 11.0, "zeta_den": 0.3}
    secs = [dict(s) for s in sp75.veh.filters["pitch"][0]] + [extra]
    mix_att, mix_rate = youla.pid_mix(sp75)
    ratios = []
    for cp1 in (gd.with_filter(base, secs, sp75.veh.dt_frame_s, 75.0), gd.candidate(cp, 75.0, 1.2 * kp, 0.8 * kd, 0.06 * kp, axes=(1,))):
        dk = -(_pitch_row(cp1, 75.0, w, dt) - _pitch_row(cp, 75.0, w, dt))
        q = dk / (1.0 + np.einsum("ki,ki->k", dk, p0[:, :, 1]))[:, None]
        ratios.append(np.abs(q[:, 1] - q[:, 4] * mix_att / mix_rate).max() / np.abs(q[:, 1]).max())
    assert ratios[0] < 1e-4 and ratios[1] > 0.1  # rounding where the notches' zeros make Q small
    # the mix is kp / kd at high frequency, with the integral's ki / (j w) at low
    ki = float(np.interp(75.0, cp.gain_t_s, cp.ki[:, 1]))
    assert mix_att[-1].real == pytest.approx(kp / kd, rel=0.02)
    assert mix_att[0] == pytest.approx((kp + ki / (1j * w[0])) / kd, rel=0.02)


def test_floor_region_is_the_floor():
    """The region of ``floor_support(5, 27)`` reaches S = 1/(1 - x) of a loop crossing the real axis at
    -x = -10^(+-5/20), and S = 1/2 -+ j cot(13.5 deg) / 2 of one crossing the unit circle 27 deg from
    -1, each at scale 1; it holds the balanced 5 dB disk, and a loop of 4 dB or 25 deg lies outside."""
    sup = youla.floor_support(5.0, 27.0)
    g = 10.0 ** (5.0 / 20.0)
    edge = np.array([1.0 / (1.0 - g), 1.0 / (1.0 - 1.0 / g), 0.5 - 0.5j / math.tan(math.radians(13.5)),
                     0.5 + 0.5j / math.tan(math.radians(13.5))]) - 0.5
    for x in edge:
        assert youla._size(np.array([x]), sup) == pytest.approx(1.0, abs=2e-3)
    disk = youla.disk_gamma(5.0) * np.exp(1j * np.linspace(0, 2 * math.pi, 97))
    assert youla._size(disk, sup) <= 1.0 + 1e-9
    worse = np.array([1.0 / (1.0 - 10.0 ** (4.0 / 20.0)) - 0.5, -0.5j / math.tan(math.radians(12.5))])
    assert all(youla._size(np.array([x]), sup) > 1.05 for x in worse)


def test_a_flyable_filter_after_the_pid_falls_short_at_the_worst_slice(sp75):
    """The paper's structure alone (``pid_mix``: a bending filter after the data's PID), aimed at the
    floor's own region, the command above 40 rad/s held to the PID's gain, Kautz functions in q: the
    loop found keeps 4.79 / 4.89 dB and 27.1 deg at 75 s (scale 1.055 > 1); its filter is within
    the PID's gain above 40 rad/s."""
    b = youla.best_disk(sp75, command_gain=(40.0, 1.0), kautz=youla.KAUTZ, mix=youla.pid_mix(sp75),
                        floor=(5.0, 27.0))
    assert b.gamma_nominal == pytest.approx(1.728, abs=0.01) and b.gamma == pytest.approx(1.055, abs=0.01)
    wm = [float(sp75.veh.plant.flex.omega_rad_s[k]) for k in mg._MODE_W["pitch"]]
    c = mg._classify(mg.grid_margins(b.loop, b.w_rad_s), b.loop, b.w_rad_s, wm)
    assert c["gl"] == pytest.approx(4.79, abs=0.05) and c["gh"] == pytest.approx(4.89, abs=0.05)
    assert c["pm"] == pytest.approx(27.1, abs=0.5)
    assert 20 * np.log10(np.abs(youla.needed_filter(sp75, b)[sp75.w > 40.0]).max()) < 1.5
