"""The MCAP writer of aresim: the mcap package's ``Writer`` interface and file layout, with the message
path written by hand.

A message is one ``struct`` pack onto the chunk in progress and two integers on its channel's index;
the per-message record objects, stream calls and statistics updates of ``mcap.writer.Writer`` cost
more than the payload check that comes before them. The records that are written once (header,
schemas, channels, metadata, attachments, chunk records, the summary) are the mcap package's own
record classes. Layout, as the mcap writer makes it: schema and channel records in the chunk where
they are registered and repeated in the summary, chunk, attachment and metadata indexes, statistics,
summary offsets, CRCs on chunks, attachments and the summary.

No message-index records by default (the MCAP specification makes them optional; readers find the
messages through the chunk indexes): they are 16 uncompressed bytes a message, and ``scan.py``
counts a damaged chunk's losses from the statistics and the sequence numbers instead.
``message_indexes=True`` writes them after each chunk, as the mcap writer does.

zstd at level 1 with a minimum match of 4 bytes: on a flight's chunks smaller than level 3's
default and faster (docs/recording.md, how large a recording is).
"""
import struct
import zlib

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header,
                          Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE = struct.Struct("<BQHIQQ")   # opcode, record length, channel, sequence, log time, publish time
_MESSAGE_FIXED = 2 + 4 + 8 + 8
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, byte length of the entries
ZSTD_PARAMS = {"level": 1, "min_match": 4}


def compressor(zstd_level=None):
    """The chunks' zstd compressor: aresim's parameters, or plain ``zstd_level``."""
    if zstd_level is not None:
        return zstandard.ZstdCompressor(level=zstd_level)
    p = dict(ZSTD_PARAMS)
    return zstandard.ZstdCompressor(compression_params=zstandard.ZstdCompressionParameters.from_level(
        p.pop("level"), **p))


