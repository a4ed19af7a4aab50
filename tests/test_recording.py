"""aresim run: MCAP channels, schemas, exact float round trip, CLI behaviour."""
import json
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

from messages.types import ALL, decode, type_for_key
from recording.flight_log import write_flight


@pytest.fixture(scope="module")
def short_recording(tmp_path_factory, veh):
    from aresim.flight import simulate
    f = simulate(veh, 3.0)
    path = tmp_path_factory.mktemp("rec") / "short.mcap"
    counts = write_flight(veh, f, str(path), {"command": "test"})
    return path, f, counts


def test_channels_rates_and_schemas(short_recording):
    path, f, counts = short_recording
    assert counts == {"ares/vehicle/state": 301, "ares/sensors/imu": 300, "ares/guidance/command": 30,
                      "ares/control/command": 300}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert {s.name for s in summary.schemas.values()} == {m.name for m in ALL}
        assert all(s.encoding == "jsonschema" for s in summary.schemas.values())
        n = 0
        for schema, channel, message in reader.iter_messages():
            mt = type_for_key(channel.topic)
            assert json.loads(schema.data)["title"] == mt.name
            decode(mt, message.data, channel.topic)
            assert message.publish_time == round(json.loads(message.data)["t_s"] * 1e9)
            n += 1
        assert n == sum(counts.values())
        meta = list(reader.iter_metadata())
        assert meta and "vehicle_sha256" in meta[0].metadata
        assert [a.name for a in reader.iter_attachments()] == ["ares_i.toml"]


def test_floats_round_trip_exactly(short_recording):
    path, f, _ = short_recording
    with open(path, "rb") as fh:
        states = [json.loads(m.data) for _s, _c, m in make_reader(fh).iter_messages(topics=["ares/vehicle/state"])]
    r = np.array([s["r_eci_ft"] for s in states])
    assert np.array_equal(r, f.x[:, 0:3])
    eta = np.array([s["eta"] for s in states])
    assert np.array_equal(eta, f.x[:, 13:19])


def test_cli_run_and_plot(tmp_path):
    out = tmp_path / "r.mcap"
    r = subprocess.run([sys.executable, "-m", "aresim_cli", "run", "--duration", "2", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "altitude_ft=" in r.stdout
    r = subprocess.run([sys.executable, "-m", "aresim_cli", "plot", str(out), "--out", str(tmp_path / "figs")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "figs").glob("fig*.png"))) == 18


@pytest.mark.parametrize("args,needle", [
    (["run", "--wind", "breeze"], "--wind must be one of"),
    (["run", "--duration", "-1"], "--duration"),
    (["run", "--vehicle", "/nonexistent.toml", "--duration", "1"], "cannot read vehicle file"),
    (["plot", "/nonexistent.mcap", "--out", "/tmp/x"], "no such recording"),
])
def test_cli_bad_input_is_one_line(args, needle):
    r = subprocess.run([sys.executable, "-m", "aresim_cli", *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
