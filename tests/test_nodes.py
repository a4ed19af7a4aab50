"""The node set's pieces in one process: codecs, the node logic against the in-process schedule,
Zenoh configuration, launch files. The multi-process runs are in test_launch*.py."""
import json
import math

import numpy as np
import pytest

from messages import from_model
from messages.types import (CONTROL_COMMAND, GUIDANCE_COMMAND, IMU, STATUS, VEHICLE_STATE, MessageError, decode,
                            encode)
from nodes.common import Codec, PartialCodec, peek_frame, session_config_dict

ALL = (VEHICLE_STATE, IMU, GUIDANCE_COMMAND, CONTROL_COMMAND, STATUS)


def sample_message(mt, seed=0):
    rng = np.random.default_rng(seed)
    m = {}
    for name, kind, _u, _d in mt.all_fields:
        if kind == "f64":
            m[name] = float(rng.normal() * 1e4)
        elif kind == "i64":
            m[name] = int(rng.integers(0, 10**12))
        elif kind == "str":
            m[name] = "pitch_program"
        else:
            m[name] = [float(v) for v in rng.normal(size=int(kind[4:-1]))]
    return m


@pytest.mark.parametrize("mt", ALL, ids=lambda m: m.name)
def test_codec_bytes_equal_the_generic_codec(mt):
    c = Codec(mt)
    for seed in range(20):
        m = sample_message(mt, seed)
        assert c.encode(m) == encode(mt, m)
        assert c.fast
        assert c.decode(encode(mt, m), mt.key) == decode(mt, encode(mt, m), mt.key)


def _bad_payloads(mt):
    good = sample_message(mt)
    body = json.loads(encode(mt, good))
    arr = next((n for n, k, _u, _d in mt.all_fields if k.startswith("f64[")), None)
    num = next((n for n, k, _u, _d in mt.all_fields if k == "f64" and n != "t_s"), "t_s")
    first = next(n for n, _k, _u, _d in mt.fields)
    cases = {"not json": b"\x00garbage", "empty": b"", "list": b"[1, 2]",
             "missing field": json.dumps({k: v for k, v in body.items() if k != first}).encode(),
             "bool number": json.dumps(dict(body, **{num: True})).encode(),
             "NaN": json.dumps(dict(body, **{num: math.nan})).encode(),
             "huge": encode(mt, dict(good, **{num: 1.0})).replace(b'"%s":1.0' % num.encode(),
                                                                 b'"%s":1e999' % num.encode()),
             "frame float": json.dumps(dict(body, frame=1.5)).encode(),
             "too big": b"{" + b" " * 70000 + b"}"}
    if arr:
        cases.update({
            "short array": json.dumps(dict(body, **{arr: body[arr][:-1]})).encode(),
            "string in array": json.dumps(dict(body, **{arr: ["x"] + body[arr][1:]})).encode(),
            "inf in array": json.dumps(dict(body, **{arr: [math.inf] + body[arr][1:]})).encode()})
    return cases


@pytest.mark.parametrize("mt", ALL, ids=lambda m: m.name)
def test_codec_rejects_what_decode_rejects_with_the_same_message(mt):
    c = Codec(mt)
    for what, payload in _bad_payloads(mt).items():
        with pytest.raises(MessageError) as slow:
            decode(mt, payload, "ares/some/topic")
        with pytest.raises(MessageError) as fast:
            c.decode(payload, "ares/some/topic")
        assert str(fast.value) == str(slow.value), what
        assert str(fast.value).startswith("ares/some/topic:")


def test_codec_accepts_integers_and_whitespace_as_decode_does():
    m = sample_message(VEHICLE_STATE)
    body = json.loads(encode(VEHICLE_STATE, m))
    body["mach"] = 3  # an integer in a number field
    payload = json.dumps(body, indent=2).encode()
    assert Codec(VEHICLE_STATE).decode(payload, "t") == decode(VEHICLE_STATE, payload, "t")


def test_partial_codec_reads_the_fields_and_rejects_like_decode():
    m = sample_message(VEHICLE_STATE, 3)
    b = encode(VEHICLE_STATE, m)
    pc = PartialCodec(VEHICLE_STATE, ("delta_y_rad", "delta_z_rad"))
    out = pc.decode(b, "t")
    for k in ("t_s", "frame", "seq", "stamp_ns", "delta_y_rad", "delta_z_rad"):
        assert out[k] == m[k] and type(out[k]) is type(m[k])
    # num of _bad_payloads is delta_y_rad, a field it reads: every case on it, or on the frame, or on
    # the payload as a whole, is rejected; cases on arrays it does not read are not its business
    unread = {"missing field", "short array", "string in array", "inf in array"}
    for what, payload in _bad_payloads(VEHICLE_STATE).items():
        if what in unread:
            continue
        with pytest.raises(MessageError, match="^ares/vehicle/state: "):
            pc.decode(payload, "ares/vehicle/state")
    # a field it does not read is not its business; one it reads is
    bad = b.replace(b'"delta_y_rad":', b'"delta_y_rad":"x",', 1)
    with pytest.raises(MessageError, match="ares/vehicle/state"):
        pc.decode(bad, "ares/vehicle/state")
    with pytest.raises(ValueError):
        PartialCodec(VEHICLE_STATE, ("q_bi",))


