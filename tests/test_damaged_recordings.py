"""Damaged recordings: read as far as they are readable, every skip reported, nothing invented.

A small flight is recorded with small chunks; copies of it are cut, bit-flipped and holed, by hand
and by Hypothesis, and read by ``scan``, ``recover`` and the commands that read MCAP.
"""
import io
import re
from contextlib import redirect_stderr, redirect_stdout
from datetime import timedelta

import pytest
from aresim.cli.main import main
from aresim.recording.flight_log import write_flight
from aresim.recording.reader import has_summary, read_messages
from aresim.recording.recover import recover
from aresim.recording.scan import NoMessages, NotMcap, ScanReport, scan
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Message

from aresim import vehicle
from aresim.flight import simulate

CHUNK = 16 * 1024

BOUND = timedelta(seconds=30)  # no example may take longer: a hang is a failure, not a wait


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A 4 s flight in about twenty chunks, its bytes, its messages and its chunk table."""
    path = tmp_path_factory.mktemp("dmg") / "clean.mcap"
    veh = vehicle.load()
    write_flight(veh, simulate(veh, 4.0), path, {"command": "test"}, chunk_size=CHUNK)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    msgs = {(m.topic, m.log_time, m.data) for m in read_messages(path)}
    chunks = sorted((c.chunk_start_offset, c.chunk_length, c.message_start_time, c.message_end_time)
                    for c in summary.chunk_indexes)
    return Clean((path, path.read_bytes(), msgs, chunks))


class Clean(tuple):
    """(path, bytes, messages, chunks), with a repr short enough for Hypothesis' reports."""

    def __repr__(self):
        return f"<clean recording {self[0].name}: {len(self[2])} messages in {len(self[3])} chunks>"


