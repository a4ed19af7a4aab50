"""Every message of aresim, built from the contract ``messages/aresim.proto``: its Zenoh key, its fields
with units (read from the .proto's field options), the one codec and the one validator.

Encoding: Protocol Buffers (proto3). A double travels as its 8 IEEE bytes, so a decoded float is
bit-identical to the encoded one; the MCAP schema of a channel is the .proto's FileDescriptorSet, so
Foxglove and the MCAP tools decode every recording. Every message carries ``t_s`` (sim time),
``frame`` (the frame index k, t_s = k dt), ``seq`` (per-publisher sequence number) and ``stamp_ns``
(wall-clock publish time, integer ns since the epoch).

The validator adds what the wire format leaves open, at publish and at receipt alike: every field
present, repeated fields of their declared length (or empty, for a field of equipment the vehicle
may not carry: ``Field.fitted``), every number finite, strings short. A violation is
a ``MessageError`` naming the topic and the field.
"""
import re
import struct
from dataclasses import dataclass

from google.protobuf import descriptor_pb2
from google.protobuf.message import DecodeError

from . import aresim_pb2 as pb

HEADER_NAMES = ("t_s", "frame", "seq", "stamp_ns")
MAX_PAYLOAD = 65536
MAX_STRING = 64
_KIND = {"double": "f64", "int64": "i64", "string": "str"}
_TYPE_NAME = {1: "double", 3: "int64", 9: "string"}


class MessageError(ValueError):
    """A payload or a message that does not meet the contract; the text names topic and field."""


@dataclass(frozen=True)
class Field:
    name: str
    kind: str    # "f64", "i64", "str" or "f64[N]"
    unit: str
    doc: str
    count: int   # elements of a repeated field, 0 for a scalar
    fitted: str = ""  # the equipment that fills it: the field is empty when the vehicle lacks it


@dataclass(frozen=True)
class MessageType:
    """One message of the contract and the Zenoh key it travels on."""
    name: str          # full protobuf name, the MCAP schema name: "aresim.VehicleState"
    key: str
    cls: type
    fields: tuple      # Field, header included, in field-number order
    description: str

    @property
    def body(self):
        """The fields after the header."""
        return self.fields[len(HEADER_NAMES):]

    @property
    def all_fields(self):
        """(name, kind, unit, description) of every field: the one-row-per-field table of the docs."""
        return tuple((f.name, f.kind, f.unit, f.doc) for f in self.fields)


def _message_type(proto_name, key):
    cls = getattr(pb, proto_name)
    desc = cls.DESCRIPTOR
    fields = []
    for fd in sorted(desc.fields, key=lambda f: f.number):
        opts = fd.GetOptions()
        count = opts.Extensions[pb.count]
        base = _KIND[_TYPE_NAME[fd.type]]
        repeated = fd.is_repeated
        if repeated != (count > 0):
            raise RuntimeError(f"aresim.proto: {desc.name}.{fd.name}: a repeated field needs (aresim.count)")
        fitted = opts.Extensions[pb.fitted]
        if fitted and not repeated:
            raise RuntimeError(f"aresim.proto: {desc.name}.{fd.name}: (aresim.fitted) is for repeated fields")
        fields.append(Field(fd.name, f"{base}[{count}]" if repeated else base, opts.Extensions[pb.unit],
                            opts.Extensions[pb.doc], count, fitted))
    if tuple(f.name for f in fields[:4]) != HEADER_NAMES:
        raise RuntimeError(f"aresim.proto: {desc.name} must start with the header {HEADER_NAMES}")
    return MessageType(desc.full_name, key, cls, tuple(fields), desc.GetOptions().Extensions[pb.summary])


def descriptor_set(file_descriptor):
    """A .proto file and what it imports, dependencies first, as a serialized FileDescriptorSet: the
    form an MCAP protobuf schema takes, and what Foxglove's decoder expects."""
    fds = descriptor_pb2.FileDescriptorSet()
    seen = set()

    def add(fd):
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            add(dep)
        fds.file.add().ParseFromString(fd.serialized_pb)
    add(file_descriptor)
    return fds.SerializeToString()


def file_descriptor_set():
    """The contract (aresim.proto) as the MCAP schema of every aresim channel: its messages with their
    field options, without the declarations of the options (``unit``, ``count``, ``doc``) and so
    without google/protobuf/descriptor.proto, which they extend. A decoder needs neither; the
    options' values stay in each field's options as their bytes (field numbers 50001-50011, which
    aresim.proto names). descriptor.proto would be most of each schema record, which every message
    type repeats, in a chunk and again uncompressed in the summary (docs/recording.md)."""
    fdp = descriptor_pb2.FileDescriptorProto.FromString(pb.DESCRIPTOR.serialized_pb)
    del fdp.dependency[:]
    del fdp.extension[:]
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(fdp)
    return fds.SerializeToString()


