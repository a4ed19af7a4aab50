"""The launch file as the graph of the run, as in a dora-rs dataflow: each node's inputs and outputs
(topic keys), checked against what the node's module declares and against each other, and its rate
against the vehicle data, before any process starts. ``aresim launch --check`` prints it.

A node module declares ``INPUTS`` and ``OUTPUTS`` (topic keys or key expressions) and, for a node
that runs on the frame clock, ``nominal_rate_hz(vehicle)``. A [[node]] may give its topics other keys
for the run (``remap = { "ares/sensors/imu" = "ares/sensors/imu_b" }``, as dora's dataflow files and
ROS 2's launch remappings do): its inputs and outputs are then the module's with those keys. A
launch file may repeat the lists (``inputs = [...]``, ``outputs = [...]``): they must then equal the
module's, remapped. A remote node (on another host) is taken at the file's word.

A topic carries one message type: that of the key its module names (a remapped key keeps the type
of the key it replaces), the same for its publisher and every reader.
"""
import importlib
import importlib.util

from aresim.messages.types import STATUS, type_for_key
from aresim.recording.reader import key_matches

from .spec import num

# keys a remap may not take: the live tools' own (a node's status, the recorder's transform)
_TOOLS_OWN = ("ares/vehicle/transform",)
_WILD = set("*$?#")


class GraphError(ValueError):
    """The graph does not hold together; the text names the node and the topic."""


def module_io(module):
    """(inputs, outputs, nominal_rate_hz or None) a node module declares, None if it declares none.
    Raises GraphError if the module does not exist."""
    try:
        found = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        found = None
    if found is None:
        raise GraphError(f"module '{module}' not found")
    if found.submodule_search_locations is not None and importlib.util.find_spec(f"{module}.__main__") is None:
        raise GraphError(f"module '{module}' is a package without __main__: `python -m {module}` runs nothing")
    mod = importlib.import_module(module)
    if not hasattr(mod, "INPUTS") or not hasattr(mod, "OUTPUTS"):
        if not callable(getattr(mod, "main", None)):  # `python -m os` would start and end at once
            raise GraphError(f"module '{module}' is not a node: it declares no INPUTS and OUTPUTS and no main()")
        return None
    return tuple(mod.INPUTS), tuple(mod.OUTPUTS), getattr(mod, "nominal_rate_hz", None)


def resolve(spec, where, vehicle=None):
    """Fill every node's inputs/outputs from its module (checking the file's lists against it) and
    check the rates against the vehicle; returns {name: (inputs, outputs)}."""
    graph = {}
    carried = {}  # topic -> (message type name, node that said so)
    for n in spec.nodes:
        w = f"{where}: node '{n.name}'"
        declared = None
        if not n.remote:
            try:
                declared = module_io(n.module)
            except GraphError as e:
                raise GraphError(f"{w}: {e}") from None
        ins = tuple(n.inputs) if n.inputs is not None else None
        outs = tuple(n.outputs) if n.outputs is not None else None
        if n.remap and declared is None:
            raise GraphError(f"{w}: 'remap' needs the topics its module declares ({n.module} declares none"
                             f"{' here: a remote node' if n.remote else ''}); name the keys in 'inputs' and 'outputs'")
        if declared is not None:
            d_in, d_out, rate = declared
            check_remap(n, d_in, d_out, w)
            for t in d_in + d_out:
                _carries(carried, n.remap.get(t, t), t, n.name, where)
            d_in = tuple(n.remap.get(t, t) for t in d_in)
            d_out = tuple(n.remap.get(t, t) for t in d_out)
            for field, mine, theirs in (("inputs", ins, d_in), ("outputs", outs, d_out)):
                if mine is not None and sorted(mine) != sorted(theirs):
                    raise GraphError(f"{w}: '{field}' {list(mine)} differ from what {n.module} "
                                     f"{'reads' if field == 'inputs' else 'publishes'}"
                                     f"{' with its remap' if n.remap else ''}: {list(theirs)}")
            ins, outs = d_in, d_out
            if rate is not None and n.rate_hz is not None and vehicle is not None:
                want = rate(vehicle)
                if abs(n.rate_hz - want) > 1e-9 * want:
                    raise GraphError(f"{w}: rate_hz {num(n.rate_hz)} does not match the vehicle data's {num(want)} Hz")
        graph[n.name] = (ins or (), outs or ())
    return graph