class McapWriter:
    """Write an MCAP file to the binary stream ``out`` (chunked, zstd). ``chunk_size``: uncompressed
    bytes after which a chunk is closed; ``zstd_level``: a plain zstd level instead of aresim's
    parameters; ``message_indexes``: write the optional message-index records."""

    def __init__(self, out, chunk_size=1 << 20, zstd_level=None, message_indexes=False):
        self._out = out
        self._chunk_size = int(chunk_size)
        self._zstd = compressor(zstd_level)
        self._message_indexes = bool(message_indexes)
        self._pos = 0
        self._buf = bytearray()     # records of the chunk in progress
        self._index = {}            # channel id -> [log time, offset, log time, offset, ...] of that chunk
        self._messages = 0          # in the chunk in progress
        self._t0 = self._t1 = 0     # its first and last log time
        self._schemas = {}
        self._channels = {}
        self._chunk_indexes = []
        self._attachment_indexes = []
        self._metadata_indexes = []
        self._counts = {}
        self._stats = Statistics(message_count=0, schema_count=0, channel_count=0, attachment_count=0,
                                 metadata_count=0, chunk_count=0, message_start_time=0, message_end_time=0,
                                 channel_message_counts={})

    def _emit(self, data):
        self._out.write(data)
        self._pos += len(data)

    def _record(self, record):
        b = RecordBuilder()
        record.write(b)
        data = b.end()
        start = self._pos
        self._emit(data)
        return start, len(data)

    def start(self, profile="", library="aresim"):
        self._emit(MAGIC)
        self._record(Header(profile=profile, library=library))

    def register_schema(self, name, encoding, data):
        sid = len(self._schemas) + 1
        self._schemas[sid] = s = Schema(id=sid, name=name, encoding=encoding, data=data)
        self._in_chunk(s)
        return sid

    def register_channel(self, topic, message_encoding, schema_id, metadata=None):
        cid = len(self._channels) + 1
        self._channels[cid] = c = Channel(id=cid, topic=topic, message_encoding=message_encoding,
                                          schema_id=schema_id, metadata=dict(metadata or {}))
        self._counts[cid] = 0
        self._in_chunk(c)
        return cid

    def _in_chunk(self, record):
        b = RecordBuilder()
        record.write(b)
        self._buf += b.end()

    def add_message(self, channel_id, log_time, data, publish_time, sequence=0):
        buf = self._buf
        idx = self._index.get(channel_id)
        if idx is None:
            if channel_id not in self._channels:
                raise KeyError(f"no channel {channel_id}")
            idx = self._index[channel_id] = []
        idx += (log_time, len(buf))
        buf += _MESSAGE.pack(Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id, sequence, log_time,
                             publish_time)
        buf += data
        if self._messages:
            if log_time < self._t0:
                self._t0 = log_time
            elif log_time > self._t1:
                self._t1 = log_time
        else:
            self._t0 = self._t1 = log_time
        self._messages += 1
        if len(buf) >= self._chunk_size:
            self.flush()

    def flush(self, records_too=False):
        """Close the chunk in progress (if it holds a message, or any record with ``records_too``) and
        write it with its indexes."""
        if not (self._messages or (records_too and self._buf)):
            return
        t0, t1 = (self._t0, self._t1) if self._messages else (0, 0)
        data = bytes(self._buf)
        chunk = Chunk(message_start_time=t0, message_end_time=t1, uncompressed_size=len(data),
                      uncompressed_crc=zlib.crc32(data), compression="zstd", data=self._zstd.compress(data))
        start, length = self._record(chunk)
        offsets = {}
        index_start = self._pos
        st = self._stats
        for cid, idx in self._index.items():
            n = len(idx)
            if self._message_indexes:
                offsets[cid] = self._pos
                self._emit(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + 8 * n, cid, 8 * n)
                           + struct.pack(f"<{n}Q", *idx))
            self._counts[cid] += n // 2
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=start, chunk_length=length,
            message_index_offsets=offsets, message_index_length=self._pos - index_start, compression="zstd",
            compressed_size=len(chunk.data), uncompressed_size=len(data)))
        if not self._messages:
            pass
        elif st.message_count == 0:
            st.message_start_time, st.message_end_time = t0, t1
        else:
            st.message_start_time = min(st.message_start_time, t0)
            st.message_end_time = max(st.message_end_time, t1)
        st.message_count += self._messages
        st.chunk_count += 1
        self._buf = bytearray()
        self._index = {}
        self._messages = 0
        self._out.flush()

    def add_metadata(self, name, data):
        self.flush()
        start, length = self._record(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=start, length=length, name=name))
        self._stats.metadata_count += 1

    def add_attachment(self, create_time, log_time, name, media_type, data):
        self.flush()
        start, length = self._record(Attachment(create_time=create_time, log_time=log_time, name=name,
                                                media_type=media_type, data=data))
        self._attachment_indexes.append(AttachmentIndex(offset=start, length=length, log_time=log_time,
                                                        create_time=create_time, data_size=len(data),
                                                        name=name, media_type=media_type))
        self._stats.attachment_count += 1

    def finish(self):
        """End the data section and write the summary and the footer (the stream stays open)."""
        self.flush(records_too=True)  # schemas or channels registered after the last message too
        self._record(DataEnd(data_section_crc=0))
        st = self._stats
        st.schema_count, st.channel_count = len(self._schemas), len(self._channels)
        st.channel_message_counts = {cid: n for cid, n in self._counts.items()}
        summary_start = self._pos
        b = RecordBuilder()
        groups = []
        for opcode, records in ((Opcode.SCHEMA, self._schemas.values()), (Opcode.CHANNEL, self._channels.values()),
                                (Opcode.STATISTICS, [st]), (Opcode.CHUNK_INDEX, self._chunk_indexes),
                                (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
                                (Opcode.METADATA_INDEX, self._metadata_indexes)):
            g = b.count
            for r in records:
                r.write(b)
            groups.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + g,
                                        group_length=b.count - g))
        offset_start = summary_start + b.count
        for g in groups:
            g.write(b)
        summary = b.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, offset_start),
                         zlib.crc32(summary))
        self._emit(summary)
        self._record(Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc))
        self._emit(MAGIC)
        self._out.flush()
