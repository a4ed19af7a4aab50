"""The node processes of a launch: how each is started (command line and environment, the launch
context in ``ARESIM_*`` variables), its output forwarded line by line, its exit described."""
import json
import os
import shlex
import signal
import subprocess
import sys
import threading
from pathlib import Path

from .spec import LaunchError, remapped_topic_types


class NodeFailure(RuntimeError):
    """A node died, left the network, stopped answering or stalled; the text names it."""

    def __init__(self, text, node=None):
        super().__init__(text)
        self.node = node


class Child:
    """One node of the launch file and the process that runs it (replaced on a restart)."""

    def __init__(self, spec, index):
        self.spec = spec
        self.name = spec.name
        self.index = index
        self.proc = None
        self.ready_line = threading.Event()
        self.reader = None
        self.pid = None
        self.restarts = 0
        self.restart_entry = None      # its entry in the launch's restart log, while it comes back
        self.restarting_since = None   # monotonic time of the respawn while the node comes back
        self.back_at = None            # monotonic time it came back (heartbeat and tokens count from then)

    @property
    def local(self):
        """A child of the launcher on this machine (directly or through ``ip netns exec``)."""
        return not self.spec.remote

    def alive(self):
        return self.proc is not None and self.proc.poll() is None

    def signal(self, sig):
        if self.alive():
            try:
                os.kill(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def exit_text(self):
        rc = self.proc.returncode
        if rc is None:
            return "running"
        if rc < 0:
            try:
                return f"killed by {signal.Signals(-rc).name}"
            except ValueError:
                return f"killed by signal {-rc}"
        return f"exited with status {rc}"


def node_command(spec, run_id, names, n, session_spec):
    """(argv, environment) that start node ``n`` (a NodeSpec) of the checked LaunchSpec ``spec``;
    ``names``: every node of the run, ``session_spec``: the node's Zenoh session (``nodes.common``)."""
    from aresim.launch.faults import node_env
    env = {"ARESIM_RUN_ID": run_id, "ARESIM_NODE": n.name, "ARESIM_CLOCK": spec.clock,
           "ARESIM_PEERS": ",".join(["launcher"] + list(names)), "ARESIM_ZENOH": json.dumps(session_spec),
           "ARESIM_STATUS_HZ": str(spec.status_rate_hz), "ARESIM_WIND": spec.wind,
           "ARESIM_SENSOR_NOISE": "1" if spec.sensor_noise else "0", "ARESIM_NOISE_SEED": str(spec.noise_seed),
           "ARESIM_LAUNCH_FILE": str(Path(spec.path).resolve()), "PYTHONUNBUFFERED": "1"}
    if spec.rt_priority and spec.clock == "realtime" and not n.sink:
        env["ARESIM_RT_PRIORITY"] = str(spec.rt_priority)
    if spec.vehicle:
        env["ARESIM_VEHICLE"] = str(Path(spec.vehicle).resolve())
    if spec.controller:
        env["ARESIM_CONTROLLER"] = spec.controller
    if spec.faults:  # the whole plan, --fault options included: the recorder and viewer show it
        env["ARESIM_FAULT_PLAN"] = json.dumps(spec.faults)
    if n.remap:
        env["ARESIM_REMAP"] = json.dumps(n.remap)
    topics = remapped_topic_types(spec)
    if topics:  # every process of the run: which message a remapped topic carries
        env["ARESIM_TOPICS"] = json.dumps(topics)
    env.update(n.env)
    faults = node_env(spec.faults, n)
    if faults:
        env["ARESIM_FAULTS"] = faults
    args = list(n.args)
    if n.rate_hz is not None:
        args += ["--rate-hz", repr(n.rate_hz)]
    if n.phase_ms is not None:
        args += ["--phase-ms", repr(n.phase_ms)]
    py = n.python or sys.executable
    if not n.remote:  # our child: it dies with us (PR_SET_PDEATHSIG, armed in the node)
        env["ARESIM_PARENT_PID"] = str(os.getpid())
    penv = dict(os.environ)
    if n.prefix:  # a network namespace or another host: the context travels on the command line
        return list(n.prefix) + ["env"] + [f"{k}={v}" for k, v in env.items()] + [py, "-m", n.module] + args, penv
    penv.update(env)
    return [py, "-m", n.module] + args, penv


def start(c, cmd, env, out):
    """Start child ``c`` (its own session and process group), its output forwarded to ``out``."""
    try:
        c.proc = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, start_new_session=True)
    except OSError as e:
        raise LaunchError(f"cannot start node '{c.name}' ({shlex.join(cmd[:3])}): {e.strerror}") from None
    c.pid = c.proc.pid
    c.reader = threading.Thread(target=_forward, args=(c, c.proc.stdout, out), daemon=True)
    c.reader.start()


def _forward(child, stream, out):
    """Print the child's lines with its name in front; a line ``ready`` marks it ready instead."""
    for raw in iter(stream.readline, b""):
        line = raw.decode("utf-8", "replace").rstrip("\n")
        if line.strip() == "ready":
            child.ready_line.set()
            continue
        text = line if line.startswith("[") else f"[{child.name}] {line}"
        try:
            print(text, file=out, flush=True)
        except ValueError:
            break
    stream.close()
