"""Replay timing, selection, loop and progress; reader and recovery of torn files in process."""
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader

from aresim.recording.reader import has_summary, info, read_messages
from aresim.recording.recover import recover
from test_recorder import ROOT, aresim, bench, flight_mcap, per_channel, start_recorder, stop  # noqa: F401


def test_rate_and_window(tmp_path, flight_mcap):
    """--rate 4 over sim time [2, 6] s takes about 1 s of wall time and sends exactly that window."""
    out = tmp_path / "rec.mcap"
    port = bench.free_port()
    rec = start_recorder(out, port, "--no-status")
    t0 = time.monotonic()
    r = aresim("replay", str(flight_mcap), "--rate", "4", "--start", "2", "--end", "6", "--connect",
               f"tcp/127.0.0.1:{port}", "--progress")
    wall = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    time.sleep(0.3)
    assert stop(rec) == 0
    assert "replay [" in r.stderr and "rate 4x" in r.stderr  # the progress line
    src = [m for m in read_messages(flight_mcap) if 2.0 <= m.publish_time / 1e9 <= 6.0]
    got = list(read_messages(out))
    # frames 200..600 of the state, IMU and control, every tenth of the guidance, every twentieth of the
    # condition, and the recorder's transform of every fourth state (25 Hz)
    assert len(got) == len(src) == 3 * 401 + 41 + 21 + 101
    assert min(m.publish_time for m in got) == 2_000_000_000 and max(m.publish_time for m in got) == 6_000_000_000
    # recorded timing: receive times follow the sim timeline / 4
    span = (got[-1].log_time - got[0].log_time) / 1e9
    assert 0.95 <= span <= 1.3, span
    assert wall < 8


def test_timeline_is_sim_time_not_log_time(tmp_path, flight_mcap):
    """The in-process flight was written in 0.1 s of wall time; replay at rate 10 of 1 s of sim time
    still takes 0.1 s per sim second, as the publish times say."""
    from aresim.recording.replay import replay
    t0 = time.monotonic()
    res = replay(flight_mcap, None, rate=10.0, start_s=0.0, end_s=1.0, progress=None)
    wall = time.monotonic() - t0
    assert res["published"] == 320 and 0.09 <= wall <= 2.0  # log times span ~10 ms: 1 ms at 10x


def test_topics_filter_and_loop(tmp_path, flight_mcap):
    out = tmp_path / "rec.mcap"
    port = bench.free_port()
    rec = start_recorder(out, port, "--no-status")
    p = subprocess.Popen([sys.executable, "-m", "aresim.cli", "replay", str(flight_mcap), "--rate", "20", "--end",
                          "0.5", "--loop", "--topics", "ares/guidance/*", "--connect", f"tcp/127.0.0.1:{port}"],
                         cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.5)
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=20) == 0
    time.sleep(0.3)
    assert stop(rec) == 0
    got = per_channel(out)
    assert set(got) == {"ares/guidance/command"}
    assert len(got["ares/guidance/command"]) >= 12  # several passes of the 6 guidance messages
    one_pass = [m.data for m in read_messages(flight_mcap, topics=["ares/guidance/*"], end_ns=500_000_000)]
    assert got["ares/guidance/command"][:12] == one_pass * 2


def test_replay_errors(flight_mcap, tmp_path):
    rrd = ("--rerun", f"save:{tmp_path / 'r.rrd'}")
    r = aresim("replay", "/nonexistent.mcap")
    assert r.returncode == 2 and "no such file" in r.stderr
    r = aresim("replay", str(ROOT / "pyproject.toml"), "--max", "--no-publish", *rrd)
    assert r.returncode == 2 and "not an MCAP" in r.stderr
    r = aresim("replay", str(flight_mcap), "--no-publish", "--start", "500", *rrd)
    assert r.returncode == 2 and r.stderr.strip() == "aresim replay: error: no message in the selection (--start/--end/--topics)"
    assert not (tmp_path / "r.rrd").exists()  # nothing started before the selection was known empty
    r = aresim("replay", str(flight_mcap), "--max", "--no-publish")
    assert r.returncode == 2 and r.stderr.strip() == ("aresim replay: error: --no-publish leaves nowhere to replay "
                                                      "to: add --rerun MODE or --foxglove")
    r = aresim("replay", str(flight_mcap), "--rerun", "bogus", "--no-publish")
    assert r.returncode == 2 and "--rerun must be" in r.stderr
    r = aresim("recover", str(ROOT / "pyproject.toml"), "--out", "/tmp/x.mcap")
    assert r.returncode == 2 and "not an MCAP" in r.stderr


