"""Flight controller node (``aresim.fsw.controller.controller_step``): from what a flight computer
sees, ``ares/sensors/imu`` and ``ares/guidance/command``, publishes ``ares/control/command`` at 100 Hz.

lockstep: control_k once imu_k and (k a multiple of guidance_every) guidance_k are in; the
command is held between guidance updates as on board. realtime: at t0 + k dt + phase, from the newest
inputs held; inputs of another frame than expected are counted "stale", and without a measurement or
a command yet the controller holds (its ``held`` flag).

Run by the launcher as ``python -m aresim.nodes.controller [--vehicle F] [--rate-hz 100] [--phase-ms 5]``.
"""
import math
import sys
import threading
import time

import numpy as np

from aresim.argtypes import Parser, at_most, non_negative, positive, positive_int
from aresim.flight import frames_of
from aresim.fsw.controller import controller_step, initial_state
from aresim.messages import from_model
from aresim.models import layout as lo
from aresim.messages.types import CONTROL_COMMAND, GUIDANCE_COMMAND, IMU

from .common import LaunchContext, check_rate, direct, load_vehicle, run_node

_NAN4 = [math.nan] * 4


# the node's graph (launch/graph.py checks a launch file against it before any process starts)
INPUTS = (IMU.key, GUIDANCE_COMMAND.key)
OUTPUTS = (CONTROL_COMMAND.key,)


def nominal_rate_hz(veh):
    """The rate the vehicle data sets for this node."""
    return 1.0 / veh.dt_frame_s

measurement = from_model.imu_vector  # the controller_step input of an imu message


