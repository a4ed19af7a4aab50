"""The message contract (messages/aresim.proto) and its one codec: bits, presence, lengths, finiteness,
the names of what is wrong, and the .proto as the only definition."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2

from aresim.messages.types import (ALL, CONTROL_COMMAND, HEADER_NAMES, IMU, STATUS, VEHICLE_CONDITION, VEHICLE_STATE,
                                   MessageError, check,
                                   decode, encode, file_descriptor_set, parse)
from aresim.models import layout as lo

TYPES = ALL + (STATUS,)


def sample_message(mt, seed=0):
    rng = np.random.default_rng(seed)
    m = {}
    for f in mt.fields:
        if f.count:
            m[f.name] = [float(v) for v in rng.normal(size=f.count) * 1e4]
        elif f.kind == "f64":
            m[f.name] = float(rng.normal() * 1e4)
        elif f.kind == "i64":
            m[f.name] = int(rng.integers(-10**12, 10**12))
        else:
            m[f.name] = "pitch_program"
    return m


def test_committed_code_is_generated_from_the_proto():
    p = subprocess.run([sys.executable, "-m", "aresim.messages.generate", "--check"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr


def test_fields_carry_units_and_lengths_from_the_proto():
    f = {x.name: x for x in VEHICLE_STATE.fields}
    assert tuple(x.name for x in VEHICLE_STATE.fields[:4]) == HEADER_NAMES
    assert (f["r_eci_ft"].kind, f["r_eci_ft"].unit, f["r_eci_ft"].count) == ("f64[3]", "ft", 3)
    assert (f["q_bi"].count, f["eta"].unit, f["stamp_ns"].kind) == (4, "in", "i64")
    assert "scalar last" in f["q_bi"].doc
    assert len(VEHICLE_STATE.fields) == 12 and VEHICLE_STATE.name == "aresim.VehicleState"
    c = {x.name: x for x in VEHICLE_CONDITION.fields}
    assert len(c) == 22 and (c["qbar_psf"].unit, c["inertia_slugft2"].count) == ("lbf/ft^2", 6)
    assert not (set(c) - set(HEADER_NAMES)) & set(f)  # a value travels on one topic only
    names = {x.name for x in CONTROL_COMMAND.fields}
    assert {"delta_y_cmd_rad", "delta_z_cmd_rad", "t_rcs_cmd_ftlbf"} <= names
    assert not names & {x.name for x in VEHICLE_STATE.body}  # a command and an achieved value never share a name


@pytest.mark.parametrize("mt", TYPES, ids=lambda m: m.name)
def test_round_trip_is_bit_exact(mt):
    for seed in range(20):
        m = sample_message(mt, seed)
        m[mt.fields[0].name] = 0.1 + seed * 1e-17  # floats that JSON-like text would have to print exactly
        b = encode(mt, m)
        d = decode(mt, b)
        assert d == m and [type(d[k]) for k in m] == [type(m[k]) for k in m]
        assert parse(mt, b).SerializeToString() == b
    # extreme values are values, not errors
    m = sample_message(mt)
    for f in mt.fields:
        if f.kind == "f64":
            m[f.name] = 1.7e308
        elif f.kind == "i64":
            m[f.name] = -2 ** 63
    assert decode(mt, encode(mt, m)) == m


def _bad_messages(mt):
    good = sample_message(mt)
    num = next(f.name for f in mt.fields if f.kind == "f64")
    arr = next((f for f in mt.fields if f.count), None)
    cases = {"missing": ({k: v for k, v in good.items() if k != "seq"}, "missing field 'seq'"),
             "unknown": (dict(good, speed=1.0), "unknown field 'speed'"),
             "nan": (dict(good, **{num: math.nan}), f"field '{num}' is not finite"),
             "inf": (dict(good, **{num: -math.inf}), f"field '{num}' is not finite"),
             "bool": (dict(good, **{num: True}), f"field '{num}' must be a number"),
             "text": (dict(good, **{num: "1.0"}), f"field '{num}' must be a number"),
             "float frame": (dict(good, frame=1.5), "field 'frame' must be a 64-bit integer"),
             "big int": (dict(good, frame=2 ** 63), "field 'frame' must be a 64-bit integer")}
    if arr is not None:
        cases["short"] = (dict(good, **{arr.name: good[arr.name][:-1]}), f"'{arr.name}' must be an array of {arr.count}")
        cases["nan in array"] = (dict(good, **{arr.name: [math.nan] * arr.count}), "holds a non-finite number")
        cases["text in array"] = (dict(good, **{arr.name: ["x"] * arr.count}), "must hold numbers only")
    return cases


@pytest.mark.parametrize("mt", TYPES, ids=lambda m: m.name)
def test_publish_refuses_what_breaks_the_contract_naming_topic_and_field(mt):
    for what, (msg, words) in _bad_messages(mt).items():
        with pytest.raises(MessageError) as e:
            encode(mt, msg, "ares/some/topic")
        assert str(e.value).startswith("ares/some/topic: ") and words in str(e.value), what
        with pytest.raises(MessageError):
            check(mt, msg)


def _raw(mt, msg):
    """The wire bytes of a message, bypassing the validator (what a foreign publisher may send)."""
    m = mt.cls()
    for k, v in msg.items():
        if isinstance(v, list):
            getattr(m, k).extend(v)
        elif v is not None:
            setattr(m, k, v)
    return m.SerializeToString()


@pytest.mark.parametrize("mt", TYPES, ids=lambda m: m.name)
def test_receipt_refuses_what_breaks_the_contract_naming_topic_and_field(mt):
    good = sample_message(mt)
    num = next(f.name for f in mt.fields if f.kind == "f64")
    arr = next((f for f in mt.fields if f.count), None)
    cases = {"empty": (b"", "missing field"), "garbage": (b"\xff\xff\xff\xff", f"not a valid {mt.name} payload"),
             "truncated": (encode(mt, good)[:-3], f"not a valid {mt.name} payload"),
             "too big": (b"\x00" * 70000, "exceeds 65536"),
             "missing": (_raw(mt, {k: v for k, v in good.items() if k != "frame"}), "missing field 'frame'"),
             "nan": (_raw(mt, dict(good, **{num: math.nan})), f"field '{num}' is not finite")}
    if arr is not None:
        cases["long"] = (_raw(mt, dict(good, **{arr.name: good[arr.name] + [1.0]})), f"array of {arr.count}")
        cases["inf in array"] = (_raw(mt, dict(good, **{arr.name: [math.inf] * arr.count})), "non-finite")
    for what, (payload, words) in cases.items():
        for fn in (decode, parse):
            with pytest.raises(MessageError) as e:
                fn(mt, payload, "ares/x")
            assert str(e.value).startswith("ares/x: ") and words in str(e.value), (what, str(e.value))


def _field_by_field(mt, payload):
    """The contract's verdict on a payload by the generic check of each field (no shortcut)."""
    from aresim.messages import types
    try:
        m = types._from_wire(mt, payload, "x")
        types._check_parsed(mt, m, "x")
    except MessageError:
        return False
    return True


