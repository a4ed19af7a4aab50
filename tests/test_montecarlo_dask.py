"""The Dask path of a Monte Carlo campaign gives the same results as the local one, bit for bit.

A LocalCluster of two worker processes on the loopback interface stands in for a cluster: the
campaign (with its vehicle file's bytes) travels to the workers, each task draws its runs'
dispersions from (seed, k) and flies them as one batch.
"""
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from aresim.analysis import montecarlo as mc
from aresim.analysis.campaign import load_campaign

distributed = pytest.importorskip("distributed")

T_S = 3.0


def _rows_bits(rows):
    """Result rows with each float as its bytes: equal bit for bit, NaN (alpha below the qbar floor
    in these short flights) included."""
    return [{k: np.float64(v).tobytes() if isinstance(v, float) else v for k, v in r.items()} for r in rows]


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=40)
    # not the default client: the command line never has one, and what works only with one must fail here
    c = Client(cluster, set_as_default=False)
    yield c
    c.close()
    cluster.close()


def test_dask_results_identical_to_local(client):
    camp = load_campaign()
    local = mc.run_campaign(camp, runs=6, seed=21, duration_s=T_S, threads=2, chunk=2, progress=False)
    seen = []
    remote = mc.run_campaign(camp, runs=6, seed=21, duration_s=T_S, scheduler=client, chunk=4,
                             progress=lambda done, total: seen.append(done))
    assert list(remote.runs) == list(local.runs)
    assert np.array_equal(remote.dmat, local.dmat)
    assert remote.summaries.tobytes() == local.summaries.tobytes()
    assert _rows_bits(remote.rows()) == _rows_bits(local.rows())
    assert sorted(seen)[-1] == 6
    # the work really ran in the worker processes
    assert "dask" in remote.where


def test_dask_by_address_and_offset(client):
    camp = load_campaign()
    addr = client.scheduler.address
    assert addr.startswith("tcp://127.0.0.1:")
    remote = mc.run_campaign(camp, runs=3, first=4, seed=21, duration_s=T_S, scheduler=addr, chunk=1, progress=False)
    local = mc.run_campaign(camp, runs=3, first=4, seed=21, duration_s=T_S, threads=1, progress=False)
    assert list(remote.runs) == [4, 5, 6]
    assert remote.summaries.tobytes() == local.summaries.tobytes()


def test_cli_scheduler(client, tmp_path):
    from aresim.cli.main import main
    out = tmp_path / "mc"
    assert main(["montecarlo", "--runs", "2", "--seed", "21", "--duration", str(T_S), "--out", str(out),
                 "--scheduler", client.scheduler.address, "--chunk", "1", "--no-plots", "--quiet"]) == 0
    rows, meta = mc.read_runs(out / "runs.parquet")
    local = mc.run_campaign(load_campaign(), runs=2, seed=21, duration_s=T_S, threads=1, progress=False)
    assert _rows_bits(rows) == _rows_bits(local.rows())


def test_two_campaigns_in_a_row_on_one_client(client):
    """The campaign's data is scattered under a key of its own each time: a second campaign on the
    same client does not find the first one's data being released ("lost dependencies")."""
    camp = load_campaign()
    a = mc.run_campaign(camp, runs=2, seed=4, duration_s=1.0, scheduler=client, chunk=1, progress=False)
    b = mc.run_campaign(camp, runs=2, seed=4, duration_s=2.0, scheduler=client, chunk=1, progress=False)
    c = mc.run_campaign(camp, runs=2, seed=4, duration_s=1.0, scheduler=client, chunk=1, progress=False)
    assert a.summaries.tobytes() == c.summaries.tobytes() and a.summaries.tobytes() != b.summaries.tobytes()