def test_peek_frame():
    m = sample_message(IMU)
    m["frame"] = 12345
    assert peek_frame(encode(IMU, m)) == 12345
    assert peek_frame(encode(IMU, m), b'"t_s":', float) == m["t_s"]
    assert peek_frame(b"garbage") is None
    assert peek_frame(b'{"t_s":1.0,"frame":x,') is None


def test_zenoh_config_is_explicit_loopback_without_multicast():
    import zenoh
    c = session_config_dict({"mode": "peer", "listen": ["tcp/127.0.0.1:7461"], "connect": ["tcp/127.0.0.1:7460"],
                             "lowlatency": True})
    assert c["scouting"]["multicast"]["enabled"] is False
    assert c["scouting"]["gossip"]["enabled"] is False
    assert c["listen"]["endpoints"] == ["tcp/127.0.0.1:7461"]
    assert c["connect"]["endpoints"] == ["tcp/127.0.0.1:7460"]
    assert "timeout_ms" not in c["connect"]  # 0 would disable the retries of a peer started first
    assert c["transport"]["unicast"]["lowlatency"] is True
    zenoh.Config.from_json5(json.dumps(c))  # zenoh accepts it


class FakePub:
    def __init__(self, mt):
        from nodes.common import Codec as C
        self.mt, self.codec, self.seq, self.sent = mt, C(mt), 0, []
        self.key = mt.key

    def header(self, t, k):
        h = from_model.header(t, k, self.seq, 0)
        self.seq += 1
        return h

    def put(self, msg):
        self.sent.append(decode(self.mt, self.codec.encode(msg), self.mt.key))


class FakeInput:
    def __init__(self, box, key):
        self.box, self.key = box, key

    def frame(self, k):
        return self.box[self.key][k]


class FakeRT:
    lockstep = True
    name = "test"

    def __init__(self):
        import threading
        self.cycles, self.frame, self.t_s, self.pubs, self.box = 0, 0, 0.0, {}, {}
        self.progress = threading.Event()

    def publisher(self, mt):
        self.pubs[mt.key] = FakePub(mt)
        return self.pubs[mt.key]

    def input(self, mt, codec=None):
        self.box.setdefault(mt.key, {})
        return FakeInput(self.box, mt.key)

    def subscribe(self, *a, **k):
        pass

    def consume(self, mt, handler, codec=None):
        return self.input(mt, codec)


