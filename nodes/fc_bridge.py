"""Flight-computer bridge node: in the controller's place in the graph, it carries what a flight
computer sees (``ares/sensors/imu``, ``ares/guidance/command``) to an external computer over the
UDP link of ``aresim.nodes.fc_link`` and publishes its replies on ``ares/control/command``.

By default it starts the C flight computer (``fsw_c/``, built with cc when missing or out of date)
as its child, with the parameter block exported from the run's vehicle data; with ``--fc-address``
it talks to a computer that is already running (a board on another address needs
``--allow-network``).

lockstep: cycle k once imu_k (and guidance_k every guidance_every frames) are in; it waits for the
reply, sending the cycle again every ``--resend-ms`` (the computer answers a repeated cycle with the
same reply), and stops with an error naming the link after ``--link-timeout-s``. realtime: at its
tick, from the newest inputs held (stale ones counted, the computer applies the stale-sensor
policy to their age); without a valid reply by ``--reply-timeout-ms`` (never past the next deadline)
the bridge holds the last command, and once the link has been silent for more than
``--stale-limit`` cycles it applies ``--stale-policy`` itself (zero centres the gimbal).

Run by the launcher as ``python -m aresim.nodes.fc_bridge [--fc-program F | --fc-address H:P] ...``.
"""
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from aresim.argtypes import Parser, at_most, seed
from aresim.messages.types import GUIDANCE_COMMAND, IMU, encode

from . import controller as ctl
from .common import LaunchContext, Stop, load_vehicle, run_node, say
from .fc_link import Impairment, Link, parse_address

INPUTS = ctl.INPUTS
OUTPUTS = ctl.OUTPUTS
nominal_rate_hz = ctl.nominal_rate_hz
DEFAULT_PROGRAM = Path(__file__).resolve().parent.parent / "build" / "fsw" / "aresim_fc"
_COMMAND_FIELDS = ("delta_y_cmd_rad", "delta_z_cmd_rad", "t_rcs_cmd_ftlbf")


def _wire(mt, m):
    """The contract's bytes of a received message (the receipt time the runtime adds is not part of it)."""
    return b"" if m is None else encode(mt, {k: v for k, v in m.items() if not k.startswith("_")})


def start_computer(program, params_path, stale_limit, stale_policy, timeout_s=10.0):
    """Start the flight computer on a free loopback port; returns (process, (host, port))."""
    proc = subprocess.Popen([str(program), "--params", str(params_path), "--listen", "127.0.0.1:0",
                             "--stale-limit", str(stale_limit), "--stale-policy", stale_policy],
                            stdout=subprocess.PIPE, text=True)
    box = []
    reader = threading.Thread(target=lambda: box.append(proc.stdout.readline()), daemon=True)
    reader.start()
    reader.join(timeout_s)
    line = box[0].strip() if box else ""
    if not line.startswith("aresim_fc: listening "):
        proc.kill()
        raise SystemExit(f"[fc_bridge] the flight computer {program} did not start "
                         f"(exit {proc.wait()}; it printed {line!r})")
    return proc, parse_address(line.rsplit(" ", 1)[1], what="the flight computer's address")


