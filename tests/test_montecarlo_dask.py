"""The Dask path of a Monte Carlo campaign gives the same results as the local one, bit for bit.

A LocalCluster of two worker processes on the loopback interface stands in for a cluster: the
campaign (with its vehicle file's bytes) travels to the workers, each task draws its runs'
dispersions from (seed, k) and flies them as one batch.
"""
import numpy as np
import pytest

from aresim.analysis import montecarlo as mc
from aresim.analysis.campaign import load_campaign

distributed = pytest.importorskip("distributed")

T_S = 3.0


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=40)
    c = Client(cluster)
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
    assert np.array_equal(remote.summaries, local.summaries)
    assert remote.rows() == local.rows()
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
    assert np.array_equal(remote.summaries, local.summaries)


def test_cli_scheduler(client, tmp_path):
    from aresim.cli.main import main
    out = tmp_path / "mc"
    assert main(["montecarlo", "--runs", "2", "--seed", "21", "--duration", str(T_S), "--out", str(out),
                 "--scheduler", client.scheduler.address, "--chunk", "1", "--no-plots", "--quiet"]) == 0
    rows, meta = mc.read_runs(out / "runs.parquet")
    local = mc.run_campaign(load_campaign(), runs=2, seed=21, duration_s=T_S, threads=1, progress=False)
    assert rows == local.rows()


def test_two_campaigns_in_a_row_on_one_client(client):
    """The campaign's data is scattered under a key of its own each time: a second campaign on the
    same client does not find the first one's data being released ("lost dependencies")."""
    camp = load_campaign()
    a = mc.run_campaign(camp, runs=2, seed=4, duration_s=1.0, scheduler=client, chunk=1, progress=False)
    b = mc.run_campaign(camp, runs=2, seed=4, duration_s=2.0, scheduler=client, chunk=1, progress=False)
    c = mc.run_campaign(camp, runs=2, seed=4, duration_s=1.0, scheduler=client, chunk=1, progress=False)
    assert np.array_equal(a.summaries, c.summaries) and not np.array_equal(a.summaries, b.summaries)