def run_cli(*args):
    """aresim in process: (exit status, stdout, stderr); an exception escaping main fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def messages_in(path, report=None):
    return [(m.topic, m.log_time, m.data) for m in read_messages(path, report=report)]


def test_an_intact_file_reads_whole(clean):
    path, _data, msgs, chunks = clean
    rep = ScanReport()
    got = messages_in(path, rep)
    assert rep.intact and rep.describe() == "intact"
    assert len(got) == len(msgs) == rep.messages and len(chunks) >= 10 and rep.chunks == len(chunks)


def chunk_messages(data, start, topics):
    """The (topic, log_time, data) of the messages in the chunk record at byte ``start``."""
    from aresim.recording.scan import _open_chunk, _parse
    (_op, chunk), _end = _parse(data, start, len(data))
    return {(topics[m.channel_id], m.log_time, m.data) for m in _open_chunk(chunk)[0] if isinstance(m, Message)}


@pytest.mark.parametrize("which", [1, "middle", -2])
def test_recover_keeps_every_message_outside_one_damaged_chunk(tmp_path, clean, which):
    path, data, msgs, chunks = clean
    k = len(chunks) // 2 if which == "middle" else which
    start, length, _t0, _t1 = chunks[k]
    with open(path, "rb") as f:
        topics = {i: c.topic for i, c in make_reader(f).get_summary().channels.items()}
    in_chunk = chunk_messages(data, start, topics)
    bad = bytearray(data)
    bad[start + length // 2:start + length // 2 + 8] = b"\xa5" * 8  # inside the chunk's compressed data
    src = tmp_path / "bad.mcap"
    src.write_bytes(bytes(bad))
    rep = recover(src, tmp_path / "out.mcap")
    kept = set(messages_in(tmp_path / "out.mcap"))
    assert has_summary(tmp_path / "out.mcap")
    assert rep["bad_chunks"] == 1 and in_chunk and kept == msgs - in_chunk
    assert rep["lost"] == len(in_chunk) and rep["messages"] == len(msgs) - len(in_chunk)


def test_a_hole_and_a_cut_are_skipped_and_counted(tmp_path, clean):
    path, data, msgs, chunks = clean
    start, length, _a, _b = chunks[5]
    holed = tmp_path / "hole.mcap"
    holed.write_bytes(data[:start + 100] + data[start + length + 500:])
    rep = ScanReport()
    got = set(messages_in(holed, rep))
    # the hole moved the summary away from where the footer says: the losses come from the gaps in the
    # sequence numbers, a floor (a channel with no message after the hole would not be counted)
    assert got < msgs and rep.damaged and rep.lost == len(msgs) - len(got) and rep.lost_from == "sequence", rep
    assert "unreadable region" in rep.describe() and f"at least {rep.lost:,} messages lost" in rep.describe(), rep.describe()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:chunks[7][0] + 50])
    rep = ScanReport()
    got = set(messages_in(cut, rep))
    assert got < msgs and rep.truncated_at is not None and "cut short at byte" in rep.describe()


def test_nothing_readable_is_an_error_not_an_empty_success(tmp_path, clean):
    _path, data, _msgs, chunks = clean
    for name, blob in (("head.mcap", data[:100]), ("magic.mcap", data[:8]), ("short.mcap", data[:7])):
        f = tmp_path / name
        f.write_bytes(blob)
        with pytest.raises(NoMessages):
            recover(f, tmp_path / "r.mcap")
        assert not (tmp_path / "r.mcap").exists() and not (tmp_path / "r.mcap.part").exists()
        for args in (("info", str(f)), ("recover", str(f), "--out", str(tmp_path / "r.mcap")),
                     ("view", str(f), "--rrd", str(tmp_path / "v.rrd")),
                     ("plot", str(f), "--out", str(tmp_path / "figs")),
                     ("replay", str(f), "--max", "--no-publish", "--rerun", "save:" + str(tmp_path / "p.rrd"))):
            code, _out, err = run_cli(*args)
            assert code == 2 and "no readable message" in err and len(err.strip().splitlines()) == 1, (args, err)
        assert not (tmp_path / "v.rrd").exists() and not (tmp_path / "figs").exists()
    text = tmp_path / "text.mcap"
    text.write_bytes(b"hello\n" * 9)
    with pytest.raises(NotMcap):
        list(scan(text))


damage = st.one_of(
    st.tuples(st.just("cut"), st.floats(0.0, 1.0)),
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)), min_size=1, max_size=6)),
    st.tuples(st.just("hole"), st.floats(0.0, 1.0), st.integers(1, 40_000)),
)


def _damaged(data, d):
    n = len(data)
    if d[0] == "cut":
        return data[:int(d[1] * n)]
    if d[0] == "flip":
        b = bytearray(data)
        for where, mask in d[1]:
            b[min(n - 1, int(where * n))] ^= mask
        return bytes(b)
    a = int(d[1] * n)
    return data[:a] + data[a + d[2]:]


@settings(max_examples=60, deadline=BOUND, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(d=damage)
def test_damaged_files_never_give_invented_messages_or_a_false_complete_file(tmp_path, clean, d):
    _path, data, msgs, _chunks = clean
    src = tmp_path / "d.mcap"
    src.write_bytes(_damaged(data, d))
    out = tmp_path / "r.mcap"
    out.unlink(missing_ok=True)
    rep = ScanReport()
    try:
        got = messages_in(src, rep)
    except NotMcap:
        assert _damaged(data, d)[:8] != data[:8]
        return
    assert set(got) <= msgs  # a message that is read is a message that was written, bit for bit
    assert rep.messages == len(got)
    if len(got) < len(msgs):
        assert not rep.intact and rep.describe() != "intact"
    try:
        r = recover(src, out)
    except NoMessages:
        assert not got and not out.exists()
        return
    assert has_summary(out) and set(messages_in(out)) == set(got) and r["messages"] == len(got)


@settings(max_examples=25, deadline=BOUND, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(d=damage, command=st.sampled_from(["info", "recover", "view"]))
def test_commands_on_damaged_files_exit_0_or_2_with_one_line(tmp_path, clean, d, command):
    _path, data, _msgs, _chunks = clean
    src = tmp_path / "d.mcap"
    src.write_bytes(_damaged(data, d))
    extra = {"info": [], "recover": ["--out", str(tmp_path / "r.mcap")], "view": ["--rrd", str(tmp_path / "v.rrd")]}
    code, _out, err = run_cli(command, str(src), *extra[command])
    assert code in (0, 2), err
    assert "Traceback" not in err and "internal error" not in err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and err.startswith(f"aresim {command}: error: "), err
    else:
        assert re.search(r"(read|kept) [\d,]+ messages|messages:", err + _out), err


OUTPUTS = [
    ("run", "--duration", "1", "--out", "{bad}/a.mcap"),
    ("run", "--duration", "1", "--out", "{dir}"),
    ("run", "--duration", "1", "--out", "{tmp}/a.mcap", "--plots", "{file}"),
    ("recover", "{rec}", "--out", "{bad}/r.mcap"),
    ("plot", "{rec}", "--out", "{file}"),
    ("view", "{rec}", "--rrd", "{bad}/v.rrd"),
    ("view", "{rec}", "--rerun", "save:{dir}"),
    ("montecarlo", "--runs", "2", "--out", "{file}"),
    ("launch", "--duration", "1", "--record", "{bad}/l.mcap"),
    ("launch", "--duration", "1", "--summary", "{dir}"),
    ("record", "--out", "{bad}/rec.mcap", "--duration", "1"),
    ("timing-effect", "--duration", "30", "--json", "{bad}/t.json"),
    ("margins", "--out", "{file}"),
    ("checkcase", "1", "--out", "{bad}/c.csv"),
]


@pytest.mark.parametrize("args", OUTPUTS, ids=lambda a: " ".join(a[:1] + a[-2:-1]))
def test_unwritable_outputs_are_refused_before_any_work(tmp_path, clean, args):
    file = tmp_path / "plain.txt"
    file.write_text("x")
    names = {"bad": str(file), "dir": str(tmp_path), "file": str(file), "tmp": str(tmp_path), "rec": str(clean[0])}
    argv = [a.format(**names) for a in args]
    code, _out, err = run_cli(*argv)
    option = next(a for i, a in enumerate(args) if a.startswith("--")
                  and any(k in args[i + 1] for k in ("{bad}", "{dir}", "{file}")))
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert option.split()[0] in err and ("is a file" in err or "is a directory" in err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain.txt"]


def test_scan_yields_records_in_file_order(clean):
    path, _data, _msgs, _chunks = clean
    times = [r.log_time for r in scan(path) if isinstance(r, Message)]
    assert times and times[0] == 0


def test_an_interrupted_write_leaves_no_file_that_reads_complete(tmp_path, monkeypatch):
    from aresim.recording import flight_log
    veh = vehicle.load()
    flight = simulate(veh, 1.0)
    real = flight_log.flight_messages

    def cut(*a, **k):
        for i, m in enumerate(real(*a, **k)):
            if i == 200:
                raise KeyboardInterrupt
            yield m
    monkeypatch.setattr(flight_log, "flight_messages", cut)
    with pytest.raises(KeyboardInterrupt):
        write_flight(veh, flight, tmp_path / "run.mcap")
    assert list(tmp_path.iterdir()) == []


def _write_messages(path, src, **writer_options):
    """An MCAP file of the messages ``src`` (read_messages' records), in their order."""
    from aresim.recording.mcap_out import McapWriter
    with open(path, "wb") as f:
        w = McapWriter(f, **writer_options)
        w.start()
        sids, cids = {}, {}
        for m in src:
            if m.schema_name not in sids:
                sids[m.schema_name] = w.register_schema(m.schema_name, m.schema_encoding, m.schema_data)
            if m.topic not in cids:
                cids[m.topic] = w.register_channel(m.topic, m.message_encoding, sids[m.schema_name])
            w.add_message(cids[m.topic], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()


def test_losses_are_counted_from_message_indexes_where_a_file_has_them(tmp_path, clean):
    """A file written with message-index records (older recordings, recover's output) and a damaged
    chunk with its summary gone: the index records after the chunk count its messages."""
    path, _data, msgs, _chunks = clean
    src = list(read_messages(path))
    indexed = tmp_path / "indexed.mcap"
    _write_messages(indexed, src, chunk_size=CHUNK, message_indexes=True)
    with open(indexed, "rb") as f:
        summary = make_reader(f).get_summary()
    c = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[3]
    assert c.message_index_length > 0
    data = bytearray(indexed.read_bytes())
    mid = c.chunk_start_offset + c.chunk_length // 2
    data[mid:mid + 8] = b"\xa5" * 8
    cut = tmp_path / "bad.mcap"
    cut.write_bytes(bytes(data[:summary.chunk_indexes[-1].chunk_start_offset]))  # the summary gone too
    rep = ScanReport()
    got = messages_in(cut, rep)
    assert rep.bad_chunks == 1 and rep.lost_from == "indexes" and rep.lost > 0
    assert rep.lost + len(got) <= len(msgs)


EMPTY = [("run", "--duration", "1", "--out", ""), ("run", "--duration", "1", "--out", "{tmp}/a.mcap", "--plots", " "),
         ("montecarlo", "--runs", "1", "--out", ""), ("margins", "--out", ""), ("linearize", "--time", "60", "--plot", ""),
         ("launch", "--check", "--record", ""), ("view", "{rec}", "--rrd", ""), ("info", ""),
         ("record", "--out", "{tmp}/r.mcap", "--name", "", "--duration", "1")]


@pytest.mark.parametrize("args", EMPTY, ids=lambda a: " ".join(a[:1] + a[-2:-1]))
def test_an_empty_value_is_refused_naming_the_option_not_read_as_the_default(tmp_path, clean, monkeypatch, args):
    monkeypatch.chdir(tmp_path)  # a default output would land here
    argv = [a.format(tmp=str(tmp_path), rec=str(clean[0])) for a in args]
    code, _out, err = run_cli(*argv)
    where = next((a for a, b in zip(args, args[1:]) if not b.strip() and a.startswith("--")), "file")
    assert code == 2 and err.strip() == f"aresim {args[0]}: error: argument {where}: empty value", err
    assert list(tmp_path.iterdir()) == []


ENDPOINTS = [("replay", "{rec}", "--max", "--listen", "tcp/127.0.0.1:99999"), ("record", "--out", "{tmp}/r.mcap", "--connect",
             "tcp/127.0.0.1:abc"), ("topic", "list", "--connect", "tcp/127.0.0.1:70000"),
             ("view", "--connect", "tcp/8.8.8.8:7447"), ("view", "--listen", "bogus")]


@pytest.mark.parametrize("args", ENDPOINTS, ids=lambda a: " ".join(a[:1] + a[-1:]))
def test_a_bad_endpoint_is_refused_before_anything_starts(tmp_path, clean, args):
    code, _out, err = run_cli(*[a.format(tmp=str(tmp_path), rec=str(clean[0])) for a in args])
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    reason = "has the form PROTOCOL/HOST:PORT" if ":" not in args[-1] else (
        "not on loopback" if "8.8.8.8" in args[-1] else "port must be")
    assert f"argument {args[-2]}: endpoint '{args[-1]}'" in err and reason in err, err
    assert list(tmp_path.iterdir()) == []


REFUSED = [
    (("replay", "{rec}", "--max", "--loop", "--rerun", "save:{tmp}/r.rrd"), "--loop replays until SIGINT"),
    (("replay", "{rec}", "--max", "--wait", "1", "--no-publish", "--rerun", "save:{tmp}/r.rrd"), "--wait waits for Zenoh"),
    (("replay", "{rec}", "--max", "--rerun-hz", "10"), "--rerun-hz is the Rerun logging rate"),
    (("view", "{rec}", "--rerun", "off"), "--rerun off shows nothing"),
    (("view", "{rec}", "--rrd", "{tmp}/a.rrd", "--rerun", "save:{tmp}/b.rrd"), "--rrd writes a file and serves nothing"),
    (("view", "{rec}", "--rerun", "save:{tmp}/b.rrd", "--web-port", "9100"), "--rerun save:PATH writes a file and serves"),
    (("view", "{rec}", "--rrd", "{tmp}/a.rrd", "--connect", "tcp/127.0.0.1:7447"), "--connect and --listen are for the live"),
    (("replay", "{rec}", "--max", "--start", "1e300"), "--start must be at most 1e9 s"),
    (("linearize", "--time", "10", "--plot", "{tmp}/map.bogus"), "--plot {tmp}/map.bogus: the name must end in one of .png"),
    (("linearize", "--time", "10", "--plot", "{tmp}"), "--plot {tmp} is a directory, not a file"),
    (("record", "--duration", "1", "--out", "{tmp}/r.mcap", "--launch-file", "{tmp}"),
     "--launch-file: cannot read launch file {tmp}: Is a directory"),
    (("record", "--duration", "1", "--out", "{tmp}/r.mcap", "--launch-file", "{rec}"), "--launch-file: clean.mcap: not valid TOML"),
    (("montecarlo", "--runs", "2", "--first", "9223372036854775807", "--out", "{tmp}/mc"),
     "--first 9223372036854775807 with 2 runs: the last index passes 2**63 - 1"),
    (("montecarlo", "--runs", "1", "--first", "99999999999999999999", "--out", "{tmp}/mc"),
     "argument --first: must be in [0, 2**63)"),
    (("montecarlo", "--runs", "1", "--threads", "100000", "--out", "{tmp}/mc"), "argument --threads: must be in 1 .. 1024"),
    (("montecarlo", "--runs", "1", "--scheduler", "tcp://127.0.0.1:99999", "--out", "{tmp}/mc"), "port 1-65535"),
    (("run", "--duration", "1", "--no-record", "--case", "99999999999999999999"), "argument --case: must be in [0, 2**63)"),
    # options that the others make meaningless are refused, not ignored
    (("run", "--duration", "1", "--no-record", "--out", "{tmp}/a.mcap"), "--out names the recording that --no-record"),
    (("run", "--duration", "1", "--no-record", "--noise-seed", "3"), "--noise-seed seeds the sensor noise: give --sensor-noise"),
    (("montecarlo", "--runs", "1", "--worker-threads", "4", "--out", "{tmp}/mc"), "--worker-threads is per Dask worker"),
    (("margins", "--axes", "pitch,"), "--axes takes pitch and/or yaw, each once"),
    (("montecarlo", "--runs", "2", "--scheduler", "tcp://127.0.0.1:1", "--out", "{tmp}/mc"),
     "--scheduler tcp://127.0.0.1:1: cannot reach the Dask scheduler: Connection refused"),
    (("margins", "--step", "1e308"), "--step must be at most half the flight (64 s) for two slices or more"),
    (("margins", "--axes", "pitch,pitch"), "--axes takes pitch and/or yaw, each once"),
    (("record", "--duration", "1", "--out", "{tmp}/r.mcap", "--meta", "=x"), "--meta takes KEY=VALUE, got '=x'"),
    (("record", "--duration", "1", "--out", "{tmp}/r.mcap", "--name", "a/b"), "--name is a word of the status key"),
    (("record", "--duration", "1", "--out", "{tmp}/r.mcap", "--name", "**"), "--name is a word of the status key"),
    (("view", "{rec}", "--hz", "1e308", "--rrd", "{tmp}/h.rrd"), "argument --hz: must be at most 1000 Hz"),
    (("replay", "{rec}", "--max", "--no-publish", "--rerun", "save:{tmp}/h.rrd", "--rerun-hz", "1e308"),
     "argument --rerun-hz: must be at most 1000 Hz"),
    # names the file system or the writers cannot take, refused before any work
    (("run", "--duration", "1", "--out", "{tmp}/" + "x" * 300 + ".mcap"), "a name in the path is longer than 255 bytes"),
    (("view", "{rec}", "--rrd", "{tmp}/" + "x" * 300 + ".rrd"), "a name in the path is longer than 255 bytes"),
    (("run", "--duration", "1", "--out", "{tmp}/run\udcff.mcap"), "the path is not valid UTF-8"),
    (("recover", "{rec}", "--out", "{tmp}/o\udcff.mcap"), "the path is not valid UTF-8"),
]


def test_a_full_disk_or_a_file_size_limit_is_one_line_and_leaves_no_file(tmp_path, clean):
    """A write the machine refuses (here a file-size limit, EFBIG; a full disk, ENOSPC, takes the same
    path) stops the command with exit 2 and one line naming the output, and no cut file stays."""
    import subprocess
    import sys
    for blocks, args in ((40, ["view", str(clean[0]), "--rrd", str(tmp_path / "v.rrd")]),
                         (40, ["recover", str(clean[0]), "--out", str(tmp_path / "r.mcap")]),
                         (40, ["replay", str(clean[0]), "--max", "--no-publish", "--rerun", f"save:{tmp_path / 'p.rrd'}"]),
                         (40, ["run", "--duration", "5", "--out", str(tmp_path / "f.mcap")]),
                         (0, ["export-fsw", "--out", str(tmp_path / "p.h")]),
                         (0, ["margins", "--step", "60", "--json", str(tmp_path / "m.json")]),
                         (0, ["linearize", "--time", "60", "--plot", str(tmp_path / "pz.png")])):
        cmd = " ".join(f"'{a}'" for a in [sys.executable, "-m", "aresim.cli", *args])
        r = subprocess.run(["bash", "-c", f"ulimit -f {blocks}; exec {cmd}"], capture_output=True, text=True, timeout=120)
        last = r.stderr.strip().splitlines()[-1]
        assert r.returncode == 2 and "File too large" in last, r.stderr
        assert "Traceback" not in r.stderr and ("writing --" in last or str(tmp_path) in last), last
        assert list(tmp_path.iterdir()) == [], (args, list(tmp_path.iterdir()))


@pytest.mark.parametrize("args,words", REFUSED, ids=lambda a: " ".join(a[:1] + a[-2:-1]) if isinstance(a, tuple) else "")
def test_out_of_range_values_and_wrong_files_are_refused_in_one_line(tmp_path, clean, args, words):
    names = {"tmp": str(tmp_path), "rec": str(clean[0])}
    code, _out, err = run_cli(*[a.format(**names) for a in args])
    assert code == 2 and len(err.strip().splitlines()) == 1 and words.format(**names) in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_file_cut_in_its_summary_says_so_where_every_message_is_whole(tmp_path, clean):
    _path, data, msgs, _chunks = clean
    f = tmp_path / "cut.mcap"
    f.write_bytes(data[:len(data) - 40])  # into the footer and the summary, after the data section
    assert set(messages_in(f)) == msgs and not has_summary(f)
    code, _out, err = run_cli("view", str(f), "--rrd", str(tmp_path / "v.rrd"))
    assert code == 0 and "(every message intact, the summary missing); aresim recover rebuilds it" in err, err
    code, _out, err = run_cli("plot", str(f), "--out", str(tmp_path / "figs"))
    assert code == 0 and "(every message intact, the summary missing); aresim recover rebuilds it" in err, err
    code, _out, err = run_cli("recover", str(f), "--out", str(tmp_path / "r.mcap"))
    assert code == 0 and f"{f}: every message intact, the summary missing; kept {len(msgs):,} messages" in err, err


def test_a_recorder_refuses_a_vehicle_file_that_cannot_fly(tmp_path, tmp_path_factory):
    """record --vehicle F attaches F to the recording: a file whose Earth numbers read but whose
    inertia no body has is refused before anything is written."""
    src = vehicle.DEFAULT_VEHICLE.read_text()
    old = "inertia_liftoff = { value = [1.2634e6, 2.8797e8, 2.8798e8,"
    assert old in src
    bad = tmp_path_factory.mktemp("vehicle") / "bad.toml"
    bad.write_text(src.replace(old, "inertia_liftoff = { value = [1.2634e6, 2.8797e8, 1e3,"))
    code, _out, err = run_cli("record", "--duration", "1", "--out", f"{tmp_path}/r.mcap", "--vehicle", str(bad))
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "field 'mass.inertia_liftoff' breaks the triangle inequality" in err
    assert list(tmp_path.iterdir()) == []


OWN_INPUT = [
    (("view", "{rec}", "--rrd", "{rec}"), "--rrd {rec} is also the recording shown"),
    (("view", "{rec}", "--rerun", "save:{rec}"), "--rerun save: {rec} is also the recording shown"),
    (("replay", "{rec}", "--max", "--no-publish", "--rerun", "save:{rec}"), "is also the recording replayed"),
    (("recover", "{rec}", "--out", "{rec}"), "--out {rec} is also the input file"),
    (("export-fsw", "--out", "{veh}", "--vehicle", "{veh}"), "--out {veh} is also the vehicle file"),
    (("run", "--duration", "1", "--out", "{veh}", "--vehicle", "{veh}"), "--out {veh} is also the vehicle file"),
    (("run", "--duration", "1", "--out", "{tmp}/x", "--plots", "{tmp}/x"), "--out {tmp}/x is also the --plots folder"),
    (("checkcase", "1", "--out", "{tmp}/c.csv", "--plots", "{tmp}/c.csv"), "--plots {tmp}/c.csv is also the --out table"),
    (("margins", "--json", "{veh}", "--vehicle", "{veh}"), "--json {veh} is also the vehicle file"),
    (("run", "--duration", "1", "--out", "/dev/null"), "--out /dev/null is not a regular file"),
    (("launch", "--duration", "1", "--rerun", "save:{tmp}/same", "--summary", "{tmp}/same"),
     "--summary {tmp}/same is also the --rerun file"),
    (("timing", "--config", "{own}/launch.toml", "--duration", "1", "--json", "{own}/launch.toml"),
     "--json {own}/launch.toml is also the launch file"),
    (("plot", "{own}/fig05.png", "--out", "{own}"), "--out {own}: the command writes fig05.png there, which is the recording"),
    (("montecarlo", "{own}/report.txt", "--runs", "1", "--out", "{own}"),
     "--out {own}: the command writes report.txt there, which is the campaign file"),
]


@pytest.mark.parametrize("args,words", OWN_INPUT, ids=lambda a: " ".join(a[:1] + a[-2:-1]) if isinstance(a, tuple) else "")
def test_an_output_that_is_an_input_or_a_device_is_refused_and_nothing_changes(tmp_path, tmp_path_factory, clean,
                                                                                args, words):
    """The writers replace their target with a finished file: given the command's own input (or a
    device) as the output, that input would be gone. Refused in one line, every file as it was."""
    keep = tmp_path_factory.mktemp("own")
    rec, veh = keep / "own.mcap", keep / "own.toml"
    rec.write_bytes(clean[1])
    veh.write_bytes(vehicle.DEFAULT_VEHICLE.read_bytes())
    # inputs under the names a command writes in its --out folder
    (keep / "fig05.png").write_bytes(clean[1])
    camp = (vehicle.DEFAULT_VEHICLE.parent / "campaign_reference.toml").read_text()
    (keep / "report.txt").write_text(camp)
    from aresim.launch.spec import DEFAULT_LAUNCH
    launch_text = DEFAULT_LAUNCH.read_text()
    (keep / "launch.toml").write_text(launch_text)
    names = {"tmp": str(tmp_path), "rec": str(rec), "veh": str(veh), "own": str(keep)}
    code, _out, err = run_cli(*[a.format(**names) for a in args])
    assert code == 2 and len(err.strip().splitlines()) == 1 and words.format(**names) in err, err
    assert rec.read_bytes() == clean[1] and veh.read_bytes() == vehicle.DEFAULT_VEHICLE.read_bytes()
    assert (keep / "fig05.png").read_bytes() == clean[1] and (keep / "report.txt").read_text() == camp and (keep / "launch.toml").read_text() == launch_text
    assert list(tmp_path.iterdir()) == []


def test_damaged_metadata_and_attachments_are_left_out_of_the_view():
    """A recording's fault plan, gaps and attached vehicle feed the view; damaged ones (wrong types,
    strings, infinities, a planet no vehicle file may hold) are left out or replaced by the reference
    vehicle's numbers instead of crashing the view."""
    from aresim.recording.fault_lane import recorded_gaps, recorded_plan
    from aresim.recording.vehicle_scene import vehicle_numbers
    assert recorded_plan({"faults": "[1, 2]"}) == {}
    assert recorded_plan({"faults": '{"dynamics": {"kill_at_s": 1e999, "delay_ms": 2}}'}) == {"dynamics": {"delay_ms": 2.0}}
    assert recorded_gaps({"gaps": '{"ares/vehicle/state": [["a", 1, 2], [1e999, 1, 1e999], [1.5, 3, 4]]}'}) == \
        [(1.5, "ares/vehicle/state", 4)]
    ref = vehicle_numbers(None)
    text = vehicle.DEFAULT_VEHICLE.read_text()
    for old, new in (("re_ft = { value = 20925646.0", "re_ft = { value = 1.0"),
                     ("flattening = { value = 0.0033528131778969143", "flattening = { value = 1.0"),
                     ("omega_e_rad_s = { value = 7.2921e-5", "omega_e_rad_s = { value = inf")):
        assert old in text
        assert vehicle_numbers(text.replace(old, new).encode()) == ref, new


def test_a_recording_without_a_topic_the_figures_need_is_one_line(tmp_path, clean):
    src = [m for m in read_messages(clean[0]) if m.topic != "ares/vehicle/condition"]
    path = tmp_path / "no_condition.mcap"
    _write_messages(path, src)
    code, _out, err = run_cli("plot", str(path), "--out", str(tmp_path / "figs"))
    assert code == 2 and err.strip().splitlines() == [f"aresim plot: error: {path}: recording lacks topic(s) "
                                                      "ares/vehicle/condition"], err
    assert not (tmp_path / "figs").exists()


def test_the_view_says_how_many_payloads_the_contract_refused(tmp_path, clean):
    """A message framed and CRC-checked whose payload is not a valid message of its topic (a state
    with a NaN, a truncated body) is skipped by the view, and its read line counts it by topic."""
    import math
    import struct
    from collections import namedtuple

    path = clean[0]
    nan_at = struct.pack("<d", math.nan)
    M = namedtuple("M", "topic schema_name schema_encoding schema_data message_encoding log_time data "
                        "publish_time sequence")
    src, bad = [], 0
    for m in read_messages(path):
        data = m.data
        if m.topic == "ares/vehicle/state" and bad < 3:
            # the first double of the payload made NaN: t_s (field 1, wire type 1)
            assert data[0] == 0x09
            data, bad = data[:1] + nan_at + data[9:], bad + 1
        src.append(M(m.topic, m.schema_name, m.schema_encoding, m.schema_data, m.message_encoding,
                     m.log_time, data, m.publish_time, m.sequence))
    damaged = tmp_path / "refused.mcap"
    _write_messages(damaged, src)
    code, _out, err = run_cli("view", str(damaged), "--rrd", str(tmp_path / "v.rrd"))
    assert code == 0, err
    line = err.splitlines()[0]
    assert "intact" not in line and "3 messages skipped whose payload the contract refuses (ares/vehicle/state 3)" in line
    code, _out, err = run_cli("view", str(path), "--rrd", str(tmp_path / "w.rrd"))
    assert code == 0 and "(intact)" in err.splitlines()[0]
    # replay leaves them out too (a live subscriber would refuse them), and says so
    code, _out, err = run_cli("replay", str(damaged), "--no-publish", "--max", "--rerun", f"save:{tmp_path / 'r.rrd'}")
    assert code == 0, err
    assert "3 messages skipped whose payload the contract refuses (ares/vehicle/state 3)" in err.splitlines()[0]
    n_data = sum(1 for m in src if m.topic in ("ares/vehicle/state", "ares/vehicle/condition", "ares/sensors/imu",
                                              "ares/control/command", "ares/guidance/command"))
    assert f"replayed {n_data - 3} messages" in err, err
    only_bad = tmp_path / "only_bad.mcap"
    _write_messages(only_bad, [m for m in src if m.topic == "ares/vehicle/state"][:3])
    code, _out, err = run_cli("replay", str(only_bad), "--no-publish", "--max", "--rerun", f"save:{tmp_path / 'o.rrd'}")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "the contract refuses the payload of every message selected (ares/vehicle/state 3)" in err


def test_an_output_that_is_the_campaigns_vehicle_file_is_refused(tmp_path, tmp_path_factory):
    """run --campaign F --case K: the vehicle file the campaign names is an input too, known once the
    campaign is read; --summary or --out given its path is refused and it stays as it was."""
    keep = tmp_path_factory.mktemp("camp")
    veh = keep / "own.toml"
    veh.write_bytes(vehicle.DEFAULT_VEHICLE.read_bytes())
    text = (vehicle.DEFAULT_VEHICLE.parent / "campaign_reference.toml").read_text()
    assert 'vehicle = "ares_i.toml"' in text
    camp = keep / "camp.toml"
    camp.write_text(text.replace('vehicle = "ares_i.toml"', f'vehicle = "{veh}"'))
    for extra in (["--no-record", "--summary", str(veh)], ["--out", str(veh)]):
        code, _out, err = run_cli("run", "--duration", "1", "--case", "0", "--campaign", str(camp), *extra)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert f"{veh} is also the vehicle file the campaign names" in err, err
        assert veh.read_bytes() == vehicle.DEFAULT_VEHICLE.read_bytes()
    assert list(tmp_path.iterdir()) == []


def test_an_attachment_failing_its_crc_is_left_out_and_said(tmp_path, clean):
    """The attached vehicle file with one number changed under its CRC: info says so, recover leaves
    it out (it does not give it a fresh, valid CRC), and the view draws with the reference instead."""
    from aresim.recording.reader import info
    data = bytearray(clean[1])
    key = b"gimbal_limit_deg = { value = 10.0"
    i = data.find(key)
    assert i > 0
    data[i + len(key) - 4:i + len(key)] = b"40.0"
    bad = tmp_path / "att.mcap"
    bad.write_bytes(bytes(data))
    rep = info(bad)
    assert rep["attachments"] == [] and not rep["scan"].intact
    assert rep["scan"].describe() == "attachment 'ares_i.toml' failing the CRC left out"
    assert info(clean[0])["attachments"] and info(clean[0])["scan"].intact
    code, _out, err = run_cli("recover", str(bad), "--out", str(tmp_path / "r.mcap"))
    assert code == 0 and "attachment 'ares_i.toml' failing the CRC left out" in err, err
    again = info(tmp_path / "r.mcap")
    assert again["attachments"] == [] and again["scan"].intact and again["messages"] == len(clean[2])


def test_a_cut_is_placed_after_the_last_whole_record(tmp_path, clean):
    """A file cut inside a record: the records before it are whole and read (the run's metadata
    too), and the cut is placed where the cut record begins (by the file's own indexes)."""
    from aresim.recording.reader import info
    path, data, _msgs, chunks = clean
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    att = summary.attachment_indexes[0]
    for cut_in, start in ((att.offset + 100, att.offset), (chunks[1][0] + 100, chunks[1][0])):
        f = tmp_path / f"cut{cut_in}.mcap"
        f.write_bytes(data[:cut_in])
        rep = info(f)
        assert rep["scan"].truncated_at == start, (cut_in, rep["scan"].truncated_at, start)
        assert "aresim.run" in rep["metadata"]
        assert rep["scan"].describe().endswith(f"cut short at byte {start:,} of {cut_in:,}")


def test_damage_says_what_it_is_and_what_it_took(tmp_path, clean):
    """Why a chunk was skipped (its CRC, its compression, a record inside it), bytes after the file's
    end, and an attachment the summary lists that a damaged region took, each named."""
    import struct
    import zlib

    import zstandard
    path, data, msgs, chunks = clean
    start, length, _t0, _t1 = chunks[3]
    (_op, chunk), _end = __import__("aresim.recording.scan", fromlist=["_parse"])._parse(data, start, len(data))
    # a record inside that does not frame, re-compressed with a CRC that holds
    plain = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)

    def rebuilt(inner, crc):
        """The file with chunk 3 made of these records and CRC (start, end, uncompressed size, CRC,
        compression, then the compressed records, as the MCAP chunk record lays them out)."""
        comp = zstandard.ZstdCompressor().compress(bytes(inner))
        head = struct.pack("<QQQI", chunk.message_start_time, chunk.message_end_time, len(inner), crc)
        body = head + struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(comp)) + comp
        return data[:start] + struct.pack("<BQ", 0x06, len(body)) + body + data[start + length:]
    inner = bytearray(plain)
    pos = 0
    while inner[pos] != 0x05:  # the first message record
        pos += 9 + struct.unpack_from("<Q", inner, pos + 1)[0]
    inner[pos + 1:pos + 9] = struct.pack("<Q", 1 << 60)  # its length past the chunk
    flipped = bytearray(plain)
    flipped[-3] ^= 0xFF  # a byte of the last message's payload
    for name, blob, words in (
            ("frame.mcap", rebuilt(inner, zlib.crc32(inner)), "1 chunk skipped (1 holding a record that does not frame)"),
            ("crc.mcap", rebuilt(flipped, zlib.crc32(plain)), "1 chunk skipped (1 failing the CRC)"),
            ("tail.mcap", data + b"\0" * 300, "300 bytes after the end of the file ignored")):
        f = tmp_path / name
        f.write_bytes(blob)
        rep = ScanReport()
        messages_in(f, rep)
        assert words in rep.describe() and not rep.intact, (name, rep.describe())
    # the vehicle file's attachment record given a length past the file: the region is skipped, the
    # summary's statistics say no message went with it, its attachment index names what did
    i = next(i for i in range(len(data)) if data[i] == 0x09 and data[i + 29:i + 40] == b"ares_i.toml")
    f = tmp_path / "att.mcap"
    f.write_bytes(data[:i + 1] + struct.pack("<Q", 1 << 40) + data[i + 9:])
    rep = ScanReport()
    assert set(messages_in(f, rep)) == msgs
    assert "no message lost (the summary's statistics); attachment 'ares_i.toml' lost in the damage" in rep.describe()


