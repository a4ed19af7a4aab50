"""The ``[[fault]]`` tables of a launch file (and ``--fault NODE:KEY=VALUE``): what is injected where.

Three kinds, told apart by key:

- in the node (``nodes/faults.py``, through its ``ARESIM_FAULTS`` environment): ``compute_ms`` (busy
  time added to every realtime tick), ``drop`` (probability that a data publish is lost),
  ``delay_ms`` (sleep before every data publish), ``seed``;
- on the node's Zenoh links (``launch/linkem.py``, a delaying TCP relay on every link of the node):
  ``link_delay_ms``, ``link_jitter_ms``;
- by the launcher, to the node's process: ``kill_at_s`` (SIGKILL) and ``stop_at_s`` (SIGSTOP), in
  seconds of flight after the clock started.

Everything is checked before any process starts; an error names the table and the field.
"""
import json
import math

from aresim.fields import unknown_field
from aresim.nodes.faults import KEYS as NODE_KEYS

from .spec import num

LINK_KEYS = {"link_delay_ms", "link_jitter_ms"}
SIGNAL_KEYS = {"kill_at_s", "stop_at_s"}
ALL_KEYS = NODE_KEYS | LINK_KEYS | SIGNAL_KEYS
REALTIME_ONLY = {"compute_ms": "it is added to realtime ticks only",
                 "drop": "a lockstep node waits for every message: a lost one stalls the run",
                 "kill_at_s": "the launcher sends it on the wall clock, which is flight time in realtime only",
                 "stop_at_s": "the launcher sends it on the wall clock, which is flight time in realtime only"}
# the largest value of each key: beyond it a fault is no longer a timing fault (a 1 s compute time or
# delay is a hundred frames), and a signal beyond the longest flight would never be sent
LIMITS = {"compute_ms": 1000.0, "drop": 1.0, "delay_ms": 1000.0, "link_delay_ms": 1000.0,
          "link_jitter_ms": 1000.0, "kill_at_s": 600.0, "stop_at_s": 600.0, "seed": 2.0 ** 63 - 1}


class FaultSpecError(ValueError):
    pass


def check_fault(table, where):
    """(node name, {key: number}) of one fault table."""
    if not isinstance(table, dict):
        raise FaultSpecError(f"{where}: must be a table")
    node = table.get("node")
    if not isinstance(node, str) or not node:
        raise FaultSpecError(f"{where}: missing field 'node' (the name of the faulted node)")
    where = f"{where} ({node})"
    out = {}
    for k, v in table.items():
        if k == "node":
            continue
        msg = unknown_field({k: v}, ALL_KEYS, where)
        if msg is not None:
            raise FaultSpecError(msg)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise FaultSpecError(f"{where}: field '{k}' must be a number >= 0, got {v!r}")
        if k == "drop" and v > 1.0:
            raise FaultSpecError(f"{where}: field 'drop' is a probability (0..1)")
        if v > LIMITS[k]:
            raise FaultSpecError(f"{where}: field '{k}' must be at most {num(LIMITS[k])}, got {v!r}")
        if k == "seed" and v != int(v):
            raise FaultSpecError(f"{where}: field 'seed' must be a whole number, got {v!r}")
        out[k] = float(v) if k != "seed" else int(v)
    if not out:
        raise FaultSpecError(f"{where}: no fault given")
    return node, out


def parse_option(item):
    """``NODE:KEY=VALUE`` (``--fault``) as a fault table."""
    node, _, kv = item.partition(":")
    key, eq, val = kv.partition("=")
    if not node or not eq:
        raise FaultSpecError(f"--fault {item!r}: want NODE:KEY=VALUE")
    try:
        num = float(val)
    except ValueError:
        raise FaultSpecError(f"--fault {item!r}: {val!r} is not a number") from None
    return {"node": node, key: num}


def check_against(faults, nodes, clock, where, mesh=True):
    """Faults that name an unknown node, or cannot act on this clock or node, are errors."""
    for name, n in nodes.items():
        if n.sink and n.env.get("ARESIM_FAULTS"):
            raise FaultSpecError(f"{where}: node '{name}': env ARESIM_FAULTS acts in a flight node's ticks and data "
                                 f"publishes, and '{name}' is a sink (it has neither)")
    for name, f in faults.items():
        if name not in nodes:
            raise FaultSpecError(f"{where}: fault for unknown node '{name}' (nodes: {', '.join(nodes)})")
        if f.get("link_jitter_ms", 0.0) > f.get("link_delay_ms", 0.0):
            raise FaultSpecError(f"{where}: fault 'link_jitter_ms' of node '{name}' must not exceed its 'link_delay_ms'")
        if clock != "realtime":
            for k, why in REALTIME_ONLY.items():
                if k in f:
                    raise FaultSpecError(f"{where}: fault '{k}' of node '{name}' needs the realtime clock ({why})")
        inside = sorted(NODE_KEYS & f.keys())
        if inside and nodes[name].sink:
            raise FaultSpecError(f"{where}: fault '{inside[0]}' of node '{name}' acts in a flight node's ticks and data "
                                 f"publishes, and '{name}' is a sink (it has neither): fault a flight node, or use "
                                 "link_delay_ms, kill_at_s or stop_at_s")
        if LINK_KEYS & f.keys() and (nodes[name].prefix or nodes[name].connect or not mesh):
            raise FaultSpecError(f"{where}: link faults of node '{name}' act on the loopback peer mesh only "
                                 "(not through a router, nor on a node with 'prefix' or 'connect')")


def check_times(faults, duration_s, where):
    """A signal fault at or after the end of the flight would never be sent: an error."""
    for name, f in faults.items():
        for k in sorted(SIGNAL_KEYS & f.keys()):
            if f[k] >= duration_s:
                raise FaultSpecError(f"{where}: fault '{k}' = {num(f[k])} s of node '{name}' is not within the "
                                     f"{num(duration_s)} s flight")


def node_env(faults, node):
    """The ARESIM_FAULTS text of a NodeSpec: its env's faults with the fault tables' node keys over them."""
    from aresim.nodes.faults import parse
    d = parse(node.env["ARESIM_FAULTS"]) if node.env.get("ARESIM_FAULTS") else {}
    d.update({k: v for k, v in faults.get(node.name, {}).items() if k in NODE_KEYS})
    return json.dumps(d) if d else None


def signal_plan(faults):
    """[(flight seconds, node, signal name)] in time order."""
    plan = [(f[k], name, "SIGKILL" if k == "kill_at_s" else "SIGSTOP")
            for name, f in faults.items() for k in SIGNAL_KEYS if k in f]
    return sorted(plan)
