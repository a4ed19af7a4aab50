"""What the launcher says of a run's recording: complete or cut short, and per channel how many
messages are missing and where, from the recorder's sequence-number accounting (its statistics
record) and the publishers' own counts."""
import json
from pathlib import Path


def recording_report(path, published, restarted=()):
    """(lines, summary dict) for the MCAP file a run's recorder wrote.

    ``published``: {topic: messages the publisher counted}; ``restarted``: topics whose publisher was
    restarted (its count covers the last process only, so only the sequence gaps say what is missing).
    """
    from aresim.recording.reader import info
    from aresim.recording.scan import RecordingError
    path = Path(path)
    if not path.exists():
        return [f"recording {path}: no file was written"], {"path": str(path), "complete": False}
    try:
        rep = info(path)
    except RecordingError as e:
        return [f"recording {path}: {e}"], {"path": str(path), "complete": False}
    stats = {k: _json(v) for k, v in rep["metadata"].get("aresim.recorder", {}).items()}
    gaps, missed = stats.get("gaps") or {}, stats.get("missed_by_seq") or {}
    channels, lines = {}, []
    for topic in sorted(set(rep["counts"]) | set(published)):
        n = rep["counts"].get(topic, 0)
        pub = published.get(topic)
        short = pub - n if pub is not None and topic not in restarted else 0
        # the data topics (their publishers count them); status is best effort, a heartbeat
        lost = max(short, int(missed.get(topic, 0))) if pub is not None else 0
        channels[topic] = {"recorded": n, "published": pub, "missing": lost, "gaps": gaps.get(topic, [])}
        if lost > 0:
            where = ", ".join(f"{a:.2f}-{b:.2f} s ({k})" for a, b, k in gaps.get(topic, [])[:5])
            lines.append(f"  MISSING on {topic}: {lost} of {pub} messages"
                         + (f"; gaps at {where}" if where else ""))
    overflow = int(stats.get("overflow") or 0)
    if overflow:
        lines.append(f"  the recorder was too slow: {overflow} messages dropped from its full queue")
    total = sum(rep["counts"].values())
    if rep["complete"]:
        head = f"recorded {total} messages on {len(rep['counts'])} topics to {path}"
    else:
        ends = ", ".join(f"{t} {b:.2f} s" for t, (_a, b) in sorted(rep["spans"].items()))
        head = (f"recording {path} is not finished (its recorder was stopped or killed): {rep['damage']}; "
                f"{total} messages readable, the channels end at {ends}; aresim recover {path} --out "
                f"{path.with_name(path.stem + '-recovered.mcap')} writes a complete file")
    summary = {"path": str(path), "complete": bool(rep["complete"]) and not overflow
               and not any(c["missing"] for c in channels.values()),
               "finished": bool(rep["complete"]), "counts": rep["counts"], "channels": channels,
               "recorder_overflow": overflow}
    return [head] + lines, summary


def _json(v):
    try:
        return json.loads(v)
    except (TypeError, ValueError):
        return v


def recording_counts(path):
    """Messages per topic of a finished MCAP file (from its summary), or None."""
    from aresim.recording.reader import reader_of, summary_of
    try:
        with open(path, "rb") as f:
            s = summary_of(reader_of(f))
    except OSError:
        return None
    if s is None or s.statistics is None:
        return None
    return {s.channels[cid].topic: int(n) for cid, n in s.statistics.channel_message_counts.items()}
