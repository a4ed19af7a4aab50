"""Reading aresim MCAP files: messages with their schemas, in file or time order, from complete files
and from files cut short by a crash (no summary, a torn last chunk).

Also the small helpers shared by the recorder, replay and viewer: Zenoh-style key matching.
"""
import re
from typing import NamedTuple

from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Message, Metadata, Schema

from .scan import ScanReport, scan, summary_fails_in


class Recorded(NamedTuple):
    """One recorded message: bytes exactly as written, with its channel's schema."""
    topic: str
    data: bytes
    log_time: int       # ns: sim time (in process, lockstep) or receive time (realtime)
    publish_time: int   # ns, sim time
    sequence: int
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str

    def decode(self):
        """The message as a dict (the contract's codec; raises MessageError naming topic and field)."""
        from aresim.messages.types import MessageError, decode, type_for_key
        mt = type_for_key(self.topic)
        if mt is None:
            raise MessageError(f"{self.topic}: not an aresim topic")
        return decode(mt, self.data, self.topic)


# --- keys -------------------------------------------------------------------------------------------

def key_matches(pattern, key):
    """True when a concrete key (``ares/vehicle/state``) is matched by a Zenoh key expression:
    ``*`` stands for one chunk, ``**`` for any number of chunks (zero included); ``$*`` inside a
    chunk for any characters of that chunk."""
    return _match(pattern.split("/"), key.split("/"))


def _match(p, k):
    if not p:
        return not k
    head = p[0]
    if head == "**":
        return any(_match(p[1:], k[i:]) for i in range(len(k) + 1))
    if not k:
        return False
    if head == "*" or head == k[0] or ("$*" in head and re.fullmatch(
            ".*".join(re.escape(s) for s in head.split("$*")), k[0])):
        return _match(p[1:], k[1:])
    return False


def matches_any(patterns, key):
    return patterns is None or any(key_matches(p, key) for p in patterns)


def sim_time_ns(t_s):
    """Publish time of a message of sim time t_s, as every aresim MCAP writer stores it."""
    return round(t_s * 1e9)


# --- reading -----------------------------------------------------------------------------------------

def summary_of(reader):
    """The summary of an open MCAP reader (``reader_of``), or None: a torn or damaged file has none
    (and may fail anywhere in the footer parse), neither has a file with no reader, and one that
    fails its CRC is not the summary written (its statistics and indexes would be believed)."""
    if reader is None:
        return None
    try:
        summary = reader.get_summary()
    except Exception:  # noqa: BLE001  McapError, or whatever a damaged footer raises
        return None
    # the mcap package reads the summary without checking its CRC; its seeking reader keeps the file
    stream = getattr(reader, "_stream", None)
    if summary is not None and stream is not None and summary_fails_in(stream):
        return None
    return summary


def reader_of(f):
    """An MCAP reader of the binary file ``f``, or None where even its header does not parse (a
    file shorter than the magic and header record, say)."""
    try:
        return make_reader(f)
    except Exception:  # noqa: BLE001  McapError, struct.error, ...: not a file to read
        return None


def has_summary(path):
    with open(path, "rb") as f:
        return summary_of(reader_of(f)) is not None


def read_messages(path, topics=None, start_ns=None, end_ns=None, order="file", report=None):
    """Yield Recorded messages. ``topics``: key expressions (None = all); ``start_ns``/``end_ns``
    bound the publish (sim) time, inclusive. ``order``: "file" (as written: receive order),
    "log" (log time) or "publish" (sim time, stable). ``report``: a ``scan.ScanReport`` that says
    what was read and what was skipped (damage, a torn end)."""
    def keep(msg):
        return ((start_ns is None or msg.publish_time >= start_ns)
                and (end_ns is None or msg.publish_time <= end_ns)
                and matches_any(topics, msg.topic))

    if order not in ("file", "log", "publish"):
        raise ValueError(f"order must be file, log or publish, not {order!r}")
    if order == "file":
        for msg in _stream(path, report):
            if keep(msg):
                yield msg
        return
    msgs = [m for m in _stream(path, report) if keep(m)]
    key = (lambda m: m.log_time) if order == "log" else (lambda m: m.publish_time)
    msgs.sort(key=key)
    yield from msgs


def _stream(path, report=None):
    """Messages in file order, read past damage (``scan``)."""
    schemas, channels = {}, {}
    for rec in scan(path, report):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        elif isinstance(rec, Message):
            ch = channels[rec.channel_id]
            sc = schemas.get(ch.schema_id)
            yield Recorded(ch.topic, rec.data, rec.log_time, rec.publish_time, rec.sequence,
                           sc.name if sc else "", sc.encoding if sc else "", sc.data if sc else b"",
                           ch.message_encoding)


def iter_records(path, report=None):
    """Every record of the data section in file order (schemas, channels, messages, metadata,
    attachments), read past damage (``scan``). Used by recovery."""
    yield from scan(path, report)


def info(path):
    """Channels, message counts, sim-time span, metadata and attachments of a recording (complete or
    not, read past damage): a dict; ``scan`` is the ScanReport and ``damage`` its description."""
    report = ScanReport()
    counts, first, last = {}, None, None
    schemas, encodings, spans = {}, {}, {}
    metadata, attachments = {}, []
    sc, ch = {}, {}
    for rec in scan(path, report):
        if isinstance(rec, Message):
            c = ch[rec.channel_id]
            counts[c.topic] = counts.get(c.topic, 0) + 1
            schemas[c.topic] = sc[c.schema_id].name if c.schema_id in sc else ""
            encodings[c.topic] = c.message_encoding
            t = rec.publish_time / 1e9
            a, b = spans.get(c.topic, (t, t))
            spans[c.topic] = (min(a, t), max(b, t))
            first = rec.publish_time if first is None else min(first, rec.publish_time)
            last = rec.publish_time if last is None else max(last, rec.publish_time)
        elif isinstance(rec, Schema):
            sc[rec.id] = rec
        elif isinstance(rec, Channel):
            ch[rec.id] = rec
        elif isinstance(rec, Metadata):
            metadata[rec.name] = dict(rec.metadata)
        elif isinstance(rec, Attachment):
            attachments.append((rec.name, len(rec.data)))
    # complete: the summary the scan found at the file's end and checked (its CRC), as has_summary
    return {"path": str(path), "complete": report.summary == "whole", "counts": counts, "schemas": schemas,
            "encodings": encodings, "spans": spans,
            "messages": sum(counts.values()), "t_first_s": None if first is None else first / 1e9,
            "t_last_s": None if last is None else last / 1e9, "metadata": metadata,
            "attachments": attachments, "truncated": report.cut_short, "scan": report,
            "damage": report.describe()}


__all__ = ["Recorded", "key_matches", "matches_any", "sim_time_ns", "has_summary",
           "read_messages", "iter_records", "info"]
