"""Fault injection for timing tests (realtime clock): extra compute time per tick, message loss at
a rate, added latency before each publish. Off unless ``ARESIM_FAULTS`` is set in the node's
environment, e.g. in a launch file's ``[[node]]``::

    env = { ARESIM_FAULTS = '{"compute_ms": 4.0, "drop": 0.05, "delay_ms": 1.0, "seed": 1}' }

or ``aresim timing --fault controller:compute_ms=4 --fault sensors:drop=0.05``.

- ``compute_ms``: busy-wait this long after every realtime tick (counts as the tick's compute time);
- ``drop``: probability that a data publish is skipped (its sequence number is still used, so the
  receivers and the observer see the gap);
- ``delay_ms``: sleep this long before every data publish, in the publishing thread (the stamp is
  taken after the sleep: it shows as a late tick and a later arrival, not as link latency).
"""
import json
import os
import random
import time

KEYS = {"compute_ms", "drop", "delay_ms", "seed"}


class FaultError(ValueError):
    pass


def parse(text, where="ARESIM_FAULTS"):
    try:
        d = json.loads(text)
    except ValueError:
        raise FaultError(f"{where}: not JSON: {text!r}") from None
    if not isinstance(d, dict):
        raise FaultError(f"{where}: must be a JSON object")
    for k, v in d.items():
        if k not in KEYS:
            raise FaultError(f"{where}: unknown fault '{k}' ({', '.join(sorted(KEYS))})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
            raise FaultError(f"{where}: fault '{k}' must be a number >= 0")
    if d.get("drop", 0) > 1:
        raise FaultError(f"{where}: fault 'drop' is a probability (0..1)")
    return d


class Faults:
    def __init__(self, spec):
        self.compute_ns = round(float(spec.get("compute_ms", 0.0)) * 1e6)
        self.drop_p = float(spec.get("drop", 0.0))
        self.delay_s = float(spec.get("delay_ms", 0.0)) * 1e-3
        self.rng = random.Random(int(spec.get("seed", 1)))
        self.dropped = 0

    def compute(self):
        if self.compute_ns:
            end = time.perf_counter_ns() + self.compute_ns
            while time.perf_counter_ns() < end:
                pass

    def before_put(self):
        """False when this publish is to be lost."""
        if self.drop_p and self.rng.random() < self.drop_p:
            self.dropped += 1
            return False
        if self.delay_s:
            time.sleep(self.delay_s)
        return True


def from_env(env=None):
    """The node's Faults, or None (no fault: no cost)."""
    env = os.environ if env is None else env
    text = env.get("ARESIM_FAULTS")
    if not text:
        return None
    return Faults(parse(text))
