"""Read an MCAP recording into per-topic column arrays (decoded from each channel's JSON)."""
import json

import numpy as np
from mcap.reader import make_reader


def read_topics(path, topics=None):
    """{topic: {field: np.ndarray}} for every JSON channel (or the given topics), in log order."""
    rows = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for _schema, channel, message in reader.iter_messages(topics=topics):
            rows.setdefault(channel.topic, []).append(json.loads(message.data))
    out = {}
    for topic, msgs in rows.items():
        cols = {}
        for name in msgs[0]:
            vals = [m[name] for m in msgs]
            cols[name] = np.array(vals) if not isinstance(vals[0], str) else np.array(vals, dtype=object)
        out[topic] = cols
    return out
