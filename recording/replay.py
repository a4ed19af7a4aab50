"""Replay an aresim MCAP on Zenoh: the recorded bytes of the data channels (state, imu, guidance,
control), republished on their topics with the recorded timing (the sim-time timeline: publish time) scaled by a rate, or as fast
as possible.

Messages go out in file order (the recorder's receive order), each no earlier than
``start + (publish_time - t0) / rate``; the schedule never runs backwards, so a message whose sim
time is behind the one before it is sent right after it. ``--max`` sends without waiting, on
reliable publishers with blocking congestion control, so nothing is dropped; at a finite rate the
publishers are reliable too but drop under congestion, as a live node would rather than fall behind.
"""
import sys
import threading
import time

from .reader import read_messages


class Progress:
    """A one-line progress display on stderr (only on a terminal unless forced)."""

    def __init__(self, t0_s, t1_s, rate, stream=None, force=False):
        self.stream = stream or sys.stderr
        self.enabled = force or self.stream.isatty()
        self.t0, self.t1, self.rate = t0_s, t1_s, rate
        self._next = 0.0
        self.start = time.monotonic()

    def update(self, t_s, n, final=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not final and now < self._next:
            return
        self._next = now + 0.2
        wall = now - self.start
        span = max(self.t1 - self.t0, 1e-9)
        frac = min(max((t_s - self.t0) / span, 0.0), 1.0)
        bar = "#" * int(24 * frac) + "." * (24 - int(24 * frac))
        rate = "max" if self.rate is None else f"{self.rate:g}x"
        speed = (t_s - self.t0) / wall if wall > 0 else 0.0
        self.stream.write(f"\rreplay [{bar}] t = {t_s:7.2f} / {self.t1:.2f} s  {n} msgs  rate {rate}"
                          f" ({speed:.1f}x real)   " + ("\n" if final else ""))
        self.stream.flush()


def _publishers(session, topics, max_speed):
    import zenoh
    cc = zenoh.CongestionControl.BLOCK if max_speed else zenoh.CongestionControl.DROP
    return {t: session.declare_publisher(t, congestion_control=cc, reliability=zenoh.Reliability.RELIABLE)
            for t in topics}


def wait_for_subscribers(pubs, timeout_s, stop=None):
    """Wait until every publisher has a matching subscriber (or the timeout, or ``stop``, a
    threading.Event, set): True if all matched."""
    t_end = time.monotonic() + timeout_s
    stop = stop or threading.Event()
    while True:
        try:
            if all(p.matching_status.matching for p in pubs.values()):
                return True
        except Exception:  # noqa: BLE001  (an older zenoh without matching status)
            return False
        if time.monotonic() >= t_end or stop.wait(0.01):
            return False


def selection(path, topics=None, start_s=None, end_s=None, refused=None):
    """The data messages of a recording that a replay sends, in file order: the data channels only (by
    their schema: a remapped topic is one too), each payload one the contract accepts. A recorded
    ares/<node>/status was the health of processes long gone, and replayed it would mix with the live
    tools' own (a live recorder would count it as its missed messages); the Foxglove transform is the
    recorder's work, which a live recorder redoes. ``refused``: a Counter, given the number of messages
    per topic left out because the contract refuses their payload (a live subscriber would refuse them
    too)."""
    from aresim.messages.types import ALL, BY_NAME, MessageError, parse
    start_ns = None if start_s is None else round(start_s * 1e9)
    end_ns = None if end_s is None else round(end_s * 1e9)
    data = {mt.name for mt in ALL}
    out = []
    for m in read_messages(path, topics=topics, start_ns=start_ns, end_ns=end_ns):
        if m.schema_name not in data or m.schema_encoding != "protobuf":
            continue
        try:
            parse(BY_NAME[m.schema_name], m.data, m.topic)
        except MessageError:
            if refused is not None:
                refused[m.topic] += 1
            continue
        out.append(m)
    return out


def replay(path, session=None, rate=1.0, max_speed=False, start_s=None, end_s=None, loop=False, topics=None,
           logger=None, progress=False, stop=None, wait_s=0.0, linger_s=0.3, sink=None, msgs=None):
    """Republish a recording. ``session``: an open Zenoh session (None: publish nothing, e.g. to only
    feed ``logger``, a ``aresim.recording.rerun_log.RerunLogger``); ``sink``: called with each message
    sent (the Foxglove server); ``msgs``: the ``selection`` already read. Returns {"published": n,
    "per_topic": {...}, "wall_s": s, "loops": k}."""
    if not max_speed and not (rate and rate > 0):
        raise ValueError("rate must be > 0 (or use max_speed)")
    stop = stop or threading.Event()
    if msgs is None:
        msgs = selection(path, topics, start_s, end_s)
    per_topic = {}
    out = {"published": 0, "per_topic": per_topic, "wall_s": 0.0, "loops": 0, "matched": None}
    if not msgs:
        return out
    names = sorted({m.topic for m in msgs})
    pubs = _publishers(session, names, max_speed) if session is not None else {}
    if pubs and wait_s > 0:
        out["matched"] = wait_for_subscribers(pubs, wait_s, stop)
    t0 = msgs[0].publish_time
    t_first_s = min(m.publish_time for m in msgs) / 1e9
    t_last_s = max(m.publish_time for m in msgs) / 1e9
    prog = Progress(t_first_s, t_last_s, None if max_speed else rate, force=progress is True)
    if progress is None:
        prog.enabled = False
    decode_msg = None
    if logger is not None:
        from aresim.messages.types import BY_NAME, decode as _decode

        def decode_msg(m):
            mt = BY_NAME.get(m.schema_name)
            if mt is None:
                return None
            try:
                return _decode(mt, m.data, m.topic)
            except ValueError:
                return None
    wall_start = time.monotonic()
    n = 0
    try:
        while True:
            start = time.monotonic()
            due_last = start
            for m in msgs:
                if stop.is_set():
                    break
                if not max_speed:
                    due = max(start + (m.publish_time - t0) / 1e9 / rate, due_last)
                    due_last = due
                    delay = due - time.monotonic()
                    while delay > 0 and not stop.is_set():
                        stop.wait(min(delay, 0.1))
                        delay = due - time.monotonic()
                    if stop.is_set():
                        break
                if pubs:
                    pubs[m.topic].put(m.data)
                if sink is not None:
                    sink(m)
                if logger is not None and logger.wants(m.topic, m.publish_time / 1e9):
                    d = decode_msg(m)
                    if d is not None:
                        logger.log(m.topic, d)
                n += 1
                per_topic[m.topic] = per_topic.get(m.topic, 0) + 1
                prog.update(m.publish_time / 1e9, n)
            out["loops"] += 1
            if not loop or stop.is_set():
                break
    finally:
        prog.update(msgs[min(n, len(msgs)) - 1].publish_time / 1e9 if n else t_first_s, n, final=True)
        if pubs and linger_s > 0:
            time.sleep(linger_s)  # let the transmit queues drain before the publishers go
        for p in pubs.values():
            try:
                p.undeclare()
            except Exception:  # noqa: BLE001
                pass
    out["published"] = n
    out["wall_s"] = time.monotonic() - wall_start
    return out
