"""The flight-computer link without Zenoh: the bridge node's logic against the C flight computer
over loopback UDP, tick by tick as the realtime clock drives it, beside the Python controller on the
same inputs. Sensor gaps, lost, corrupted and duplicated datagrams are counted, and the stale
policies act where the Python controller's would."""
import numpy as np
import pytest

from aresim.messages import from_model
from aresim.nodes import controller as ctl
from aresim.nodes import fc_bridge
from aresim.nodes.fc_link import KIND_CYCLE, pack, parse_address, unpack

from fsw_c_util import program


class FakeRuntime:
    """What a node's logic uses of aresim.nodes.common.Runtime, and a publisher that keeps what it gets."""

    def __init__(self):
        self.frame, self.t_s, self.cycles = 0, 0.0, 0
        self.sent = []
        self.seq = 0

    def header(self, t_s, frame):
        self.seq += 1
        return from_model.header(t_s, frame, self.seq - 1, 0)

    def put(self, m):
        self.sent.append(m)


@pytest.fixture(scope="module")
def fc(tmp_path_factory):
    return program(tmp_path_factory)


def logic(cls, veh, *args):
    a = fc_bridge.build_parser().parse_args(list(args))
    node = fc_bridge.Bridge(veh, a) if cls is fc_bridge.Bridge else ctl.Controller(
        veh, None, 0.0, a.stale_limit, a.stale_policy)
    node.warmup()
    node.rt = node.pub = FakeRuntime()
    node.configure(None)
    return node