def check_remap(n, d_in, d_out, w):
    """Each remap of a node: from a topic its module names to a concrete key under ares/ that is
    no live tool's own and no contract key of another message; no two topics to one key."""
    taken = {}
    for src, dst in n.remap.items():
        if src not in d_in + d_out or _WILD & set(src):
            raise GraphError(f"{w}: remap: {src} is not a topic of {n.module} (it reads {list(d_in)}, "
                             f"publishes {list(d_out)})")
        if not dst or _WILD & set(dst) or dst.startswith("/") or dst.endswith("/") or "//" in dst or " " in dst:
            raise GraphError(f"{w}: remap: {src} -> {dst!r}: a topic key, without wildcards or empty parts")
        if not dst.startswith("ares/"):
            raise GraphError(f"{w}: remap: {src} -> {dst}: a topic stays under ares/ (what the recorder, "
                             "viewer and topic tools subscribe to)")
        if type_for_key(dst) is STATUS or dst in _TOOLS_OWN:
            raise GraphError(f"{w}: remap: {src} -> {dst}: that key is a live tool's own (a node's status, "
                             "the recorder's transform)")
        if dst in taken:
            raise GraphError(f"{w}: remap: {taken[dst]} and {src} both -> {dst}")
        taken[dst] = src


def _carries(carried, topic, declared, node, where):
    """Note the message type a node's topic carries; GraphError when another node's differs."""
    if _WILD & set(topic):
        return
    mt = type_for_key(declared)
    name = mt.name if mt is not None else None
    std = type_for_key(topic)
    if std is not None and name is not None and std is not mt:
        raise GraphError(f"{where}: node '{node}': {topic} carries {std.name}, not the {name} of {declared}")
    seen = carried.get(topic)
    if seen is None:
        carried[topic] = (name, node)
    elif name is not None and seen[0] is not None and seen[0] != name:
        raise GraphError(f"{where}: topic {topic} carries {seen[0]} for node '{seen[1]}' and {name} for "
                         f"node '{node}'")


def remapped_types(spec):
    """{key: message type name} of every key a remap gives a topic of the contract."""
    out = {}
    for n in spec.nodes:
        for src, dst in n.remap.items():
            mt = type_for_key(src)
            if mt is not None and type_for_key(dst) is None:
                out[dst] = mt.name
    return out


def published_key(spec, key):
    """The key a topic of the contract takes in the run: its publisher's remap, else its own."""
    for n in spec.nodes:
        if key in n.remap and not n.remote:
            io = module_io(n.module)
            if io is not None and key in io[1]:
                return n.remap[key]
    return key


def check(graph, where):
    """Every topic has at most one publisher, and every input of a flight node one publisher."""
    owner = {}
    for name, (_ins, outs) in graph.items():
        for t in outs:
            if t in owner:
                raise GraphError(f"{where}: topic {t} is published by both '{owner[t]}' and '{name}'")
            owner[t] = name
    for name, (ins, _outs) in graph.items():
        for t in ins:
            if "*" in t:
                continue  # a wildcard input (recorder, viewer, guidance's status watch) takes what there is
            if t not in owner:
                raise GraphError(f"{where}: node '{name}' reads {t}, which no node publishes")
    return owner


def run_rate_hz(n, vehicle):
    """The rate a node runs at: its rate_hz, else its module's nominal one for the vehicle; None for a
    node without a frame clock (a sink) or another host's."""
    if n.rate_hz is not None:
        return n.rate_hz
    if n.remote or vehicle is None:
        return None
    io = module_io(n.module)
    return io[2](vehicle) if io is not None and io[2] is not None else None


def describe(spec, graph, owner, vehicle=None):
    """Lines of text: every node with its rate and its topics, inputs with their publisher."""
    lines = []
    for n in spec.nodes:
        ins, outs = graph[n.name]
        was = {dst: src for src, dst in n.remap.items()}
        hz = run_rate_hz(n, vehicle)
        rate = f"{num(hz)} Hz" if hz else "-"
        lines.append(f"{n.name} ({n.module}, {rate}{', sink' if n.sink else ''})")
        for t in outs:
            readers = [m for m, (i, _o) in graph.items() if m != n.name and any(key_matches(p, t) for p in i)]
            notes = ([f"remapped from {was[t]}"] if t in was else []) + ([f"read by {', '.join(readers)}"] if readers else [])
            lines.append(f"  -> {t}" + (f"  ({'; '.join(notes)})" if notes else ""))
        for t in ins:
            src = owner.get(t) if "*" not in t else ", ".join(sorted({o for k, o in owner.items() if key_matches(t, k)}))
            notes = ([f"remapped from {was[t]}"] if t in was else []) + ([f"from {src}"] if src else [])
            lines.append(f"  <- {t}" + (f"  ({'; '.join(notes)})" if notes else ""))
    return lines
