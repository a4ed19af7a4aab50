"""Reading an MCAP file record by record, past damage: the one reader of the data section.

The MCAP project's readers stop at the first record they cannot frame or whose CRC fails, which
loses everything after one flipped byte; nothing in the ecosystem reads on from there, hence this
walker. It frames each record itself (opcode, 64-bit length), parses it with the mcap package's own
record classes, checks every chunk against its CRC (and the summary against the footer's), and
after damage resynchronises on the next record that frames, parses and is followed by another that
frames. A chunk that fails is skipped
whole (its messages cannot be trusted). How many messages, and of which channel, were lost with it:
the summary's statistics less what was read, in a complete file; else the gap in each channel's
sequence numbers across the skip (every aresim publisher numbers its messages one by one); in a
file written with message indexes, the index records that follow the skipped chunk.

``scan(path)`` yields the records of the data section in file order, chunks opened (Schema, Channel,
Message, Metadata, Attachment), after the schemas and channels that a complete file repeats in its
summary, and fills a ``ScanReport``.
"""
import mmap
import re
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, DataEnd, Footer, Header, Message,
                          MessageIndex, Metadata, Schema, Statistics)

MAGIC = b"\x89MCAP0\r\n"
_FRAME = struct.Struct("<BQ")
_PARSERS = {
    Opcode.HEADER: Header.read, Opcode.SCHEMA: Schema.read, Opcode.CHANNEL: Channel.read,
    Opcode.CHUNK: Chunk.read, Opcode.MESSAGE_INDEX: MessageIndex.read, Opcode.ATTACHMENT: Attachment.read,
    Opcode.METADATA: Metadata.read, Opcode.DATA_END: DataEnd.read, Opcode.FOOTER: Footer.read,
}
_SUMMARY_OPS = frozenset((Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX, Opcode.STATISTICS, Opcode.METADATA_INDEX,
                          Opcode.SUMMARY_OFFSET))
_KNOWN = frozenset(_PARSERS) | _SUMMARY_OPS | {Opcode.MESSAGE}
# where a read may pick up again after damage: records with enough structure to be told from noise
_RESYNC = re.compile(b"[" + bytes((Opcode.SCHEMA, Opcode.CHANNEL, Opcode.CHUNK, Opcode.MESSAGE_INDEX,
                                   Opcode.ATTACHMENT, Opcode.METADATA, Opcode.DATA_END)) + b"]")


class RecordingError(ValueError):
    """A recording that cannot be used: the message names the file and what is wrong."""


class NotMcap(RecordingError):
    """The file does not start with the MCAP magic."""


class NoMessages(RecordingError):
    """Not one message of the file is readable."""


