"""Live Foxglove: a WebSocket client speaking foxglove.sdk.v1 (the `websockets` package)
connects to `aresim launch --foxglove` (a lockstep run) and `aresim replay --foxglove`, subscribes
to every channel advertised and decodes what arrives with the advertised schemas; the server
listens on 127.0.0.1 only; bad options are one line with exit status 2; the shipped layout names
only topics and fields that exist."""
import contextlib
import json
import re
import struct
import subprocess
import sys
import threading
import time

import pytest

from aresim.messages.types import ALL, decode, type_for_key
from aresim.recording import foxglove as fx
from test_recorder import ROOT, aresim, bench, flight_mcap  # noqa: F401

NODES = ("dynamics", "sensors", "guidance", "controller")


class Client:
    """Collects the advertised channels and, per topic, the messages received (subscribed to all)."""

    def __init__(self, port, timeout_s=60.0):
        from websockets.sync.client import connect
        t_end = time.monotonic() + timeout_s
        self._stack = contextlib.ExitStack()
        while True:
            try:
                # held as a context manager: websockets 17.1 deprecates a connection opened without one
                self.ws = self._stack.enter_context(
                    connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=2))
                break
            except OSError:
                if time.monotonic() > t_end:
                    raise
                time.sleep(0.05)
        self.channels, self.subs, self.got, self.info = {}, {}, {}, None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        from websockets.exceptions import ConnectionClosed
        while not self._stop.is_set():
            try:
                msg = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except ConnectionClosed:
                return
            if isinstance(msg, str):
                m = json.loads(msg)
                if m["op"] == "serverInfo":
                    self.info = m
                elif m["op"] == "advertise":
                    new = []
                    for ch in m["channels"]:
                        self.channels[ch["id"]] = ch
                        sid = len(self.subs) + 1
                        self.subs[sid] = ch
                        new.append({"id": sid, "channelId": ch["id"]})
                    self.ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
            elif msg[0] == 0x01:  # message data: opcode, subscription id, log time, payload
                sid, log_ns = struct.unpack_from("<IQ", msg, 1)
                ch = self.subs[sid]
                self.got.setdefault(ch["topic"], []).append((log_ns, bytes(msg[13:])))

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self._stack.close()


def _decoded(topic, payload):
    if topic == fx.TOPIC:
        from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
        return FrameTransform.FromString(payload)
    return decode(type_for_key(topic), payload, topic)