class Controller:
    name = "controller"

    def __init__(self, veh, rate_hz=None, phase_ms=5.0, stale_limit=5, stale_policy="hold", input_wait_ms=0.0):
        if stale_policy not in ("hold", "zero"):
            raise ValueError(f"controller: --stale-policy must be hold or zero, got {stale_policy!r}")
        if stale_limit < 1:
            raise ValueError(f"controller: --stale-limit must be at least 1 cycle, got {stale_limit}")
        if not 0.0 <= input_wait_ms < 1e3 / (rate_hz or 100.0):
            raise ValueError(f"controller: --input-wait-ms must be in [0, one period), got {input_wait_ms}")
        self.input_wait_ns = round(input_wait_ms * 1e6)
        self._want = None
        self._arrived = threading.Event()
        self.stale_limit = int(stale_limit)
        self.stale_policy = stale_policy
        self.stale_actions = 0
        self._last_stale_note = -1e9
        self.veh = veh
        self.cp = veh.controller
        self.dt = veh.dt_frame_s
        self.every = veh.guidance_every
        self.rate_hz = nominal_rate_hz(veh)
        check_rate(self.name, rate_hz, self.rate_hz)
        self.phase_s = phase_ms * 1e-3
        self.finished = False
        self.stale = {"imu": 0, "guidance": 0}
        self.latest = {}
        self.k = 0

    def warmup(self):
        x = self.veh.x0
        imu = np.zeros(lo.N_IMU)  # the pad attitude, at rest
        imu[lo.IMU_Q_MEAS_BI] = x[lo.X_Q_BI]
        controller_step(self.cp, initial_state(self.cp), 0.0, imu, x[lo.X_Q_BI].copy())
        self._step = direct(controller_step)

    def setup(self, rt):
        self.rt = rt
        self.pub = rt.publisher(CONTROL_COMMAND)
        self.imu_in = rt.consume(IMU, self.on_imu)
        self.guid_in = rt.consume(GUIDANCE_COMMAND, self.on_guidance)

    def configure(self, duration_s):
        self.n = frames_of(self.veh, duration_s)
        self.n_ticks = self.n
        self.cs = initial_state(self.cp)
        self.q_cmd = np.array(_NAN4)  # no command yet: the controller holds
        if self.n == 0:
            self.finished = True

    def step(self, k, imu, q_cmd, zero=False, imu_frame=None):
        t = k * self.dt
        self.cs, out = self._step(self.cp, self.cs, t, imu, q_cmd)
        if zero:  # stale-sensor policy "zero": centre the gimbal, no RCS torque
            out[lo.CMD_U] = 0.0
            out[lo.CMD_Q_ERR] = (0.0, 0.0, 0.0, 1.0)
            out[lo.CMD_HELD] = 1.0
        self.pub.put(from_model.control_command(self.pub.header(t, k), out.tolist(), imu_frame))
        self.rt.frame, self.rt.t_s = k, t
        self.rt.cycles += 1
        self.k = k + 1

    # lockstep: control_k once imu_k and (every guidance_every frames) guidance_k are in
    def run_lockstep(self):
        for k in range(self.n):
            imu = self.imu_in.frame(k)
            g = self.guid_in.frame(k) if k % self.every == 0 else None
            self.control_frame(k, imu, g)
        self.finished = True

    def control_frame(self, k, imu, guidance=None):
        """Frame k from its messages (guidance: the command of this frame, or None to hold)."""
        if guidance is not None:
            self.q_cmd = np.array(guidance["q_cmd"])
        self.step(k, measurement(imu), self.q_cmd)

    def on_imu(self, m):
        self._hold("imu", m["frame"], measurement(m))
        if self._want is not None and m["frame"] >= self._want:
            self._arrived.set()

    def await_inputs(self, k, next_deadline_ns):
        """Realtime, before tick k (outside the runtime's lock): wait up to input_wait_ms, and never
        past the next deadline, for the imu sample of frame k, so that the command follows the
        sample by its compute time rather than by a fixed phase margin."""
        if not self.input_wait_ns:
            return
        with self.rt.lock:
            imu = self.latest.get("imu")
            if imu is not None and imu[0] >= k:
                return
            self._want = k
            self._arrived.clear()
        limit = min(time.monotonic_ns() + self.input_wait_ns, next_deadline_ns - 500_000)
        self._arrived.wait(max(0.0, (limit - time.monotonic_ns()) * 1e-9))
        self._want = None

    def on_guidance(self, m):
        self._hold("guidance", m["frame"], np.array(m["q_cmd"]))

    def _hold(self, name, j, value):
        old = self.latest.get(name)
        if old is None or j > old[0]:
            self.latest[name] = (j, value)

    # realtime: sample and hold
    def tick(self, k):
        imu = self.latest.get("imu")
        g = self.latest.get("guidance")
        if imu is None or imu[0] != k:
            self.stale["imu"] += 1
        if g is None or g[0] != k - k % self.every:
            self.stale["guidance"] += 1
        meas = imu[1] if imu is not None else np.full(lo.N_IMU, math.nan)
        zero = False
        age = None if imu is None else k - imu[0]
        if imu is not None and age > self.stale_limit:
            # the measurement is more than stale_limit cycles old: act on the policy and say so
            self.stale_actions += 1
            if self.stale_policy == "zero":
                zero = True
            meas = np.full(lo.N_IMU, math.nan)  # the flight software holds its last command on invalid input
            now = time.monotonic()
            if now - self._last_stale_note > 1.0:
                self._last_stale_note = now
                print(f"controller: sensor data {age} cycles old at frame {k} (limit {self.stale_limit}): "
                      f"{'zeroing' if zero else 'holding'} the gimbal command ({self.stale_actions} cycles so far)",
                      file=sys.stderr, flush=True)
        q = g[1] if g is not None else self.q_cmd
        self.step(k, meas, q, zero, imu[0] if imu is not None and not math.isnan(meas[0]) else -1)

    def report(self):
        return {"frames": self.k, "stale_inputs": sum(self.stale.values()), "stale_by_input": self.stale,
                "stale_policy": self.stale_policy, "stale_limit_cycles": self.stale_limit,
                "stale_policy_cycles": self.stale_actions, "input_wait_ms": self.input_wait_ns * 1e-6}


def build_parser():
    """The node's options (the launcher checks a launch file's args with it before starting)."""
    p = Parser(prog="python -m aresim.nodes.controller", description=__doc__.split("\n")[0])
    p.add_argument("--vehicle", default=None)
    p.add_argument("--rate-hz", type=positive, default=None)
    p.add_argument("--phase-ms", type=non_negative, default=5.0)
    p.add_argument("--stale-limit", type=positive_int, default=5,
                   help="realtime: sensor data older than this many cycles triggers the stale policy")
    p.add_argument("--stale-policy", choices=("hold", "zero"), default="hold",
                   help="on stale sensor data hold the last gimbal command or zero it (default hold)")
    # past a second every realtime cycle would be late
    p.add_argument("--input-wait-ms", type=at_most(1000.0, "ms", zero=True), default=0.0,
                   help="realtime: after its tick, wait up to this long for the imu sample of the frame "
                        "(default 0: use the newest sample held)")
    return p


def main(argv=None):
    p = build_parser()
    a = p.parse_args(argv)
    veh, _d = load_vehicle(LaunchContext(), a.vehicle, None)
    try:
        ctl = Controller(veh, a.rate_hz, a.phase_ms, a.stale_limit, a.stale_policy, a.input_wait_ms)
    except ValueError as e:
        raise SystemExit(str(e)) from None
    run_node(ctl)


if __name__ == "__main__":
    main()
