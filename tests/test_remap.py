"""Topic remapping in the launch file (``remap`` of a [[node]]): the graph checks before anything
starts, and a lockstep flight on remapped topics that is still the in-process one, bit for bit."""
import subprocess
import sys
from pathlib import Path

import pytest

from aresim import vehicle
from aresim.launch.spec import LaunchError, check_graph, load_spec

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = (ROOT / "launch" / "reference.toml").read_text()
IMU_B = "ares/sensors/imu_b"

SENSORS_OUT = 'outputs = ["ares/sensors/imu"]\n'
CONTROLLER_IN = 'inputs = ["ares/sensors/imu", "ares/guidance/command"]'


def launch_file(tmp_path, sensors=None, controller=None, name="remap.toml"):
    """reference.toml with a remap table added to the sensors and controller nodes (None: no remap;
    the file's own inputs/outputs lists go, the modules' remapped ones stand)."""
    text = REFERENCE
    if sensors is not None:
        text = text.replace(SENSORS_OUT, f"remap = {sensors}\n", 1)
    if controller is not None:
        text = text.replace(CONTROLLER_IN, f"remap = {controller}", 1)
    path = tmp_path / name
    path.write_text(text)
    return path


def graph_error(path):
    with pytest.raises(LaunchError) as e:
        check_graph(load_spec(path), vehicle.load())
    return str(e.value)


IMU_REMAP = '{ "ares/sensors/imu" = "ares/sensors/imu_b" }'


def test_a_remap_on_both_ends_passes_and_is_printed(tmp_path):
    lines = check_graph(load_spec(launch_file(tmp_path, IMU_REMAP, IMU_REMAP)), vehicle.load())
    text = "\n".join(lines)
    assert f"-> {IMU_B}  (remapped from ares/sensors/imu; read by controller)" in text, text
    assert f"<- {IMU_B}  (remapped from ares/sensors/imu; from sensors)" in text, text
    assert "ares/sensors/imu " not in text + " " and "ares/sensors/imu\n" not in text + "\n"


def test_a_remap_on_one_end_leaves_the_reader_without_a_source(tmp_path):
    err = graph_error(launch_file(tmp_path, IMU_REMAP, None))
    assert err == "remap.toml: node 'controller' reads ares/sensors/imu, which no node publishes", err


@pytest.mark.parametrize("table, words", [
    ('{ "ares/control/command" = "ares/x" }', "remap: ares/control/command is not a topic of aresim.nodes.sensors"),
    ('{ "ares/sensors/imu" = "ares/sensors/*" }', "a topic key, without wildcards"),
    ('{ "ares/sensors/imu" = "" }', "a topic key, without wildcards"),
    ('{ "ares/sensors/imu" = "sim/imu" }', "a topic stays under ares/"),
    ('{ "ares/sensors/imu" = "ares/recorder/status" }', "a live tool's own"),
    ('{ "ares/sensors/imu" = "ares/vehicle/transform" }', "a live tool's own"),
    ('{ "ares/sensors/imu" = "ares/control/command" }',
     "ares/control/command carries aresim.ControlCommand, not the aresim.Imu of ares/sensors/imu"),
    ('{ "ares/sensors/imu" = "ares/sensors/imu_b", "ares/vehicle/state" = "ares/sensors/imu_b" }',
     "both -> ares/sensors/imu_b"),
])
def test_bad_remaps_are_named(tmp_path, table, words):
    err = graph_error(launch_file(tmp_path, table, IMU_REMAP))
    assert err.startswith("remap.toml: node 'sensors': ") and words in err, err


def test_a_reader_remapped_onto_a_topic_of_another_type_is_refused(tmp_path):
    """The controller reads the guidance command's key where the imu was: one topic, two types."""
    err = graph_error(launch_file(tmp_path, None, '{ "ares/sensors/imu" = "ares/guidance/command" }'))
    assert "ares/guidance/command carries aresim.GuidanceCommand, not the aresim.Imu" in err, err


def test_file_lists_must_be_the_remapped_ones(tmp_path):
    path = launch_file(tmp_path, None, None)
    text = path.read_text().replace(SENSORS_OUT, SENSORS_OUT + f"remap = {IMU_REMAP}\n", 1)
    path.write_text(text)
    err = graph_error(path)
    assert ("node 'sensors': 'outputs' ['ares/sensors/imu'] differ from what aresim.nodes.sensors publishes "
            "with its remap: ['ares/sensors/imu_b']") in err, err


