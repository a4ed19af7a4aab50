"""Guidance node: the open-loop ascent program (``aresim.fsw.guidance.guidance_step``), publishing
``ares/guidance/command`` at 10 Hz (every ``guidance_every``-th frame).

The program is open loop: the command of frame k is a function of t_k alone. lockstep: guidance runs
ahead of the flight by at most ``--lead-s`` of sim time (5 s), paced by the newest frame the other
nodes report in their ``ares/<node>/status`` (so it takes no per-frame input and costs the flight
nothing); the controller holds the commands until their frame. realtime: at t0 + j / rate + phase,
the command of frame j * guidance_every from its own clock.

Run by the launcher as ``python -m aresim.nodes.guidance [--vehicle F] [--rate-hz 10] [--phase-ms 1]``.
"""

from aresim.argtypes import Parser, at_most, non_negative, positive
from aresim.flight import frames_of
from aresim.fsw.guidance import guidance_step
from aresim.messages import from_model
from aresim.messages.types import GUIDANCE_COMMAND, STATUS

from .common import LaunchContext, check_rate, direct, load_vehicle, run_node


# the node's graph (launch/graph.py checks a launch file against it before any process starts)
INPUTS = ("ares/*/status",)
OUTPUTS = (GUIDANCE_COMMAND.key,)


def nominal_rate_hz(veh):
    """The rate the vehicle data sets for this node."""
    return 1.0 / (veh.dt_frame_s * veh.guidance_every)

class Guidance:
    name = "guidance"

    def __init__(self, veh, rate_hz=None, phase_ms=1.0, lead_s=5.0):
        self.veh = veh
        self.gp = veh.guidance
        self.dt = veh.dt_frame_s
        self.every = veh.guidance_every
        self.rate_hz = nominal_rate_hz(veh)
        check_rate(self.name, rate_hz, self.rate_hz)
        self.phase_s = phase_ms * 1e-3
        self.finished = False
        self.k = 0  # next frame to command
        self.lead = max(1, int(round(lead_s / self.dt)))
        self.flight_frame = 0  # newest frame reported by the other nodes

    def warmup(self):
        guidance_step(self.gp, 0.0)
        self._step = direct(guidance_step)

    def setup(self, rt):
        self.rt = rt
        self.pub = rt.publisher(GUIDANCE_COMMAND)
        if rt.lockstep:
            rt.subscribe(STATUS, self.on_status, key="ares/*/status")

    def configure(self, duration_s):
        self.n = frames_of(self.veh, duration_s)
        self.n_ticks = -(-self.n // self.every)  # frames 0, every, ... below n
        if self.n == 0:
            self.finished = True

    def command(self, k):
        t = k * self.dt
        q, phase = self._step(self.gp, t)
        self.pub.put(from_model.guidance_command(self.pub.header(t, k), q.tolist(), phase))
        self.rt.frame, self.rt.t_s = k, t
        self.rt.cycles += 1
        self.k = k + self.every
        if self.k >= self.n:
            self.finished = True
            self.rt.progress.set()

    def begin_lockstep(self):
        self._advance()

    def _advance(self):
        while not self.finished and self.k <= self.flight_frame + self.lead:
            self.command(self.k)

    def on_status(self, m):
        if m["node"] != self.rt.name and m["frame"] > self.flight_frame:
            self.flight_frame = m["frame"]
            self._advance()

    def tick(self, j):
        self.command(j * self.every)

    def report(self):
        return {"frames": self.k}


def build_parser():
    """The node's options (the launcher checks a launch file's args with it before starting)."""
    p = Parser(prog="python -m aresim.nodes.guidance", description=__doc__.split("\n")[0])
    p.add_argument("--vehicle", default=None)
    p.add_argument("--rate-hz", type=positive, default=None)
    p.add_argument("--phase-ms", type=non_negative, default=1.0)
    p.add_argument("--lead-s", type=at_most(600.0, "s"), default=5.0, help="lockstep: how far ahead of the flight to command")
    return p


def main(argv=None):
    p = build_parser()
    a = p.parse_args(argv)
    veh, _d = load_vehicle(LaunchContext(), a.vehicle, None)
    run_node(Guidance(veh, a.rate_hz, a.phase_ms, a.lead_s))


if __name__ == "__main__":
    main()
