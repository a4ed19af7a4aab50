"""Recover an MCAP file cut short (recorder killed, disk full, power lost): keep every record up to
the first torn or corrupt one and write a complete, indexed file.

A file the recorder wrote has its header, run metadata and attachments first, then chunks of about
0.05 s each, every new channel's first chunk at once; so what survives a SIGKILL is all but the chunk
in progress. Chunks are checked against their CRC; the first bad one ends the recovery (what follows
a torn record cannot be framed). Schemas, channels, messages (bytes, log and publish times, sequence),
metadata and attachments are copied as they were; a metadata record ``aresim.recovery`` says what
was done.
"""
import json
from pathlib import Path

from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from .reader import iter_records


def recover(src, dst, chunk_size=1 << 20):
    """Write the recoverable content of ``src`` to ``dst``; returns a report dict."""
    src, dst = str(src), str(dst)
    if Path(src).resolve() == Path(dst).resolve():
        raise ValueError("recover needs an output file different from its input")
    report = {"source": src, "truncated": False, "chunks": 0, "bad_chunks": 0, "messages": 0, "orphans": 0,
              "per_topic": {}, "metadata": 0, "attachments": 0}
    schemas, channels = {}, {}       # source id -> record
    out_schema, out_channel = {}, {}  # source id -> output id
    with open(dst, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start(profile="", library="aresim recover")

        def channel_id(cid):
            if cid in out_channel:
                return out_channel[cid]
            ch = channels.get(cid)
            if ch is None:
                return None
            sid = 0
            if ch.schema_id:
                if ch.schema_id not in out_schema:
                    sc = schemas.get(ch.schema_id)
                    if sc is None:
                        return None
                    out_schema[ch.schema_id] = w.register_schema(sc.name, sc.encoding, sc.data)
                sid = out_schema[ch.schema_id]
            out_channel[cid] = w.register_channel(ch.topic, ch.message_encoding, sid, dict(ch.metadata))
            return out_channel[cid]

        def take(rec):
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                cid = channel_id(rec.channel_id)
                if cid is None:
                    report["orphans"] += 1
                    return
                w.add_message(cid, rec.log_time, rec.data, rec.publish_time, rec.sequence)
                report["messages"] += 1
                topic = channels[rec.channel_id].topic
                report["per_topic"][topic] = report["per_topic"].get(topic, 0) + 1
            elif isinstance(rec, Metadata):
                w.add_metadata(rec.name, dict(rec.metadata))
                report["metadata"] += 1
            elif isinstance(rec, Attachment):
                w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
                report["attachments"] += 1

        scan = {}
        for rec in iter_records(src, scan):
            if isinstance(rec, Chunk):
                try:
                    inner = breakup_chunk(rec, validate_crc=True)
                except Exception:  # noqa: BLE001  bad CRC or undecompressable: stop here
                    report["bad_chunks"] += 1
                    report["truncated"] = True
                    break
                report["chunks"] += 1
                for r in inner:
                    take(r)
            else:
                take(rec)
        if scan.get("truncated"):
            report["truncated"] = True
            report["error"] = scan.get("error", "")
        report["source_bytes"] = Path(src).stat().st_size
        w.add_metadata("aresim.recovery", {k: (v if isinstance(v, str) else json.dumps(v))
                                          for k, v in report.items()})
        w.finish()
    return report
