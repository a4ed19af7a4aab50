"""Faults of a run as lanes of the Rerun timeline: what was injected (the launch file's ``[[fault]]``
tables and ``--fault`` options, ``launch/faults.py``), what the recorder found missing (sequence
gaps), and what the nodes' status reports (overruns, rejected messages). Each fault is one lane,
``/faults/<node>/<fault>``, with a line naming it at the sim time it begins; ``FaultLane.count`` is
the number begun so far (the step series of the flight-modes panel).

Pure Python, no Rerun: the logger asks ``due(t)`` for the lines whose time has come.
"""
import json
import math
import tomllib

# the launcher's fault keys (launch/faults.py), as a reader of the timeline wants them said
DESCRIBE = {
    "compute_ms": "{v:g} ms of busy time added to every realtime tick",
    "drop": "each data publish lost with probability {v:g}",
    "delay_ms": "{v:g} ms of sleep before every data publish",
    "link_delay_ms": "{v:g} ms added on every Zenoh link of the node",
    "link_jitter_ms": "up to {v:g} ms of jitter on those links",
    "kill_at_s": "SIGKILL at {v:g} s of flight",
    "stop_at_s": "SIGSTOP at {v:g} s of flight",
}
# these begin at their own time of flight (the launcher's clock from the start of the flight,
# which is sim time on the realtime clock); the others act from the first frame
TIMED = ("kill_at_s", "stop_at_s")
PLAN_ENV = "ARESIM_FAULT_PLAN"


def _clean(plan):
    """{node: {key: number}} of the known fault keys of a plan (anything else left out)."""
    out = {}
    for node, f in (plan if isinstance(plan, dict) else {}).items():  # a damaged recording's may be anything
        if not isinstance(node, str) or not isinstance(f, dict):
            continue
        keep = {k: float(v) for k, v in f.items()
                if k in DESCRIBE and _number(v) and 0.0 <= v <= 1e9}
        if keep:
            out[node] = keep
    return out


def _number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def plan_from_json(text):
    """The fault plan the launcher hands its nodes (``$ARESIM_FAULT_PLAN``, JSON), or {}."""
    try:
        return _clean(json.loads(text)) if text else {}
    except (TypeError, ValueError):
        return {}


def plan_from_launch_text(text):
    """The ``[[fault]]`` tables of a launch file's text merged per node, or {} (unreadable text)."""
    try:
        tables = tomllib.loads(text).get("fault", [])
    except (tomllib.TOMLDecodeError, TypeError):
        return {}
    plan = {}
    for t in tables if isinstance(tables, list) else []:
        if isinstance(t, dict) and isinstance(t.get("node"), str):
            plan.setdefault(t["node"], {}).update({k: v for k, v in t.items() if k != "node"})
    return _clean(plan)


def recorded_plan(run_meta):
    """The fault plan of a recording's ``aresim.run`` metadata: its ``faults`` (what the launcher
    applied, ``--fault`` options included) or else its launch file's tables."""
    if run_meta.get("faults"):
        return plan_from_json(run_meta["faults"])
    return plan_from_launch_text(run_meta.get("launch_text", ""))


def recorded_gaps(recorder_meta):
    """[(sim time, topic, messages missing)] of a recording's ``aresim.recorder`` metadata."""
    try:
        gaps = json.loads(recorder_meta.get("gaps", "{}"))
    except (TypeError, ValueError):
        return []
    out = []
    for topic, rows in gaps.items() if isinstance(gaps, dict) else ():
        for row in rows if isinstance(rows, list) else ():
            if (isinstance(row, list) and len(row) == 3 and all(_number(v) for v in row)
                    and 0.0 <= row[0] <= 1e9 and 0 < row[2] < 2 ** 63):  # a damaged file's rows are left out
                out.append((float(row[0]), str(topic), int(row[2])))
    return sorted(out)


def lane(node, what):
    """Entity path of one fault's lane."""
    return f"/faults/{node.replace('/', '.')}/{what}"


class FaultLane:
    """The fault lines of a run in time order. ``plan``: {node: {key: value}}; ``gaps``: the
    recorder's sequence gaps [(sim time, topic, missing)]."""

    def __init__(self, plan=None, gaps=()):
        self._rel = []  # (s after the first frame, path, text)
        for node, f in sorted(_clean(plan).items()):
            for key, v in sorted(f.items()):
                at = v if key in TIMED else 0.0
                self._rel.append((at, lane(node, key), f"{node}: {key} = {v:g} ({DESCRIBE[key].format(v=v)})"))
        self._abs = [(t, lane(topic, "loss"), f"{topic}: {n} message{'s' if n != 1 else ''} missing after "
                      f"t = {t:.2f} s (recorder, by sequence number)") for t, topic, n in gaps]
        self._pending = None
        self._status = {}
        self.count = 0

    def due(self, t_s):
        """[(sim time, path, text)] of the lines that begin by t_s, each once. The first call fixes
        the run's first frame (the plan's times count from it)."""
        if self._pending is None:
            self._pending = sorted([(t_s + at, p, x) for at, p, x in self._rel] + self._abs)
        n = 0
        while n < len(self._pending) and self._pending[n][0] <= t_s + 1e-9:
            n += 1
        out, self._pending = self._pending[:n], self._pending[n:]
        self.count += len(out)
        return [(t, p, f"t = {t:.2f} s: {x}") for t, p, x in out]

    def status(self, m):
        """[(path, text)] when a node status shows new overruns or rejected messages; a lane's
        first line counts as a fault begun."""
        node = m["node"]
        now = {"overruns": int(m["overruns"]), "rejected": int(m["rejected"])}
        prev = self._status.get(node, {"overruns": 0, "rejected": 0})
        self._status[node] = now
        out = []
        for what, n in now.items():
            if n > prev[what]:
                if prev[what] == 0:
                    self.count += 1
                out.append((lane(node, what), f"t = {float(m['t_s']):.2f} s: {node}: {n} {what}"
                             + (" messages" if what == "rejected" else "")))
        return out