def test_a_file_whose_every_payload_is_refused_is_said_so(tmp_path, clean):
    """Every payload of the drawn topics garbage (framed, CRC-checked): the view and the replay say the
    contract refuses them all, naming the topics, and write nothing."""
    src = [m._replace(data=b"\xff" * 7) for m in read_messages(clean[0])]
    path = tmp_path / "garbage.mcap"
    _write_messages(path, src)
    for args, words in ((("view", str(path), "--rrd", str(tmp_path / "g.rrd")), "every message the view draws"),
                        (("replay", str(path), "--max", "--no-publish", "--rerun", f"save:{tmp_path}/p.rrd"),
                         "every message selected")):
        code, _out, err = run_cli(*args)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert f"the contract refuses the payload of {words} (ares/control/command 400" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["garbage.mcap"]


def test_a_contract_topic_on_a_foreign_channel_is_named_not_decoded(tmp_path, clean):
    """The state's topic on a JSON channel of another schema: plot says what the channel holds
    instead of reporting the bytes as a payload the protobuf codec cannot parse."""
    src = [m._replace(message_encoding="json", schema_name="my.Thing", schema_encoding="jsonschema", schema_data=b"{}")
           if m.topic == "ares/vehicle/state" else m for m in read_messages(clean[0])]
    path = tmp_path / "foreign.mcap"
    _write_messages(path, src)
    code, _out, err = run_cli("plot", str(path), "--out", str(tmp_path / "figs"))
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert ("ares/vehicle/state: its channel holds json messages of schema 'my.Thing', not the contract's "
            "protobuf aresim.VehicleState") in err, err
    assert not (tmp_path / "figs").exists()


