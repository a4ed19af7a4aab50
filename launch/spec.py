"""The launch file: its tables as ``LaunchSpec`` and ``NodeSpec``, read, checked and completed (the
nodes that --record and --rerun add, ports, faults) before any process starts. See docs/nodes.md."""
import math
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path


from aresim.fields import check_fields, read_toml

from .ports import PortError, free_port_base, port_free

LAUNCH_DIR = Path(__file__).resolve().parent
DEFAULT_LAUNCH = LAUNCH_DIR / "reference.toml"
CLOCKS = ("lockstep", "realtime")
READY = ("token", "stdout")
RESTART = ("never", "on-failure")
# a node's name goes into topic keys, liveliness tokens and file names of every tool: ASCII only
NODE_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")


class LaunchError(ValueError):
    """A bad launch file or option; the text names the file and the field."""


def num(v):
    """A number as short as it prints without changing: a value just past a limit must not read as the
    limit itself (10.0000001 is not 10)."""
    text = f"{v:g}"
    return text if float(text) == v else repr(v)


@dataclass
class NodeSpec:
    name: str
    module: str
    args: list = field(default_factory=list)
    rate_hz: float | None = None
    phase_ms: float | None = None
    ready: str = "token"
    sink: bool = False
    prefix: list = field(default_factory=list)
    remote: bool = False
    python: str = ""
    env: dict = field(default_factory=dict)
    connect: list | None = None
    inputs: list | None = None       # topic keys it reads / publishes (launch/graph.py); None: its module's
    outputs: list | None = None
    remap: dict = field(default_factory=dict)  # a topic its module names -> the key it takes in this run
    heartbeat_timeout_s: float | None = None
    restart: str | None = None       # never | on-failure; None: the [launch] default
    max_restarts: int | None = None
    option: str = ""                 # the command-line option that added the node (--record ...); "" for the file's


@dataclass
class LaunchSpec:
    path: str
    clock: str = "lockstep"
    duration_s: float | None = None
    vehicle: str = ""
    wind: str = "none"
    controller: str = ""  # the flight-controller option (vehicle.CONTROLLERS); "" = the vehicle file's
    sensor_noise: bool = False
    noise_seed: int = 1
    startup_timeout_s: float = 300.0
    heartbeat_timeout_s: float = 0.6
    stall_timeout_s: float = 10.0
    status_rate_hz: float = 10.0
    settle_s: float = 0.2
    stop_timeout_s: float = 1.0
    sink_timeout_s: float = 120.0
    realtime_lead_s: float = 0.5
    zenoh_mode: str = "peer"
    host: str = "127.0.0.1"
    base_port: int = 7460
    lowlatency: bool = False
    router: dict | None = None
    security: dict | None = None     # [zenoh.security] (launch/security.py), applied to every session
    record_module: str = ""
    restart: str = "never"
    max_restarts: int = 3
    rt_priority: int = 0             # realtime: SCHED_FIFO priority of the nodes (0 = the ordinary scheduler)
    cpu_latency_us: int = -1         # PM QoS CPU wake-up latency bound held for the run (-1 = none)
    restart_grace_s: float = 60.0
    nodes: list = field(default_factory=list)
    faults: dict = field(default_factory=dict)   # node name -> checked fault table (launch/faults.py)

    def restart_policy(self, node):
        """(policy, max restarts) of a NodeSpec."""
        pol = node.restart if node.restart is not None else self.restart
        return pol, (node.max_restarts if node.max_restarts is not None else self.max_restarts)


# --- launch file -----------------------------------------------------------------------------------------

MAX_WAIT_S = 3600.0  # the longest timeout a launch file may set: longer is a hang, not a wait


def _get(table, key, kinds, where, default):
    if key not in table:
        return default
    v = table[key]
    if kinds is float and isinstance(v, int) and not isinstance(v, bool):
        v = float(v)
    if not isinstance(v, kinds) or (kinds is not bool and isinstance(v, bool)):
        raise LaunchError(f"{where}: field '{key}' has the wrong type ({type(v).__name__})")
    if kinds is float and not math.isfinite(v):
        raise LaunchError(f"{where}: field '{key}' must be a finite number, got {v}")
    return v


