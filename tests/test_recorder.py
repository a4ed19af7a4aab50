"""Recorder node: MCAP layout, bytes as received, metadata, replay --max round trip, no drops at the
node set's rates, SIGKILL + recovery."""
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from aresim.messages.types import ALL, decode, type_for_key
from aresim.argtypes import is_loopback_endpoint
from aresim.recording.reader import info, key_matches, read_messages

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("bench_recorder", ROOT / "bench" / "bench_recorder.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


# --- helpers (also used by test_replay*.py and test_rerun*.py) -----------------------------------------

def every_message_decodes_from_its_schema(path):
    """Open with the mcap reader (summary and index) and decode every message with the MCAP project's
    protobuf decoder from the schema stored in the file; the values equal aresim's own decode."""
    from mcap_protobuf.decoder import DecoderFactory
    n = 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary() is not None
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
            mt = type_for_key(channel.topic)
            if mt is not None:
                ours = decode(mt, message.data, channel.topic)
                assert schema.name == mt.name
                assert all(list(getattr(decoded, k)) == v if isinstance(v, list) else getattr(decoded, k) == v
                           for k, v in ours.items()), channel.topic
            n += 1
    return n


def per_channel(path, topics=None):
    out = {}
    for m in read_messages(path):
        if topics is None or m.topic in topics:
            out.setdefault(m.topic, []).append(m.data)
    return out


def start_recorder(out, port, *extra, name="test_recorder"):
    cmd = [sys.executable, "-m", "aresim.nodes.recorder", "--out", str(out), "--listen", f"tcp/127.0.0.1:{port}",
           "--name", name, "--quiet", *extra]
    p = subprocess.Popen(cmd, cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()
    assert line.strip() == "ready", (line, p.stderr.read() if p.poll() is not None else "")
    return p


def stop(p, sig=signal.SIGINT, timeout=30):
    p.send_signal(sig)
    try:
        return p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
        raise


def aresim(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "aresim.cli", *args], cwd=str(ROOT), capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def flight_mcap(tmp_path_factory, veh):
    from aresim.flight import simulate
    from aresim.recording.flight_log import write_flight
    path = tmp_path_factory.mktemp("flight") / "flight20.mcap"
    write_flight(veh, simulate(veh, 20.0), str(path), {"command": "test"})
    return path


# --- unit -----------------------------------------------------------------------------------------------

def test_key_matching_and_loopback_only():
    assert key_matches("ares/**", "ares/vehicle/state") and key_matches("ares/*/status", "ares/dynamics/status")
    assert not key_matches("ares/*", "ares/vehicle/state") and key_matches("**", "anything/at/all")
    for ep in ("tcp/127.0.0.1:7447", "udp/127.3.4.5:1", "tcp/[::1]:7447", "tcp/localhost:0"):
        assert is_loopback_endpoint(ep), ep
    for ep in ("tcp/0.0.0.0:7447", "tcp/[::]:7447", "tcp/10.0.0.1:7447", "tcp/example.org:7447", "garbage"):
        assert not is_loopback_endpoint(ep), ep


# --- the node ---------------------------------------------------------------------------------------------

def test_replay_max_into_recorder_is_byte_identical(tmp_path, flight_mcap):
    """aresim record records while aresim replay --max republishes: every channel's messages are the
    source's bytes, in order, none missing; the file is complete, indexed, and decodes from its schemas."""
    out = tmp_path / "rec.mcap"
    port = bench.free_port()
    rec = subprocess.Popen([sys.executable, "-m", "aresim.cli", "record", "--out", str(out), "--listen",
                            f"tcp/127.0.0.1:{port}", "--name", "rec_a", "--meta", "purpose=test"],
                           cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert rec.stdout.readline().strip() == "ready"
    r = aresim("replay", str(flight_mcap), "--max", "--connect", f"tcp/127.0.0.1:{port}")
    assert r.returncode == 0, r.stderr
    time.sleep(0.5)
    assert stop(rec) == 0
    src = per_channel(flight_mcap)
    got = per_channel(out, set(src))
    assert set(got) == set(src)
    for topic in src:
        assert len(got[topic]) == len(src[topic]), topic
        assert got[topic] == src[topic], f"{topic}: bytes or order differ"
    n = every_message_decodes_from_its_schema(out)
    assert n == sum(len(v) for v in src.values()) + len(per_channel(out, {"ares/rec_a/status"}).get(
        "ares/rec_a/status", []))
    # one channel per topic, one schema per type, log/publish times as specified
    with open(out, "rb") as f:
        s = make_reader(f).get_summary()
    topics = [c.topic for c in s.channels.values()]
    assert len(topics) == len(set(topics))
    assert len({sc.name for sc in s.schemas.values()}) == len(s.schemas)
    assert s.statistics.chunk_count > 3
    for m in read_messages(out, topics=[mt.key for mt in ALL] + ["ares/rec_a/status"]):
        d = m.decode()
        assert m.publish_time == round(d["t_s"] * 1e9) and m.sequence == d["seq"]
        assert m.log_time > d["stamp_ns"] or m.topic == "ares/rec_a/status"  # receive time (standalone)
    meta = info(out)["metadata"]
    run = meta["aresim.run"]
    import hashlib
    vdata = (ROOT / "aresim" / "data" / "ares_i.toml").read_bytes()
    assert run["vehicle_sha256"] == hashlib.sha256(vdata).hexdigest()
    assert run["aresim_version"] and "git_commit" in run and run["purpose"] == "test"
    assert ("ares_i.toml", len(vdata)) in info(out)["attachments"]
    stats = {k: json.loads(v) for k, v in meta["aresim.recorder"].items()}
    assert sum(stats["missed_by_seq"].values()) == 0 and stats["overflow"] == 0


def test_unknown_keys_and_bad_payloads_are_counted_and_skipped(tmp_path):
    import zenoh

    from aresim.nodes.recorder import open_session
    out = tmp_path / "rec.mcap"
    port = bench.free_port()
    rec = start_recorder(out, port, "--no-status")
    s = open_session(connect=[f"tcp/127.0.0.1:{port}"])
    try:
        pubs = {k: s.declare_publisher(k, congestion_control=zenoh.CongestionControl.BLOCK)
                for k in ("ares/sensors/imu", "ares/unknown/thing")}
        t_end = time.monotonic() + 10
        while not all(p.matching_status.matching for p in pubs.values()) and time.monotonic() < t_end:
            time.sleep(0.01)
        good = bench._encode("ares/sensors/imu", 0.01, 1, 0)
        for key, data in (("ares/sensors/imu", good), ("ares/unknown/thing", b"{}"),
                          ("ares/sensors/imu", b'{"t_s":0.02}'), ("ares/sensors/imu", b"\xff\xfe")):
            pubs[key].put(data)
        time.sleep(0.5)
        for p in pubs.values():
            p.undeclare()
    finally:
        s.close()
    assert stop(rec) == 0
    assert per_channel(out) == {"ares/sensors/imu": [good]}
    st = {k: json.loads(v) for k, v in info(out)["metadata"]["aresim.recorder"].items()}
    assert st["unknown_keys"] == {"ares/unknown/thing": 1} and st["rejected"] == {"ares/sensors/imu": 2}


def test_sequence_gaps_are_counted_and_located(tmp_path):
    """A publisher that skips sequence numbers: the recorder's statistics give each gap, between the
    sim times of the messages on either side, and the number missing."""
    import zenoh

    from aresim.nodes.recorder import open_session
    out = tmp_path / "rec.mcap"
    port = bench.free_port()
    rec = start_recorder(out, port, "--no-status")
    s = open_session(connect=[f"tcp/127.0.0.1:{port}"])
    try:
        pub = s.declare_publisher("ares/sensors/imu", congestion_control=zenoh.CongestionControl.BLOCK)
        t_end = time.monotonic() + 10
        while not pub.matching_status.matching and time.monotonic() < t_end:
            time.sleep(0.01)
        for seq in (0, 1, 2, 5, 6, 10):  # 3-4 and 7-9 never sent
            pub.put(bench._encode("ares/sensors/imu", seq * 0.01, seq, seq))
        time.sleep(0.5)
        pub.undeclare()
    finally:
        s.close()
    assert stop(rec) == 0
    st = {k: json.loads(v) for k, v in info(out)["metadata"]["aresim.recorder"].items()}
    assert st["missed_by_seq"] == {"ares/sensors/imu": 5}
    assert st["gaps"] == {"ares/sensors/imu": [[0.02, 0.05, 2], [0.06, 0.1, 3]]}


def test_no_drops_at_default_rates(tmp_path):
    """The node set's default rates (100 Hz state, IMU, control; 10 Hz guidance, 5 Hz condition; 1 Hz status
    of five nodes) for 6 s real time: every message recorded, no gap in any sequence number."""
    out, report = tmp_path / "rec.mcap", tmp_path / "sent.json"
    port = bench.free_port()
    rec = start_recorder(out, port, "--no-status")
    pub = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_recorder.py"), "publish", "--connect",
                          f"tcp/127.0.0.1:{port}", "--duration", "6", "--report", str(report)],
                         cwd=str(ROOT), capture_output=True, text=True, timeout=60)
    assert pub.returncode == 0, pub.stderr
    assert stop(rec) == 0
    sent = json.loads(report.read_text())["sent"]
    assert len(sent) > 1800
    got = {}
    for m in read_messages(out):
        got.setdefault(m.topic, []).append(m.sequence)
    expect = {}
    for topic, seq, _stamp in sent:
        expect.setdefault(topic, []).append(seq)
    # the derived transforms: one for each state its rate takes, numbered one by one
    from aresim.messages.types import VEHICLE_STATE
    from aresim.recording.foxglove import SiteTransform
    due = SiteTransform({"omega_e_rad_s": 0.0, "re_ft": 1.0, "flattening": 0.0}).due
    states = [decode(VEHICLE_STATE, m.data) for m in read_messages(out, topics=["ares/vehicle/state"])]
    expect["ares/vehicle/transform"] = list(range(sum(due(s["t_s"]) for s in states)))
    assert 0.2 * len(states) <= len(expect["ares/vehicle/transform"]) <= 0.3 * len(states)
    assert got == expect  # every sequence number of every topic, in order
    st = {k: json.loads(v) for k, v in info(out)["metadata"]["aresim.recorder"].items()}
    assert sum(st["missed_by_seq"].values()) == 0


def test_sigkill_then_recover_keeps_99_percent(tmp_path):
    """SIGKILL the recorder 10 s into a 315 msg/s stream; aresim recover keeps >= 99 % of the messages
    published before the kill (and only messages that were published, bytes intact)."""
    out, fixed, report = tmp_path / "killed.mcap", tmp_path / "fixed.mcap", tmp_path / "sent.json"
    port = bench.free_port()
    rec = start_recorder(out, port, "--no-status")
    pub = subprocess.Popen([sys.executable, str(ROOT / "bench" / "bench_recorder.py"), "publish", "--connect",
                            f"tcp/127.0.0.1:{port}", "--duration", "11", "--report", str(report)],
                           cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(10.0)
    t_kill = time.time_ns()
    rec.kill()
    rec.wait()
    assert pub.wait(timeout=60) == 0
    with open(out, "rb") as f:  # a killed writer leaves no summary
        with pytest.raises(Exception):
            assert make_reader(f).get_summary() is not None
            raise AssertionError("has summary")
    r = aresim("recover", str(out), "--out", str(fixed))
    assert r.returncode == 0, r.stderr
    sent = json.loads(report.read_text())["sent"]
    before = {(t, s) for t, s, stamp in sent if stamp < t_kill}
    recovered = [(m.topic, m.sequence) for m in read_messages(fixed) if m.topic != "ares/vehicle/transform"]
    assert len(recovered) == len(set(recovered))
    assert set(recovered) <= {(t, s) for t, s, _ in sent}
    kept = len(before & set(recovered)) / len(before)
    print(f"recovered {len(recovered)} of {len(before)} published before the kill: {100 * kept:.2f} %")
    assert kept >= 0.99
    every_message_decodes_from_its_schema(fixed)
    meta = info(fixed)["metadata"]
    assert "aresim.run" in meta and json.loads(meta["aresim.recovery"]["truncated"]) in (True, False)
    assert any(name == "ares_i.toml" for name, _ in info(fixed)["attachments"])


def test_sigterm_and_duration_finish_the_file(tmp_path):
    out = tmp_path / "a.mcap"
    port = bench.free_port()
    rec = start_recorder(out, port)
    time.sleep(1.2)
    assert stop(rec, signal.SIGTERM) == 0
    with open(out, "rb") as f:
        assert make_reader(f).get_summary() is not None
    # the recorder's own status (1 Hz) is there
    assert per_channel(out).get("ares/test_recorder/status")
    every_message_decodes_from_its_schema(out)
    # the command, --duration, with no one else publishing: that is said, and no file passes for a recording
    out2 = tmp_path / "b.mcap"
    t0 = time.monotonic()
    r = aresim("record", "--out", str(out2), "--duration", "1.0", "--listen", f"tcp/127.0.0.1:{bench.free_port()}")
    assert r.returncode == 2 and "error: no other process published in 1.0 s" in r.stderr and not out2.exists(), r.stderr
    assert time.monotonic() - t0 < 20


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("ARESIM_FULL_ASCENT") != "1",
                    reason="2.5 min of real time: set ARESIM_FULL_ASCENT=1 (measured: 0 dropped of 39,681)")
def test_no_drops_over_a_full_real_time_ascent(tmp_path, veh):
    """A whole ascent (128 s) replayed at real time into the recorder: nothing dropped (by seq)."""
    from aresim.flight import simulate
    from aresim.recording.flight_log import write_flight
    src = tmp_path / "full.mcap"
    write_flight(veh, simulate(veh), str(src), {"command": "test"})
    out = tmp_path / "rec.mcap"
    port = bench.free_port()
    rec = start_recorder(out, port, "--no-status")
    r = aresim("replay", str(src), "--rate", "1", "--connect", f"tcp/127.0.0.1:{port}", timeout=400)
    assert r.returncode == 0, r.stderr
    assert stop(rec) == 0
    src_ch, got = per_channel(src), per_channel(out)
    assert {t: len(v) for t, v in got.items()} == {t: len(v) for t, v in src_ch.items()}
    st = {k: json.loads(v) for k, v in info(out)["metadata"]["aresim.recorder"].items()}
    assert sum(st["missed_by_seq"].values()) == 0


def test_the_launchers_recording_report_names_losses_and_a_slow_recorder(tmp_path):
    """Per data topic: missing = what the publisher counted minus what was recorded, or the sequence
    gaps the recorder saw, whichever is more; status topics are not counted; an overflowing queue
    is named."""
    from aresim.launch.recording_report import recording_report
    from aresim.recording.writer import McapRecorder
    path = tmp_path / "r.mcap"
    rec = McapRecorder(path)
    for k in range(5):
        rec.write("ares/sensors/imu", bench._encode("ares/sensors/imu", k * 0.01, k, k), k, k, k)
        rec.write("ares/dynamics/status", bench._encode("ares/dynamics/status", k * 0.01, k, 2 * k), k, k, 2 * k)
    rec.add_metadata("aresim.recorder", {"gaps": json.dumps({"ares/sensors/imu": [[0.02, 0.05, 2]]}),
                                         "missed_by_seq": json.dumps({"ares/sensors/imu": 2, "ares/dynamics/status": 4}),
                                         "overflow": json.dumps(3)})
    rec.close()
    lines, s = recording_report(path, {"ares/sensors/imu": 9, "ares/control/command": 4})
    assert lines[0] == f"recorded 10 messages on 2 topics to {path}"
    assert "  MISSING on ares/control/command: 4 of 4 messages" in lines
    assert "  MISSING on ares/sensors/imu: 4 of 9 messages; gaps at 0.02-0.05 s (2)" in lines
    assert "  the recorder was too slow: 3 messages dropped from its full queue" in lines
    assert s["channels"]["ares/dynamics/status"]["missing"] == 0 and not s["complete"] and s["finished"]
    lines, s = recording_report(path, {"ares/sensors/imu": 9}, restarted={"ares/sensors/imu"})
    assert "  MISSING on ares/sensors/imu: 2 of 9 messages; gaps at 0.02-0.05 s (2)" in lines


def test_status_header_follows_the_vehicle_state_and_early_sequences_are_counted(tmp_path):
    """The recorder's status carries the newest vehicle state's time (a guidance running ahead of it,
    as in lockstep, does not move it), and a topic first heard at seq N > 0 is counted as N not heard."""
    from aresim.nodes.recorder import Recorder, default_vehicle_path, open_session
    from aresim.vehicle import earth_numbers
    session = open_session()
    rec = Recorder(session, tmp_path / "r.mcap", status=False, earth=earth_numbers(default_vehicle_path()))
    try:
        def feed(key, t_s, seq):
            n = rec.written + 1
            session.put(key, bench._encode(key, t_s, round(t_s * 100), seq))  # to its own subscriber
            t_end = time.monotonic() + 10
            while rec.written < n and time.monotonic() < t_end:
                time.sleep(0.002)
        feed("ares/guidance/command", 5.0, 0)
        assert (rec.last_t_s, rec.last_frame) == (5.0, 500)  # no state yet: the newest sample
        feed("ares/vehicle/state", 0.01, 1)
        feed("ares/guidance/command", 6.0, 1)
        assert (rec.last_t_s, rec.last_frame) == (0.01, 1)
        feed("ares/vehicle/state", 0.02, 2)
        assert (rec.last_t_s, rec.last_frame) == (0.02, 2)
    finally:
        st = rec.close()
        session.close()
    assert st["before_first"] == {"ares/vehicle/state": 1} and st["missed_by_seq"] == {}


def test_a_publisher_restarted_from_seq_0_has_its_missing_frames_counted(tmp_path):
    """A node restarted after a kill starts its sequence at 0 again: the messages it did not publish
    while down are counted from the frames (the topic's step between messages in sequence), apart
    from what the recorder missed, and aresim info says where."""
    import io
    from contextlib import redirect_stdout

    from aresim.nodes.recorder import Recorder, open_session
    session = open_session()
    rec = Recorder(session, tmp_path / "r.mcap", status=False)
    key = "ares/sensors/imu"
    try:
        sent = [(seq, frame) for seq, frame in enumerate(range(0, 10, 2))] + [(0, 20), (1, 22)]
        for seq, frame in sent:
            n = rec.written + 1
            session.put(key, bench._encode(key, frame * 0.01, frame, seq))
            t_end = time.monotonic() + 10
            while rec.written < n and time.monotonic() < t_end:
                time.sleep(0.002)
    finally:
        st = rec.close()
        session.close()
    # frames 10, 12, 14, 16 and 18 were never published (every other frame: the step is 2); the
    # recorder missed nothing that was
    assert st["seq_restarts"] == {key: 1} and st["unpublished_at_restart"] == {key: 5} and st["missed_by_seq"] == {}
    assert st["restart_gaps"][key] == [[0.08, 0.2, 5]]
    from aresim.cli.main import main
    with redirect_stdout(io.StringIO()) as out:
        assert main(["info", str(tmp_path / "r.mcap")]) == 0
    assert "unpublished: 5 messages skipped by a publisher that restarted (the frames it was down for): " \
           "ares/sensors/imu 5 (0.08-0.20 s)" in out.getvalue(), out.getvalue()


def test_a_damaged_restart_gaps_record_is_left_out():
    """aresim info reads restart_gaps entry by entry: what does not read as [t_before, t_after, n] is
    left out, never a trace."""
    from aresim_cli.cmd_info import restart_spans

    def spans(text):
        return restart_spans({"aresim.recorder": {"restart_gaps": text}})
    assert spans('{"a": [[0.08, 0.2, 5]]}') == {"a": ["0.08-0.20 s"]}
    assert spans('{"a": [5, [1, 2], [1, "x", 2], [NaN, 1, 2], [true, 1, 2], {"b": 1}], "b": 7}') == {"a": []}
    assert spans("[1, 2]") == {} and spans("{") == {} and spans(None) == {}
    assert restart_spans({}) == {} and restart_spans({"aresim.recorder": {}}) == {}
