"""The node set across hosts through a Zenoh router: Linux network namespaces on a bridge stand for
the hosts (``launch/netns.py``, ``launch/multihost.toml``); and the router path on loopback, which
needs no root."""
import os
import re
import shutil
import subprocess

import pytest

from aresim.launch.recording_report import recording_counts
from aresim.launch.ports import free_port_base
from aresim.launch.verify import compare, recorded_messages, reference_messages

from test_launch import ROOT, Launch


def _netns_possible():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        return False
    r = subprocess.run(["ip", "netns", "add", "aresim_probe"], capture_output=True)
    subprocess.run(["ip", "netns", "del", "aresim_probe"], capture_output=True)
    return r.returncode == 0


@pytest.fixture
def hosts():
    from aresim.launch import netns
    if not _netns_possible():
        pytest.skip("network namespaces need root and iproute2")
    names = netns.up(2)
    yield names
    netns.down()


def test_lockstep_across_network_namespaces_through_the_router(tmp_path, hosts, veh):
    from aresim.flight import simulate
    rec = tmp_path / "mh.mcap"
    la = Launch(tmp_path, "--config", str(ROOT / "launch" / "multihost.toml"), "--duration", "10",
                "--record", str(rec))
    rc = la.wait()
    assert rc == 0, la.text()
    assert "Zenoh router tcp/10.77.0.1:7447" in la.text()
    s = la.summary_json()
    ns = {n: r["netns"] for n, r in s["nodes"].items()}
    mine = os.readlink("/proc/self/ns/net")
    assert ns["dynamics"] != ns["sensors"] and ns["sensors"] == ns["controller"] == ns["guidance"]
    assert mine not in (ns["dynamics"], ns["sensors"])
    res = compare(recorded_messages(rec), reference_messages(veh, simulate(veh, 10.0)))
    assert all(r["identical"] for r in res.values()), res
    print(f"multi-host lockstep through the router: {s['real_time_factor']:.1f}x real time")


def test_router_on_loopback(tmp_path, veh):
    """mode = client through the launcher's router, on 127.0.0.1 (what multihost.toml does between
    hosts), with the recorder; no root needed."""
    port = free_port_base(1)
    text = (ROOT / "launch" / "reference.toml").read_text()
    text = re.sub(r'^mode = "peer"', 'mode = "client"', text, count=1, flags=re.M)
    text = re.sub(r"^\[\[node\]\]", f'[zenoh.router]\nlisten = ["tcp/127.0.0.1:{port}"]\n'
                                     f'connect = ["tcp/127.0.0.1:{port}"]\n\n[[node]]', text, count=1, flags=re.M)
    cfg = tmp_path / "router.toml"
    cfg.write_text(text)
    rec = tmp_path / "r.mcap"
    la = Launch(tmp_path, "--config", str(cfg), "--duration", "4", "--record", str(rec))
    rc = la.wait()
    assert rc == 0, la.text()
    assert f"Zenoh router tcp/127.0.0.1:{port}" in la.text()
    assert recording_counts(rec)["ares/vehicle/state"] == 401