def test_recover_torn_files_keeps_a_prefix(tmp_path, flight_mcap):
    """Cut a recorder-style file (small chunks) anywhere: recovery keeps every whole chunk before the
    cut, bytes and times intact, and writes a complete file."""
    from aresim.recording.writer import McapRecorder
    src = [m for m in read_messages(flight_mcap) if m.topic != "ares/vehicle/transform"]
    path = tmp_path / "small_chunks.mcap"
    rec = McapRecorder(str(path), metadata={"k": "v"}, attachments=[("a.toml", b"x = 1\n")], flush_new_channels=True)
    rec.flush()
    for i, m in enumerate(src):
        rec.write(m.topic, m.data, m.log_time, m.publish_time, m.sequence)
        if i % 16 == 15:
            rec.flush()
    rec.close()
    data = path.read_bytes()
    whole = recover(path, tmp_path / "whole.mcap")
    assert whole["messages"] == len(src) and not whole["truncated"]
    for frac in (0.85, 0.5, 0.2371):  # the data section ends at 87 % of this file: its summary lists 400 chunks
        cut = tmp_path / f"cut{frac}.mcap"
        cut.write_bytes(data[: int(len(data) * frac)])
        assert not has_summary(cut)
        out = tmp_path / f"fixed{frac}.mcap"
        rep = recover(cut, out)
        assert rep["truncated"]
        got = list(read_messages(out))
        assert [(m.topic, m.data, m.log_time, m.publish_time, m.sequence) for m in got] == \
            [(m.topic, m.data, m.log_time, m.publish_time, m.sequence) for m in src[: len(got)]]
        assert len(got) >= frac * len(src) - 16 * 3 - 60
        with open(out, "rb") as f:
            assert make_reader(f).get_summary().statistics.message_count == len(got)
        meta = info(out)
        assert meta["metadata"]["aresim.run"] == {"k": "v"} and meta["attachments"] == [("a.toml", 6)]
    # reading a torn file directly stops quietly at the tear
    assert 0 < len(list(read_messages(tmp_path / "cut0.5.mcap"))) < len(src)


def test_recover_refuses_same_file(tmp_path, flight_mcap):
    with pytest.raises(ValueError):
        recover(flight_mcap, flight_mcap)


def test_a_replay_never_sends_the_live_tools_own_topics(tmp_path, flight_mcap):  # noqa: F811
    """A recording that holds a recorder's status and transforms, replayed into a live recorder of the
    same name: the live recorder's status channel is its own alone (one pid, no sequence gap or
    restart) and its transforms are its own of the replayed states, not the recorded ones again."""
    port = bench.free_port()
    first = tmp_path / "first.mcap"
    rec = start_recorder(first, port, name="recorder")
    r = aresim("replay", str(flight_mcap), "--max", "--connect", f"tcp/127.0.0.1:{port}")
    assert r.returncode == 0, r.stderr
    time.sleep(1.5)  # a status message or two (1 Hz)
    assert stop(rec) == 0
    recorded = per_channel(first)
    assert recorded.get("ares/recorder/status") and recorded.get("ares/vehicle/transform")

    port = bench.free_port()
    second = tmp_path / "second.mcap"
    rec = start_recorder(second, port, name="recorder")
    r = aresim("replay", str(first), "--max", "--connect", f"tcp/127.0.0.1:{port}")
    assert r.returncode == 0, r.stderr
    time.sleep(1.5)
    assert stop(rec) == 0
    got = per_channel(second)
    st = bench.recorder_stats(second)
    assert "ares/recorder/status" not in st["missed_by_seq"] and "ares/recorder/status" not in st["seq_restarts"]
    from aresim.messages.types import STATUS, decode
    pids = {decode(STATUS, d)["pid"] for d in got["ares/recorder/status"]}
    assert pids == {rec.pid}
    assert len(got["ares/vehicle/state"]) == len(recorded["ares/vehicle/state"])
    assert len(got["ares/vehicle/transform"]) == len(recorded["ares/vehicle/transform"]) == len(
        recorded["ares/vehicle/state"]) // 4 + 1
    for key in ("ares/vehicle/state", "ares/vehicle/condition", "ares/sensors/imu", "ares/guidance/command",
                "ares/control/command"):
        assert got[key] == recorded[key]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_wait_for_subscribers(flight_mcap, sig):
    """A replay waiting for subscribers (none come) stops at SIGINT or SIGTERM, not at the end of --wait."""
    p = subprocess.Popen([sys.executable, "-m", "aresim.cli", "replay", str(flight_mcap), "--max", "--wait", "600"],
                         cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t_end = time.monotonic() + 60
        line = ""
        while "read" not in line and time.monotonic() < t_end:  # the file is read: the wait has begun
            line = p.stderr.readline()
        time.sleep(0.5)
        p.send_signal(sig)
        t0 = time.monotonic()
        p.wait(timeout=15)
        assert time.monotonic() - t0 < 5
    finally:
        p.kill()
        p.communicate()