def test_cli_scheduler_from_a_shell(client, tmp_path):
    """``aresim montecarlo --scheduler`` as a user runs it: a process of its own, no default client."""
    out = tmp_path / "mc"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.run([str(Path(sys.executable).with_name("aresim")), "montecarlo", "--runs", "3", "--seed", "21",
                        "--duration", str(T_S), "--out", str(out), "--scheduler", client.scheduler.address,
                        "--chunk", "2", "--no-plots", "--quiet"],
                       capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    rows, meta = mc.read_runs(out / "runs.parquet")
    local = mc.run_campaign(load_campaign(), runs=3, seed=21, duration_s=T_S, threads=1, progress=False)
    assert _rows_bits(rows) == _rows_bits(local.rows())
    assert "dask tcp://127.0.0.1:" in (out / "report.txt").read_text()


def test_campaigns_differing_in_vehicle_or_controller_get_their_own_results(client, tmp_path):
    """Two campaigns of the same text, one with another vehicle file and one with the blended
    controller, flown on the cluster while the first one's tasks are held: each gets its own runs."""
    import dataclasses
    from aresim.analysis.campaign import DATA_DIR
    text = '[campaign]\nname = "keys"\nvehicle = "ares_i.toml"\n[dispersions]\ncg_y_ft = { dist = "uniform", low = -0.2, high = 0.2 }\n'
    veh = (DATA_DIR / "ares_i.toml").read_text()
    hotter = veh.replace("peak_vacuum_thrust_lbf = { value = 3.0e6", "peak_vacuum_thrust_lbf = { value = 3.1e6")
    assert hotter != veh
    camps = {}
    for name, vtext in (("a", veh), ("b", hotter)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "ares_i.toml").write_text(vtext)
        (tmp_path / name / "c.toml").write_text(text)
        camps[name] = load_campaign(tmp_path / name / "c.toml")
    camps["blended"] = dataclasses.replace(camps["a"], controller="blended")
    assert camps["a"].sha256 == camps["b"].sha256 != camps["a"].vehicle_sha256
    got = {}

    def meanwhile(done):  # the first campaign's futures are all still held here
        if done == 1:
            for name in ("b", "blended"):
                got[name] = mc.fly_runs_dask(camps[name], 3, np.arange(2), client, T_S, chunk=1)[1]

    got["a"] = mc.fly_runs_dask(camps["a"], 3, np.arange(2), client, T_S, chunk=1, progress=meanwhile)[1]
    for name, camp in camps.items():
        local = mc.run_campaign(camp, runs=2, seed=3, duration_s=T_S, threads=1, progress=False).summaries
        assert got[name].tobytes() == local.tobytes(), name
    assert got["a"].tobytes() != got["b"].tobytes() and got["a"].tobytes() != got["blended"].tobytes()


@pytest.fixture
def silent_port():
    """A port that takes TCP connections and never says a word."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held = []

    def accept():
        while True:
            try:
                held.append(srv.accept()[0])
            except OSError:
                return
    threading.Thread(target=accept, daemon=True).start()
    yield srv.getsockname()[1]
    srv.close()
    for c in held:
        c.close()


def test_silent_scheduler_port_is_one_line_within_the_timeout(silent_port, tmp_path, capsys, monkeypatch):
    from aresim.cli.main import main
    monkeypatch.setattr(mc, "CONNECT_TIMEOUT_S", 2.0)
    t0 = time.perf_counter()
    assert main(["montecarlo", "--runs", "2", "--duration", "1", "--out", str(tmp_path / "x"), "--quiet",
                 "--scheduler", f"tcp://127.0.0.1:{silent_port}"]) == 2
    assert time.perf_counter() - t0 < 6.0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"aresim montecarlo: error: --scheduler tcp://127.0.0.1:{silent_port}: no Dask scheduler "
                   "answered within 2 s (the port takes connections but does not speak Dask)"]
    assert not (tmp_path / "x").exists()


def test_a_worker_address_is_not_a_scheduler(client, tmp_path, capsys):
    from aresim.cli.main import main
    worker = next(iter(client.scheduler_info()["workers"]))
    assert main(["montecarlo", "--runs", "2", "--duration", "1", "--out", str(tmp_path / "x"), "--quiet",
                 "--scheduler", worker]) == 2
    assert "a Dask Worker answered, not a scheduler" in capsys.readouterr().err


@pytest.mark.parametrize("address", ["inproc://x:5", "tls://127.0.0.1:8786", "ucx://127.0.0.1:8786",
                                     "foo://127.0.0.1:8786", "ws://127.0.0.1:8786", "tcp://127.0.0.1",
                                     "tcp://:8786", "tcp://127.0.0.1:0", "tcp://127.0.0.1:65536",
                                     "tcp://127.0.0.1:87a6", "127.0.0.1:8786", "tcp://h/x:8786", "tcp://::1:8786"])
def test_scheduler_addresses_other_than_tcp_host_port_are_refused_at_once(address, tmp_path, capsys):
    from aresim.cli.main import main
    t0 = time.perf_counter()
    assert main(["montecarlo", "--runs", "2", "--duration", "1", "--out", str(tmp_path / "x"), "--quiet",
                 "--scheduler", address]) == 2
    assert time.perf_counter() - t0 < 3.0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"aresim montecarlo: error: --scheduler must be a Dask scheduler address tcp://HOST:PORT "
                   f"(port 1-65535), got {address!r}"]