@dataclass
class ScanReport:
    """What a scan read and what it could not."""
    size_bytes: int = 0
    messages: int = 0
    chunks: int = 0
    bad_chunks: int = 0
    bad_chunk_why: dict = field(default_factory=dict)  # why chunks were skipped -> how many
    damaged: list = field(default_factory=list)  # (offset, bytes) of every region skipped
    lost: int = 0                                 # messages of skipped chunks and regions
    lost_per_channel: dict = field(default_factory=dict)
    lost_from: str = ""                           # "statistics", "indexes" or "sequence" (what counted them)
    orphans_per_channel: dict = field(default_factory=dict)
    truncated_at: int | None = None               # offset where the data section stops, if it is cut
    data_end: bool = False                        # the writer finished the data section
    orphans: int = 0                              # messages whose channel record is not in the file
    topics: dict = field(default_factory=dict)    # channel id -> topic, as declared
    bad_attachments: list = field(default_factory=list)  # names of attachments failing their CRC, left out
    schemas: set = field(default_factory=set)     # schema ids declared
    attachments: list = field(default_factory=list)  # names of the attachments read
    indexed_attachments: list = field(default_factory=list)  # names the summary's attachment index lists
    trailing_bytes: int = 0                       # bytes after the file's end (its footer and closing magic)
    bad_chunk_at: list = field(default_factory=list)  # (offset, why) of every chunk skipped
    # the summary section: "whole", "missing" (no footer, or a footer pointing at none), "failing its
    # CRC" or "not parsing"; "" before a scan
    summary: str = ""

    @property
    def summary_damaged(self):
        """The footer points at a summary that is not the one written: nothing in it is used."""
        return self.summary in ("failing its CRC", "not parsing")

    @property
    def cut_short(self):
        """The file ends before its writer finished it: in the data section, or before its summary."""
        return self.truncated_at is not None or self.summary == "missing"

    @property
    def lost_attachments(self):
        """Attachments the summary lists that the read did not find (in a skipped region)."""
        return [a for a in self.indexed_attachments if a not in self.attachments and a not in self.bad_attachments]

    @property
    def intact(self):
        return (not self.damaged and not self.bad_chunks and not self.bad_attachments and self.truncated_at is None
                and self.data_end and not self.trailing_bytes and not self.lost_attachments
                and not self.summary_damaged)

    def first_damage(self):
        """The first chunk or region skipped, in one clause ("the chunk at byte 398,112 failing the
        CRC"), or None where none was."""
        found = [(off, f"the chunk at byte {off:,} {why}") for off, why in self.bad_chunk_at]
        found += [(off, f"{length:,} unreadable bytes at byte {off:,}") for off, length in self.damaged]
        return min(found)[1] if found else None

    def describe(self):
        """One clause: "intact", "every message intact, the summary missing" (a file cut after its data
        section: every message whole, ``intact`` holds), or what was skipped and lost."""
        if self.intact:
            return "every message intact, the summary missing" if self.summary == "missing" else "intact"
        parts = []
        if self.bad_chunks:
            why = ", ".join(f"{k} {w}" for w, k in sorted(self.bad_chunk_why.items()))
            parts.append(f"{self.bad_chunks} chunk{'s' if self.bad_chunks != 1 else ''} skipped ({why})")
        if self.damaged:
            parts.append(f"{len(self.damaged)} unreadable region{'s' if len(self.damaged) != 1 else ''} "
                         f"({sum(b for _, b in self.damaged):,} bytes) skipped")
        if self.lost:
            per = ", ".join(f"{self.topics.get(c, f'channel {c}')} {k}" for c, k in sorted(self.lost_per_channel.items()))
            # a floor: by sequence numbers, a channel with no message after the skip is not counted; by
            # message indexes, an unframed region may have taken indexes with it
            floor = self.lost_from == "sequence" or (self.lost_from == "indexes" and self.damaged)
            parts.append(f"{'at least ' if floor else ''}{self.lost:,} messages lost ({per})")
        elif self.damaged and self.lost_from == "statistics":
            parts.append("no message lost (the summary's statistics)")
        elif self.damaged:
            parts.append("the number of messages lost is unknown")
        if self.orphans:
            parts.append(f"{self.orphans:,} messages of undeclared channels dropped")
        if self.bad_attachments:
            names = ", ".join(repr(a) for a in self.bad_attachments)
            parts.append(f"attachment{'s' if len(self.bad_attachments) != 1 else ''} {names} failing the CRC left out")
        if self.lost_attachments:
            names = ", ".join(repr(a) for a in self.lost_attachments)
            parts.append(f"attachment{'s' if len(self.lost_attachments) != 1 else ''} {names} lost in the damage")
        if self.summary_damaged:  # its statistics and indexes not believed: everything counted from the chunks
            parts.append(f"the summary {self.summary}, ignored")
        if self.trailing_bytes:
            parts.append(f"{self.trailing_bytes:,} bytes after the end of the file ignored")
        if self.truncated_at is not None and self.size_bytes <= len(MAGIC):
            parts.append(f"only {self.size_bytes} byte{'s' if self.size_bytes != 1 else ''}: the start of an MCAP "
                         f"file, cut before its first record")
        elif self.truncated_at is not None and self.truncated_at >= self.size_bytes:
            parts.append("no end-of-data record after the last one (the writer did not finish)")
        elif self.truncated_at is not None:
            parts.append(f"cut short at byte {self.truncated_at:,} of {self.size_bytes:,}")
        elif not self.data_end:
            parts.append("no end-of-data record")
        return "; ".join(parts)


def _parse(buf, pos, n):
    """(record, end) of a record framed at pos, or None when it does not frame or parse."""
    if pos + 9 > n:
        return None
    op, length = _FRAME.unpack_from(buf, pos)
    end = pos + 9 + length
    if op not in _KNOWN or end > n:
        return None
    if op in _SUMMARY_OPS:
        return (op, None), end
    content = buf[pos + 9:end]
    try:
        stream = ReadDataStream(BytesIO(content))
        rec = Message.read(stream, length) if op == Opcode.MESSAGE else _PARSERS[op](stream)
        if stream.count > length:
            return None
        if op == Opcode.MESSAGE_INDEX and stream.count != length:
            return None
    except Exception:  # noqa: BLE001  (EndOfFile, UnicodeDecodeError, struct.error): not a record
        return None
    return (op, rec), end