def feed(nodes, flight, k, imu=True):
    """The messages of frame k from the in-process flight, to every node."""
    for n in nodes:
        if imu:
            n.on_imu(from_model.imu(from_model.header(k * 0.01, k, k, 0), flight.imu[k]))
        if k % 10 == 0:
            n.on_guidance(from_model.guidance_command(from_model.header(k * 0.01, k, k // 10, 0), flight.q_cmd[k],
                                                      flight.phase[k]))


SLOW_MACHINE_MS = 1000  # a reply is awaited this long where none may be lost (a loaded machine is slow, not lossy)
FIELDS = ("delta_y_cmd_rad", "delta_z_cmd_rad", "t_rcs_cmd_ftlbf", "q_err", "held", "imu_frame", "frame")


def same(a, b):
    return [{f: m[f] for f in FIELDS} for m in a] == [{f: m[f] for f in FIELDS} for m in b]


@pytest.mark.parametrize("policy", ["hold", "zero"])
def test_sensor_gaps_give_the_python_controllers_commands(fc, veh, nominal_flight, policy):
    """The imu stops for 12 frames twice (beyond the stale limit of 5): the C computer holds or zeroes
    as the Python controller does, bit for bit, and both count the same stale cycles."""
    opts = ("--fc-program", str(fc), "--stale-policy", policy, "--reply-timeout-ms", str(SLOW_MACHINE_MS))
    br, py = logic(fc_bridge.Bridge, veh, *opts), logic(ctl.Controller, veh, *opts)
    gaps = set(range(300, 312)) | set(range(700, 712))
    for k in range(1000):
        feed((br, py), nominal_flight, k, imu=k not in gaps)
        br.tick(k)
        py.tick(k)
    rep = br.report()
    assert same(br.pub.sent, py.pub.sent)
    assert py.stale_actions == 2 * (12 - 5) and rep["stale_inputs"] == py.report()["stale_inputs"]
    held = [m for m in br.pub.sent if m["held"]]
    assert len(held) == 14 and all(m["imu_frame"] == -1 and m["q_err"] == [0.0, 0.0, 0.0, 1.0] for m in held)
    if policy == "zero":
        assert all(m["delta_y_cmd_rad"] == 0.0 and m["t_rcs_cmd_ftlbf"] == 0.0 for m in held)
    link = rep["fc_link"]
    assert (link["cycles"], link["replies"], link["lost"], link["corrupt"]) == (1000, 1000, 0, 0)


def test_lost_and_corrupted_datagrams_are_counted_and_the_policy_acts(fc, veh, nominal_flight):
    """From frame 200 every datagram is lost for 20 cycles, then half of them corrupted for 20: the
    bridge holds the last command, zeroes it after 5 silent cycles (policy zero), counts each cycle
    without a reply, and the computer and the bridge count the corrupted ones; then the link recovers."""
    br = logic(fc_bridge.Bridge, veh, "--fc-program", str(fc), "--stale-policy", "zero", "--reply-timeout-ms", "100")
    imp = br.link.imp
    for k in range(300):
        feed((br,), nominal_flight, k)
        imp.drop, imp.corrupt = (1.0 if 200 <= k < 220 else 0.0), (0.5 if 220 <= k < 240 else 0.0)
        imp.active = bool(imp.drop or imp.corrupt)
        br.tick(k)
    sent = br.pub.sent
    rep = br.report()["fc_link"]
    good = sent[199]
    assert good["held"] == 0 and sent[240]["held"] == 0 and sent[299]["imu_frame"] == 299
    for k in range(200, 205):  # inside the stale limit: the last command, held
        assert sent[k]["held"] == 1 and sent[k]["delta_y_cmd_rad"] == good["delta_y_cmd_rad"] != 0.0
    for k in range(205, 220):
        assert sent[k]["held"] == 1 and sent[k]["delta_y_cmd_rad"] == 0.0 and sent[k]["delta_z_cmd_rad"] == 0.0
    assert rep["injected"]["dropped"] == 20
    # a corrupted cycle is refused by the computer (its count arrives with the next reply), a corrupted
    # reply by the bridge: together one per corrupted datagram
    assert rep["fc_rejected"] + rep["corrupt"] == rep["injected"]["corrupted"]
    assert rep["fc_rejected"] > 0 and rep["corrupt"] > 0
    unanswered = [k for k in range(300) if sent[k]["imu_frame"] == -1]
    assert rep["lost"] == len(unanswered) == 300 - rep["replies"] and 25 <= rep["lost"] <= 40
    assert rep["link_policy_cycles"] >= 15 and rep["cycles"] == 300


def test_duplicated_datagrams_are_counted_and_harmless(fc, veh, nominal_flight):
    br = logic(fc_bridge.Bridge, veh, "--fc-program", str(fc), "--link-duplicate", "0.3", "--link-seed", "4",
               "--reply-timeout-ms", str(SLOW_MACHINE_MS))
    py = logic(ctl.Controller, veh)
    for k in range(300):
        feed((br, py), nominal_flight, k)
        br.tick(k)
        py.tick(k)
    rep = br.report()["fc_link"]
    assert same(br.pub.sent, py.pub.sent)
    assert rep["injected"]["duplicated"] > 100 and rep["fc_repeats"] > 0 and rep["duplicate"] > 0
    assert rep["lost"] == 0 and rep["replies"] == 300


def test_packet_layout_and_checks():
    p = pack(KIND_CYCLE, 7, 12345, b"imu", b"guid")
    assert len(p) == 36 + 7 + 4 and p[:4] == b"AFCL"
    q = unpack(p)
    assert (q.kind, q.seq, q.frame, q.a, q.b) == (KIND_CYCLE, 7, 12345, b"imu", b"guid")
    for i in range(len(p)):  # any single flipped bit is caught
        b = bytearray(p)
        b[i] ^= 0x04
        assert unpack(bytes(b)) is None
    assert unpack(p[:-1]) is None and unpack(p + b"\0") is None


def test_addresses_are_loopback_unless_allowed():
    assert parse_address("127.0.0.1:5000") == ("127.0.0.1", 5000)
    with pytest.raises(ValueError, match="not on loopback"):
        parse_address("192.168.1.20:5000")
    assert parse_address("192.168.1.20:5000", allow_network=True) == ("192.168.1.20", 5000)
    for bad in ("localhost:5000", "127.0.0.1", "127.0.0.1:0", "127.0.0.1:70000"):
        with pytest.raises(ValueError, match="IPV4:PORT"):
            parse_address(bad)


def test_bridge_options_are_checked(veh):
    for args in (["--link-drop", "1.5"], ["--link-corrupt", "nan"], ["--fc-address", "10.0.0.1:9"]):
        with pytest.raises(SystemExit) as e:
            fc_bridge.main(args)
        assert e.value.code == 2 or "not on loopback" in str(e.value.code)
    np.testing.assert_equal(fc_bridge.INPUTS, ctl.INPUTS)


def test_late_replies_are_counted_and_not_used(fc, veh, nominal_flight):
    """A reply that comes after its cycle was given up (here every one: a 1 us reply timeout) is
    counted late at the next cycle and never published; the bridge publishes its held command."""
    import time
    br = logic(fc_bridge.Bridge, veh, "--fc-program", str(fc), "--reply-timeout-ms", "0.001")
    for k in range(50):
        feed((br,), nominal_flight, k)
        br.tick(k)
        time.sleep(0.005)  # the reply arrives meanwhile
    rep = br.report()["fc_link"]
    assert rep["lost"] + rep["replies"] == 50 and rep["lost"] >= 45
    assert rep["late"] >= rep["lost"] - 2 and rep["duplicate"] == 0
    assert all(m["held"] == 1 and m["imu_frame"] == -1 for m in br.pub.sent if m["frame"] < 50 and
               m["frame"] not in br.link.answered)


def test_a_computer_left_running_serves_the_next_flight_from_its_start(fc, veh, tmp_path):
    """The start datagram resets the computer: a second flight's cycle 0 is answered as the first
    flight's was (not taken for an old cycle), with the same command."""
    import subprocess
    import time
    from aresim.fsw.export_c import param_block
    from aresim.messages.types import GUIDANCE_COMMAND, IMU, encode
    from aresim.models import layout as lo
    from aresim.nodes.fc_link import Link
    block = tmp_path / "p.fswp"
    block.write_bytes(param_block(veh.controller))
    board = subprocess.Popen([str(fc), "--params", str(block)], stdout=subprocess.PIPE, text=True)
    try:
        address = parse_address(board.stdout.readline().strip().rsplit(" ", 1)[1])
        q = veh.x0[lo.X_Q_BI]
        hdr = from_model.header(0.0, 0, 0, 0)
        imu = encode(IMU, from_model.imu(hdr, np.r_[q, 0.01, 0.002, 0.0, 0.01, 0.002, 0.0]))
        guidance = encode(GUIDANCE_COMMAND, from_model.guidance_command(hdr, q, 0))
        replies = []
        for _flight in range(2):
            link = Link(address)
            assert link.start(2.0)
            for k in range(3):
                link.send_cycle(k, imu if k == 0 else b"", guidance if k == 0 else b"")
                replies.append(link.await_reply(k, time.monotonic_ns() + 1_000_000_000))
            link.sock.close()
        assert all(r is not None for r in replies)
        first, second = replies[:3], replies[3:]
        assert same(first, second)
        assert first[0]["held"] == 0 and first[0]["t_rcs_cmd_ftlbf"] != 0.0 and first[2]["imu_frame"] == 0
    finally:
        board.kill()
        board.wait()