def _restart_fields(table, where, policy, most):
    """The 'restart' policy and 'max_restarts' of a [launch] or [[node]] table (None: not given)."""
    policy = _get(table, "restart", str, where, policy)
    if policy is not None and policy not in RESTART:
        raise LaunchError(f"{where}: field 'restart' must be never or on-failure, got {policy!r}")
    most = _get(table, "max_restarts", int, where, most)
    if most is not None and not 0 <= most <= 1000:
        raise LaunchError(f"{where}: field 'max_restarts' must be in [0, 1000]")
    return policy, most


def _strlist(table, key, where, default):
    v = table.get(key, default)
    if v is None:
        return None
    if not isinstance(v, list) or not all(isinstance(a, str) for a in v):
        raise LaunchError(f"{where}: field '{key}' must be a list of strings")
    return list(v)


def load_spec(path=None, clock=None):
    """Read and check a launch file (default launch/reference.toml); ``clock``: the clock the run will
    use, over the file's (--clock, aresim timing), which the checks are made against."""
    path = Path(path) if path else DEFAULT_LAUNCH
    if not path.exists() and not path.is_absolute() and (LAUNCH_DIR / path.name).exists() and path.parent == Path("launch"):
        path = LAUNCH_DIR / path.name
    data, _ = read_toml(path, "launch file", LaunchError)
    check_fields(data, {"launch", "zenoh", "record", "node", "fault"}, path.name, LaunchError)
    s = LaunchSpec(path=str(path))
    w = f"{path.name} [launch]"
    lt = _table(data, "launch", path.name)
    check_fields(lt, _LAUNCH_KEYS, w, LaunchError)
    s.clock = _get(lt, "clock", str, w, s.clock)
    s.duration_s = _get(lt, "duration_s", float, w, None)
    s.vehicle = _get(lt, "vehicle", str, w, s.vehicle)
    if s.vehicle and not Path(s.vehicle).is_file():
        raise LaunchError(f"{w}: field 'vehicle': no such file {s.vehicle}")
    s.wind = _get(lt, "wind", str, w, s.wind)
    from aresim.vehicle import WIND_PROFILES
    if s.wind not in WIND_PROFILES:
        raise LaunchError(f"{w}: field 'wind' must be one of {', '.join(WIND_PROFILES)}, got {s.wind!r}")
    s.controller = _get(lt, "controller", str, w, s.controller)
    from aresim.vehicle import CONTROLLERS
    if s.controller and s.controller not in CONTROLLERS:
        raise LaunchError(f"{w}: field 'controller' must be one of {', '.join(CONTROLLERS)}, got {s.controller!r}")
    s.sensor_noise = _get(lt, "sensor_noise", bool, w, s.sensor_noise)
    s.noise_seed = _get(lt, "noise_seed", int, w, s.noise_seed)
    if not 0 <= s.noise_seed < 2 ** 63:  # as --noise-seed
        raise LaunchError(f"{w}: field 'noise_seed' must be in [0, 2**63), got {s.noise_seed}")
    for key in ("startup_timeout_s", "heartbeat_timeout_s", "stall_timeout_s", "status_rate_hz", "settle_s",
                "stop_timeout_s", "sink_timeout_s", "realtime_lead_s"):
        v = _get(lt, key, float, w, getattr(s, key))
        if not 0 < v <= (1000.0 if key == "status_rate_hz" else MAX_WAIT_S):
            raise LaunchError(f"{w}: field '{key}' must be positive and at most "
                              f"{'1000 Hz' if key == 'status_rate_hz' else f'{MAX_WAIT_S:g} s'}, got {num(v)}")
        setattr(s, key, v)
    s.restart, s.max_restarts = _restart_fields(lt, w, s.restart, s.max_restarts)
    s.restart_grace_s = _get(lt, "restart_grace_s", float, w, s.restart_grace_s)
    if not 0 <= s.restart_grace_s <= MAX_WAIT_S:
        raise LaunchError(f"{w}: field 'restart_grace_s' must be in [0, {MAX_WAIT_S:g}] s, got {num(s.restart_grace_s)}")
    s.rt_priority = _get(lt, "rt_priority", int, w, s.rt_priority)
    s.cpu_latency_us = _get(lt, "cpu_latency_us", int, w, s.cpu_latency_us)
    if not -1 <= s.cpu_latency_us <= 1_000_000:
        raise LaunchError(f"{w}: field 'cpu_latency_us' must be -1 (off) or a latency of 0 to 1,000,000 us")
    if not 0 <= s.rt_priority <= 99:
        raise LaunchError(f"{w}: field 'rt_priority' must be 0 (off) or a SCHED_FIFO priority 1..99")
    if s.status_rate_hz < 1.0:
        raise LaunchError(f"{w}: field 'status_rate_hz' must be at least 1 Hz, got {num(s.status_rate_hz)}")
    if s.heartbeat_timeout_s < 3.0 / s.status_rate_hz:
        raise LaunchError(f"{w}: 'heartbeat_timeout_s' must cover 3 status periods ({num(3.0 / s.status_rate_hz)} s), "
                          f"got {num(s.heartbeat_timeout_s)}")
    zt = _table(data, "zenoh", path.name)
    w = f"{path.name} [zenoh]"
    check_fields(zt, _ZENOH_KEYS, w, LaunchError)
    if "security" in zt:
        from aresim.launch.security import SecurityError, parse_security
        try:
            s.security = parse_security(zt["security"], f"{path.name} [zenoh.security]", base=path.parent)
        except SecurityError as e:
            raise LaunchError(str(e)) from None
        from aresim.launch.security import uses_tls
        if uses_tls(s.security) and s.security["tls_cert"] is None:  # the launcher's session always listens
            raise LaunchError(f"{path.name} [zenoh.security]: TLS is on ('tls_root_ca'), and the launcher listens for "
                              f"its nodes: give 'tls_cert' and 'tls_key' too (its certificate and key)")
    s.zenoh_mode = _get(zt, "mode", str, w, s.zenoh_mode)
    if s.zenoh_mode not in ("peer", "client"):
        raise LaunchError(f"{w}: 'mode' must be peer or client, got {s.zenoh_mode!r}")
    s.host = _get(zt, "host", str, w, s.host)
    import ipaddress
    try:
        ipaddress.IPv4Address(s.host)
    except ValueError:  # the launcher builds tcp/HOST:PORT endpoints and probes the ports over IPv4
        raise LaunchError(f"{w}: 'host' must be an IPv4 address (127.0.0.1 for this machine), got {s.host!r}") from None
    s.base_port = _get(zt, "base_port", int, w, s.base_port)
    s.lowlatency = _get(zt, "lowlatency", bool, w, s.lowlatency)
    if "router" in zt:
        r = zt["router"]
        if not isinstance(r, dict):
            raise LaunchError(f"{w}: 'router' must be a table with 'listen' and 'connect'")
        check_fields(r, {"listen", "connect"}, f"{w} [zenoh.router]", LaunchError)
        s.router = {"listen": _strlist(r, "listen", w + " router", []),
                    "connect": _strlist(r, "connect", w + " router", [])}
        if not s.router["listen"] or not s.router["connect"]:
            raise LaunchError(f"{w}: 'router' needs 'listen' (the launcher's router) and 'connect' (the nodes')")
    elif s.zenoh_mode == "client":
        raise LaunchError(f"{w}: mode 'client' needs a [zenoh.router]")
    from aresim.argtypes import endpoint_problem, is_loopback_endpoint
    allow = _get(zt, "allow_network", bool, w, False)
    eps = [f"tcp/{s.host}:0"] + (s.router["listen"] + s.router["connect"] if s.router else [])
    bad = next((ep for ep in eps if endpoint_problem(ep)), None)
    if bad is not None:
        raise LaunchError(f"{w}: endpoint {bad!r}: {endpoint_problem(bad)}")
    off = [ep for ep in eps if not is_loopback_endpoint(ep)]
    if off and not allow:
        raise LaunchError(f"{w}: {off[0]} is not on loopback; set allow_network = true to listen or connect "
                          "beyond this machine")
    rt = _table(data, "record", path.name)
    check_fields(rt, {"module"}, f"{path.name} [record]", LaunchError)
    s.record_module = _get(rt, "module", str, f"{path.name} [record]", "")
    if s.record_module:  # checked whether or not this run records: the file names it
        import importlib.util
        try:
            found = importlib.util.find_spec(s.record_module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise LaunchError(f"{path.name} [record]: module {s.record_module!r} does not exist")
    nodes = data.get("node", [])
    if not isinstance(nodes, list) or not nodes:
        raise LaunchError(f"{path.name}: no [[node]] entries")
    names = set()
    for i, nt in enumerate(nodes):
        if not isinstance(nt, dict):
            raise LaunchError(f"{path.name}: [[node]] #{i + 1} must be a table")
        s.nodes.append(_node(nt, f"{path.name} [[node]] #{i + 1}"))
        if s.nodes[-1].name in names:
            raise LaunchError(f"{path.name}: node name '{s.nodes[-1].name}' used twice")
        names.add(s.nodes[-1].name)
        for ep in s.nodes[-1].connect or ():  # a node's own endpoints, under the same policy as the mesh's
            why = endpoint_problem(ep) or (None if allow or is_loopback_endpoint(ep) else
                                          "not on loopback; set [zenoh] allow_network = true to connect beyond this machine")
            if why:
                raise LaunchError(f"{path.name} [[node]] #{i + 1}: 'connect' {ep!r}: {why}")
    faults = data.get("fault", [])
    if not isinstance(faults, list):
        raise LaunchError(f"{path.name}: 'fault' must be an array of tables ([[fault]])")
    for i, ft in enumerate(faults):
        add_fault(s, ft, f"{path.name} [[fault]] #{i + 1}")
    if clock is not None:  # the clock the run will use (--clock, aresim timing), checked against
        s.clock = clock
    check_spec(s)
    return s


def add_fault(spec, table, where, override=False):
    """Check one fault table and merge it into spec.faults (several tables for one node merge; the
    same key twice is an error, unless ``override``: a --fault option over the file's)."""
    from aresim.launch.faults import FaultSpecError, check_fault
    try:
        name, f = check_fault(table, where)
    except FaultSpecError as e:
        raise LaunchError(str(e)) from None
    have = spec.faults.setdefault(name, {})
    twice = sorted(set(have) & set(f))
    if twice and not override:
        raise LaunchError(f"{where}: fault '{twice[0]}' of node '{name}' is given twice (which one was meant?)")
    have.update(f)


_LAUNCH_KEYS = {"clock", "duration_s", "vehicle", "wind", "controller", "sensor_noise", "noise_seed", "startup_timeout_s",
                "heartbeat_timeout_s", "stall_timeout_s", "status_rate_hz", "settle_s", "stop_timeout_s",
                "sink_timeout_s", "realtime_lead_s", "restart", "max_restarts", "restart_grace_s", "rt_priority",
                "cpu_latency_us"}
_ZENOH_KEYS = {"mode", "host", "base_port", "lowlatency", "router", "security", "allow_network"}
_NODE_KEYS = {"name", "module", "args", "rate_hz", "phase_ms", "ready", "sink", "prefix", "remote", "python",
              "env", "connect", "heartbeat_timeout_s", "restart", "max_restarts", "inputs", "outputs", "remap"}


def _table(data, name, where):
    t = data.get(name, {})
    if not isinstance(t, dict):
        raise LaunchError(f"{where}: '{name}' must be a table ([{name}])")
    return t


def _node(nt, where):
    check_fields(nt, _NODE_KEYS, where, LaunchError)
    name = _get(nt, "name", str, where, "")
    if not NODE_NAME.fullmatch(name):
        shown = repr(name) if len(name) <= 64 else f"{name[:32]!r}... ({len(name)} characters)"
        raise LaunchError(f"{where}: 'name' must be a word of 1 to 64 ASCII letters, digits, - and _, got {shown}")
    if name == "launcher":
        raise LaunchError(f"{where}: 'name' 'launcher' is the launcher's own (its status and tokens use it)")
    where = f"{where} ({name})"
    module = _get(nt, "module", str, where, "")
    if not module:
        raise LaunchError(f"{where}: missing field 'module'")
    n = NodeSpec(name=name, module=module)
    n.args = _strlist(nt, "args", where, [])
    n.rate_hz = _get(nt, "rate_hz", float, where, None)
    n.phase_ms = _get(nt, "phase_ms", float, where, None)
    if n.rate_hz is not None and not 0 < n.rate_hz <= 1000.0:  # a node's tick: 1 ms at the fastest
        raise LaunchError(f"{where}: 'rate_hz' must be in (0, 1000] Hz, got {num(n.rate_hz)}")
    period_ms = 1000.0 / n.rate_hz if n.rate_hz is not None else 1000.0
    if n.phase_ms is not None and not 0.0 <= n.phase_ms < period_ms:
        raise LaunchError(f"{where}: 'phase_ms' is an offset inside the node's period: it must be in "
                          f"[0, {num(period_ms)}) ms, got {num(n.phase_ms)}")
    n.ready = _get(nt, "ready", str, where, "token")
    if n.ready not in READY:
        raise LaunchError(f"{where}: 'ready' must be token or stdout")
    n.sink = _get(nt, "sink", bool, where, False)
    n.prefix = _strlist(nt, "prefix", where, [])
    n.remote = _get(nt, "remote", bool, where, False)
    if n.remote and not n.prefix:
        raise LaunchError(f"{where}: a remote node needs a 'prefix' (e.g. [\"ssh\", \"host\", \"--\"])")
    n.python = _get(nt, "python", str, where, "")
    if not n.prefix and n.python and not (os.path.isfile(n.python) and os.access(n.python, os.X_OK)):
        raise LaunchError(f"{where}: 'python' {n.python} is not an executable file")
    env = nt.get("env", {})
    if not isinstance(env, dict) or not all(isinstance(v, str) for v in env.values()):
        raise LaunchError(f"{where}: 'env' must be a table of strings")
    bad = next((k for k, v in env.items() if not k or "=" in k or "\0" in k or "\0" in v), None)
    if bad is not None:
        raise LaunchError(f"{where}: 'env' {bad!r}: a variable's name must be non-empty without '=' and neither "
                          f"name nor value may hold a NUL")
    n.env = dict(env)
    ours = sorted(k for k in n.env if k.startswith("ARESIM_") and k != "ARESIM_FAULTS")
    if ours:  # the launch context: the launcher sets these for every node alike
        raise LaunchError(f"{where}: 'env' may not set {ours[0]}: the launcher sets the run's ARESIM_* context "
                          f"(only ARESIM_FAULTS is a node's own)")
    n.connect = _strlist(nt, "connect", where, None)
    n.inputs = _strlist(nt, "inputs", where, None)
    n.outputs = _strlist(nt, "outputs", where, None)
    remap = nt.get("remap", {})
    if not isinstance(remap, dict) or not all(isinstance(v, str) for v in remap.values()):
        raise LaunchError(f"{where}: 'remap' must be a table of topic keys, e.g. "
                          "remap = { \"ares/sensors/imu\" = \"ares/sensors/imu_b\" }")
    n.remap = dict(remap)
    n.heartbeat_timeout_s = _get(nt, "heartbeat_timeout_s", float, where, None)
    if n.heartbeat_timeout_s is not None and not 0 <= n.heartbeat_timeout_s <= MAX_WAIT_S:
        raise LaunchError(f"{where}: field 'heartbeat_timeout_s' must be in [0, {MAX_WAIT_S:g}] s (0: no heartbeat "
                          f"watch), got {num(n.heartbeat_timeout_s)}")
    n.restart, n.max_restarts = _restart_fields(nt, where, None, None)
    if "ARESIM_FAULTS" in n.env:  # checked now, not when the node starts
        from aresim.nodes.faults import FaultError, parse
        try:
            parse(n.env["ARESIM_FAULTS"], f"{where}: env ARESIM_FAULTS")
        except FaultError as e:
            raise LaunchError(str(e)) from None
    return n


def check_ports(spec):
    """LaunchError unless every port of the loopback mesh (the launcher's and one per node) is free."""
    if spec.router is None:
        for i in range(len(spec.nodes) + 1):
            if not port_free(spec.host, spec.base_port + i):
                raise LaunchError(f"port {spec.base_port + i} on {spec.host} is in use "
                                  "(another launch?): choose another --port-base")


def check_graph(spec, vehicle):
    """The run's graph (launch/graph.py) checked whole against the node modules and the vehicle data,
    and every node's args against its own options: lines describing the graph, or LaunchError naming
    the node and the topic or option."""
    from aresim.launch import graph
    where = Path(spec.path).name
    try:
        g = graph.resolve(spec, where, vehicle)
        owner = graph.check(g, where)
    except graph.GraphError as e:
        raise LaunchError(str(e)) from None
    for n in spec.nodes:
        _check_prefix(n, where)
        a = check_node_args(n, where)
        for opt, mine in (("vehicle", vehicle.path if vehicle is not None else None), ("wind", spec.wind)):
            v = getattr(a, opt, None)
            if v is None or mine is None:
                continue
            same = Path(v).resolve() == Path(mine).resolve() if opt == "vehicle" else v == mine
            if not same:  # the nodes of one run fly one vehicle in one wind
                raise LaunchError(f"{where}: node '{n.name}': args: --{opt} {v} differs from the run's ({mine}): "
                                  f"set it once, in [launch] {opt}")
    return graph.describe(spec, g, owner, vehicle)


def _check_prefix(n, where):
    """A node's prefix runs on this machine (ssh, ip netns exec, taskset): its program must be one."""
    if not n.prefix:
        return
    prog = n.prefix[0]
    if not prog or shutil.which(prog) is None:
        what = "no executable file" if os.sep in prog else "no program on the PATH"
        raise LaunchError(f"{where}: node '{n.name}': 'prefix' {prog!r} is {what} of this machine")


def remapped_topic_types(spec):
    """{key: message type name} of the topics the launch file's remaps make (graph.remapped_types)."""
    from aresim.launch import graph
    return graph.remapped_types(spec)


def check_node_args(n, where):
    """Parse a node's args with the options of its module (those that declare ``build_parser``), as the
    node will: a bad value is named here, before any process starts."""
    import importlib
    if n.remote or n.prefix:
        return None  # another host's or namespace's installation parses them
    try:
        build = getattr(importlib.import_module(n.module), "build_parser", None)
    except ImportError:
        return None  # graph.resolve names a module that does not import
    if build is None:
        return None
    parser = build()

    def refuse(message):
        raise LaunchError(f"{where}: node '{n.name}': args: {message}")

    parser.error = refuse
    given = sorted({a.split("=", 1)[0] for a in n.args} & {"-h", "--help", "--rate-hz", "--phase-ms"})
    if given:  # help would print and stop the node at once; rate and phase are the node's own fields
        refuse(f"{given[0]} is not an argument of a run" + (": set the node's rate_hz / phase_ms"
                                                           if given[0] in ("--rate-hz", "--phase-ms") else ""))
    argv = list(n.args)
    if n.rate_hz is not None:
        argv += ["--rate-hz", repr(n.rate_hz)]
    if n.phase_ms is not None:
        argv += ["--phase-ms", repr(n.phase_ms)]
    return parser.parse_args(argv)


def check_spec(s):
    if s.clock not in CLOCKS:
        raise LaunchError(f"{Path(s.path).name}: clock must be lockstep or realtime, got {s.clock!r}")
    if s.duration_s is not None and not (0 < s.duration_s <= 600):
        raise LaunchError(f"{Path(s.path).name}: duration_s must be in (0, 600] s, got {num(s.duration_s)}")
    if not any(not n.sink for n in s.nodes):
        raise LaunchError(f"{Path(s.path).name}: no flight node (every node is a sink)")
    if s.router is None and not (1 <= s.base_port <= 65535 - len(s.nodes) - 2):
        raise LaunchError(f"{Path(s.path).name}: base_port {s.base_port} out of range")
    fname = Path(s.path).name
    for n in s.nodes:
        pol, _m = s.restart_policy(n)
        if pol == "on-failure" and not n.sink and s.clock != "realtime":
            raise LaunchError(f"{fname}: node '{n.name}': restart on-failure needs the realtime clock (a lockstep "
                              "run replays the in-process simulation bit for bit: a node brought back mid-run cannot rejoin it)")
        if n.module == "aresim.nodes.recorder":
            _check_recording_out(s, n, fname)
    check_outputs(s)
    _check_foxglove_port(s, fname)
    from aresim.launch.faults import check_against
    try:
        check_against(s.faults, {n.name: n for n in s.nodes}, s.clock, fname, mesh=s.router is None)
    except ValueError as e:
        raise LaunchError(str(e)) from None


def _check_recording_out(s, n, fname):
    """A recorder node's --out must be a file it can replace, and none of the run's inputs."""
    import stat
    for out in map(Path, _option_values(list(n.args), "--out")):
        for other, what in ((s.path, "the launch file"), (s.vehicle, "the vehicle file")):
            if other and (out.resolve() == Path(other).resolve()
                          or (out.exists() and Path(other).exists() and os.path.samefile(out, other))):
                raise LaunchError(f"{fname}: node '{n.name}': --out {out} is also {what}: recording it would destroy that")
        if out.is_dir():
            raise LaunchError(f"{fname}: node '{n.name}': --out {out} is a directory, not a file")
        if out.exists() and not stat.S_ISREG(out.stat().st_mode):
            raise LaunchError(f"{fname}: node '{n.name}': --out {out} is not a regular file (a device or a pipe)")


def _option_values(args, option):
    """The values an argument list gives an option (``--out X`` and ``--out=X``)."""
    return ([a.split("=", 1)[1] for a in args if a.startswith(option + "=")]
            + [args[i + 1] for i, a in enumerate(args[:-1]) if a == option])


def node_outputs(n):
    """(path, what) of the files a node writes on this machine: its --out (a recorder's), the .rrd of a
    --rerun save:PATH."""
    if n.remote:
        return []
    what = n.option or f"node '{n.name}' (--out)"
    outs = [(out, what) for out in _option_values(n.args, "--out")]
    if n.module == "aresim.nodes.viewer":
        outs += [(mode[len("save:"):], n.option or f"node '{n.name}' (--rerun save:)")
                 for mode in _option_values(n.args, "--rerun") if mode.startswith("save:")]
    return outs


def _same_file(a, b):
    a, b = Path(a), Path(b)
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def check_outputs(spec, extra=()):
    """No two writers of one file in a run (the nodes' outputs, and ``extra``: (path or None, option)
    pairs such as --summary): their writes would interleave into a corrupt file."""
    seen = []
    for path, what in [o for n in spec.nodes for o in node_outputs(n)] + [e for e in extra if e[0]]:
        other = next((w for p, w in seen if _same_file(p, path)), None)
        if other is not None:
            raise LaunchError(f"{Path(spec.path).name}: {what} {path} is also the output of {other}: two writers "
                              "of one file leave it corrupt")
        seen.append((path, what))


def mesh_ports(spec):
    """The TCP ports the run's Zenoh sessions listen on: the loopback mesh's (the launcher's and one
    per node), or the router's listen endpoints."""
    if spec.router is None:
        return list(range(spec.base_port, spec.base_port + len(spec.nodes) + 1))
    ports = []
    for ep in spec.router["listen"]:
        tail = ep.rsplit(":", 1)[-1].split("#", 1)[0]
        if tail.isdigit():
            ports.append(int(tail))
    return ports


def _check_foxglove_port(s, fname):
    """The Foxglove server's port must be none of the mesh's: one of the two would fail to listen
    after the others had started."""
    from aresim.nodes.foxglove_bridge import MODULE
    from aresim.recording.foxglove_live import DEFAULT_PORT
    taken = mesh_ports(s)
    for n in s.nodes:
        if n.module != MODULE:
            continue
        given = _option_values(n.args, "--port") or [str(DEFAULT_PORT)]
        for value in given:
            if value.isdigit() and int(value) in taken:
                what = n.option or f"node '{n.name}' --port"
                span = (f"{taken[0]}..{taken[-1]} on {s.host}: the launcher's and one per node" if s.router is None
                        else f"the router listens on {', '.join(s.router['listen'])}")
                raise LaunchError(f"{fname}: {what} {value} is a port of the Zenoh mesh ({span}): choose another "
                                  "port" + (" or --port-base" if s.router is None else ""))


def recorder_node(spec, out):
    """The node entry that --record adds: aresim.nodes.recorder unless [record] names another module."""
    module = spec.record_module or "aresim.nodes.recorder"
    args = ["--out", str(out)]
    ready, hb = "token", None
    if module == "aresim.nodes.recorder":
        ready, hb = "stdout", 3.5  # it says "ready" on stdout and sends its status at the run's status rate
        args += ["--launch-file", str(spec.path)]
        if spec.vehicle:
            args += ["--vehicle", spec.vehicle]
    return NodeSpec(name="recorder", module=module, args=args, ready=ready, sink=True, heartbeat_timeout_s=hb,
                    option="--record")


def set_port_base(spec, value, avoid=()):
    """Apply a --port-base option: a port number, or 'auto' for free loopback ports (none of ``avoid``,
    ports another server of the run will take)."""
    if value == "auto":
        n = len(spec.nodes) + 2
        try:
            for _ in range(20):
                spec.base_port = free_port_base(n, spec.host)
                if not any(spec.base_port <= p < spec.base_port + n for p in avoid):
                    break
        except PortError as e:
            raise LaunchError(f"--port-base auto: {e}") from None
        return
    try:
        spec.base_port = int(value)
    except ValueError:
        raise LaunchError(f"--port-base must be a port number or 'auto', got {value!r}") from None
    if not 1 <= spec.base_port <= 65535 - len(spec.nodes) - 2:
        raise LaunchError(f"--port-base must leave room for {len(spec.nodes) + 2} ports below 65536, got {value}")


def apply_fault_options(spec, faults=(), restart=None):
    """--fault NODE:KEY=VALUE items (as [[fault]] tables) and --restart POLICY (every node's default)."""
    from aresim.launch.faults import FaultSpecError, parse_option
    given = {}
    for item in faults:
        try:
            table = parse_option(item)
        except FaultSpecError as e:
            raise LaunchError(str(e)) from None
        for key in table:  # the same fault twice: which one was meant?
            if key != "node" and (table.get("node"), key) in given:
                raise LaunchError(f"--fault {item!r}: {table.get('node')}:{key} is given twice "
                                  f"(also {given[table.get('node'), key]!r})")
            given[table.get("node"), key] = item
        add_fault(spec, table, f"--fault {item!r}", override=True)
    if restart is not None:
        if restart not in RESTART:
            raise LaunchError(f"--restart must be never or on-failure, got {restart!r}")
        spec.restart = restart
        for n in spec.nodes:  # over any per-node policy of the launch file
            if not n.sink:
                n.restart = None


def viewer_node(mode, hz=30.0):
    """The node entry that --rerun adds: aresim.nodes.viewer (Rerun logging, downsampled; never blocks publishers)."""
    from aresim.nodes.viewer import viewer_node_args
    from aresim.recording.rerun_log import parse_mode
    try:
        parse_mode(mode)
    except ValueError as e:
        raise LaunchError(f"--rerun: {e}") from None
    return NodeSpec(name="viewer", module="aresim.nodes.viewer", args=viewer_node_args(mode, hz=hz), ready="stdout",
                    sink=True, heartbeat_timeout_s=0.0,  # it sends no status: exit and token only
                    option="--rerun save:" if mode.startswith("save:") else "--rerun")


