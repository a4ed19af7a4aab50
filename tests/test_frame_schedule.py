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
        q_rad_s="e0f633c13c7fd836ac382a49ab8ca8628afe7b8bee8d5bddcf2e62d3a225b958",
        att_2qe="a71982ab07be37aade6ed62dd971591313893a5836d0dce8d8297a50f79cd305",
        eta1_in="8be6f00ef51086ebb5e8e50f91aaa1ea465f602e288261e09acdd835be153773",
        delta_rad="7a757300b05882f0c9e3b9682ed35676c7f21bb3d74084de1f5c52fec1bac735",
        peaks=(0.0003809736556872039, 0.00048191151033061264, 1.7919105904021526, 0.002131869736133577)),
    "yaw": dict(
        t_s="a85876f84bd872f3c8891ad6d7394b33ab4509bca5a99d3f0955cb28142394b4",
        q_rad_s="bab47d366c9ecc38efea6f4d5fd8f108645ddfd960f6a3adfea0a0d4bd832fba",
        att_2qe="f8f255e48655be2df8b6bc2ad2a38553dbccb59bb56160fdfc12a027a18c4838",
        eta1_in="34585c97fe34bb3265388c7d7e83955aae60351e7367565df6d9a8e3e4814374",
        delta_rad="35e94d465e3f9f52da148cdb7e546ec2cf276baec57f5ad1202d50ec7468794f",
        peaks=(0.0003803621724630678, 0.0004819434709230977, 1.7924607739482759, 0.0021328227342730364)),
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
    (dict(extra_delay_frames=2), (0.5583694339873396, 1.4036965099697372, 9.83846984265034)),
    (dict(loss=0.05), (0.5592418459045897, 1.401035606318968, 9.813836888672776)),
    (dict(extra_delay_frames=2, loss=0.05, seed=3), (0.5583938406902096, 1.403818567901134, 9.841374446769015)),
    (dict(), (0.5592379242317888, 1.4009116456064183, 9.81350488840962)),
]


@pytest.mark.parametrize("kw, want", IMPAIRED, ids=["delay 2", "loss 5 %", "both", "none"])
def test_fly_impaired_keeps_its_bits(gust, kw, want):
    assert te.fly_impaired(gust, 40.0, **kw) == want


def test_effect_table_keeps_its_bits(gust):
    rows, _m = te.effect_table(gust, duration_s=40.0, delays_ms=(0, 20), losses=(0.0, 0.05))
    assert rows == [
        ('delay_ms', 0, 0.5592379242317888, 1.4009116456064183, 9.81350488840962, 0.0),
        ('delay_ms', 20, 0.5583694339873396, 1.4036965099697372, 9.83846984265034, 1.274280491880657),
        ('loss', 0.05, 0.5592418459045897, 1.401035606318968, 9.813836888672776, 0.033533697154754134),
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