def _crc_holds(buf, start, end):
    """Whether an attachment record's CRC (its last 4 bytes, over the fields before it; 0 = none)
    matches."""
    stored = int.from_bytes(buf[end - 4:end], "little")
    return stored == 0 or stored == zlib.crc32(buf[start + 9:end - 4])


# records whose content is checked (a chunk's and an attachment's CRC) or whose parse ignores what follows
# its fields: one of them followed by a record the end of the file cuts is whole, and the cut is after it
_CHECKED_OPS = frozenset((Opcode.CHUNK, Opcode.ATTACHMENT, Opcode.METADATA, Opcode.SCHEMA, Opcode.CHANNEL,
                          Opcode.HEADER))


def _cut_at(buf, pos, n):
    """A record of a known opcode starts at pos and the file ends inside it (a file cut short there)."""
    if pos + 9 > n:
        return True
    op, length = _FRAME.unpack_from(buf, pos)
    return op in _KNOWN and pos + 9 + length > n


def _frames(buf, pos, n):
    """A record frames at pos: a known opcode and a length that stays inside the file."""
    if pos + 9 > n:
        return False
    op, length = _FRAME.unpack_from(buf, pos)
    return op in _KNOWN and pos + 9 + length <= n


def _open_chunk(chunk):
    """(the records inside a chunk, None), or (None, why it cannot be read: its CRC, its compression,
    or a record inside that does not frame or parse)."""
    try:
        if chunk.compression == "zstd":
            import zstandard
            data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4":
            import lz4.frame
            data = lz4.frame.decompress(chunk.data)
        elif chunk.compression == "":
            data = chunk.data
        else:
            return None, f"compressed with {chunk.compression!r}, which this reader does not know"
    except Exception:  # noqa: BLE001  corrupt compressed data
        return None, "not decompressing"
    if len(data) != chunk.uncompressed_size:
        return None, "not decompressing to its size"
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:  # 0: no CRC written
        return None, "failing the CRC"
    out, pos, n = [], 0, len(data)
    while pos < n:
        if pos + 9 > n:
            return None, "holding a record that does not frame"
        op, length = _FRAME.unpack_from(data, pos)
        end = pos + 9 + length
        if end > n:
            return None, "holding a record that does not frame"
        stream = ReadDataStream(BytesIO(data[pos + 9:end]))
        try:
            if op == Opcode.MESSAGE:
                out.append(Message.read(stream, length))
            elif op == Opcode.CHANNEL:
                out.append(Channel.read(stream))
            elif op == Opcode.SCHEMA:
                out.append(Schema.read(stream))
        except Exception:  # noqa: BLE001
            return None, "holding a record that does not parse"
        pos = end
    return out, None


def _good(buf, pos, n):
    """A record at pos that frames and parses, is not a bad chunk, and is followed by one that frames
    (or by the end of the file): a safe place to pick the read up again."""
    got = _parse(buf, pos, n)
    if got is None:
        return None
    (op, rec), end = got
    if op == Opcode.CHUNK and _open_chunk(rec)[0] is None:
        return None
    if op == Opcode.DATA_END:
        nxt = _parse(buf, end, n)
        return got if nxt is not None and nxt[0][0] == Opcode.FOOTER else None
    if end < n and _parse(buf, end, n) is None:
        return None
    return got


def _resync(buf, pos, n):
    for m in _RESYNC.finditer(buf, pos):
        got = _good(buf, m.start(), n)
        if got is not None:
            return m.start(), got
    return None, None