@pytest.mark.parametrize("mt", [VEHICLE_STATE, VEHICLE_CONDITION, IMU, CONTROL_COMMAND], ids=lambda m: m.name)
def test_the_check_read_from_the_bytes_agrees_with_the_field_by_field_check(mt):
    """parse reads a payload laid out as protobuf writes it (doubles, then the control command's
    integers) straight from its bytes; on payloads cut, flipped, grown, spliced and with fields
    repeated or made non-finite at random, it accepts and refuses exactly what the field-by-field
    check does, and decode gives the values protobuf reads."""
    import random
    rng = random.Random(13)
    base = []
    for seed in range(8):
        m = sample_message(mt, seed)
        m["frame"], m["seq"] = [0, 1, 127, 128, 2**21, 2**62, -1, -(2**63)][seed], seed * 1000
        m["stamp_ns"] = [0, 1_765_000_000_123_456_789, -5, 2**63 - 1][seed % 4]
        base.append(encode(mt, m))
    bad_values = (math.nan, math.inf, -math.inf, -0.0, 1e308)
    accepted = refused = 0
    for _ in range(6000):
        p = bytearray(rng.choice(base))
        for _ in range(rng.randint(1, 3)):
            op = rng.randrange(7)
            i = rng.randrange(len(p) + 1)
            if op == 0 and p:
                p[min(i, len(p) - 1)] = rng.randrange(256)
            elif op == 1:
                p.insert(i, rng.randrange(256))
            elif op == 2 and p:
                del p[min(i, len(p) - 1)]
            elif op == 3:
                del p[i:]
            elif op == 4:  # a field again: a header varint, or a copy of a stretch of the payload
                p[i:i] = rng.choice([b"\x10\x05", b"\x18\x00", b"\x09" + bytes(8), bytes(p[i:i + rng.randrange(1, 40)])])
            elif op == 5 and len(p) >= 8:  # a double made extreme where one may lie
                j = rng.randrange(len(p) - 7)
                p[j:j + 8] = np.float64(rng.choice(bad_values)).tobytes()
            else:
                p += rng.choice(base)[rng.randrange(60):]
        p = bytes(p)
        expect = _field_by_field(mt, p)
        try:
            parse(mt, p)
            got = True
        except MessageError:
            got = False
        assert got == expect, p.hex()
        if got:  # decode reads the doubles from the same bytes: the values protobuf's parse holds
            pm = mt.cls.FromString(p)
            assert decode(mt, p) == {f.name: list(getattr(pm, f.name)) if f.count else getattr(pm, f.name)
                                     for f in mt.fields}, p.hex()
        accepted += got
        refused += not got
    for p in base:
        assert _field_by_field(mt, p)
        parse(mt, p)
    assert accepted > 100 and refused > 1000, (accepted, refused)