def _verify(*args):
    """python -m aresim.launch.verify in a process of its own (a read that hangs is a failure after
    60 s, not a hung test run): (exit status, stdout, stderr)."""
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "aresim.launch.verify", *map(str, args)], capture_output=True,
                       text=True, timeout=60)
    return r.returncode, r.stdout, r.stderr


def _summary_record(data, opcode):
    """(offset, length) of the first record of ``opcode`` in the summary section of an MCAP file."""
    import struct
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 20)[0]
    pos = summary_start
    while data[pos] != opcode:
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    return pos, struct.unpack_from("<Q", data, pos + 1)[0]


def test_verify_refuses_a_chunk_failing_its_crc_before_comparing(tmp_path, clean):
    """A flipped byte in one chunk: verify names the file and the chunk, exit 2, no report; the
    undamaged file compares equal (so the refusal is the damage's, not the flight's)."""
    path, data, _msgs, chunks = clean
    code, out, err = _verify(path)
    assert code == 0 and out.count('"identical": true') == 5, out + err
    for k in (len(chunks) // 2, len(chunks) - 2):
        start, length, _t0, _t1 = chunks[k]
        bad = bytearray(data)
        bad[start + length // 2] ^= 0xFF
        f = tmp_path / f"flip{k}.mcap"
        f.write_bytes(bytes(bad))
        code, out, err = _verify(f)
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, (code, out, err)
        rep = ScanReport()
        messages_in(f, rep)
        assert rep.bad_chunk_at == [(start, "failing the CRC")], rep.bad_chunk_at
        assert err.startswith(f"verify: {f}: damaged, not compared: the chunk at byte {start:,} failing the CRC "
                              f"(1 chunk skipped (1 failing the CRC); {rep.lost:,} messages lost"), err
        assert "Traceback" not in err


def test_verify_reads_a_fifo_a_foreign_file_and_a_garbled_length_as_the_other_readers_do(tmp_path, clean):
    """A named pipe is no file (not opened: reading it would wait for a writer); an MCAP file of
    other topics holds nothing to compare; a chunk whose inner record lengths are garbled is damage,
    not a crash of the MCAP package's reader."""
    import json
    import os
    import struct

    from mcap.writer import Writer
    fifo = tmp_path / "f.mcap"
    os.mkfifo(fifo)
    code, out, err = _verify(fifo)
    assert (code, out, err.strip()) == (2, "", f"verify: file {fifo} is not a file")
    assert run_cli("info", str(fifo))[2].strip().endswith(f"file {fifo} is not a file")
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as fh:
        w = Writer(fh)
        w.start()
        cid = w.register_channel(topic="/foo", message_encoding="json",
                                 schema_id=w.register_schema(name="Foo", encoding="jsonschema", data=b"{}"))
        for i in range(100):
            w.add_message(channel_id=cid, log_time=i * 10**7, publish_time=i * 10**7, data=json.dumps({"x": i}).encode())
        w.finish()
    code, out, err = _verify(foreign)
    assert (code, out, err.strip()) == (2, "", f"verify: {foreign} holds no message of the contract's data "
                                               f"topics to verify")
    # a message record inside a chunk given a length past 2**63 (the chunk's CRC made to hold): damage,
    # which the MCAP package's reader took for an index it could not fit
    import zlib

    import zstandard
    from aresim.recording.scan import _parse
    _path, data, _msgs, chunks = clean
    start, length, _t0, _t1 = chunks[4]
    (_op, chunk), _end = _parse(data, start, len(data))
    inner = bytearray(zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size))
    pos = 0
    while inner[pos] != 0x05:
        pos += 9 + struct.unpack_from("<Q", inner, pos + 1)[0]
    inner[pos + 1:pos + 9] = struct.pack("<Q", (1 << 64) - 9)
    comp = zstandard.ZstdCompressor().compress(bytes(inner))
    body = (struct.pack("<QQQI", chunk.message_start_time, chunk.message_end_time, len(inner), zlib.crc32(inner))
            + struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(comp)) + comp)
    f = tmp_path / "len.mcap"
    f.write_bytes(data[:start] + struct.pack("<BQ", 0x06, len(body)) + body + data[start + length:])
    code, out, err = _verify(f)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"verify: {f}: damaged, not compared: the chunk at byte {start:,} holding a record that "
                          f"does not frame (1 chunk skipped (1 holding a record that does not frame)"), err