def scan(path, report=None):
    """Yield the data section's records (chunks opened) of the MCAP file at ``path``; damage is skipped
    and described in ``report`` (a ScanReport). Raises NotMcap for a file without the magic."""
    report = ScanReport() if report is None else report
    with open(path, "rb") as f:
        size = f.seek(0, 2)
        report.size_bytes = size
        if size < len(MAGIC):
            f.seek(0)
            head = f.read()
            if MAGIC.startswith(head) and head:
                report.truncated_at = size
                report.summary = "missing"
                return
            raise NotMcap(f"{path} is not an MCAP file ({'empty' if not head else 'bad magic'})")
        buf = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    try:
        if buf[:8] != MAGIC:
            raise NotMcap(f"{path} is not an MCAP file (bad magic)")
        stats = None
        for rec in _summary_declarations(buf, size, report):
            if isinstance(rec, Statistics):
                stats = rec
            elif isinstance(rec, AttachmentIndex):
                report.indexed_attachments.append(rec.name)
            else:
                yield from _take(rec, report)
        yield from _count_losses(_walk(buf, size, report), report, stats)
    finally:
        buf.close()


def _footer(buf, n):
    """(the footer record, its offset) of a file that ends with one and the closing magic, else
    (None, None)."""
    fpos = n - len(MAGIC) - 29  # the footer record: opcode, length, 20 bytes of content
    if fpos < len(MAGIC) or buf[n - len(MAGIC):n] != MAGIC:
        return None, None
    got = _parse(buf, fpos, n - len(MAGIC))
    if got is None or got[0][0] != Opcode.FOOTER:
        return None, None
    return got[0][1], fpos


def summary_state(buf, n):
    """(state, footer, footer offset) of the summary section of the MCAP bytes ``buf`` (``n`` long):
    state "whole", "missing" (no footer, or one that points at no summary) or "failing its CRC"
    (the footer's summary_crc, over the summary and the footer's fields before it; 0 = none
    written). The summary is the file's own account of itself (statistics, indexes): one that
    does not check is not believed."""
    footer, fpos = _footer(buf, n)
    if footer is None or not len(MAGIC) < footer.summary_start < fpos:
        return "missing", footer, fpos
    if footer.summary_crc and zlib.crc32(buf[footer.summary_start:fpos + 9 + 16]) != footer.summary_crc:
        return "failing its CRC", footer, fpos
    return "whole", footer, fpos


def summary_fails_in(f):
    """Whether the open MCAP file ``f`` ends with a summary that fails its CRC (its position is kept)."""
    pos = f.tell()
    try:
        size = f.seek(0, 2)
        if size < len(MAGIC) + 29:
            return False
        try:
            buf = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except (AttributeError, OSError, ValueError):  # not a file on disk (BytesIO): read it
            f.seek(0)
            buf = f.read()
        try:
            return summary_state(buf, size)[0] == "failing its CRC"
        finally:
            if isinstance(buf, mmap.mmap):
                buf.close()
    finally:
        f.seek(pos)


def _summary_declarations(buf, n, report):
    """The schemas and channels that a complete file repeats in its summary section (found from the
    footer): with them, a channel whose declaring chunk is damaged still has its other messages read.
    Sets ``report.summary``; a summary that fails its CRC or does not parse gives nothing."""
    state, footer, fpos = summary_state(buf, n)
    report.summary = state
    if state != "whole":
        return []
    pos = footer.summary_start
    out = []
    while pos < fpos:
        got = _parse(buf, pos, fpos)
        if got is None:
            report.summary = "not parsing"
            return []
        (op, rec), end = got
        if op in (Opcode.SCHEMA, Opcode.CHANNEL):
            out.append(rec)
        elif op in (Opcode.STATISTICS, Opcode.ATTACHMENT_INDEX):
            cls = Statistics if op == Opcode.STATISTICS else AttachmentIndex
            try:
                out.append(cls.read(ReadDataStream(BytesIO(buf[pos + 9:end]))))
            except Exception:  # noqa: BLE001
                report.summary = "not parsing"
                return []
        pos = end
    return out


class _Skip:
    """Marks a skipped chunk or region in the walk's stream of records (never yielded by ``scan``)."""


_SKIP = _Skip()


