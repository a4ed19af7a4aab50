"""Sensors node: the instrument unit. Samples ``ares/vehicle/state`` and publishes
``ares/sensors/imu`` at 100 Hz (``aresim.fsw.sensors.sensor_sample``, bending and noise included).

lockstep: imu_k from state_k, for k = 0 .. n - 1. realtime: at t0 + k dt + phase, the measurement of
the newest state held (counted "stale" when it is not state_k); the noise sample index is k.

Run by the launcher as ``python -m aresim.nodes.sensors [--vehicle F] [--rate-hz 100] [--phase-ms 2]``.
"""


from aresim.argtypes import Parser, non_negative, positive
from aresim.flight import frames_of
from aresim.fsw.sensors import sensor_sample
from aresim.messages import from_model
from aresim.messages.from_model import state_vector
from aresim.messages.types import IMU, VEHICLE_STATE

from .common import LaunchContext, check_rate, direct, load_vehicle, run_node


# the node's graph (launch/graph.py checks a launch file against it before any process starts)
INPUTS = (VEHICLE_STATE.key,)
OUTPUTS = (IMU.key,)


def nominal_rate_hz(veh):
    """The rate the vehicle data sets for this node."""
    return 1.0 / veh.dt_frame_s

class Sensors:
    name = "sensors"

    def __init__(self, veh, d, rate_hz=None, phase_ms=2.0):
        self.veh = veh
        self.d = d
        self.psi = veh.plant.flex.psi
        self.psi_aft = veh.plant.flex.psi_aft
        self.aft = veh.aft_gyros_fitted  # the aft-skirt gyros' rates are published only when fitted
        self.dt = veh.dt_frame_s
        self.rate_hz = nominal_rate_hz(veh)
        check_rate(self.name, rate_hz, self.rate_hz)
        self.phase_s = phase_ms * 1e-3
        self.finished = False
        self.stale = 0
        self.latest = None
        self.k = 0

    def warmup(self):
        sensor_sample(self.psi, self.psi_aft, self.d, 0, self.veh.x0.copy())
        self._sample = direct(sensor_sample)

    def setup(self, rt):
        self.rt = rt
        self.pub = rt.publisher(IMU)
        self.state = rt.consume(VEHICLE_STATE, self.on_state)

    def configure(self, duration_s):
        self.n = frames_of(self.veh, duration_s)
        self.n_ticks = self.n
        if self.n == 0:
            self.finished = True

    def sample(self, k, x):
        meas = self._sample(self.psi, self.psi_aft, self.d, k, x)
        t = k * self.dt
        self.pub.put(from_model.imu(self.pub.header(t, k), meas, self.aft))
        self.rt.frame, self.rt.t_s = k, t
        self.rt.cycles += 1

    def run_lockstep(self):
        for k in range(self.n):  # no measurement at the last frame (state_n)
            self.sample(k, state_vector(self.state.frame(k)))
            self.k = k + 1
        self.finished = True

    def on_state(self, m):
        j = m["frame"]
        if self.latest is None or j > self.latest[0]:
            self.latest = (j, m)

    def tick(self, k):
        if self.latest is None:
            self.stale += 1
            return  # nothing to measure yet
        j, m = self.latest
        if j != k:
            self.stale += 1
        self.sample(k, state_vector(m))
        self.k = k + 1

    def report(self):
        return {"frames": self.k, "stale_inputs": self.stale}


def build_parser():
    """The node's options (the launcher checks a launch file's args with it before starting)."""
    p = Parser(prog="python -m aresim.nodes.sensors", description=__doc__.split("\n")[0])
    p.add_argument("--vehicle", default=None)
    p.add_argument("--wind", default=None)
    p.add_argument("--rate-hz", type=positive, default=None)
    p.add_argument("--phase-ms", type=non_negative, default=2.0)
    return p


def main(argv=None):
    p = build_parser()
    a = p.parse_args(argv)
    veh, d = load_vehicle(LaunchContext(), a.vehicle, a.wind)
    run_node(Sensors(veh, d, a.rate_hz, a.phase_ms))


if __name__ == "__main__":
    main()
