"""Vehicle dynamics node: integrates the plant and publishes ``ares/vehicle/state`` at 100 Hz and
``ares/vehicle/condition`` (the flight condition) at 5 Hz.

Frame k: publish state_k, then integrate [t_k, t_k+1] with the controller output of frame k - 1
(``aresim.flight.plant_frame``; zeros at k = 0). So while sensors and controller work on frame k the
dynamics already integrates it. In lockstep, with the actuator's transport delay of a frame or more,
state_k+1 goes out as soon as control_k-2 arrives (the command frame k applies is older still).

lockstep: waits for the ares/control/command that the next frame needs. realtime: at t0 + k dt uses the newest
command it holds (sample and hold) and counts the frames it was not k - 1 ("stale").

Run by the launcher as ``python -m aresim.nodes.dynamics [--vehicle F] [--wind W] [--rate-hz 100]``.
"""

import numpy as np

from aresim.argtypes import Parser, non_negative, positive
from aresim.flight import dynamics_frame, frames_of
from aresim.models.plant import outputs
from aresim.messages import from_model
from aresim.messages.types import CONTROL_COMMAND, VEHICLE_CONDITION, VEHICLE_STATE

from .common import LaunchContext, check_rate, direct, load_vehicle, run_node


# the node's graph (launch/graph.py checks a launch file against it before any process starts)
INPUTS = (CONTROL_COMMAND.key,)
OUTPUTS = (VEHICLE_STATE.key, VEHICLE_CONDITION.key)


def nominal_rate_hz(veh):
    """The rate the vehicle data sets for this node."""
    return 1.0 / veh.dt_frame_s