# --- the validator --------------------------------------------------------------------------------------

def _bad_number(where, f, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return MessageError(f"{where}: field '{f.name}' must {'hold numbers only' if f.count else 'be a number'}")
    return MessageError(f"{where}: field '{f.name}' {'holds a non-finite number' if f.count else 'is not finite'}")


def _check_fields(mt, get, where):
    """The contract's checks on a message read through ``get(field) -> value or None`` (absent)."""
    for f in mt.fields:
        v = get(f)
        if v is None:
            raise MessageError(f"{where}: missing field '{f.name}'")
        if f.count:
            if len(v) != f.count and not (f.fitted and len(v) == 0):
                empty = f" (or empty without the {f.fitted})" if f.fitted else ""
                raise MessageError(f"{where}: field '{f.name}' must be an array of {f.count} numbers{empty}")
            for a in v:
                if isinstance(a, bool) or not isinstance(a, (int, float)) or a - a != 0.0:
                    raise _bad_number(where, f, a)
        elif f.kind == "f64":
            if isinstance(v, bool) or not isinstance(v, (int, float)) or v - v != 0.0:
                raise _bad_number(where, f, v)
        elif f.kind == "i64":
            if isinstance(v, bool) or not isinstance(v, int) or not -2 ** 63 <= v < 2 ** 63:
                raise MessageError(f"{where}: field '{f.name}' must be a 64-bit integer")
        elif not isinstance(v, str) or len(v.encode()) > MAX_STRING:
            raise MessageError(f"{where}: field '{f.name}' must be a string of at most {MAX_STRING} bytes")


def check(mt, msg, topic=None):
    """Raise MessageError unless the dict ``msg`` meets the contract of ``mt`` (what ``encode`` does
    first). Extra keys are errors too: a misspelt field is never dropped silently."""
    where = topic or mt.key
    if not isinstance(msg, dict):
        raise MessageError(f"{where}: a message is a dict of fields, got {type(msg).__name__}")
    extra = set(msg) - {f.name for f in mt.fields}
    if extra:
        raise MessageError(f"{where}: unknown field '{sorted(extra)[0]}'")
    _check_fields(mt, lambda f: msg.get(f.name), where)


def varint(v):
    """Protobuf's varint of a non-negative integer."""
    b = _VARINTS.get(v)
    if b is not None:
        return b
    out = bytearray()
    w = v
    while w > 0x7F:
        out.append((w & 0x7F) | 0x80)
        w >>= 7
    out.append(w)
    b = bytes(out)
    if v < _VARINT_MEMO_BELOW:
        _VARINTS[v] = b
    return b


# frames and sequence numbers repeat on every topic: their varints are kept (at most 65,536 of them,
# a few MB), wall stamps are not
_VARINTS = {}
_VARINT_MEMO_BELOW = 1 << 16


# the header as protobuf writes it: t_s (tag 1, 8 bytes), then frame, seq and stamp_ns (tags 2-4), each
# a varint: bytes with the continuation bit, then one without (at most 10 in all)
_VARINT = rb"[\x80-\xff]{0,9}[\x00-\x7f]"
_HEADER = re.compile(rb"\x09.{8}\x10" + _VARINT + rb"\x18" + _VARINT + rb"\x20" + _VARINT, re.DOTALL)


def _canonical_body(mt, body=None):
    """(whole, values, tags) of the body as protobuf writes it when the body is doubles or arrays of
    doubles, then any integers (fields in number order, arrays packed): ``whole`` matches a payload
    that is the header and then that body, its one group the integers' bytes; ``values`` (a struct)
    reads every double, from the integers' start back; ``tags`` are the doubles' tag and length bytes.
    None for a body of another kind, or a header not as expected. ``body``: the body fields present
    (default all; an empty array is not written at all)."""
    desc = mt.cls.DESCRIPTOR
    by_name = {f.name: f for f in desc.fields}
    head = [(by_name[n].number, by_name[n].type) for n in HEADER_NAMES]
    body = list(mt.body if body is None else body)
    ints = []
    while body and body[-1].kind == "i64":
        ints.insert(0, body.pop())
    if head != [(1, 1), (2, 3), (3, 3), (4, 3)] or not all(f.kind.startswith("f64") for f in body):
        return None
    val_fmt, expect, pattern = "<", [], _HEADER.pattern
    for f in body:
        num = by_name[f.name].number
        tag = varint((num << 3) | 2) + varint(8 * f.count) if f.count else varint((num << 3) | 1)
        n = max(f.count, 1)
        val_fmt += f"{len(tag)}x{n}d"
        expect.append(tag)
        pattern += re.escape(tag) + b".{%d}" % (8 * n)
    pattern += b"(" + b"".join(re.escape(varint(by_name[f.name].number << 3)) + _VARINT for f in ints) + b")"
    return re.compile(pattern, re.DOTALL).fullmatch, struct.Struct(val_fmt), tuple(expect)


def _length(expr, f):
    """The fast paths' length condition of an array field."""
    return f"len({expr}) in (0, {f.count})" if f.fitted else f"len({expr}) == {f.count}"


def _compile(mt):
    """(fast_encode, fast_decode, fast_check) of one message type: the contract's checks unrolled into straight
    code, the way protoc writes per-message code, because a generic loop over thirty fields costs more
    than the protobuf work itself. Each returns None where the generic path must decide (and name the
    error; fast_check says False): a field missing or of the wrong length, a non-finite sum (an element is NaN or infinite,
    or finite ones overflowed), a type the protobuf constructor refuses."""
    doubles = [f for f in mt.fields if f.kind.startswith("f64")]
    terms = " + ".join(f"sum(m.{f.name})" if f.count else f"m.{f.name}" for f in doubles) or "0.0"
    lengths = " and ".join(_length(f"m.{f.name}", f) for f in mt.fields if f.count) or "True"
    scalars = [f.name for f in mt.fields if not f.count]
    present = " and ".join(f"m.HasField({n!r})" for n in scalars) or "True"
    d_terms = " + ".join(f"sum(d[{f.name!r}])" if f.count else f"d[{f.name!r}]" for f in doubles) or "0.0"
    d_lengths = " and ".join(_length(f"d[{f.name!r}]", f) for f in mt.fields if f.count) or "True"
    # exact scalar types: the protobuf constructor would take True for a double or an int
    py = {"f64": "float", "i64": "int", "str": "str"}
    d_types = " and ".join(f"type(d[{f.name!r}]) is {py[f.kind]}" for f in mt.fields if not f.count) or "True"
    strings = [f.name for f in mt.fields if f.kind == "str"]
    d_strings = " and ".join(f"len(d[{n!r}].encode()) <= {MAX_STRING}" for n in strings) or "True"
    m_strings = " and ".join(f"len(m.{n}.encode()) <= {MAX_STRING}" for n in strings) or "True"
    reps = [f.name for f in mt.fields if f.count]
    grab = "".join(f"\n    {n} = list(m.{n})" for n in reps)
    l_lengths = " and ".join(_length(f.name, f) for f in mt.fields if f.count) or "True"
    l_terms = " + ".join(f"sum({f.name})" if f.count else f"m.{f.name}" for f in doubles) or "0.0"
    l_dict = ", ".join(f"{f.name!r}: " + (f.name if f.count else f"m.{f.name}") for f in mt.fields)
    raw = _canonical_body(mt)
    # a payload that is the header's four fields, each once, then the body's tags at their places
    # (as protobuf writes the message) holds every field once, at its length: what is left is the
    # finite check, one sum over the doubles unpacked straight from the bytes
    raw_check = "" if raw is None else f"""
    if p is not None:
        w = whole(p)
        if w is not None:
            s = m.t_s + sum(values.unpack_from(p, w.start(1) - {raw[1].size}))
            return s - s == 0.0"""
    # the same payloads decode from those doubles: reading the protobuf object's repeated fields into
    # lists costs more than the rest of the decode
    raw_decode = ""
    if raw is not None:
        at, parts = 0, []
        for f in mt.body:
            if f.kind == "i64":
                parts.append(f"{f.name!r}: m.{f.name}")
                continue
            n = max(f.count, 1)
            parts.append(f"{f.name!r}: list(v[{at}:{at + n}])" if f.count else f"{f.name!r}: v[{at}]")
            at += n
        head = ", ".join(f"{n!r}: m.{n}" for n in HEADER_NAMES)
        raw_decode = f"""
    if p is not None:
        w = whole(p)
        if w is not None:
            v = values.unpack_from(p, w.start(1) - {raw[1].size})
            s = m.t_s + sum(v)
            if s - s != 0.0:
                return None
            return {{{head}, {", ".join(parts)}}}"""
    src = f"""
def fast_check(m, p=None):{raw_check}
    if not ({present} and {lengths} and {m_strings}):
        return False
    s = {terms}
    return s - s == 0.0

def fast_decode(m, p=None):{raw_decode}{grab}
    if not ({present} and {l_lengths} and {m_strings}):
        return None
    s = {l_terms}
    if s - s != 0.0:
        return None
    return {{{l_dict}}}

def fast_encode(d):
    if len(d) != {len(mt.fields)}:
        return None
    try:
        if not ({d_types} and {d_lengths} and {d_strings}):
            return None
        s = {d_terms}
        if s - s != 0.0:
            return None
        return cls(**d).SerializeToString()
    except (KeyError, TypeError, ValueError):
        return None
"""
    env = {"cls": mt.cls}
    if raw is not None:
        env.update(whole=raw[0], values=raw[1])
    exec(compile(src, f"<aresim codec {mt.name}>", "exec"), env)  # noqa: S102 (our own descriptor's code)
    return env["fast_encode"], env["fast_decode"], env["fast_check"]


_FAST = {}


def _fast(mt):
    f = _FAST.get(mt.name)
    if f is None:
        f = _FAST[mt.name] = _compile(mt)
    return f


def encode(mt, msg, topic=None):
    """Bytes of a message dict, after the contract's checks."""
    out = _fast(mt)[0](msg) if type(msg) is dict else None
    if out is None:
        check(mt, msg, topic)  # raises, naming the field
        out = mt.cls(**msg).SerializeToString()
    return out


class RowEncoder:
    """Payloads of many messages of one type whose body is doubles (vehicle state, IMU), or doubles
    and then integers (control command), from a matrix of bodies: one row per message, the body's
    doubles in field order, and ``ints`` (one row per message) the integer fields that follow them.
    The contract's checks hold (every number finite, checked for the whole matrix at once, the first
    offending field named; the lengths are the matrix's shape) and the bytes are protobuf's, the
    doubles packed at once by numpy; ``payload`` adds each header as the message goes out (its stamp
    is that instant). ``empty``: names of fitted-equipment fields left empty, whose columns the
    matrix does not hold."""

    def __init__(self, mt, body, topic=None, empty=(), ints=None):
        import numpy as np
        fields = [f for f in mt.body if f.name not in empty]
        for name in empty:
            if not any(f.name == name and f.fitted for f in mt.body):
                raise MessageError(f"{topic or mt.key}: field '{name}' cannot be empty (no (aresim.fitted) equipment)")
        int_fields = []
        while fields and fields[-1].kind == "i64":
            int_fields.insert(0, fields.pop())
        raw = _canonical_body(mt, fields)
        if raw is None:
            raise TypeError(f"{mt.name}: the body is not doubles followed by integers")
        self.where = topic or mt.key
        self._tails = self._int_tails(mt, int_fields, ints, len(body))
        body = np.asarray(body, dtype=np.float64)
        counts = [max(f.count, 1) for f in fields]
        if body.ndim != 2 or body.shape[1] != sum(counts):
            raise MessageError(f"{self.where}: a body row holds {sum(counts)} numbers, got shape {body.shape}")
        bad = ~np.isfinite(body).all(axis=0)
        if bad.any():
            col = int(np.argmax(bad))
            f = fields[int(np.searchsorted(np.cumsum(counts), col, side="right"))]
            raise MessageError(f"{self.where}: field '{f.name}' "
                               f"{'holds a non-finite number' if f.count else 'is not finite'}")
        start = 0
        rec = np.empty(len(body), dtype=np.dtype([x for i, (tag, n) in enumerate(zip(raw[2], counts))
                                                  for x in ((f"t{i}", f"V{len(tag)}"), (f"v{i}", "<f8", (n,)))]))
        for i, (tag, n) in enumerate(zip(raw[2], counts)):
            rec[f"t{i}"] = np.void(tag)
            rec[f"v{i}"] = body[:, start:start + n]
            start += n
        self._blob = rec.tobytes()
        self._size = rec.dtype.itemsize
        self._stamp, self._stamp_b = None, b""

    def payload(self, row, t_s, frame, seq, stamp_ns):
        """The bytes of message ``row`` with its header (the header's values checked as ``encode`` does)."""
        for name, v in (("frame", frame), ("seq", seq), ("stamp_ns", stamp_ns)):
            if type(v) is not int or not -2 ** 63 <= v < 2 ** 63:
                raise MessageError(f"{self.where}: field '{name}' must be a 64-bit integer")
        if type(t_s) is not float or t_s - t_s != 0.0:
            raise MessageError(f"{self.where}: field 't_s' {'is not finite' if type(t_s) is float else 'must be a number'}")
        m = 0xFFFF_FFFF_FFFF_FFFF
        if stamp_ns != self._stamp:  # in process one stamp serves every message
            self._stamp, self._stamp_b = stamp_ns, varint(stamp_ns & m)
        return b"".join((_T_S.pack(0x09, t_s), b"\x10", varint(frame & m), b"\x18", varint(seq & m), b"\x20",
                         self._stamp_b, self._blob[row * self._size:(row + 1) * self._size],
                         self._tails[row] if self._tails else b""))

    def _int_tails(self, mt, int_fields, ints, n_rows):
        """The bytes of each row's integer fields (tag and varint), or None for a body of doubles."""
        import numpy as np
        if not int_fields:
            if ints is not None:
                raise MessageError(f"{self.where}: {mt.name} has no integer fields after its doubles")
            return None
        ints = np.asarray(ints)
        if ints.dtype.kind not in "iu" or ints.shape != (n_rows, len(int_fields)):
            raise MessageError(f"{self.where}: 'ints' must be integers of shape ({n_rows}, {len(int_fields)}) for "
                               f"{', '.join(f.name for f in int_fields)}, got {ints.dtype} {ints.shape}")
        by_name = {f.name: f for f in mt.cls.DESCRIPTOR.fields}
        tags = [varint(by_name[f.name].number << 3) for f in int_fields]  # wire type 0, varint
        m = 0xFFFF_FFFF_FFFF_FFFF
        return [b"".join(t + varint(v & m) for t, v in zip(tags, row)) for row in ints.tolist()]


_T_S = struct.Struct("<Bd")


def _from_wire(mt, payload, where):
    if len(payload) > MAX_PAYLOAD:
        raise MessageError(f"{where}: payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    try:
        return mt.cls.FromString(bytes(payload))
    except (DecodeError, RuntimeWarning, ValueError) as e:
        raise MessageError(f"{where}: not a valid {mt.name} payload ({type(e).__name__})") from None


def _check_parsed(mt, m, where):
    _check_fields(mt, lambda f: getattr(m, f.name) if f.count or m.HasField(f.name) else None, where)


def parse(mt, payload, topic=None):
    """The protobuf message of a payload, after the contract's checks (raises MessageError)."""
    where = topic or mt.key
    m = _from_wire(mt, payload, where)
    if not _fast(mt)[2](m, payload):
        _check_parsed(mt, m, where)
    return m


def decode(mt, payload, topic=None):
    """The dict of a payload (repeated fields as lists), after the contract's checks."""
    where = topic or mt.key
    m = _from_wire(mt, payload, where)
    d = _fast(mt)[1](m, payload if type(payload) is bytes else bytes(payload))
    if d is None:
        _check_parsed(mt, m, where)  # raises, naming the field, unless a finite sum overflowed
        d = {f.name: (list(getattr(m, f.name)) if f.count else getattr(m, f.name)) for f in mt.fields}
    return d


# --- the topics ----------------------------------------------------------------------------------------

VEHICLE_STATE = _message_type("VehicleState", "ares/vehicle/state")
VEHICLE_CONDITION = _message_type("VehicleCondition", "ares/vehicle/condition")
GUIDANCE_COMMAND = _message_type("GuidanceCommand", "ares/guidance/command")
IMU = _message_type("Imu", "ares/sensors/imu")
CONTROL_COMMAND = _message_type("ControlCommand", "ares/control/command")
STATUS = _message_type("NodeStatus", "ares/{node}/status")

ALL = (VEHICLE_STATE, VEHICLE_CONDITION, GUIDANCE_COMMAND, IMU, CONTROL_COMMAND)
BY_KEY = {m.key: m for m in ALL}
BY_NAME = {m.name: m for m in ALL + (STATUS,)}


_REMAPPED = {}  # key -> message type: the topics a launch file's remaps make


def use_topics(table):
    """Take the remapped topics of a launch ({key: message type name}, ``ARESIM_TOPICS``), so that
    ``type_for_key`` knows what they carry."""
    for key, name in table.items():
        mt = BY_NAME.get(name)
        if mt is None or mt is STATUS:
            raise MessageError(f"topic {key}: {name!r} is not a data message of the contract")
        _REMAPPED[key] = mt


def type_for_key(key):
    """The message type of a concrete key (status keys match ares/<node>/status; a remapped key
    carries the type of the key it replaces, ``use_topics``)."""
    if key in BY_KEY:
        return BY_KEY[key]
    if key in _REMAPPED:
        return _REMAPPED[key]
    parts = key.split("/")
    if len(parts) == 3 and parts[0] == "ares" and parts[2] == "status":
        return STATUS
    return None
