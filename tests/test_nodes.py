"""The node set's pieces in one process: the node logic against the in-process schedule, Zenoh
configuration, launch files. The codec is in test_contract.py, the multi-process runs in test_launch*.py."""
import json
from pathlib import Path

import numpy as np
import pytest

from aresim.messages import from_model
from aresim.messages.types import CONTROL_COMMAND, GUIDANCE_COMMAND, IMU, VEHICLE_CONDITION, VEHICLE_STATE, decode, encode
from aresim.nodes.common import session_config_dict


def test_zenoh_config_is_explicit_loopback_without_multicast():
    import zenoh
    c = session_config_dict({"mode": "peer", "listen": ["tcp/127.0.0.1:7461"], "connect": ["tcp/127.0.0.1:7460"],
                             "lowlatency": True})
    assert c["scouting"]["multicast"]["enabled"] is False
    assert c["scouting"]["gossip"]["enabled"] is False
    assert c["listen"]["endpoints"] == ["tcp/127.0.0.1:7461"]
    assert c["connect"]["endpoints"] == ["tcp/127.0.0.1:7460"]
    assert "timeout_ms" not in c["connect"]  # 0 would disable the retries of a peer started first
    assert c["transport"]["unicast"]["lowlatency"] is True
    zenoh.Config.from_json5(json.dumps(c))  # zenoh accepts it


RUNTIME_THREADS = r"""
import collections, os, sys, time
from aresim.launch.ports import free_port_base
from aresim.nodes.common import zenoh_open
port = free_port_base(1)
a = zenoh_open({"mode": "peer", "listen": [f"tcp/127.0.0.1:{port}"]})
b = zenoh_open({"mode": "peer", "connect": [f"tcp/127.0.0.1:{port}"]})
got = []
sub = a.declare_subscriber("t/x", lambda s: got.append(1))
pub = b.declare_publisher("t/x")
t_end = time.monotonic() + 10
while not got and time.monotonic() < t_end:
    pub.put(b"1")
    time.sleep(0.01)
names = collections.Counter()
for t in os.listdir("/proc/self/task"):
    name = open(f"/proc/self/task/{t}/comm").read().strip()
    names[name.split("-")[0]] += 1
print(len(got) > 0, os.environ["ZENOH_RUNTIME"] == sys.argv[1], names["app"], names["tx"], names["rx"], names["net"], names["acc"])
os._exit(0)
"""


@pytest.mark.parametrize("env", [None, "()"])
def test_zenoh_runs_on_one_worker_and_a_send_thread_unless_told_otherwise(env):
    """Zenoh's runtimes as zenoh_open sets them: one pool (one worker) for receive, accept, network
    and application, one for sending (docs/nodes.md); a ZENOH_RUNTIME of the user's is kept ('()':
    Zenoh's own pools, two receive workers among them)."""
    import os
    import subprocess
    import sys

    from aresim.nodes.common import ZENOH_RUNTIME
    e = {k: v for k, v in os.environ.items() if k != "ZENOH_RUNTIME"}
    if env is not None:
        e["ZENOH_RUNTIME"] = env
    out = subprocess.run([sys.executable, "-c", RUNTIME_THREADS, env or ZENOH_RUNTIME], env=e, capture_output=True,
                         text=True, timeout=60)
    heard, kept, app, tx, rx, net, acc = out.stdout.split()
    assert heard == "True" and kept == "True", out.stderr
    if env is None:
        # (tokio names the threads it adds for blocking calls after their runtime: app-1, app-2, ...)
        assert (int(rx), int(net), int(acc)) == (0, 0, 0) and int(app) >= 1 and int(tx) >= 1, out.stdout
    else:
        assert int(rx) == 2 and int(tx) == 1, out.stdout


class FakePub:
    def __init__(self, mt):
        self.mt, self.seq, self.sent = mt, 0, []
        self.key = mt.key

    def header(self, t, k):
        h = from_model.header(t, k, self.seq, 0)
        self.seq += 1
        return h

    def put(self, msg):
        self.sent.append(decode(self.mt, encode(self.mt, msg), self.mt.key))


class FakeInput:
    def __init__(self, box, key):
        self.box, self.key = box, key

    def frame(self, k):
        return self.box[self.key][k]


class FakeRT:
    lockstep = True
    name = "test"

    def __init__(self):
        import threading
        self.cycles, self.frame, self.t_s, self.pubs, self.box = 0, 0, 0.0, {}, {}
        self.progress = threading.Event()

    def publisher(self, mt):
        self.pubs[mt.key] = FakePub(mt)
        return self.pubs[mt.key]

    def input(self, mt):
        self.box.setdefault(mt.key, {})
        return FakeInput(self.box, mt.key)

    def subscribe(self, *a, **k):
        pass

    def consume(self, mt, handler):
        return self.input(mt)