class Dynamics:
    name = "dynamics"

    def __init__(self, veh, d, rate_hz=None, phase_ms=0.0):
        self.veh = veh
        self.d = d
        self.dt = veh.dt_frame_s
        self.rate_hz = nominal_rate_hz(veh)
        check_rate(self.name, rate_hz, self.rate_hz)
        self.phase_s = phase_ms * 1e-3
        self.finished = False
        self.stale = 0
        self.latest = None       # realtime: (frame, [3])
        self.resumed_from = None

    def warmup(self):
        v = self.veh
        x = v.x0.copy()
        dynamics_frame(v.plant, self.d, 0, self.dt, v.n_sub, x, np.zeros((v.delay_frames, 3)), np.zeros(3))
        outputs(v.plant, self.d, 0.0, x, np.zeros(3))
        self._frame = direct(dynamics_frame)

    def setup(self, rt):
        self.rt = rt
        self.pub = rt.publisher(VEHICLE_STATE)
        self.pub_condition = rt.publisher(VEHICLE_CONDITION)
        self.condition_every = from_model.condition_every(self.dt)
        self.control = rt.consume(CONTROL_COMMAND, self.on_control)

    def configure(self, duration_s):
        self.n = frames_of(self.veh, duration_s)
        self.n_ticks = self.n + 1  # states 0 .. n
        v = self.veh
        self.x = v.x0.copy()
        self.fifo = np.zeros((v.delay_frames, 3))
        self.u = np.zeros(3)
        self.y = outputs(v.plant, self.d, 0.0, self.x, self.u)
        self.k = 0
        self.control_rx = np.zeros(self.n + 1, dtype=np.int64)
        self.control_imu = np.full(self.n + 1, -1, dtype=np.int64)

    def resume(self, last):
        """Continue a flight from the newest state the launcher saw (a restart of this node): the
        gimbal rates and the actuator's command queue, which the message does not carry, start at zero."""
        m = last.get(VEHICLE_STATE.key)
        if m is None:
            return
        self.x, self.k = from_model.state_vector(m), int(m["frame"])
        self.u = np.array([m["delta_y_achieved_rad"], m["delta_z_achieved_rad"], 0.0])
        self.y = outputs(self.veh.plant, self.d, self.k * self.dt, self.x, self.u)
        self.resumed_from = self.k

    def publish(self):
        """Publish state_k (the state at the start of frame k), after its flight condition when due:
        a reader in arrival order then draws state_k with the condition of frame k."""
        k = self.k
        t = k * self.dt
        if k % self.condition_every == 0:
            pc = self.pub_condition
            pc.put(from_model.vehicle_condition(pc.header(t, k), self.y))
        self.pub.put(from_model.vehicle_state(self.pub.header(t, k), self.x))
        self.rt.frame, self.rt.t_s = k, t

    def integrate(self, cmd_prev):
        """Frame k: state_k -> state_k+1 with cmd_prev (the controller output of frame k - 1)."""
        v = self.veh
        self.x, self.fifo, self.u, self.y = self._frame(v.plant, self.d, self.k, self.dt, v.n_sub, self.x,
                                                           self.fifo, cmd_prev)
        self.k += 1
        self.rt.cycles += 1

    # lockstep: state_k+1 as soon as the command it applies is in
    def run_lockstep(self):
        """Frame k applies the command of frame k - 1 - delay_frames; the command of frame k - 1 only
        joins the transport queue. With a transport delay of a frame or more, the queue's newest slot
        is filled when its command arrives, a frame before it is applied: state_k+1 goes out once
        control_k-2 is in, so sensors, controller and dynamics work on two frames at once. The bits
        are those of ``flight.fly``: every command is applied in the same frame as there."""
        self.publish()
        lag = 1 if self.veh.delay_frames >= 1 else 0
        for k in range(self.n):
            if lag and k >= 2:
                self.fifo[-1] = from_model.command_vector(self.control.frame(k - 2))
            if k == 0:
                cmd = np.zeros(3)
            elif lag:
                cmd = np.zeros(3)  # the slot of control_k-1, filled before it is applied
            else:
                cmd = from_model.command_vector(self.control.frame(k - 1))
            self.integrate(cmd)
            self.publish()
        if lag and self.n >= 2:
            self.control.frame(self.n - 2)  # the last command a frame of the flight applied
        self.finished = True

    # realtime: sample and hold
    def on_control(self, m):
        j = m["frame"]
        if 0 <= j < len(self.control_rx) and not self.control_rx[j]:
            self.control_rx[j] = m.get("_rx_ns", 0)  # first receipt: the end-to-end latency of the timing report
            self.control_imu[j] = m["imu_frame"]
        if self.latest is None or j > self.latest[0]:
            self.latest = (j, from_model.command_vector(m))

    def tick(self, k):
        if k != self.k:  # ticks were skipped: the plant can only integrate frame by frame
            while self.k < k:
                self.integrate(self._held(self.k))
        self.publish()
        if k < self.n:
            self.integrate(self._held(k))

    def _held(self, k):
        if k == 0:
            return np.zeros(3)
        if self.latest is None:
            self.stale += 1
            return np.zeros(3)
        if self.latest[0] != k - 1:
            self.stale += 1
        return self.latest[1]

    def report(self):
        return {"frames": self.k, "n_frames": self.n, "dt_s": self.dt, "stale_inputs": self.stale,
                "resumed_from_frame": self.resumed_from,
                "control_rx_ns": self.control_rx.tolist() if not self.rt.lockstep else [],
                "control_imu_frame": self.control_imu.tolist() if not self.rt.lockstep else []}


def build_parser():
    """The node's options (the launcher checks a launch file's args with it before starting)."""
    p = Parser(prog="python -m aresim.nodes.dynamics", description=__doc__.split("\n")[0])
    p.add_argument("--vehicle", default=None, help="vehicle data file (default: the launch context's)")
    p.add_argument("--wind", default=None, help="wind profile (default: the launch context's)")
    p.add_argument("--rate-hz", type=positive, default=None, help="must equal the vehicle's frame rate")
    p.add_argument("--phase-ms", type=non_negative, default=0.0, help="realtime: offset of the tick in the frame")
    return p


def main(argv=None):
    p = build_parser()
    a = p.parse_args(argv)
    veh, d = load_vehicle(LaunchContext(), a.vehicle, a.wind)
    run_node(Dynamics(veh, d, a.rate_hz, a.phase_ms))


if __name__ == "__main__":
    main()
