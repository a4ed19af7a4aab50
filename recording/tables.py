"""Read an MCAP recording into per-topic column arrays (decoded with the contract's codec)."""
import numpy as np
from mcap.reader import make_reader

from aresim.messages.types import decode, type_for_key


def read_topics(path, topics=None):
    """{topic: {field: np.ndarray}} for every aresim channel (or the given topics), in log order."""
    rows = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for _schema, channel, message in reader.iter_messages(topics=topics):
            mt = type_for_key(channel.topic)
            if mt is not None:
                rows.setdefault(channel.topic, []).append(decode(mt, message.data, channel.topic))
    out = {}
    for topic, msgs in rows.items():
        cols = {}
        for name in msgs[0]:
            vals = [m[name] for m in msgs]
            cols[name] = np.array(vals) if not isinstance(vals[0], str) else np.array(vals, dtype=object)
        out[topic] = cols
    return out
