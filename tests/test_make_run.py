"""`make run`, the README's first command, flown briefly: the lockstep node set, the recorder, the Rerun
file and the figures, as a user gets them. A break of the main job fails here first."""
import os
import subprocess
from pathlib import Path

import pytest

from aresim.recording.reader import has_summary, info

ROOT = Path(__file__).resolve().parent.parent
DATA_TOPICS = ("ares/vehicle/state", "ares/vehicle/condition", "ares/sensors/imu", "ares/guidance/command",
               "ares/control/command")


@pytest.mark.slow
def test_make_run_flies_records_and_draws(tmp_path):
    # -o keeps make from reinstalling the environment the suite is running in
    p = subprocess.run(["make", "-s", "-o", ".venv/.installed", "run", f"RECORDINGS={tmp_path}",
                        "RUN_ARGS=--duration 3"], cwd=ROOT, capture_output=True, text=True, timeout=300,
                       env={**os.environ, "RERUN_ANALYTICS": "false"})
    assert p.returncode == 0, p.stderr[-3000:]
    assert "Traceback" not in p.stderr
    (mcap,) = tmp_path.glob("*.mcap")
    (rrd,) = tmp_path.glob("*.rrd")
    assert has_summary(mcap)
    rec = info(mcap)
    # 3 s at 100 Hz: states 0..300, 300 sensor samples and commands, the condition at 5 Hz (0..300),
    # guidance at 10 Hz
    assert [rec["counts"][t] for t in DATA_TOPICS] == [301, 16, 300, 30, 300]
    # the recorder's closing line counts every message of the file, the transforms it made included,
    # and names where sequence numbers were missed: never on a data topic (they travel reliably)
    line = next(x for x in p.stderr.splitlines() if "aresim record: wrote" in x)
    total = sum(rec["counts"].values())
    assert f"wrote {total} messages" in line and f"{total - 76} received, 76 Foxglove transforms" in line
    missed = line.split("missed by seq ", 1)[1].split(", unknown keys", 1)[0]
    assert all(t not in missed for t in DATA_TOPICS), line
    assert rrd.stat().st_size > 100_000 and rrd.read_bytes()[:4] == b"RRF2"
    figures = list((tmp_path / f"{mcap.stem}-figures").glob("*.png"))
    assert len(figures) >= 15
    # portable: no path of this machine in the recording (metadata, command, attachments)
    blob = mcap.read_bytes()
    for machine_path in (str(tmp_path), str(ROOT), os.path.expanduser("~")):
        assert machine_path.encode() not in blob, machine_path
    run = rec["metadata"]["aresim.run"]
    assert run["vehicle_file"] == "ares_i.toml" and len(run["vehicle_sha256"]) == 64
    assert run["wind"] == "design"  # the paper's figures are flown in its design wind
