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
# channel's float64 bytes, and the peaks: equal to what the Python frame loop of doublet.py gave
# (checked at the 5 ms step it replaced), recorded again at the data file's 10 ms step
DOUBLET = {
    "pitch": dict(
        t_s="a85876f84bd872f3c8891ad6d7394b33ab4509bca5a99d3f0955cb28142394b4",
        q_rad_s="fc8164cf43bd699c93f9278007ebf3b6444ebab5ead2a7b972697eb80626c4b9",
        att_2qe="40f4d04b8782450b6a7e967107847bf001036c3ddab3fc70fb74dc169bbc0dcb",
        eta1_in="00ecea3f53777bfb3ef7c910558e21e2f6f6ae132d132e5b22d2810d5440b2df",
        delta_rad="96b67be258fdcf7990d1d512ad238386b2fa25c2e8c2d4ba4a682cb18f3d041f",
        peaks=(0.00039541999666302743, 0.0005478942087685512, 1.8968324631252902, 0.0019930756015278245)),
    "yaw": dict(
        t_s="a85876f84bd872f3c8891ad6d7394b33ab4509bca5a99d3f0955cb28142394b4",
        q_rad_s="fff0732a785d594f2426a502949da02e076c7df1fe19c6998c202d696278cb97",
        att_2qe="68035e86c79cb8d9f829b076f82dbdbef549f5702d1bd999844193ed5d2b7823",
        eta1_in="b8d58d0de8d2b73abc83f79f52b2f10ec794aff6e744dc7cca403374698e6389",
        delta_rad="a21da718d08df846dd63b0025147ad3d9bd97765216715148403ebf439245ce0",
        peaks=(0.0003954966720781168, 0.0005478699092919745, 1.8968085541212445, 0.001993097578052507)),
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
    (dict(extra_delay_frames=2), (0.43354554738711376, 1.2770181003959056, 8.893228296515662)),
    (dict(loss=0.05), (0.4339796791435492, 1.2777283683606049, 8.898596062738076)),
    (dict(extra_delay_frames=2, loss=0.05, seed=3), (0.43355562044306306, 1.2770267184024828, 8.892655050921558)),
    (dict(), (0.43398216227652414, 1.2777343402025558, 8.89885168414957)),
]


@pytest.mark.parametrize("kw, want", IMPAIRED, ids=["delay 2", "loss 5 %", "both", "none"])
def test_fly_impaired_keeps_its_bits(gust, kw, want):
    assert te.fly_impaired(gust, 40.0, **kw) == want


def test_effect_table_keeps_its_bits(gust):
    rows, _m = te.effect_table(gust, duration_s=40.0, delays_ms=(0, 20), losses=(0.0, 0.05))
    assert rows == [
        ('delay_ms', 0, 0.43398216227652414, 1.2777343402025558, 8.89885168414957, 0.0),
        ('delay_ms', 20, 0.43354554738711376, 1.2770181003959056, 8.893228296515662, 1.1410291602603422),
        ('loss', 0.05, 0.4339796791435492, 1.2777283683606049, 8.898596062738076, 0.030027083164745845),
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