def test_node_logic_follows_the_in_process_schedule(veh):
    """The four nodes' step logic, fed each other's decoded messages frame by frame in one process,
    gives the in-process run's messages bit for bit (what lockstep does over Zenoh)."""
    from aresim.flight import simulate
    from aresim.models.plant import nominal_dispersion
    from launch.verify import compare, reference_messages
    from nodes.controller import Controller
    from nodes.dynamics import Dynamics
    from nodes.guidance import Guidance
    from nodes.sensors import Sensors, state_vector

    d = nominal_dispersion()
    duration = 3.0
    rts = {n: FakeRT() for n in ("dyn", "sen", "gui", "con")}
    dyn, sen, gui, con = Dynamics(veh, d), Sensors(veh, d), Guidance(veh), Controller(veh)
    for node, rt in zip((dyn, sen, gui, con), rts.values()):
        node.warmup()
        node.setup(rt)
        node.configure(duration)
    n = dyn.n
    states = rts["dyn"].pubs[VEHICLE_STATE.key].sent
    imus = rts["sen"].pubs[IMU.key].sent
    guid = rts["gui"].pubs[GUIDANCE_COMMAND.key].sent
    ctrl = rts["con"].pubs[CONTROL_COMMAND.key].sent
    dyn.publish()
    gui.flight_frame = n
    gui.begin_lockstep()
    for k in range(n):
        cmd = np.zeros(3) if k == 0 else np.array([ctrl[k - 1][f] for f in ("delta_y_rad", "delta_z_rad", "t_rcs_ftlbf")])
        dyn.integrate(cmd)  # frame k of the plant runs beside frame k of the flight software
        sen.sample(k, state_vector(states[k]))
        con.control_frame(k, imus[k], states[k], guid[k // veh.guidance_every] if k % veh.guidance_every == 0 else None)
        dyn.publish()
    res = compare({VEHICLE_STATE.key: states, IMU.key: imus, GUIDANCE_COMMAND.key: guid, CONTROL_COMMAND.key: ctrl},
                  reference_messages(veh, simulate(veh, duration)))
    for key, r in res.items():
        assert r["identical"], (key, r)
        assert r["max_abs_diff"] == 0.0
    assert len(states) == n + 1 and len(ctrl) == n and len(guid) == n // veh.guidance_every


# --- launch files --------------------------------------------------------------------------------------

def test_reference_launch_file_loads():
    from launch.launcher import DEFAULT_LAUNCH, load_spec
    s = load_spec(DEFAULT_LAUNCH)
    assert [n.name for n in s.nodes] == ["dynamics", "sensors", "guidance", "controller"]
    assert s.clock == "lockstep" and s.host == "127.0.0.1" and s.router is None
    assert {n.rate_hz for n in s.nodes} == {100.0, 10.0}
    m = load_spec("launch/multihost.toml")
    assert m.router["listen"] == ["tcp/10.77.0.1:7447"] and m.zenoh_mode == "client"
    assert all(n.prefix[:3] == ["ip", "netns", "exec"] for n in m.nodes)


def test_endpoints_full_mesh_and_router(tmp_path):
    from launch.launcher import Launch, load_spec
    s = load_spec()
    s.base_port = 9000
    mine, nodes = Launch(s).endpoints()
    assert mine == {"mode": "peer", "listen": ["tcp/127.0.0.1:9000"], "lowlatency": False}
    assert nodes["dynamics"]["listen"] == ["tcp/127.0.0.1:9001"]
    assert nodes["controller"]["connect"] == [f"tcp/127.0.0.1:{9000 + i}" for i in range(4)]
    m = load_spec("launch/multihost.toml")
    mine, nodes = Launch(m).endpoints()
    assert mine["mode"] == "router" and all(v["mode"] == "client" for v in nodes.values())


@pytest.mark.parametrize("text, error", [
    ("[launch]\nclock = 'fast'\n[[node]]\nname='a'\nmodule='m'\n", "clock must be lockstep or realtime"),
    ("[launch]\nstatus_rate_hz = 0.5\n[[node]]\nname='a'\nmodule='m'\n", "status_rate_hz"),
    ("[[node]]\nname='a'\nmodule='m'\nrate = 3\n", "unknown field 'rate'"),
    ("[[node]]\nname='a'\n", "missing field 'module'"),
    ("[[node]]\nname='a b'\nmodule='m'\n", "'name' must be a word"),
    ("[[node]]\nname='a'\nmodule='m'\n[[node]]\nname='a'\nmodule='n'\n", "used twice"),
    ("[launch]\n", "no [[node]] entries"),
    ("[zenoh]\nmode = 'client'\n[[node]]\nname='a'\nmodule='m'\n", "needs a [zenoh.router]"),
    ("[[node]]\nname='a'\nmodule='m'\nsink = true\n", "no flight node"),
    ("[[node]]\nname='a'\nmodule='m'\nargs = 'x'\n", "'args' must be a list of strings"),
    ("[launch]\nheartbeat_timeout_s = 0.1\n[[node]]\nname='a'\nmodule='m'\n", "heartbeat_timeout_s"),
    ("[launch\n", "not valid TOML"),
    ("[nodes]\n", "unknown table 'nodes'"),
])
def test_launch_file_errors_name_the_field(tmp_path, text, error):
    from launch.launcher import LaunchError, load_spec
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(LaunchError, match=".*" + __import__("re").escape(error)):
        load_spec(f)


def test_cli_user_errors_exit_2(tmp_path, capsys):
    from aresim_cli.main import main
    f = tmp_path / "bad.toml"
    f.write_text("[[node]]\nname='a'\n")
    assert main(["launch", "--config", str(f)]) == 2
    assert "missing field 'module'" in capsys.readouterr().err
    assert main(["launch", "--config", str(tmp_path / "none.toml")]) == 2
    assert main(["launch", "--port-base", "x"]) == 2


def test_record_adds_a_recorder_node(tmp_path):
    from launch.launcher import load_spec, recorder_node
    s = load_spec()
    n = recorder_node(s, tmp_path / "x.mcap")
    assert n.name == "recorder" and n.sink and n.args[:2] == ["--out", str(tmp_path / "x.mcap")]
    assert n.module in ("nodes.recorder", "nodes.basic_recorder")
    s.record_module = "nodes.basic_recorder"
    assert recorder_node(s, "y.mcap").ready == "token"