def listen_to(port, *args, while_running=None, timeout_s=120):
    """Run `aresim ARGS` and a client on the Foxglove port it serves, until the command ends:
    (client, stderr). ``while_running()`` is called once the client is connected."""
    p = subprocess.Popen([sys.executable, "-m", "aresim.cli", *args], cwd=str(ROOT), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    client = None
    try:
        client = Client(port)
        if while_running is not None:
            while_running()
        _, err = p.communicate(timeout=timeout_s)
        assert p.returncode == 0, err[-2000:]
        time.sleep(0.2)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        if client is not None:
            client.close()
    return client, err


def test_lockstep_launch_serves_every_channel_to_a_websocket_client():
    port = bench.free_port()
    client, _ = listen_to(port, "launch", "--clock", "lockstep", "--duration", "20", "--port-base", "auto",
                          "--foxglove", str(port))
    topics = {ch["topic"] for ch in client.channels.values()}
    want = {mt.key for mt in ALL} | {fx.TOPIC} | {f"ares/{n}/status" for n in NODES}
    assert want <= topics, want - topics
    assert all(ch["encoding"] == "protobuf" and ch["schemaEncoding"] == "protobuf" for ch in client.channels.values())
    assert client.info["name"] == "aresim"
    missing = want - set(client.got)
    assert not missing, f"no message on {missing}"
    states = [_decoded("ares/vehicle/state", b) for _, b in client.got["ares/vehicle/state"]]
    assert len(states) > 1000  # most of the 2,001 states of a 20 s flight
    t_last = states[-1]["t_s"]
    assert t_last > 19.5  # to the end of the flight (the last frames may go out as the node set stops)
    last_log, last_tf = client.got[fx.TOPIC][-1]
    tf = _decoded(fx.TOPIC, last_tf)
    assert (tf.parent_frame_id, tf.child_frame_id) == ("launch_site", "body") and tf.translation.z > 500.0
    # log time: sim time, as in a recording; one transform every fourth state (25 Hz)
    assert last_log % 40_000_000 == 0 and 0 <= round(t_last * 1e9) - last_log < 40_000_000


def test_replay_serves_foxglove_on_loopback(flight_mcap):  # noqa: F811
    port = bench.free_port()

    def only_loopback():
        listening = subprocess.run(["ss", "-ltn"], capture_output=True, text=True).stdout
        socks = [line.split()[3] for line in listening.splitlines()
                 if line.split()[3:4] and line.split()[3].endswith(f":{port}")]
        assert socks and all(s.startswith("127.0.0.1:") for s in socks), socks

    client, err = listen_to(port, "replay", str(flight_mcap), "--rate", "2", "--start", "0", "--end", "6",
                            "--no-publish", "--foxglove", str(port), while_running=only_loopback)
    assert f"Foxglove at ws://127.0.0.1:{port}" in err
    n = {t: len(v) for t, v in client.got.items()}
    # replay sends the data channels: states, imu and control at 100 Hz, guidance at 10 Hz, conditions
    # at 5 Hz (the client subscribes a few hundred ms into the 3 s replay), and the transform of every
    # fourth state (the client's subscriptions take effect one channel after another, so one of the two
    # may start a little earlier)
    assert n["ares/vehicle/state"] > 300 and abs(4 * n[fx.TOPIC] - n["ares/vehicle/state"]) <= 8
    assert n["ares/guidance/command"] > 30 and n["ares/vehicle/condition"] > 15 and n["ares/sensors/imu"] > 300 and n["ares/control/command"] > 300
    t, payload = client.got["ares/control/command"][-1]
    assert _decoded("ares/control/command", payload)["t_s"] == pytest.approx(t / 1e9)


def test_bad_foxglove_options_are_one_line(flight_mcap):  # noqa: F811
    for args, word in ((("--foxglove-bind", "0.0.0.0"), "--foxglove-bind needs --foxglove"),
                       (("--foxglove", "8765", "--foxglove-bind", "pad-39b"), "--foxglove-bind: not an IP address"),
                       (("--foxglove", "0"), "--foxglove")):
        r = aresim("replay", str(flight_mcap), "--no-publish", *args)
        assert r.returncode == 2, (args, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and word in lines[0] and "Traceback" not in r.stderr, (args, r.stderr)
    r = aresim("launch", "--check", "--foxglove", "8765", "--foxglove-bind", "nowhere")
    assert r.returncode == 2 and "--foxglove-bind" in r.stderr and "Traceback" not in r.stderr


def test_shipped_layout_names_existing_topics_and_fields():
    from aresim.recording.foxglove_live import layout_path
    text = layout_path().read_text()
    layout = json.loads(text)
    assert any(k.startswith("3D!") for k in layout["configById"])
    three_d = next(v for k, v in layout["configById"].items() if k.startswith("3D!"))
    assert three_d["followTf"] == fx.CHILD
    fields = {mt.key: {f.name for f in mt.cls.DESCRIPTOR.fields} for mt in ALL}
    paths = re.findall(r'"value":\s*"([^"]+)"', text)
    assert len(paths) >= 20
    for path in paths:
        topic, field = re.match(r"([a-z/_]+)\.([a-z_0-9]+)", path).groups()
        assert field in fields[topic], path
    titles = [v.get("title") for k, v in layout["configById"].items() if k.startswith("Plot!")]
    assert all(t and "[" in t for t in titles), titles  # every plot names its unit
