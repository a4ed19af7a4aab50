"""The standalone tools as a user runs them: ``aresim info`` on a recording, ``aresim topic`` on a
running node set, and record / replay that find each other with no endpoint options."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def aresim(*args, env=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "aresim.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture()
def registry(tmp_path, monkeypatch):
    """A registry of our own, so that tools of other tests or of the user are not found."""
    d = tmp_path / "registry"
    monkeypatch.setenv("ARESIM_REGISTRY", str(d))
    return {**os.environ, "ARESIM_REGISTRY": str(d), "RERUN_ANALYTICS": "false"}


@pytest.fixture(scope="module")
def flight5(tmp_path_factory):
    out = tmp_path_factory.mktemp("f") / "f5.mcap"
    r = aresim("run", "--duration", "5", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_info_lists_topics_counts_rates_and_schemas(flight5):
    r = aresim("info", str(flight5))
    assert r.returncode == 0, r.stderr
    assert "sim time:    0.000 .. 5.000 s (5.000 s)" in r.stdout
    lines = {ln.split()[0]: ln.split() for ln in r.stdout.splitlines() if ln.startswith("ares/")}
    assert lines["ares/vehicle/state"][1:4] == ["501", "100.00", "aresim.VehicleState"]
    assert lines["ares/guidance/command"][1:3] == ["50", "10.00"]
    assert lines["ares/vehicle/transform"][3] == "foxglove.FrameTransform"
    j = json.loads(aresim("info", str(flight5), "--json").stdout)
    # states, conditions (5 Hz), transforms (25 Hz), IMU and control samples, guidance
    assert j["complete"] and j["messages"] == 501 + 26 + 126 + 500 * 2 + 50 and j["sim_time_s"] == [0.0, 5.0]


def test_info_says_what_the_recorder_missed_and_refused_and_leaves_damaged_counts_out(tmp_path, flight5):
    """A live recording's own counts (the recorder's metadata): messages it never received, by gaps
    in their sequence numbers, and payloads its checks refused; a damaged record of them is left out."""
    from aresim.cli.cmd_info import recorder_counts
    from aresim.recording.mcap_out import McapWriter
    from aresim.recording.reader import read_messages
    out = tmp_path / "live.mcap"
    with open(out, "wb") as f:
        w = McapWriter(f)
        w.start()
        sids, cids = {}, {}
        for m in read_messages(flight5):
            if m.schema_name not in sids:
                sids[m.schema_name] = w.register_schema(m.schema_name, m.schema_encoding, m.schema_data)
            if m.topic not in cids:
                cids[m.topic] = w.register_channel(m.topic, m.message_encoding, sids[m.schema_name])
            w.add_message(cids[m.topic], m.log_time, m.data, m.publish_time, m.sequence)
        w.add_metadata("aresim.recorder", {"missed_by_seq": json.dumps({"ares/sensors/status": 2, "ares/vehicle/state": 0}),
                                           "rejected": json.dumps({"ares/control/command": 3}),
                                           "before_first": json.dumps({"ares/guidance/status": 4})})
        w.finish()
    r = aresim("info", str(out))
    assert r.returncode == 0, r.stderr
    lines = {ln.split(":")[0]: ln for ln in r.stdout.splitlines()}
    assert lines["missed"].endswith("(gaps in their sequence numbers; node status goes out best effort): "
                                    "ares/sensors/status 2")
    assert lines["rejected"].endswith("not written: ares/control/command 3")
    assert lines["not heard"].endswith("(published before it subscribed, or lost): ares/guidance/status 4")
    j = json.loads(aresim("info", str(out), "--json").stdout)
    assert j["missed_by_recorder"] == {"ares/sensors/status": 2} and j["rejected_by_recorder"] == {"ares/control/command": 3}
    assert j["before_first_by_recorder"] == {"ares/guidance/status": 4}
    plain = aresim("info", str(flight5))
    assert "missed:" not in plain.stdout and json.loads(aresim("info", str(flight5), "--json").stdout)["missed_by_recorder"] is None
    for bad in ("[1, 2]", '{"a": -1}', '{"a": 1.5}', "not json", '{"a": true}'):
        assert recorder_counts({"aresim.recorder": {"missed_by_seq": bad}}, "missed_by_seq") is None, bad
    assert recorder_counts({"aresim.recorder": "x"}, "missed_by_seq") is None


def test_info_on_bad_files_is_one_line(tmp_path, flight5):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(flight5.read_bytes()[:100])
    text = tmp_path / "t.mcap"
    text.write_text("hello\n")
    for f, words in ((tmp_path / "none.mcap", "no such file"), (cut, "no readable message"), (text, "not an MCAP")):
        r = aresim("info", str(f))
        assert r.returncode == 2 and words in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_topic_list_echo_hz_on_a_running_node_set(tmp_path, registry):
    import signal
    import time
    la = subprocess.Popen([sys.executable, "-m", "aresim.cli", "launch", "--clock", "realtime", "--duration", "25",
                           "--port-base", "auto"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, env=registry)
    try:
        for line in la.stdout:
            if "starting the realtime clock" in line:
                break
        lst = aresim("topic", "list", "--window", "1.5", env=registry)
        assert lst.returncode == 0, lst.stderr
        rates = {ln.split()[0]: float(ln.split()[1]) for ln in lst.stdout.splitlines()}
        assert rates["ares/vehicle/state"] == pytest.approx(100.0, rel=0.05)
        assert rates["ares/guidance/command"] == pytest.approx(10.0, rel=0.2)
        echo = aresim("topic", "echo", "ares/control/command", "--count", "3", "--fields", "frame,delta_y_cmd_rad,held",
                      env=registry)
        assert echo.returncode == 0, echo.stderr
        rows = echo.stdout.strip().splitlines()
        assert len(rows) == 3 and all(r.startswith("ares/control/command  frame: ") and "held: 0" in r for r in rows)
        frames = [int(r.split("frame: ")[1].split()[0]) for r in rows]
        assert frames == sorted(frames) and frames[-1] - frames[0] == 2
        hz = aresim("topic", "hz", "ares/sensors/imu", "--duration", "2.2", env=registry)
        assert hz.returncode == 0, hz.stderr
        last = hz.stdout.strip().splitlines()[-1]
        assert float(last.split("average rate ")[1].split()[0]) == pytest.approx(100.0, rel=0.02), last
        bad = aresim("topic", "echo", "ares/control/command", "--fields", "speed", "--count", "1", env=registry)
        assert bad.returncode == 2 and "has no field 'speed'" in bad.stderr
        wild = aresim("topic", "hz", "ares/**", "--duration", "1", env=registry)
        assert wild.returncode == 2 and "topic hz measures one topic" in wild.stderr
        # --duration kept: two rates in 2 s while the set publishes on; the wall time holds the start-up
        # too (several seconds on a loaded machine), so it only bounds a run to the set's end (25 s)
        t0 = time.monotonic()
        hz = aresim("topic", "hz", "ares/vehicle/state", "--duration", "2", env=registry)
        assert hz.returncode == 0 and len(hz.stdout.splitlines()) == 2 and time.monotonic() - t0 < 12.0, hz.stdout
        # a wildcard echo with --fields: a type without them is said once, not shown as rejected
        some = aresim("topic", "echo", "ares/sensors/*", "--fields", "q_meas_bi", "--duration", "2.5", env=registry)
        assert some.returncode == 0 and "rejected" not in some.stdout, some.stdout
        assert "ares/sensors/status  (aresim.NodeStatus has no field 'q_meas_bi')" in some.stdout.splitlines()
        # Ctrl-C (SIGINT at its default, as from a terminal): 130, one line, no trace
        dfl = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
               "os.execv(sys.executable, [sys.executable, '-m', 'aresim.cli', *sys.argv[1:]])")
        ec = subprocess.Popen([sys.executable, "-c", dfl, "topic", "echo", "ares/vehicle/state"], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=registry)
        assert ec.stdout.readline().startswith("ares/vehicle/state")  # echoing, past its start-up
        ec.send_signal(signal.SIGINT)
        _, err = ec.communicate(timeout=10)
        assert ec.returncode == 130 and err.strip() == "aresim topic echo: interrupted", (ec.returncode, err)
        # an echo and an hz left running when the node set ends stop after --wait s of silence
        tails = [subprocess.Popen([sys.executable, "-m", "aresim.cli", "topic", verb, "ares/guidance/command",
                                   "--wait", "2"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True, env=registry) for verb in ("echo", "hz")]
    finally:
        la.wait(timeout=60)
    assert la.returncode == 0
    t_end = time.monotonic()
    for tail in tails:
        assert tail.wait(timeout=15) == 0 and time.monotonic() - t_end < 6.0
        err = tail.stderr.read()
        assert "no message on ares/guidance/command for 2 s: stopped" in err, err


def test_a_live_view_that_hears_nothing_keeps_no_file(tmp_path, registry):
    rrd = tmp_path / "live.rrd"
    r = aresim("view", "--duration", "1", "--rerun", f"save:{rrd}", env=registry)
    assert r.returncode == 2 and "error: no message heard: is a node set running?" in r.stderr and not rrd.exists(), r.stderr


def test_topic_tools_that_hear_nothing_say_so_in_one_line(registry):
    """No node set: list, echo and hz each end with one line naming what they waited for, exit 2."""
    for args, words in ((("list", "--window", "1"), "no message heard in 1 s"),
                        (("echo", "ares/sensors/imu", "--wait", "1"), "no message on ares/sensors/imu in 1 s"),
                        (("hz", "bogus/topic", "--wait", "1.5"), "no message on bogus/topic in 1.5 s")):
        r = aresim("topic", *args, env=registry)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and words in r.stderr and r.stdout == "", (args, r.stderr)


def test_record_and_replay_find_each_other_without_endpoints(tmp_path, registry, flight5):
    out = tmp_path / "rec.mcap"
    rec = subprocess.Popen([sys.executable, "-m", "aresim.cli", "record", "--out", str(out), "--duration", "8"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=registry)
    assert rec.stdout.readline().strip() == "ready"
    assert len(list(Path(registry["ARESIM_REGISTRY"]).glob("*.json"))) == 1  # the recorder announced itself
    r = aresim("replay", str(flight5), "--max", env=registry)
    assert r.returncode == 0, r.stderr
    rec.wait(timeout=30)
    assert rec.returncode == 0, rec.stderr.read()
    from aresim.recording.reader import info
    i = info(out)
    st = {k: json.loads(v) for k, v in i["metadata"]["aresim.recorder"].items()}
    assert {t: i["counts"][t] for t in ("ares/vehicle/state", "ares/sensors/imu", "ares/control/command")} == \
        {"ares/vehicle/state": 501, "ares/sensors/imu": 500, "ares/control/command": 500}
    assert sum(st["missed_by_seq"].values()) == 0
    assert i["metadata"]["aresim.run"]["command"] == "aresim record --out rec.mcap --duration 8"  # as typed
    assert not list(Path(registry["ARESIM_REGISTRY"]).glob("*.json"))  # and left the registry


def test_replay_publishes_data_channels_only(tmp_path, registry):
    """A node-set recording holds the nodes' status channels: replayed, they would mix with the live
    tools' own; replay sends the four data topics."""
    from aresim.recording.replay import replay
    from aresim.recording.writer import McapRecorder
    from aresim.messages.types import STATUS, encode
    path = tmp_path / "with_status.mcap"
    rec = McapRecorder(str(path))
    msg = {"t_s": 0.0, "frame": 0, "seq": 0, "stamp_ns": 1, "node": "recorder", "pid": 1, "rate_hz": 1.0,
           "cycles": 0, "overruns": 0, "rejected": 0}
    rec.write("ares/recorder/status", encode(STATUS, msg), 0, 0)
    rec.close()
    assert replay(path, session=None, max_speed=True)["published"] == 0


