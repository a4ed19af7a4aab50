"""The launch file as the graph of the run, as in a dora-rs dataflow: each node's inputs and outputs
(topic keys), checked against what the node's module declares and against each other, and its rate
against the vehicle data, before any process starts. ``aresim launch --check`` prints it.

A node module declares ``INPUTS`` and ``OUTPUTS`` (topic keys or key expressions) and, for a node
that runs on the frame clock, ``nominal_rate_hz(vehicle)``. A launch file may repeat the lists in a
[[node]] (``inputs = [...]``, ``outputs = [...]``): they must then equal the module's. A remote node
(on another host) is taken at the file's word.
"""
import importlib
import importlib.util

from aresim.recording.reader import key_matches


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
    mod = importlib.import_module(module)
    if not hasattr(mod, "INPUTS") or not hasattr(mod, "OUTPUTS"):
        return None
    return tuple(mod.INPUTS), tuple(mod.OUTPUTS), getattr(mod, "nominal_rate_hz", None)


def resolve(spec, where, vehicle=None):
    """Fill every node's inputs/outputs from its module (checking the file's lists against it) and
    check the rates against the vehicle; returns {name: (inputs, outputs)}."""
    graph = {}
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
        if declared is not None:
            d_in, d_out, rate = declared
            for field, mine, theirs in (("inputs", ins, d_in), ("outputs", outs, d_out)):
                if mine is not None and sorted(mine) != sorted(theirs):
                    raise GraphError(f"{w}: '{field}' {list(mine)} differ from what {n.module} "
                                     f"{'reads' if field == 'inputs' else 'publishes'}: {list(theirs)}")
            ins, outs = d_in, d_out
            if rate is not None and n.rate_hz is not None and vehicle is not None:
                want = rate(vehicle)
                if abs(n.rate_hz - want) > 1e-9 * want:
                    raise GraphError(f"{w}: rate_hz {n.rate_hz:g} does not match the vehicle data's {want:g} Hz")
        graph[n.name] = (ins or (), outs or ())
    return graph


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


def describe(spec, graph, owner):
    """Lines of text: every node with its rate and its topics, inputs with their publisher."""
    lines = []
    for n in spec.nodes:
        ins, outs = graph[n.name]
        rate = f"{n.rate_hz:g} Hz" if n.rate_hz else "-"
        lines.append(f"{n.name} ({n.module}, {rate}{', sink' if n.sink else ''})")
        for t in outs:
            readers = [m for m, (i, _o) in graph.items() if m != n.name and any(key_matches(p, t) for p in i)]
            lines.append(f"  -> {t}" + (f"  (read by {', '.join(readers)})" if readers else ""))
        for t in ins:
            src = owner.get(t) if "*" not in t else ", ".join(sorted({o for k, o in owner.items() if key_matches(t, k)}))
            lines.append(f"  <- {t}" + (f"  (from {src})" if src else ""))
    return lines