def _count_losses(records, report, stats):
    """Pass the walk's records through, counting the messages the skips took (``report.lost``)."""
    indexed = {}         # channel -> lost, from message-index records after skipped chunks
    by_seq = {}          # channel -> lost, from the sequence gaps across skips
    read = {}            # channel -> messages read
    last = {}            # channel -> sequence of the last message read
    pending = {}         # channel -> sequence of its last message before a skip not yet closed
    skipped = False
    for rec in records:
        if rec is _SKIP:
            skipped = True
            pending.update((c, q) for c, q in last.items() if c not in pending)
            continue
        if isinstance(rec, MessageIndex):
            indexed[rec.channel_id] = indexed.get(rec.channel_id, 0) + len(rec.records)
            continue
        if isinstance(rec, Message):
            c = rec.channel_id
            read[c] = read.get(c, 0) + 1
            before = pending.pop(c, None)
            if before is not None and rec.sequence > before + 1:
                by_seq[c] = by_seq.get(c, 0) + rec.sequence - before - 1
            last[c] = rec.sequence
        yield rec
    if not skipped and report.truncated_at is None:
        return
    lost = None
    if stats is not None and report.truncated_at is None:
        gone = {c: n - read.get(c, 0) - report.orphans_per_channel.get(c, 0)
                for c, n in stats.channel_message_counts.items()}
        lost = {c: k for c, k in gone.items() if k > 0}
        report.lost_from = "statistics"
    elif indexed:
        lost = indexed
        report.lost_from = "indexes"
    else:
        lost = by_seq
        report.lost_from = "sequence"
    report.lost_per_channel = lost
    report.lost = sum(lost.values())


def _walk(buf, n, report):
    pos = len(MAGIC)
    lost_after = False  # message indexes that follow now belong to a chunk that was skipped
    while pos < n:
        got = _parse(buf, pos, n)
        if got is not None and got[0][0] == Opcode.CHUNK:
            inner, why = _open_chunk(got[0][1])
            if inner is None:
                report.bad_chunks += 1
                report.bad_chunk_why[why] = report.bad_chunk_why.get(why, 0) + 1
                report.bad_chunk_at.append((pos, why))
                lost_after = True
                yield _SKIP
                pos = got[1]
                continue
        elif got is None or (got[1] < n and not _frames(buf, got[1], n) and got[0][0] != Opcode.FOOTER
                             and not (got[0][0] in _CHECKED_OPS and _cut_at(buf, got[1], n))):
            # the record here does not frame (or the next does not, so its length is suspect)
            j, got = _resync(buf, pos + 1, n)
            if j is None:
                report.truncated_at = pos
                return
            report.damaged.append((pos, j - pos))
            lost_after = True
            yield _SKIP
            pos = j
            continue
        (op, rec), end = got
        start, pos = pos, end
        if op == Opcode.ATTACHMENT and not _crc_holds(buf, start, end):
            report.bad_attachments.append(rec.name)  # a vehicle file we would fly or show as it is not
            continue
        if op == Opcode.ATTACHMENT:
            report.attachments.append(rec.name)
        if op == Opcode.CHUNK:
            report.chunks += 1
            lost_after = False
            for r in inner:
                yield from _take(r, report)
        elif op == Opcode.MESSAGE_INDEX:
            if lost_after:
                yield rec
        elif op == Opcode.DATA_END:
            report.data_end = True
            report.trailing_bytes = _after_footer(buf, pos, n)
            return
        elif op == Opcode.FOOTER:
            return
        elif op == Opcode.MESSAGE:
            lost_after = False
            yield from _take(rec, report)
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA, Opcode.ATTACHMENT):
            yield from _take(rec, report)
    report.truncated_at = n if not report.data_end else None


def _after_footer(buf, pos, n):
    """How many bytes follow the footer's closing magic, the summary read from ``pos`` (after the
    end-of-data record); 0 where the summary or footer does not frame (the file is cut there,
    which the summary's own check says)."""
    while pos < n:
        got = _parse(buf, pos, n)
        if got is None:
            return 0
        (op, _rec), end = got
        if op == Opcode.FOOTER:
            return n - end - len(MAGIC) if buf[end:end + len(MAGIC)] == MAGIC else 0
        pos = end
    return 0


def _take(rec, report):
    if isinstance(rec, Message):
        if rec.channel_id not in report.topics:
            report.orphans += 1
            report.orphans_per_channel[rec.channel_id] = report.orphans_per_channel.get(rec.channel_id, 0) + 1
            return
        report.messages += 1
    elif isinstance(rec, Schema):
        report.schemas.add(rec.id)
    elif isinstance(rec, Channel):
        if rec.schema_id and rec.schema_id not in report.schemas:
            return  # its schema was lost: its messages cannot be decoded, they count as orphans
        report.topics[rec.id] = rec.topic
    yield rec