def test_a_summary_failing_its_crc_is_damage_and_its_statistics_are_not_believed(tmp_path, clean):
    """One bit of the Statistics record flipped (its message count) and a chunk damaged: the file is
    not complete, the summary is said to fail its CRC, and the messages lost are counted from the
    sequence numbers across the skipped chunk, not from the statistics' wrong count."""
    import json
    path, data, msgs, chunks = clean
    pos, _length = _summary_record(data, 0x0B)
    with open(path, "rb") as f:
        topics = {i: c.topic for i, c in make_reader(f).get_summary().channels.items()}
    start, length, _t0, _t1 = chunks[len(chunks) // 2]
    in_chunk = chunk_messages(data, start, topics)
    for name, chunk_too in (("stats.mcap", False), ("both.mcap", True)):
        bad = bytearray(data)
        bad[pos + 9] ^= 0x01  # the low bit of message_count
        if chunk_too:
            bad[start + length // 2] ^= 0xFF
        f = tmp_path / name
        f.write_bytes(bytes(bad))
        rep = ScanReport()
        got = set(messages_in(f, rep))
        assert got == (msgs - in_chunk if chunk_too else msgs)
        assert not rep.intact and not has_summary(f)
        if chunk_too:
            assert rep.lost_from == "sequence" and rep.lost == len(in_chunk) > 0, (rep.lost, len(in_chunk))
        else:
            assert rep.lost == 0 and rep.describe() == "the summary failing its CRC, ignored"
        assert rep.summary == "failing its CRC"
        code, out, err = run_cli("info", str(f))
        assert code == 0 and f"({len(bad):,} bytes, summary failing its CRC (aresim recover rebuilds it))" in out, out
        assert "damage:      " in out and "the summary failing its CRC, ignored" in out, out
        code, out, err = run_cli("info", "--json", str(f))
        j = json.loads(out)
        assert (j["complete"], j["truncated"], j["messages"]) == (False, False, len(got))
        assert j["damage"].endswith("the summary failing its CRC, ignored") and j["lost_messages"] == rep.lost
        code, _out, err = run_cli("recover", str(f), "--out", str(tmp_path / f"r{name}"))
        assert code == 0 and "intact" not in err and "the summary failing its CRC, ignored" in err, err
        code, out, err = _verify(f)
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
        assert "damaged, not compared" in err and "the summary failing its CRC, ignored" in err, err


def test_a_file_cut_after_its_data_is_cut_short_in_the_json_and_the_recovery_record(tmp_path, clean):
    """The last bytes of the closing magic gone: every message whole, no summary; info's JSON says
    what its text says (not complete, cut short), and so does recover's aresim.recovery record."""
    import json
    _path, data, msgs, _chunks = clean
    f = tmp_path / "cut.mcap"
    f.write_bytes(data[:-6])
    code, out, _err = run_cli("info", str(f))
    assert code == 0 and f"({len(data) - 6:,} bytes, no summary (aresim recover rebuilds it))" in out, out
    code, out, _err = run_cli("info", "--json", str(f))
    j = json.loads(out)
    assert (j["complete"], j["truncated"], j["messages"], j["lost_messages"]) == (False, True, len(msgs), 0)
    assert j["damage"] == "every message intact, the summary missing"
    rep = recover(f, tmp_path / "r.mcap")
    assert rep["truncated"] and rep["damage"] == "every message intact, the summary missing"
    with open(tmp_path / "r.mcap", "rb") as fh:
        meta = next(dict(m.metadata) for m in make_reader(fh).iter_metadata() if m.name == "aresim.recovery")
    assert json.loads(meta["truncated"]) is True and meta["damage"] == "every message intact, the summary missing"
    code, out, err = _verify(f)
    assert (code, out) == (2, "") and err.strip() == (f"verify: {f}: not a complete recording (every message "
                                                       f"intact, the summary missing); aresim recover rebuilds it")
    whole = tmp_path / "whole.mcap"
    whole.write_bytes(data)
    assert json.loads(run_cli("info", "--json", str(whole))[1])["truncated"] is False
