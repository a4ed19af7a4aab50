"""One frame schedule: the doublet and the loop-timing analyses fly ``flight.fly_frames`` with their
impairments as data, and give the bits the frame loops they replaced gave (recorded here)."""
import hashlib

import numpy as np
import pytest

from aresim import vehicle
from aresim.analysis import doublet as db
from aresim.analysis import timing_effect as te
from aresim.flight import command_lost, impairments, simulate


def _sha(a):
    return hashlib.sha256(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes()).hexdigest()


@pytest.fixture(scope="module")
def veh():
    return vehicle.load()


@pytest.fixture(scope="module")
def gust():
    return vehicle.load(wind="gust")


# nonlinear_doublet(veh, axis=...) at its defaults (60 s, 1 mrad, 0.5 s, 3 s window): sha256 of each
# channel's float64 bytes, and the peaks, as the Python frame loop of doublet.py computed them
DOUBLET = {
    "pitch": dict(
        t_s="a85876f84bd872f3c8891ad6d7394b33ab4509bca5a99d3f0955cb28142394b4",
        q_rad_s="58622bf544f32115fb3a9e9abbd1826bb23753d84fc421d335ec8d41405fe44f",
        att_2qe="529e24163b3b605987c3674b9856215ef71787d019d7061b52d49a5ad4fa5628",
        eta1_in="e827c9c6e2113ab3b7c600db972938d8f8d0887d3b3f9d6567210a5324387d1c",
        delta_rad="550fb7b9c4b0fd8f9a051cd686e0becfcdc16bb6ac0e5c33c89ed8c19cc36e97",
        peaks=(0.0003954174749218383, 0.0005478977313454481, 1.896834853812869, 0.0019928558252357417)),
    "yaw": dict(
        t_s="a85876f84bd872f3c8891ad6d7394b33ab4509bca5a99d3f0955cb28142394b4",
        q_rad_s="8984fbf22fa3bce88aafa39687c6c7ca67a98cd2cdd1ffe5920e6b8f3e0f8a3d",
        att_2qe="85c70f1067d058e90e504aa1badd52fdb6fc5c8d4f328111b648b09b15ded8ed",
        eta1_in="78c1f1e246e0df669cecdd5b2f72d425c1c0a04b79fd806e0e48d0157b5bf9e9",
        delta_rad="c2da2344e34a9537d18aed0cf49e03d0b44c97609b778db4b20f22e9258c5102",
        peaks=(0.0003954941473292988, 0.00054787343020328, 1.896810941483598, 0.001992877802515962)),
}
CHANNELS = ("q_rad_s", "att_2qe", "eta1_in", "delta_rad")


@pytest.mark.parametrize("axis", ["pitch", "yaw"])
def test_nonlinear_doublet_keeps_its_bits(veh, axis):
    r = db.nonlinear_doublet(veh, axis=axis)
    want = DOUBLET[axis]
    assert tuple(float(np.abs(getattr(r, c)).max()) for c in CHANNELS) == want["peaks"]
    assert {c: _sha(getattr(r, c)) for c in ("t_s",) + CHANNELS} == {c: want[c] for c in ("t_s",) + CHANNELS}


# fly_impaired(gust, 40 s, ...): (peak att. error deg, peak gimbal deg, peak eta in)
IMPAIRED = [
    (dict(extra_delay_frames=2), (0.433545549180813, 1.2770169886307912, 8.893228124716476)),
    (dict(loss=0.05), (0.43397968325133096, 1.2777272108026883, 8.898595864852423)),
    (dict(extra_delay_frames=2, loss=0.05, seed=3), (0.4335556175668747, 1.2770256098163049, 8.892654923386681)),
    (dict(), (0.4339821629755783, 1.2777332221941375, 8.898851481764467)),
]


@pytest.mark.parametrize("kw, want", IMPAIRED, ids=["delay 2", "loss 5 %", "both", "none"])
def test_fly_impaired_keeps_its_bits(gust, kw, want):
    assert te.fly_impaired(gust, 40.0, **kw) == want


def test_effect_table_keeps_its_bits(gust):
    rows, _m = te.effect_table(gust, duration_s=40.0, delays_ms=(0, 20), losses=(0.0, 0.05))
    assert rows == [
        ("delay_ms", 0, 0.4339821629755783, 1.2777332221941375, 8.898851481764467, 0.0),
        ("delay_ms", 20, 0.433545549180813, 1.2770169886307912, 8.893228124716476, 1.1410291602199585),
        ("loss", 0.05, 0.43397968325133096, 1.2777272108026883, 8.898595864852423, 0.03002708316368312),
    ]


def test_no_impairment_is_the_nominal_flight(veh):
    nominal = simulate(veh, 5.0)
    n = nominal.n_frames
    for imp in (impairments(), impairments(cmd_offset=np.zeros((n, 3))), impairments(loss=0.0, seed=7)):
        f = simulate(veh, 5.0, impair=imp)
        for name in ("x", "y", "imu", "cmd", "u"):
            np.testing.assert_array_equal(getattr(f, name), getattr(nominal, name), err_msg=name)


def test_a_lost_command_holds_the_last_one_received(veh):
    f = simulate(veh, 2.0, impair=impairments(loss=0.5, seed=2))
    dl = veh.delay_frames
    # frame k applies the command received last before it, delay_frames frames late
    got = [k for k in range(f.n_frames) if not command_lost(0.5, 2, k)]
    assert 0 < len(got) < f.n_frames
    for k in range(dl + 1, f.n_frames):
        sent = [j for j in got if j <= k - 1 - dl]
        want = f.cmd[sent[-1], :3] if sent else np.zeros(3)
        np.testing.assert_array_equal(f.u[k], want)