@pytest.mark.parametrize("args, words", [
    (["record", "--out", "x.mcap", "--duration", "nan"], "argument --duration: must be a finite number, got 'nan'"),
    (["view", "x.mcap", "--duration", "-1"], "argument --duration: must be positive, got '-1'"),
    (["run", "--duration", "inf"], "argument --duration: must be a finite number, got 'inf'"),
    (["replay", "x.mcap", "--rate", "0"], "argument --rate: must be positive, got '0'"),
    (["replay", "x.mcap", "--start", "-3"], "argument --start: must be >= 0, got '-3'"),
    (["launch", "--duration", "ten"], "argument --duration: not a number: 'ten'"),
    (["topic", "list", "--window", "0"], "argument --window: must be positive"),
    (["nosuch"], "invalid choice: 'nosuch'"),
    (["topic", "echo", "ares/**/x**"], "'ares/**/x**' is not a valid Zenoh key expression"),
    (["launch", "--port-base", "70000", "--check"], "--port-base must leave room"),
    (["launch", "--duration", "900", "--check"], "--duration must be at most 600 s"),
    (["run", "--duration", "0.001"], "--duration must be in [0.01, 133] s: at least one frame"),
    (["launch", "--duration", "0.001", "--check"], "--duration (or duration_s) must be in [0.01, 133] s"),
    # past the data's end (the thrust table and its tail) the spent stage would fly into the Earth
    (["run", "--duration", "600", "--no-record"], "--duration must be in [0.01, 133] s"),
    (["launch", "--duration", "300", "--check"], "the model has no ground"),
    (["montecarlo", "--runs", "2", "--duration", "0.001", "--out", "/tmp/never-written"], "--duration must be in [0.01, 133] s"),
    (["timing-effect", "--duration", "200"], "--duration must be in [0.01, 133] s"),
    (["topic", "list", "--window", "1e300"], "argument --window: must be at most 3600 s"),
    (["topic", "echo", "ares/control/command", "--wait", "1e10"], "argument --wait: must be at most 3600 s"),
    (["margins", "--step", "50", "--json", "/tmp/m.json", "--out", "/tmp/m.json"], "--json /tmp/m.json is also the --out folder"),
    (["margins", "--step", "50", "--out", "/tmp/m4", "--json", "/tmp/m4/margins.csv"], "is inside the --out folder"),
    (["run", "--duration", "0.015", "--no-record"], "--duration must be a whole number of 10 ms frames, got 0.015"),
    (["linearize", "--time", "10", "--plot", "/tmp/.png"], "the file needs a name before its extension"),
    (["record", "--out", "/tmp/never.mcap", "--duration", "1", "--meta", "a=1", "--meta", "a=2"], "--meta a given twice"),
    # a signal fault is sent on the wall clock, so realtime only, and within the flight
    (["launch", "--fault", "dynamics:kill_at_s=5", "--check"], "needs the realtime clock"),
    (["launch", "--clock", "realtime", "--duration", "2", "--fault", "dynamics:kill_at_s=5", "--check"],
     "fault 'kill_at_s' = 5 s of node 'dynamics' is not within the 2 s flight"),
    (["launch", "--fault", "dynamics:delay_ms=1e300", "--check"], "field 'delay_ms' must be at most 1000"),
    (["montecarlo", "--runs", "100000000"], "--runs must be at most 1,000,000"),
    (["margins", "--step", "0.001"], "--step must be at least 0.5 s"),
    (["launch", "--config", "aresim/data/nesc/reference/SHA256SUMS"], "SHA256SUMS: not valid TOML"),
])
def test_bad_numbers_and_options_are_one_line(args, words):
    r = aresim(*args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and words in r.stderr, r.stderr
    assert "usage" not in r.stderr and "Traceback" not in r.stderr


def test_a_vehicle_that_cannot_fly_is_an_error_not_a_flight(tmp_path):
    """Vehicle data that pass every field's check but fly no flight: a state that stops being finite
    (a cg 1,000 ft off the axis) or a vehicle that sinks (thrust barely above the weight, less the
    exit pressure at sea level) is one line and exit 2, not a summary of NaN or of -90,000 ft."""
    from aresim.vehicle import DEFAULT_VEHICLE
    text = DEFAULT_VEHICLE.read_text()
    cases = {"cg.toml": ("cg_liftoff_ft = { value = [220.31, 0.02,", "cg_liftoff_ft = { value = [220.31, 1000.0,"),
             "heavy.toml": ("liftoff_weight_lbf = { value = 2.0e6", "liftoff_weight_lbf = { value = 2.95e6")}
    for name, (old, new) in cases.items():
        assert old in text
        (tmp_path / name).write_text(text.replace(old, new, 1))
    r = aresim("run", "--vehicle", str(tmp_path / "cg.toml"), "--no-record")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "the flight diverged: its state is not finite" in r.stderr
    r = aresim("linearize", "--time", "60", "--vehicle", str(tmp_path / "cg.toml"), "--model", "rigid")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "the flight diverged: its state is not finite" in r.stderr
    r = aresim("run", "--vehicle", str(tmp_path / "heavy.toml"), "--no-record")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "the vehicle is below the ground at t = 25.9" in r.stderr
    # a campaign's case of that vehicle: the error alone, not the case's banner before it
    camp = (DEFAULT_VEHICLE.parent / "campaign_reference.toml").read_text()
    assert 'vehicle = "ares_i.toml"' in camp
    (tmp_path / "camp.toml").write_text(camp.replace('vehicle = "ares_i.toml"', f'vehicle = "{tmp_path / "cg.toml"}"'))
    r = aresim("run", "--no-record", "--duration", "30", "--case", "0", "--campaign", str(tmp_path / "camp.toml"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "the flight diverged" in r.stderr, r.stderr
    # the analyses' operating points come from a flight too: none from one that does not fly
    for cmd in (("linearize", "--time", "60"), ("margins", "--step", "60", "--axes", "pitch", "--controller", "paper")):
        r = aresim(*cmd, "--vehicle", str(tmp_path / "heavy.toml"))
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "the vehicle is below the ground" in r.stderr, cmd


def test_a_foxglove_port_in_use_is_refused_before_anything_starts(tmp_path, flight5):
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        for args in (["launch", "--check", "--foxglove", str(port)],
                     ["replay", str(flight5), "--max", "--no-publish", "--foxglove", str(port)]):
            r = aresim(*args)
            assert r.returncode == 2 and r.stderr.strip() == (
                f"aresim {args[0]}: error: --foxglove {port}: the port is in use on 127.0.0.1"), r.stderr
    # an address the machine does not have (TEST-NET-1) is not a port in use
    r = aresim("replay", str(flight5), "--max", "--no-publish", "--foxglove", "8765", "--foxglove-bind", "192.0.2.1")
    assert r.returncode == 2 and r.stderr.strip() == (
        "aresim replay: error: --foxglove-bind 192.0.2.1: not an address of this machine"), r.stderr


def test_a_cache_folder_that_cannot_be_written(tmp_path, flight5):
    """XDG_CACHE_HOME on a file: compile says which folder it cannot write (exit 2, one line), and the
    other commands still run (their compiled code goes to a private temporary folder)."""
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    env = {**os.environ, "XDG_CACHE_HOME": str(blocker)}
    r = aresim("compile", env=env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"cannot write the compile cache {blocker}/aresim/numba/" in r.stderr
    r = aresim("info", str(flight5), env=env)
    assert r.returncode == 0 and "messages:    1,703" in r.stdout, r.stderr


@pytest.mark.parametrize("entry", ["script", "module"])
def test_ctrl_c_while_a_command_starts_prints_no_trace(entry):
    """SIGINT while the command's imports run (numba's, then the CLI's): the process ends at once, by
    the signal or with 130, and never with Python's trace of the import it cut."""
    import signal
    import time
    cmd = [str(Path(sys.executable).parent / "aresim")] if entry == "script" else [sys.executable, "-m", "aresim.cli"]
    # as from a terminal: SIGINT at its default (a test run in the background inherits it ignored)
    dfl = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
           "os.execv(sys.argv[1], sys.argv[1:])")
    seen = []
    for after_s in (0.0, 0.05, 0.1, 0.2, 0.3):
        p = subprocess.Popen([sys.executable, "-c", dfl, *cmd, "linearize", "--time", "60"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            # from the moment numpy's extension is mapped (aresim's import of numba has begun: what
            # comes before is the interpreter's own start, which prints its own fatal error)
            t_end = time.monotonic() + 20
            while "_multiarray_umath" not in Path(f"/proc/{p.pid}/maps").read_text() and time.monotonic() < t_end:
                time.sleep(0.001)
            time.sleep(after_s)
            p.send_signal(signal.SIGINT)
            p.wait(timeout=20)
        finally:
            if p.poll() is None:
                p.kill()
        err = p.stderr.read()
        assert "Traceback" not in err and p.returncode in (130, -signal.SIGINT), (after_s, p.returncode, err)
        seen.append(p.returncode)
    assert seen[0] == -signal.SIGINT, seen  # in numba's import: the signal ends it


def test_outputs_follow_links_and_never_overwrite_an_input(tmp_path):
    """A written file replaces a link's target, not the link; /dev/stdout is no file to finish; a
    folder output refuses to write over the vehicle file or the NESC reference data, and a table over
    a plot of the same command."""
    import shutil

    from aresim.checkcases.reference import SHIPPED
    from aresim.nodes.recorder import default_vehicle_path
    real, link = tmp_path / "real.bin", tmp_path / "lnk.bin"
    real.write_text("ORIGINAL")
    link.symlink_to(real.name)
    r = aresim("export-fsw", "--out", str(link))
    assert r.returncode == 0 and link.is_symlink() and real.stat().st_size > 1000, r.stderr
    was_link = os.path.islink("/dev/stdout")
    with open(tmp_path / "stdout.txt", "w") as out:  # stdout a regular file, as with > F in a shell
        r = subprocess.run([sys.executable, "-m", "aresim.cli", "margins", "--step", "60", "--json", "/dev/stdout"],
                           cwd=ROOT, stdout=out, stderr=subprocess.PIPE, text=True, timeout=120)
    assert r.returncode == 2 and "--json /dev/stdout is a stream of this process" in r.stderr, r.stderr
    assert os.path.islink("/dev/stdout") == was_link
    vd = tmp_path / "vd"
    vd.mkdir()
    for name, extra in (("margins.json", ()), ("bode_pitch_60s.png", ("--bode-at", "60"))):
        veh = vd / name
        shutil.copy(default_vehicle_path(), veh)
        before = veh.read_bytes()
        r = aresim("margins", "--step", "60", "--vehicle", str(veh), "--out", str(vd), *extra)
        assert r.returncode == 2 and f"writes {name} there, which is the vehicle file" in r.stderr, r.stderr
        assert veh.read_bytes() == before
    nesc = tmp_path / "nesc"
    shutil.copytree(SHIPPED, nesc)
    ref = next(nesc.glob("Atmos_06_*/*sim_01.csv*"))
    before = ref.read_bytes()
    r = aresim("checkcase", "6", "--out", str(ref), env={**os.environ, "ARESIM_NESC_DIR": str(nesc)})
    assert r.returncode == 2 and "inside the NESC reference data" in r.stderr and ref.read_bytes() == before
    r = aresim("checkcase", "6", "--plots", str(tmp_path / "pp"), "--out", str(tmp_path / "pp" / "checkcase_06.png"))
    assert r.returncode == 2 and "writes checkcase_06.png there, which is the --out table" in r.stderr
    assert not (tmp_path / "pp").exists()