def test_schema_is_a_file_descriptor_set_with_the_contract():
    fds = descriptor_pb2.FileDescriptorSet.FromString(file_descriptor_set())
    names = [f.name for f in fds.file]
    assert names == ["aresim.proto"] and not fds.file[0].dependency  # self-contained, descriptor.proto left out
    messages = {m.name for m in fds.file[0].message_type}
    assert messages == {"VehicleState", "VehicleCondition", "GuidanceCommand", "Imu", "ControlCommand", "NodeStatus"}
    # the units and docs stay in the fields' options, readable with the contract's extensions
    from aresim.messages import aresim_pb2 as pb
    cond = next(m for m in fds.file[0].message_type if m.name == "VehicleCondition")
    qbar = next(f for f in cond.field if f.name == "qbar_psf")
    assert qbar.options.Extensions[pb.unit] == "lbf/ft^2" and "dynamic pressure" in qbar.options.Extensions[pb.doc]
    # a pool built from the schema alone (as a decoder builds it) encodes what aresim encodes
    from google.protobuf import descriptor_pool, message_factory
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fds.file[0])
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("aresim.VehicleCondition"))
    m = sample_message(VEHICLE_CONDITION)
    assert cls.FromString(encode(VEHICLE_CONDITION, m)).SerializeToString() == encode(VEHICLE_CONDITION, m)


def test_payload_size_is_the_doubles_and_little_more():
    m = sample_message(VEHICLE_STATE)
    n_doubles = sum(f.count or 1 for f in VEHICLE_STATE.fields if f.kind.startswith("f64"))
    # 8 bytes a double; a tag (1-2 bytes) per scalar; tag + length per array; 3 varints of <= 10 bytes
    bound = 8 * n_doubles + 2 * 20 + 3 * 10 + 3 * 11
    assert n_doubles == 28 and len(encode(VEHICLE_STATE, m)) <= bound