@pytest.mark.parametrize("option", ["paper", "blended"])
def test_node_logic_follows_the_in_process_schedule(option):
    """The four nodes' step logic, fed each other's decoded messages frame by frame in one process,
    gives the in-process run's messages bit for bit (what lockstep does over Zenoh), with either
    controller option (the blended one reads the aft-skirt gyros of the imu message)."""
    from aresim import vehicle
    veh = vehicle.load(controller=option)
    from aresim.flight import simulate
    from aresim.models.plant import nominal_dispersion
    from aresim.launch.verify import compare, reference_messages
    from aresim.nodes.controller import Controller
    from aresim.nodes.dynamics import Dynamics
    from aresim.nodes.guidance import Guidance
    from aresim.nodes.sensors import Sensors, state_vector

    d = nominal_dispersion()
    duration = 3.0
    rts = {n: FakeRT() for n in ("dyn", "sen", "gui", "con")}
    dyn, sen, gui, con = Dynamics(veh, d), Sensors(veh, d), Guidance(veh), Controller(veh)
    for node, rt in zip((dyn, sen, gui, con), rts.values()):
        node.warmup()
        node.setup(rt)
        node.configure(duration)
    n = dyn.n
    states = rts["dyn"].pubs[VEHICLE_STATE.key].sent
    conditions = rts["dyn"].pubs[VEHICLE_CONDITION.key].sent
    imus = rts["sen"].pubs[IMU.key].sent
    guid = rts["gui"].pubs[GUIDANCE_COMMAND.key].sent
    ctrl = rts["con"].pubs[CONTROL_COMMAND.key].sent
    dyn.publish()
    gui.flight_frame = n
    gui.begin_lockstep()
    for k in range(n):
        cmd = np.zeros(3) if k == 0 else from_model.command_vector(ctrl[k - 1])
        dyn.integrate(cmd)  # frame k of the plant runs beside frame k of the flight software
        sen.sample(k, state_vector(states[k]))
        con.control_frame(k, imus[k], guid[k // veh.guidance_every] if k % veh.guidance_every == 0 else None)
        dyn.publish()
    res = compare({VEHICLE_STATE.key: states, VEHICLE_CONDITION.key: conditions, IMU.key: imus, GUIDANCE_COMMAND.key: guid, CONTROL_COMMAND.key: ctrl},
                  reference_messages(veh, simulate(veh, duration)))
    for key, r in res.items():
        assert r["identical"], (key, r)
        assert r["max_abs_diff"] == 0.0
    assert len(states) == n + 1 and len(ctrl) == n and len(guid) == n // veh.guidance_every
    assert [m["frame"] for m in conditions] == list(range(0, n + 1, 20))


# --- launch files --------------------------------------------------------------------------------------

def test_reference_launch_file_loads():
    from aresim.launch.spec import DEFAULT_LAUNCH, load_spec
    s = load_spec(DEFAULT_LAUNCH)
    assert [n.name for n in s.nodes] == ["dynamics", "sensors", "guidance", "controller"]
    assert s.clock == "lockstep" and s.host == "127.0.0.1" and s.router is None
    assert {n.rate_hz for n in s.nodes} == {100.0, 10.0}
    m = load_spec("launch/multihost.toml")
    assert m.router["listen"] == ["tcp/10.77.0.1:7447"] and m.zenoh_mode == "client"
    assert all(n.prefix[:3] == ["ip", "netns", "exec"] for n in m.nodes)


def test_endpoints_full_mesh_and_router(tmp_path):
    from aresim.launch.launcher import Launch
    from aresim.launch.spec import load_spec
    s = load_spec()
    s.base_port = 9000
    mine, nodes = Launch(s).endpoints()
    assert mine == {"mode": "peer", "listen": ["tcp/127.0.0.1:9000"], "lowlatency": False}
    assert nodes["dynamics"]["listen"] == ["tcp/127.0.0.1:9001"]
    s.lowlatency = True
    mine, nodes = Launch(s).endpoints()
    assert all(v["lowlatency"] for v in nodes.values()) and mine["lowlatency"] is False  # the launcher's links stay normal
    assert nodes["controller"]["connect"] == [f"tcp/127.0.0.1:{9000 + i}" for i in range(4)]
    m = load_spec("launch/multihost.toml")
    mine, nodes = Launch(m).endpoints()
    assert mine["mode"] == "router" and all(v["mode"] == "client" for v in nodes.values())


@pytest.mark.parametrize("text, error", [
    ("[launch]\nclock = 'fast'\n[[node]]\nname='a'\nmodule='m'\n", "clock must be lockstep or realtime"),
    ("[launch]\nstatus_rate_hz = 0.5\n[[node]]\nname='a'\nmodule='m'\n", "status_rate_hz"),
    ("[[node]]\nname='a'\nmodule='m'\nrate = 3\n", "unknown field 'rate'"),
    ("[[node]]\nname='a'\n", "missing field 'module'"),
    ("[[node]]\nname='a b'\nmodule='m'\n", "'name' must be a word"),
    ("[[node]]\nname='a'\nmodule='m'\n[[node]]\nname='a'\nmodule='n'\n", "used twice"),
    ("[launch]\n", "no [[node]] entries"),
    ("[zenoh]\nmode = 'client'\n[[node]]\nname='a'\nmodule='m'\n", "needs a [zenoh.router]"),
    ("[[node]]\nname='a'\nmodule='m'\nsink = true\n", "no flight node"),
    ("[[node]]\nname='a'\nmodule='m'\nargs = 'x'\n", "'args' must be a list of strings"),
    ("[launch]\nheartbeat_timeout_s = 0.1\n[[node]]\nname='a'\nmodule='m'\n", "heartbeat_timeout_s"),
    ("[launch\n", "not valid TOML"),
    ("[nodes]\n", "unknown field 'nodes' (did you mean 'node'?)"),
    ("[launch]\nnoise_seed = -1\n[[node]]\nname='a'\nmodule='m'\n", "field 'noise_seed' must be in [0, 2**63), got -1"),
    ("[[node]]\nname='a'\nmodule='m'\nrate_hz = 100.0\nphase_ms = 50.0\n", "it must be in [0, 10) ms, got 50"),
    ("[[node]]\nname='a'\nmodule='m'\nphase_ms = -1.0\n", "it must be in [0, 1000) ms, got -1"),
    ("[[node]]\nname='a'\nmodule='m'\nrate_hz = 1e9\nphase_ms = 2.0\n", "'rate_hz' must be in (0, 1000] Hz, got 1e+09"),
    ("[[node]]\nname='a'\nmodule='m'\nrate_hz = 0.0\n", "'rate_hz' must be in (0, 1000] Hz, got 0"),
    # a wait that never ends, a negative one, a latency bound of days
    ("[launch]\nstartup_timeout_s = 1e300\n[[node]]\nname='a'\nmodule='m'\n", "'startup_timeout_s' must be positive and at most 3600 s"),
    ("[launch]\nrestart_grace_s = -5.0\n[[node]]\nname='a'\nmodule='m'\n", "'restart_grace_s' must be in [0, 3600] s"),
    ("[launch]\ncpu_latency_us = 99999999999999\n[[node]]\nname='a'\nmodule='m'\n", "'cpu_latency_us' must be -1 (off)"),
    ("[[node]]\nname='a'\nmodule='m'\nheartbeat_timeout_s = -1.0\n", "'heartbeat_timeout_s' must be in [0, 3600] s"),
    ("[[node]]\nname='a'\nmodule='m'\nmax_restarts = 100000\n", "'max_restarts' must be in [0, 1000]"),
    ("[[node]]\nname='a'\nmodule='m'\nenv = { ARESIM_VEHICLE = 'x.toml' }\n", "'env' may not set ARESIM_VEHICLE"),
    ("[zenoh]\nhost = '::1'\n[[node]]\nname='a'\nmodule='m'\n", "'host' must be an IPv4 address (127.0.0.1"),
    ("[zenoh]\nmode = 'client'\n[zenoh.router]\nlistn = ['tcp/127.0.0.1:7447']\n[[node]]\nname='a'\nmodule='m'\n",
     "[zenoh.router]: unknown field 'listn' (did you mean 'listen'?)"),
    ("[record]\nmodule = 'aresim.nodes.nosuch'\n[[node]]\nname='a'\nmodule='m'\n",
     "[record]: module 'aresim.nodes.nosuch' does not exist"),
    # a node that could not start, or would start on an endpoint no one meant
    ("[[node]]\nname='a'\nmodule='m'\npython = '/nonexistent/python3'\n", "'python' /nonexistent/python3 is not an executable file"),
    ("[[node]]\nname='a'\nmodule='m'\nenv = { 'A=B' = 'x' }\n", "'env' 'A=B': a variable's name must be non-empty without '='"),
    ("[[node]]\nname='a'\nmodule='m'\nconnect = ['bogus']\n", "'connect' 'bogus': an endpoint has the form PROTOCOL/HOST:PORT"),
    ("[[node]]\nname='a'\nmodule='m'\nconnect = ['tcp/10.1.2.3:7000']\n", "'connect' 'tcp/10.1.2.3:7000': not on loopback"),
    (f"[zenoh.security]\ntls_root_ca = '{__file__}'\n[[node]]\nname='a'\nmodule='m'\n",
     "TLS is on ('tls_root_ca'), and the launcher listens for its nodes: give 'tls_cert' and 'tls_key' too"),
])
def test_launch_file_errors_name_the_field(tmp_path, text, error):
    from aresim.launch.spec import LaunchError, load_spec
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(LaunchError, match=".*" + __import__("re").escape(error)):
        load_spec(f)


def test_cli_user_errors_exit_2(tmp_path, capsys):
    from aresim.cli.main import main
    f = tmp_path / "bad.toml"
    f.write_text("[[node]]\nname='a'\n")
    assert main(["launch", "--config", str(f)]) == 2
    assert "missing field 'module'" in capsys.readouterr().err
    assert main(["launch", "--config", str(tmp_path / "none.toml")]) == 2
    assert main(["launch", "--port-base", "x"]) == 2


def test_record_adds_a_recorder_node(tmp_path):
    from aresim.launch.spec import load_spec, recorder_node
    s = load_spec()
    n = recorder_node(s, tmp_path / "x.mcap")
    assert n.name == "recorder" and n.sink and n.args[:2] == ["--out", str(tmp_path / "x.mcap")]
    assert n.module == "aresim.nodes.recorder" and n.ready == "stdout"
    s.record_module = "my_lab.recorder"
    assert recorder_node(s, "y.mcap").ready == "token"


# --- the graph -----------------------------------------------------------------------------------------

class RecordingRT(FakeRT):
    """Notes the topics a node's setup() declares."""

    def __init__(self):
        super().__init__()
        self.reads, self.writes = [], []

    def publisher(self, mt):
        self.writes.append(mt.key)
        return super().publisher(mt)

    def input(self, mt):
        self.reads.append(mt.key)
        return super().input(mt)

    def subscribe(self, mt, handler, key=None):
        self.reads.append(key or mt.key)


@pytest.mark.parametrize("name", ["dynamics", "sensors", "guidance", "controller"])
def test_each_node_declares_the_topics_its_setup_uses(veh, name):
    import importlib

    from aresim.models.plant import nominal_dispersion
    mod = importlib.import_module(f"aresim.nodes.{name}")
    cls = {"dynamics": "Dynamics", "sensors": "Sensors", "guidance": "Guidance", "controller": "Controller"}[name]
    args = (veh, nominal_dispersion()) if name in ("dynamics", "sensors") else (veh,)
    node = getattr(mod, cls)(*args)
    for lockstep in (True, False):  # (guidance watches the others' progress in lockstep only)
        rt = RecordingRT()
        rt.lockstep = lockstep
        node.setup(rt)
        assert sorted(rt.writes) == sorted(mod.OUTPUTS)
        assert set(rt.reads) <= set(mod.INPUTS) and (not lockstep or sorted(set(rt.reads)) == sorted(mod.INPUTS))
    assert node.rate_hz == mod.nominal_rate_hz(veh) == (10.0 if name == "guidance" else 100.0)


def test_launch_check_prints_the_graph_and_starts_nothing(tmp_path):
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-m", "aresim.cli", "launch", "--check", "--port-base", "auto"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    out = p.stdout.splitlines()
    assert out[0] == "reference.toml: 4 nodes, clock lockstep; every check passed"
    i = out.index("controller (aresim.nodes.controller, 100 Hz)")
    assert out[i + 1:i + 4] == ["  -> ares/control/command  (read by dynamics)", "  <- ares/sensors/imu  (from sensors)",
                                "  <- ares/guidance/command  (from guidance)"]


def _with(text, old, new):
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize("edit, words", [
    (('module = "aresim.nodes.sensors"', 'module = "aresim.nodes.sensorz"'), ["sensors", "module 'aresim.nodes.sensorz' not found"]),
    (('\nrate_hz = 10.0', '\nrate_hz = 20.0'), ["guidance", "rate_hz 20 does not match the vehicle data's 10 Hz"]),
    (('outputs = ["ares/sensors/imu"]', 'outputs = ["ares/sensors/gps"]'), ["sensors", "'outputs'", "ares/sensors/imu"]),
    (('inputs = ["ares/sensors/imu", "ares/guidance/command"]', 'inputs = ["ares/sensors/imu"]'),
     ["controller", "'inputs'"]),
])
def test_a_broken_graph_is_refused_before_anything_starts(tmp_path, edit, words):
    import subprocess
    import sys
    from aresim.launch.spec import DEFAULT_LAUNCH
    cfg = tmp_path / "bad.toml"
    cfg.write_text(_with(Path(DEFAULT_LAUNCH).read_text(), *edit))
    p = subprocess.run([sys.executable, "-m", "aresim.cli", "launch", "--config", str(cfg), "--port-base", "auto"],
                       capture_output=True, text=True, timeout=120)
    err = p.stderr.strip()
    assert p.returncode == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "bad.toml" in err and all(w in err for w in words), err
    assert "alive" not in p.stderr and "starting" not in p.stderr


def test_a_recorder_node_may_not_record_over_the_launch_file_or_a_folder(tmp_path):
    """A recorder node's --out is checked with the graph (launch and --check): the launch file itself
    (which the run would replace by its recording), a folder and a device are refused."""
    from aresim.launch.spec import DEFAULT_LAUNCH, LaunchError, check_spec, load_spec
    cfg = tmp_path / "self.toml"
    for out, words in ((cfg, "is also the launch file"), (tmp_path, "is a directory"), ("/dev/null", "is not a regular file")):
        cfg.write_text(Path(DEFAULT_LAUNCH).read_text() + f'\n[[node]]\nname = "recorder"\nmodule = "aresim.nodes.recorder"\n'
                       f'args = ["--out={out}"]\nsink = true\n')
        with pytest.raises(LaunchError, match=f"node 'recorder': --out {out} {words}"):
            check_spec(load_spec(cfg))


def test_an_input_nobody_publishes_is_refused(tmp_path):
    from aresim import vehicle
    from aresim.launch.spec import LaunchError, check_graph, load_spec
    s = load_spec()
    s.nodes = [n for n in s.nodes if n.name != "sensors"]
    with pytest.raises(LaunchError, match="node 'controller' reads ares/sensors/imu, which no node publishes"):
        check_graph(s, vehicle.load())


def test_a_burst_of_signals_never_deadlocks_the_stop_event():
    """Setting an Event from a signal handler deadlocks when a second signal lands inside the first
    handler's set() (a recorder hung that way after its launcher's death; the plain pattern hung in
    5 of 20 such bursts here). stop_on_signals cannot: SIGINT and SIGTERM alternating for 0.3 s at
    a process spinning on stop.wait, ten times, and its loop always ends at once, without a traceback."""
    import signal
    import subprocess
    import sys
    import time
    code = ("import threading, sys\n"
            "from aresim.nodes.common import stop_on_signals\n"
            "stop = threading.Event(); stop_on_signals(stop)\n"
            "print('ready', flush=True)\n"
            "while not stop.wait(0.0001):\n    pass\n"
            "print('left', flush=True)\n")
    for _ in range(10):
        p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert p.stdout.readline().strip() == "ready"
        t_end = time.monotonic() + 0.3
        while time.monotonic() < t_end and p.poll() is None:
            try:
                p.send_signal(signal.SIGINT)
                p.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                break
        out, err = p.communicate(timeout=5)  # a deadlock times out here
        # (the storm may outlast the main loop: a signal during the interpreter's own exit, once it has
        # restored the default handlers, then ends the process by that signal: still after "left")
        assert out.strip() == "left" and p.returncode in (0, -signal.SIGINT, -signal.SIGTERM), (p.returncode, err)
        assert "Traceback" not in err, err


def test_the_clock_of_the_command_line_is_the_one_checked(tmp_path):
    """A lockstep launch file with a realtime-only fault and restart policy: refused as it is, taken
    with --clock realtime (the run's clock, not the file's, decides)."""
    import subprocess
    import sys
    from aresim.launch.spec import DEFAULT_LAUNCH
    cfg = tmp_path / "rt.toml"
    text = Path(DEFAULT_LAUNCH).read_text()
    assert 'clock = "lockstep"' in text
    assert 'restart = "never"' in text
    cfg.write_text(text.replace('restart = "never"', 'restart = "on-failure"', 1)
                   + '\n[[fault]]\nnode = "controller"\nkill_at_s = 1.0\n')
    run = [sys.executable, "-m", "aresim.cli", "launch", "--config", str(cfg), "--check", "--port-base", "auto"]
    p = subprocess.run(run, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "needs the realtime clock" in p.stderr, p.stderr
    p = subprocess.run(run + ["--clock", "realtime"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "every check passed" in p.stdout, p.stderr
