"""The controller node's stale-sensor policy (issue #6 item 3), driven tick by tick with a stub runtime."""
import numpy as np
import pytest

from aresim.messages.types import CONTROL_COMMAND, decode, encode
from aresim.nodes.controller import Controller
from aresim.models import layout as lo


class _Pub:
    def __init__(self):
        self.sent = []
        self.seq = 0

    def header(self, t, k):
        self.seq += 1
        return {"t_s": t, "frame": k, "seq": self.seq - 1, "stamp_ns": 0}

    def put(self, msg):
        self.sent.append(msg)


class _Rt:
    lockstep = False
    cycles = 0
    frame = 0
    t_s = 0.0


def _controller(veh, policy):
    c = Controller(veh, stale_limit=3, stale_policy=policy)
    c.warmup()
    c.rt, c.pub = _Rt(), _Pub()
    c.configure(1.0)
    return c


@pytest.mark.parametrize("policy", ["hold", "zero"])
def test_stale_imu_holds_or_zeroes_the_gimbal(veh, policy):
    c = _controller(veh, policy)
    x = veh.x0
    qc = x[lo.X_Q_BI].copy()
    c.latest["guidance"] = (0, qc)
    # a small attitude error so that the command is not zero
    # the aft-skirt gyros read the IU's rates (rigid body)
    meas = np.concatenate([x[lo.X_Q_BI] + np.array([0.0, 0.002, 0.0, 0.0]), x[lo.X_OMEGA_B_RAD_S], x[lo.X_OMEGA_B_RAD_S]])
    for k in range(10):
        if k < 4:  # the sensors stop after frame 3
            c.latest["imu"] = (k, meas)
        c.tick(k)
    out = [decode(CONTROL_COMMAND, encode(CONTROL_COMMAND, m))
           for m in c.pub.sent]
    fresh = out[3]["delta_y_cmd_rad"]
    assert fresh != 0.0 and out[3]["held"] == 0
    for m in out[4:7]:  # 1-3 cycles old: within the limit, the controller still uses it
        assert m["held"] == 0
    for m in out[7:]:  # older than 3 cycles: the policy acts and says so in the held flag
        assert m["held"] == 1 and m["q_err"] == [0.0, 0.0, 0.0, 1.0]
        assert m["delta_y_cmd_rad"] == (0.0 if policy == "zero" else out[6]["delta_y_cmd_rad"])
    assert c.report()["stale_policy_cycles"] == 3


def test_bad_policy_is_refused(veh):
    with pytest.raises(ValueError, match="stale-policy"):
        Controller(veh, stale_policy="panic")
