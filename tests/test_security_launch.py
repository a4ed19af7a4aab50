"""The launch file's [zenoh.security] on the whole node set: the mesh runs on mutual TLS with
user/password authentication, and a session with wrong credentials sees nothing of it."""
import json
import shutil
import time

import pytest

from hil_util import ROOT, launch

pytestmark = [pytest.mark.hil, pytest.mark.slow]


def _secured_launch_file(tmp_path):
    from aresim.launch.security import make_test_pki
    pki = make_test_pki(tmp_path / "pki")
    users = tmp_path / "users.txt"
    users.write_text("aresim:right-password\n")
    text = (ROOT / "launch" / "reference.toml").read_text().replace('clock = "lockstep"', 'clock = "realtime"', 1)
    text = text.replace("[zenoh]\n", f'''[zenoh.security]
user = "aresim"
password = "right-password"
dictionary_file = "{users}"
tls_root_ca = "{pki['ca']}"
tls_cert = "{pki['server_cert']}"
tls_key = "{pki['server_key']}"
mtls = true

[zenoh]
''', 1)
    cfg = tmp_path / "secured.toml"
    cfg.write_text(text)
    return cfg, pki, users


def _watcher(port, sec):
    """A tool's session joining the mesh: it connects to the launcher and to every node."""
    import zenoh

    from aresim.nodes.common import session_config_dict
    conf = session_config_dict({"mode": "peer", "listen": [], "security": sec,
                                "connect": [f"tls/127.0.0.1:{port + i}" for i in range(5)]})
    ses = zenoh.open(zenoh.Config.from_json5(json.dumps(conf)))
    got = []
    sub = ses.declare_subscriber("ares/vehicle/state", lambda s: got.append(1))
    return ses, sub, got


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command for the test PKI")
def test_secured_mesh_flies_and_refuses_wrong_credentials(tmp_path):
    from aresim.launch.security import parse_security
    cfg, pki, users = _secured_launch_file(tmp_path)
    la = launch(tmp_path, "--config", str(cfg), "--duration", "12")
    la.wait_for("starting the realtime clock")
    base = la.base
    good = parse_security({"user": "aresim", "password": "right-password", "tls_root_ca": pki["ca"],
                           "tls_cert": pki["server_cert"], "tls_key": pki["server_key"], "mtls": True}, "good")
    wrong_pw = dict(good, password="wrong")
    rogue = dict(good, tls_cert=pki["rogue_cert"], tls_key=pki["rogue_key"])
    sessions = {name: _watcher(base, sec) for name, sec in
                (("good", good), ("wrong password", wrong_pw), ("rogue certificate", rogue))}
    time.sleep(4.0)
    counts = {name: len(got) for name, (_s, _sub, got) in sessions.items()}
    for ses, _sub, _got in sessions.values():
        ses.close()
    rc = la.wait(120)
    log = la.text()
    assert rc == 0, log
    assert la.summary()["frames"] == 1200
    assert counts["good"] > 100, counts            # ~100 state messages a second reach a right session
    assert counts["wrong password"] == 0, counts
    assert counts["rogue certificate"] == 0, counts
    print(f"\nstate messages seen in 4 s: {counts}")
