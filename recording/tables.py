"""Read an MCAP recording into per-topic column arrays (decoded with the contract's codec)."""
import numpy as np

from aresim.messages.types import MessageError, decode, type_for_key

from .reader import read_messages


def read_topics(path, topics=None, report=None):
    """{topic: {field: np.ndarray}} for every aresim channel (or the given topics), in log order,
    read past damage (``report``: a ScanReport of what was read and skipped)."""
    rows = {}
    foreign = {}  # topic -> (encoding, schema) of a channel on a contract topic that is not the contract's
    for m in read_messages(path, topics=topics, order="log", report=report):
        mt = type_for_key(m.topic)
        if mt is None:
            continue
        if m.message_encoding != "protobuf" or m.schema_name != mt.name:
            foreign[m.topic] = (m.message_encoding, m.schema_name)
            continue
        rows.setdefault(m.topic, []).append(decode(mt, m.data, m.topic))
    for topic, (encoding, schema) in foreign.items():
        if topic not in rows:
            raise MessageError(f"{topic}: its channel holds {encoding} messages of schema {schema!r}, not the "
                               f"contract's protobuf {type_for_key(topic).name}")
    out = {}
    for topic, msgs in rows.items():
        cols = {}
        for name in msgs[0]:
            vals = [m[name] for m in msgs]
            cols[name] = np.array(vals) if not isinstance(vals[0], str) else np.array(vals, dtype=object)
        out[topic] = cols
    return out