def test_the_command_line_says_it_in_one_line(tmp_path):
    bad = launch_file(tmp_path, '"ares/sensors/imu_b"', None, name="bad.toml")
    p = subprocess.run([sys.executable, "-m", "aresim.cli", "launch", "--check", "--config", str(bad)],
                       cwd=str(ROOT), capture_output=True, text=True, timeout=120)
    err = p.stderr.strip()
    assert p.returncode == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "bad.toml" in err and "'remap' must be a table of topic keys" in err, err
    good = launch_file(tmp_path, IMU_REMAP, IMU_REMAP, name="good.toml")
    p = subprocess.run([sys.executable, "-m", "aresim.cli", "launch", "--check", "--config", str(good)],
                       cwd=str(ROOT), capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "every check passed" in p.stdout and "remapped from" in p.stdout, p.stderr


def test_a_lockstep_flight_on_a_remapped_topic_is_the_in_process_one(tmp_path):
    """The imu on ares/sensors/imu_b: the recording holds that channel (decoded as the contract's
    Imu, no ares/sensors/imu), and every data message equals the in-process run's, bit for bit."""
    from mcap.reader import make_reader

    from aresim.flight import simulate
    from aresim.launch.verify import TOPICS, compare, reference_messages
    from aresim.messages.types import BY_NAME, decode
    from test_launch import Launch
    rec = tmp_path / "remap.mcap"
    la = Launch(tmp_path, "--config", str(launch_file(tmp_path, IMU_REMAP, IMU_REMAP)), "--duration", "2",
                "--record", str(rec))
    assert la.wait() == 0, la.text()
    recorded, schemas = {mt.key: [] for mt in TOPICS}, {}
    with open(rec, "rb") as f:
        for schema, ch, m in make_reader(f).iter_messages():
            schemas[ch.topic] = schema.name
            mt = BY_NAME.get(schema.name)
            if mt in TOPICS:
                recorded[mt.key].append(decode(mt, m.data, ch.topic))
    assert schemas.get(IMU_B) == "aresim.Imu" and "ares/sensors/imu" not in schemas, schemas
    veh = vehicle.load()
    res = compare(recorded, reference_messages(veh, simulate(veh, 2.0)))
    assert all(r["identical"] and r["compared"] > 0 for r in res.values()), res


def test_the_channel_report_names_a_remapped_topic_by_its_key(tmp_path):
    """The launcher watches the imu where the sensors put it (ares/sensors/imu_b): the end-of-run
    report names it so, against the sensors' 100 Hz, not under the contract's key against nothing."""
    from types import SimpleNamespace

    from aresim.launch.run_summary import summarize
    spec = load_spec(launch_file(tmp_path, IMU_REMAP, IMU_REMAP), clock="realtime")
    t0, n = 1_000_000_000, 300

    def heard_at(hz, every=1):
        step = round(1e9 / hz)
        return [(t0 + i * step, i * every, t0 + i * step + 80_000) for i in range(n)]

    def report(rate, published):
        return {"pid": 1, "cycles": n, "overruns": 0, "rejected": {}, "rate_hz": rate, "published": published}

    heard = SimpleNamespace(
        pids={"sensors": {1}, "guidance": {1}},
        done={"sensors": report(100.0, {IMU_B: n}), "guidance": report(10.0, {"ares/guidance/command": n})},
        monitor={"ares/sensors/imu": heard_at(100.0), "ares/guidance/command": heard_at(10.0, every=10)},
        monitor_rejected={})
    said = []
    out = summarize(spec, heard, None, None, [], [], said.append)
    assert set(out["channels"]) == {IMU_B, "ares/guidance/command"}, out["channels"]
    imu = out["channels"][IMU_B]
    assert imu["nominal_hz"] == 100.0 and abs(imu["rate_error_pct"]) < 1e-6, imu
    line = next(s for s in said if "msgs" in s and IMU_B in s)
    assert "100.000 Hz (nominal 100, " in line and "0.000 %)" in line, said
    assert not any("ares/sensors/imu " in s for s in said), said
    # a topic whose publisher said no rate: no percentage against a nominal of 0
    heard.done["guidance"]["rate_hz"] = None
    said.clear()
    summarize(spec, heard, None, None, [], [], said.append)
    line = next(s for s in said if "ares/guidance/command" in s)
    assert "(nominal unknown)" in line and "nominal 0" not in line, line