class Bridge(ctl.Controller):
    name = "fc_bridge"

    def __init__(self, veh, a, impairment=None):
        super().__init__(veh, a.rate_hz, a.phase_ms, a.stale_limit, a.stale_policy, a.input_wait_ms)
        self.opts = a
        self.impairment = impairment or Impairment(a.link_drop, a.link_corrupt, a.link_duplicate, a.link_seed)
        self.proc = None
        self.link = None
        self.last_cmd = None       # the newest valid command, held when a reply does not come
        self.silent = 0            # consecutive cycles without a valid reply
        self.link_policy_cycles = 0
        self._last_note = -1e9
        self._next_deadline_ns = None  # realtime: the reply is never awaited past it
        self._guidance_bytes = (None, b"")

    def warmup(self):
        a = self.opts
        if a.fc_address:
            address = parse_address(a.fc_address, a.allow_network)
        else:
            address = self._start_own_computer()
        self.link = Link(address, "0.0.0.0" if a.allow_network else "127.0.0.1", self.impairment, a.spin_us)
        if not self.link.start(a.link_timeout_s):
            raise SystemExit(f"[fc_bridge] flight-computer link {self.link.name}: no answer to the start of the flight "
                             f"in {a.link_timeout_s:g} s (is aresim_fc listening there?)")

    def _start_own_computer(self):
        from aresim.build_c import BuildError, build_program, out_of_date
        from aresim.fsw.export_c import param_block
        program = Path(self.opts.fc_program or DEFAULT_PROGRAM)
        if not self.opts.fc_program and out_of_date(program):  # as make would (an explicit one is the user's)
            try:
                build_program(program)
            except BuildError as e:
                raise SystemExit(f"[fc_bridge] {program} is out of date and cannot be built: {e}") from None
        with tempfile.TemporaryDirectory(prefix="aresim-fc-") as tmp:  # read before the computer says it listens
            params = Path(tmp) / "params.fswp"
            params.write_bytes(param_block(self.cp))
            self.proc, address = start_computer(program, params, self.stale_limit, self.stale_policy)
        return address

    def setup(self, rt):
        super().setup(rt)
        self._share_scheduling(rt.rt_sched)

    def _share_scheduling(self, sched):
        """Under SCHED_FIFO, the computer one priority above the bridge's process, as the tick loop
        (it was started before the bridge's own switch, and it only runs while the tick waits for it)."""
        if self.proc is None or not sched.startswith("SCHED_FIFO"):
            return
        try:
            top = os.sched_get_priority_max(os.SCHED_FIFO)  # at the top already: the same priority
            os.sched_setscheduler(self.proc.pid, os.SCHED_FIFO, os.sched_param(min(top, int(sched.split()[1]) + 1)))
        except OSError as e:
            say(self.name, f"the flight computer stays on the ordinary scheduler ({e})")

    def await_inputs(self, k, next_deadline_ns):
        self._next_deadline_ns = next_deadline_ns
        super().await_inputs(k, next_deadline_ns)

    # inputs: the messages themselves are held, to travel on the link in the contract's encoding
    def on_imu(self, m):
        self._hold("imu", m["frame"], m)
        if self._want is not None and m["frame"] >= self._want:
            self._arrived.set()

    def on_guidance(self, m):
        self._hold("guidance", m["frame"], m)

    def control_frame(self, k, imu, guidance=None):
        """lockstep: cycle k from its messages; waits for the reply (resending), or fails naming the link."""
        if guidance is not None:
            self.latest["guidance"] = (guidance["frame"], guidance)
        g = self.latest.get("guidance")
        data = (_wire(IMU, imu), self._guidance_wire(g))
        self.link.send_cycle(k, *data)
        end = time.monotonic_ns() + round(self.opts.link_timeout_s * 1e9)
        resend_ns = round(self.opts.resend_ms * 1e6)
        while True:
            now = time.monotonic_ns()
            gone = self._computer_gone()
            if now >= end or gone:
                self._fail(f"flight-computer link {self.link.name}: "
                           + (gone or f"no valid reply to cycle {k} in {self.opts.link_timeout_s:g} s "
                                      f"({self.link.counts['resent']} cycles resent)"))
            cmd = self.link.await_reply(k, min(end, now + resend_ns))
            if cmd is not None:
                return self._publish(k, cmd)
            self.link.resend(k, *data)

    def _computer_gone(self):
        """What happened to the computer this bridge started, if it is no longer running (else None)."""
        if self.proc is None or self.proc.poll() is None:
            return None
        code = self.proc.returncode
        how = f"killed by signal {-code}" if code < 0 else f"exit status {code}"
        return f"the flight computer (pid {self.proc.pid}) has left ({how})"

    def _fail(self, text):
        """Leave with an error named in one line (the runtime exits with status 1)."""
        say(self.name, text)
        self.rt.fatal = RuntimeError(text)
        raise Stop()

    def tick(self, k):
        """realtime: cycle k from the newest inputs held."""
        imu, g = self.latest.get("imu"), self.latest.get("guidance")
        if imu is None or imu[0] != k:
            self.stale["imu"] += 1
        if g is None or g[0] != k - k % self.every:
            self.stale["guidance"] += 1
        # (a reply that came after its cycle was given up is read, and counted late, while this one is awaited)
        self.link.send_cycle(k, _wire(IMU, imu[1] if imu else None), self._guidance_wire(g))
        limit = time.monotonic_ns() + round(self.opts.reply_timeout_ms * 1e6)
        if self._next_deadline_ns is not None:
            limit = min(limit, self._next_deadline_ns - 500_000)
        cmd = self.link.await_reply(k, limit)
        if cmd is None:
            self.link.counts["lost"] += 1
            gone = self._computer_gone() if self.silent == self.stale_limit else None
            if gone:  # not a link that drops: the rig has lost its computer (the launcher names the node)
                self._fail(f"flight-computer link {self.link.name}: {gone}")
            return self._publish(k, self._fallback(k), valid=False)
        self._publish(k, cmd)

    def _guidance_wire(self, held):
        """The bytes of the guidance command held, (frame, message) or None: encoded once per command
        (it changes at the guidance rate, and travels with every cycle)."""
        if held is None:
            return b""
        if self._guidance_bytes[0] != held[0]:
            self._guidance_bytes = (held[0], _wire(GUIDANCE_COMMAND, held[1]))
        return self._guidance_bytes[1]

    def _fallback(self, k):
        """The command of a cycle without a valid reply: the last one held, or after stale_limit silent
        cycles, the stale policy's (said on stderr once a second)."""
        self.silent += 1
        cmd = dict(self.last_cmd) if self.last_cmd is not None else {f: 0.0 for f in _COMMAND_FIELDS}
        cmd.update({"t_s": k * self.dt, "frame": k, "q_err": [0.0, 0.0, 0.0, 0.0], "held": 1, "imu_frame": -1})
        if self.silent > self.stale_limit:
            self.link_policy_cycles += 1
            if self.stale_policy == "zero":
                cmd.update({f: 0.0 for f in _COMMAND_FIELDS})
            now = time.monotonic()
            if now - self._last_note > 1.0:
                self._last_note = now
                say(self.name, f"flight-computer link {self.link.name}: no reply for {self.silent} cycles at frame {k} "
                               f"(limit {self.stale_limit}): {'zeroing' if self.stale_policy == 'zero' else 'holding'} "
                               f"the gimbal command ({self.link_policy_cycles} cycles so far)")
        return cmd

    def _publish(self, k, cmd, valid=True):
        if valid:
            self.last_cmd, self.silent = cmd, 0
        m = dict(cmd)
        m.update(self.pub.header(k * self.dt, k))
        self.pub.put(m)
        self.rt.frame, self.rt.t_s = k, m["t_s"]
        self.rt.cycles += 1
        self.k = k + 1

    def report(self):
        """The controller's report, and the link's (the flight is over: the computer is told to leave)."""
        rep = super().report()
        self.link.drain(self.k)
        self.link.stop()
        if self.proc is not None:
            try:
                self.proc.wait(2.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        rep["fc_link"] = dict(self.link.report(), link_policy_cycles=self.link_policy_cycles)
        return rep


class _Parser(Parser):
    """The options, and the address against --allow-network (so that the launcher's check of a launch
    file's args refuses a computer off loopback before any process starts)."""

    def parse_args(self, args=None, namespace=None):
        a = super().parse_args(args, namespace)
        if a.fc_program:
            prog = a.fc_program
            if not os.path.exists(prog):
                self.error(f"--fc-program {prog}: no such program (make fsw-c builds build/fsw/aresim_fc)")
            if not os.path.isfile(prog) or not os.access(prog, os.X_OK):
                self.error(f"--fc-program {prog}: not an executable file")
            try:  # a program the kernel can start: an ELF binary or a script
                with open(prog, "rb") as f:
                    head = f.read(4)
            except OSError as e:
                self.error(f"--fc-program {prog}: {e.strerror}")
            if head != b"\x7fELF" and not head.startswith(b"#!"):
                self.error(f"--fc-program {prog}: not a program (neither an ELF binary nor a #! script)")
        if a.fc_address:
            try:
                parse_address(a.fc_address, a.allow_network)
            except ValueError as e:
                self.error(str(e))
        return a


def build_parser():
    """The controller's options and the link's."""
    p = _Parser(prog="python -m aresim.nodes.fc_bridge", description=__doc__.split("\n")[0],
                parents=[ctl.build_parser()], conflict_handler="resolve")
    p.add_argument("--fc-program", default=None, metavar="F",
                   help="the flight computer to start (default build/fsw/aresim_fc, built with cc when missing "
                        "or older than its sources)")
    p.add_argument("--fc-address", default=None, metavar="IPV4:PORT",
                   help="talk to a flight computer already running there instead of starting one")
    p.add_argument("--allow-network", action="store_true", help="allow a flight computer off loopback")
    p.add_argument("--reply-timeout-ms", type=at_most(1000.0, "ms"), default=3.0,
                   help="realtime: how long a cycle waits for its reply (never past the next deadline)")
    p.add_argument("--spin-us", type=at_most(10000.0, "us", zero=True), default=0.0,
                   help="poll for the reply this long before sleeping on the socket (saves a wake-up, costs CPU)")
    p.add_argument("--resend-ms", type=at_most(10000.0, "ms"), default=20.0, help="lockstep: send a cycle again after this long")
    p.add_argument("--link-timeout-s", type=at_most(3600.0, "s"), default=10.0,
                   help="no answer to the start of the flight, or lockstep: to a cycle, for this long is an error "
                        "naming the link")
    for what in ("drop", "corrupt", "duplicate"):
        p.add_argument(f"--link-{what}", type=at_most(1.0, "", zero=True), default=0.0,
                       help=f"impair the link: probability that a datagram is {what}{'ped' if what == 'drop' else 'd'}")
    p.add_argument("--link-seed", type=seed, default=1, help="seed of the impairment draws")
    return p


def main(argv=None):
    a = build_parser().parse_args(argv)
    veh, _d = load_vehicle(LaunchContext(), a.vehicle, None)
    try:
        bridge = Bridge(veh, a)
    except ValueError as e:
        raise SystemExit(f"[fc_bridge] {e}") from None
    run_node(bridge)


if __name__ == "__main__":
    sys.exit(main())
