"""Recover an MCAP file cut short or damaged (recorder killed, disk full, power lost, flipped bits):
keep every readable record and write a complete, indexed file.

A file the recorder wrote has its header, run metadata and attachments first, then chunks of about
0.05 s each, every new channel's first chunk at once; so what survives a SIGKILL is all but the chunk
in progress. The source is read with ``scan``: a chunk failing its CRC, or a region that does not
frame, is skipped and the read goes on with the next readable record. Schemas, channels, messages
(bytes, log and publish times, sequence), metadata and attachments are copied as they were; a
metadata record ``aresim.recovery`` says what was kept and what was lost.
"""
import json
import os
from pathlib import Path

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from .scan import NoMessages, ScanReport, scan


def recover(src, dst, chunk_size=1 << 20):
    """Write the recoverable content of ``src`` to ``dst``; returns a report dict.

    The output appears only once it is complete (written beside it, then renamed). Raises
    ``NoMessages`` when nothing is readable, and writes nothing then.
    """
    src, dst = Path(src), Path(dst)
    if src.resolve() == dst.resolve():
        raise ValueError("recover needs an output file different from its input")
    sr = ScanReport()
    records = list(scan(src, sr))
    if not sr.messages:
        raise NoMessages(f"{src}: no readable message ({sr.describe()}): nothing to recover")
    report = {"source": str(src), "source_bytes": sr.size_bytes, "messages": sr.messages,
              "chunks": sr.chunks, "bad_chunks": sr.bad_chunks, "lost": sr.lost,
              "lost_per_topic": {sr.topics.get(c, str(c)): k for c, k in sr.lost_per_channel.items()},
              "damaged_bytes": sum(b for _, b in sr.damaged), "orphans": sr.orphans,
              "truncated": sr.cut_short, "damage": sr.describe(),
              "per_topic": {}, "metadata": 0, "attachments": 0}
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(dst.name + ".part")
    try:
        with open(tmp, "wb") as f:
            _write(f, records, report, chunk_size)
        os.replace(tmp, dst)
    finally:
        tmp.unlink(missing_ok=True)
    return report


def _write(f, records, report, chunk_size):
    w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
    w.start(profile="", library="aresim recover")
    schemas, channels = {}, {}       # source id -> record
    out_schema, out_channel = {}, {}  # source id -> output id

    def channel_id(cid):
        if cid not in out_channel:
            ch = channels[cid]
            sid = 0
            if ch.schema_id:
                if ch.schema_id not in out_schema:
                    sc = schemas[ch.schema_id]
                    out_schema[ch.schema_id] = w.register_schema(sc.name, sc.encoding, sc.data)
                sid = out_schema[ch.schema_id]
            out_channel[cid] = w.register_channel(ch.topic, ch.message_encoding, sid, dict(ch.metadata))
        return out_channel[cid]

    per_topic = report["per_topic"]
    for rec in records:
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        elif isinstance(rec, Message):
            w.add_message(channel_id(rec.channel_id), rec.log_time, rec.data, rec.publish_time, rec.sequence)
            topic = channels[rec.channel_id].topic
            per_topic[topic] = per_topic.get(topic, 0) + 1
        elif isinstance(rec, Metadata):
            w.add_metadata(rec.name, dict(rec.metadata))
            report["metadata"] += 1
        elif isinstance(rec, Attachment):
            w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
            report["attachments"] += 1
    w.add_metadata("aresim.recovery", {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in report.items()})
    w.finish()