def test_a_flight_encoded_at_once_is_the_bytes_encode_writes(veh):
    """RowEncoder (aresim run's path) writes the vehicle states, conditions and IMU samples of a flight
    byte for byte as encode does message by message, and refuses a non-finite number naming the field."""
    from aresim.flight import simulate
    from aresim.messages import from_model
    from aresim.messages.types import RowEncoder
    f = simulate(veh, 1.0)
    states = RowEncoder(VEHICLE_STATE, from_model.vehicle_state_rows(f.x))
    conditions = RowEncoder(VEHICLE_CONDITION, from_model.vehicle_condition_rows(f.y))
    imus = RowEncoder(IMU, from_model.imu_rows(f.imu))
    cmd_doubles, cmd_ints = from_model.control_command_rows(f.cmd[:f.n_frames])
    commands = RowEncoder(CONTROL_COMMAND, cmd_doubles, ints=cmd_ints)
    for k in range(f.n_frames):
        hdr = from_model.header(f.t_s[k], k, 2 * k, 1_765_000_000_000_000_000 + k)
        assert states.payload(k, hdr["t_s"], k, 2 * k, hdr["stamp_ns"]) == encode(
            VEHICLE_STATE, from_model.vehicle_state(hdr, f.x[k]))
        assert conditions.payload(k, hdr["t_s"], k, 2 * k, hdr["stamp_ns"]) == encode(
            VEHICLE_CONDITION, from_model.vehicle_condition(hdr, f.y[k]))
        assert imus.payload(k, hdr["t_s"], k, 2 * k, hdr["stamp_ns"]) == encode(IMU, from_model.imu(hdr, f.imu[k]))
        assert commands.payload(k, hdr["t_s"], k, 2 * k, hdr["stamp_ns"]) == encode(
            CONTROL_COMMAND, from_model.control_command(hdr, f.cmd[k]))
    # a negative integer is protobuf's ten-byte varint, as encode writes it
    doubles, ints = from_model.control_command_rows(f.cmd[:2])
    ints[:, 1] = -1
    hdr = from_model.header(0.0, 0, 0, 7)
    assert RowEncoder(CONTROL_COMMAND, doubles, ints=ints).payload(0, 0.0, 0, 0, 7) == encode(
        CONTROL_COMMAND, from_model.control_command(hdr, f.cmd[0], imu_frame=-1))
    with pytest.raises(MessageError, match=r"'ints' must be integers of shape \(2, 2\) for held, imu_frame"):
        RowEncoder(CONTROL_COMMAND, doubles, ints=ints[:, :1])
    with pytest.raises(MessageError, match="has no integer fields"):
        RowEncoder(IMU, from_model.imu_rows(f.imu), ints=ints)
    bad = f.cmd[:2].copy()
    bad[0, lo.CMD_HELD] = 0.5
    with pytest.raises(ValueError, match="'held' of a controller output must be 0 or 1"):
        from_model.control_command_rows(bad)
    rec_y = f.y.copy()
    rec_y[5, lo.Y_QBAR_PSF] = math.nan
    rows = from_model.vehicle_condition_rows(rec_y)
    bad = next(name for name, ix in from_model.VEHICLE_CONDITION_FIELDS
               if (ix == lo.Y_QBAR_PSF if isinstance(ix, int) else ix.start <= lo.Y_QBAR_PSF < ix.stop))
    with pytest.raises(MessageError, match=f"ares/vehicle/condition: field '{bad}' "):
        RowEncoder(VEHICLE_CONDITION, rows)
    with pytest.raises(MessageError, match="field 't_s' is not finite"):
        states.payload(0, math.inf, 0, 0, 0)
    with pytest.raises(MessageError, match="field 'seq' must be a 64-bit integer"):
        states.payload(0, 0.0, 0, 2 ** 63, 0)


def test_the_codec_benchmark_measures_every_topic_and_candidate():
    """bench/bench_codec.py (the figures of docs/contract.md) runs on a short flight: three candidates
    on each of the five data topics, protobuf a third of JSON's size and within the CDR layout's."""
    p = subprocess.run([sys.executable, "bench/bench_codec.py", "--duration", "0.5"], capture_output=True,
                       text=True, timeout=300, cwd=Path(__file__).resolve().parent.parent)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [line.split("|")[1:-1] for line in p.stdout.splitlines() if line.startswith("| ares/")]
    size = {(r[0].strip(), r[1].split()[0]): int(r[4]) for r in rows}
    assert len(rows) == 15 and {t for t, _ in size} == {"ares/vehicle/state", "ares/vehicle/condition",
                                                        "ares/sensors/imu", "ares/guidance/command",
                                                        "ares/control/command"}
    for topic in {t for t, _ in size}:
        assert size[topic, "protobuf"] * 2.4 < size[topic, "JSON"]
        assert size[topic, "protobuf"] <= size[topic, "CDR-like"] + 2
