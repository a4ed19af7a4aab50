"""Zenoh security (aresim.launch.security): user/password authentication, TLS with mutual authentication and
access control, proved with real sessions on loopback in this one process (forking a process that
holds a Zenoh session hangs), plus the checks of the ``[zenoh.security]`` table."""
import json
import shutil
import socket
import threading
import time

import pytest

zenoh = pytest.importorskip("zenoh")

from aresim.launch.security import SecurityError, apply_security, make_test_pki, parse_security  # noqa: E402
from aresim.nodes.common import session_config_dict  # noqa: E402

ARRIVE_S = 5.0   # a sample that should cross does so in milliseconds; this only bounds a failure
SILENT_S = 1.5   # how long a refused link is watched; the positive control shows it is long enough
W = "test.toml [zenoh.security]"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    if shutil.which("openssl") is None:
        pytest.skip("the openssl command is needed to make the test certificates")
    return make_test_pki(tmp_path_factory.mktemp("pki"))


@pytest.fixture
def dictionary(tmp_path):
    p = tmp_path / "users.txt"
    p.write_text("controller:c-secret\nsensors:s-secret\ndynamics:d-secret\n")
    return str(p)


@pytest.fixture
def open_session():
    """open_session(mode, listen/connect endpoints, security table, role, extra config) -> session;
    every session is closed at the end of the test."""
    opened = []

    def _open(mode, sec, role, listen=(), connect=(), extra=None):
        conf = session_config_dict({"mode": mode, "listen": list(listen), "connect": list(connect)})
        assert conf["scouting"]["multicast"]["enabled"] is False
        apply_security(conf, parse_security(sec, W), role)
        conf.update(extra or {})
        s = zenoh.open(zenoh.Config.from_json5(json.dumps(conf)))
        opened.append(s)
        return s

    yield _open
    for s in reversed(opened):
        s.close()


def watch(pairs, key, window):
    """Put on ``key`` from each publisher until its subscriber got a sample or ``window`` ends.

    pairs: [(subscriber session, publisher session)]. Returns [got?] in the same order. The puts
    repeat because a subscription takes a few milliseconds to reach the other side.
    """
    got = [threading.Event() for _ in pairs]
    # one payload per pair: a session's subscribers also see its own puts and those of other pairs
    tag = [f"ping {i}".encode() for i in range(len(pairs))]
    subs = [sub.declare_subscriber(key, lambda s, e=e, t=t: e.set() if s.payload.to_bytes() == t else None)
            for (sub, _), e, t in zip(pairs, got, tag)]
    end = time.monotonic() + window
    try:
        while time.monotonic() < end and not all(e.is_set() for e in got):
            for (_, pub), e, t in zip(pairs, got, tag):
                if not e.is_set():
                    pub.put(key, t)
            time.sleep(0.02)
    finally:
        for s in subs:
            s.undeclare()
    return [e.is_set() for e in got]


def refused(open_session, router, good, mode, sec, connect, key):
    """Whether a session with ``sec`` is kept out of ``router``: either opening it fails, or no sample
    crosses in either direction while ``good`` (an admitted session) does get one."""
    try:
        bad = open_session(mode, sec, "node", connect=connect)
    except zenoh.ZError:
        return True
    to_router, to_bad, to_good = watch([(router, bad), (bad, router), (good, router)], key, SILENT_S)
    assert to_good, "the positive control got nothing: the window proves nothing"
    return not to_router and not to_bad


# --- user/password ----------------------------------------------------------------------------------

@pytest.fixture
def usrpwd_router(open_session, dictionary):
    ep = f"tcp/127.0.0.1:{free_port()}"
    router = open_session("router", {"dictionary_file": dictionary}, "router", listen=[ep])
    good = open_session("client", {"user": "controller", "password": "c-secret"}, "node", connect=[ep])
    return router, good, ep


def test_usrpwd_right_password_gets_data_both_ways(usrpwd_router):
    router, client, _ = usrpwd_router
    assert watch([(router, client), (client, router)], "ares/test/usrpwd", ARRIVE_S) == [True, True]


@pytest.mark.parametrize("sec", [{"user": "controller", "password": "wrong"},
                                 {"user": "intruder", "password": "c-secret"},
                                 {}], ids=["wrong-password", "unknown-user", "no-credentials"])
def test_usrpwd_client_refused(open_session, usrpwd_router, sec):
    router, good, ep = usrpwd_router
    assert refused(open_session, router, good, "client", sec, [ep], "ares/test/refused")


def test_usrpwd_peer_with_wrong_password_gets_nothing(open_session, usrpwd_router):
    # a peer retries its connect endpoints in the background, so its open succeeds: only the
    # absence of samples shows the refusal
    router, good, ep = usrpwd_router
    bad = open_session("peer", {"user": "controller", "password": "wrong"}, "node", connect=[ep])
    assert watch([(router, bad), (bad, router), (good, router)], "ares/test/peer", SILENT_S) == [False, False, True]


# --- TLS ----------------------------------------------------------------------------------------------

@pytest.fixture
def mtls_router(open_session, pki):
    ep = f"tls/localhost:{free_port()}"
    sec = {"tls_root_ca": pki["ca"], "tls_cert": pki["server_cert"], "tls_key": pki["server_key"], "mtls": True}
    router = open_session("router", sec, "router", listen=[ep])
    good = open_session("client", {"tls_root_ca": pki["ca"], "tls_cert": pki["client_cert"],
                                   "tls_key": pki["client_key"], "mtls": True}, "node", connect=[ep])
    return router, good, ep


def test_mtls_client_with_ca_signed_cert_gets_data(mtls_router):
    router, client, _ = mtls_router
    assert watch([(router, client), (client, router)], "ares/test/tls", ARRIVE_S) == [True, True]


@pytest.mark.parametrize("case", ["rogue-cert", "wrong-root-ca", "no-client-cert"])
def test_mtls_client_refused(open_session, pki, mtls_router, case):
    router, good, ep = mtls_router
    sec = {"rogue-cert": {"tls_root_ca": pki["ca"], "tls_cert": pki["rogue_cert"], "tls_key": pki["rogue_key"],
                          "mtls": True},
           # the client cannot verify the router's certificate, however good its own
           "wrong-root-ca": {"tls_root_ca": pki["rogue_ca"], "tls_cert": pki["client_cert"],
                             "tls_key": pki["client_key"], "mtls": True},
           "no-client-cert": {"tls_root_ca": pki["ca"]}}[case]
    assert refused(open_session, router, good, "client", sec, [ep], "ares/test/tls-refused")


def test_tls_checks_the_endpoint_host_against_the_san(open_session, pki, tmp_path):
    # pki: only for its skip without openssl; this test needs a certificate for localhost alone
    only = make_test_pki(tmp_path / "pki", hosts=["localhost"])
    router_sec = {"tls_cert": only["server_cert"], "tls_key": only["server_key"]}
    ok, wrong = f"tls/localhost:{free_port()}", f"tls/127.0.0.1:{free_port()}"
    open_session("router", router_sec, "router", listen=[ok, wrong])
    open_session("client", {"tls_root_ca": only["ca"]}, "node", connect=[ok])
    with pytest.raises(zenoh.ZError):
        open_session("client", {"tls_root_ca": only["ca"]}, "node", connect=[wrong])


def test_tls_table_refuses_a_clear_text_endpoint(open_session, pki):
    sec = {"tls_root_ca": pki["ca"], "tls_cert": pki["server_cert"], "tls_key": pki["server_key"]}
    with pytest.raises(zenoh.ZError, match="(?i)protocol"):
        open_session("router", sec, "router", listen=[f"tcp/127.0.0.1:{free_port()}"])


def test_one_table_serves_router_and_nodes(open_session, pki, tmp_path):
    # the launch file has one [zenoh.security] table: the router and every node apply the same one
    users = tmp_path / "users.txt"
    users.write_text("aresim:run-secret\n")
    sec = {"user": "aresim", "password": "run-secret", "dictionary_file": str(users), "tls_root_ca": pki["ca"],
           "tls_cert": pki["server_cert"], "tls_key": pki["server_key"], "mtls": True}
    ep = f"tls/127.0.0.1:{free_port()}"
    router = open_session("router", sec, "router", listen=[ep])
    client = open_session("client", sec, "node", connect=[ep])
    peer = open_session("peer", sec, "node", connect=[ep])
    assert watch([(router, client), (peer, client), (client, peer)], "ares/test/one", ARRIVE_S) == [True] * 3
    assert refused(open_session, router, client, "client", dict(sec, password="stale"), [ep], "ares/test/one")


# --- access control (the docs/security.md example) -------------------------------------------------------

def command_acl(subject):
    """Only the controller may put ares/control/command: a deny rule for every other known identity
    (an explicit deny beats an explicit allow in Zenoh, so 'everyone but' is a list of the others)."""
    return {"access_control": {
        "enabled": True, "default_permission": "allow",
        "rules": [{"id": "no-command", "permission": "deny", "flows": ["ingress"],
                   "messages": ["put", "delete"], "key_exprs": ["ares/control/command"]}],
        "subjects": [dict(id="not-controller", **subject)],
        "policies": [{"rules": ["no-command"], "subjects": ["not-controller"]}]}}


def test_acl_by_username(open_session, dictionary):
    ep = f"tcp/127.0.0.1:{free_port()}"
    open_session("router", {"dictionary_file": dictionary}, "router", listen=[ep],
                 extra=command_acl({"usernames": ["sensors", "dynamics"]}))
    node = {n: open_session("client", {"user": n, "password": p}, "node", connect=[ep])
            for n, p in (("controller", "c-secret"), ("sensors", "s-secret"), ("dynamics", "d-secret"))}
    pairs = [(node["dynamics"], node["controller"]), (node["dynamics"], node["sensors"])]
    assert watch(pairs, "ares/control/command", SILENT_S) == [True, False]
    assert watch([(node["dynamics"], node["sensors"])], "ares/sensors/imu", ARRIVE_S) == [True]


def test_acl_by_cert_common_name(open_session, pki):
    ep = f"tls/localhost:{free_port()}"
    open_session("router", {"tls_root_ca": pki["ca"], "tls_cert": pki["server_cert"], "tls_key": pki["server_key"],
                            "mtls": True}, "router", listen=[ep],
                 extra=command_acl({"cert_common_names": ["aresim-node"]}))
    ctl, other = (open_session("client", {"tls_root_ca": pki["ca"], "tls_cert": pki[c], "tls_key": pki[k],
                                          "mtls": True}, "node", connect=[ep])
                  for c, k in (("server_cert", "server_key"), ("client_cert", "client_key")))
    assert watch([(other, ctl), (ctl, other)], "ares/control/command", SILENT_S) == [True, False]
    assert watch([(ctl, other)], "ares/vehicle/state", ARRIVE_S) == [True]


# --- the table ------------------------------------------------------------------------------------------

def test_parse_security_normalizes(tmp_path, dictionary):
    (tmp_path / "ca.crt").write_text("x")
    sec = parse_security({"user": "u", "password": "p", "dictionary_file": dictionary, "tls_root_ca": "ca.crt"},
                         W, base=tmp_path)
    assert sec == {"user": "u", "password": "p", "dictionary_file": dictionary,
                   "tls_root_ca": str((tmp_path / "ca.crt").resolve()), "tls_cert": None, "tls_key": None,
                   "mtls": False}
    assert parse_security({}, W)["mtls"] is False


@pytest.mark.parametrize("table, words", [
    ({"usr": "a"}, ["unknown field", "'usr'"]),
    ({"mtls": "yes"}, ["'mtls'", "bool"]),
    ({"mtls": 1}, ["'mtls'", "bool"]),
    ({"user": 7, "password": "p"}, ["'user'", "str"]),
    ({"tls_key": True}, ["'tls_key'", "str"]),
    ({"dictionary_file": "/nonexistent/users.txt"}, ["'dictionary_file'", "/nonexistent/users.txt"]),
    ({"tls_root_ca": "/nonexistent/ca.crt"}, ["'tls_root_ca'", "/nonexistent/ca.crt"]),
    ({"user": "u"}, ["'user'", "'password'"]),
    ({"password": "p"}, ["'password'", "'user'"]),
    ({"user": "", "password": "p"}, ["'user'", "empty"]),
    ({"user": "a:b", "password": "p"}, ["'user'", "':'"]),
])
def test_parse_security_errors_name_the_field(table, words):
    with pytest.raises(SecurityError) as e:
        parse_security(table, W)
    for w in [W] + words:
        assert w in str(e.value)


def test_parse_security_tls_pairs(pki):
    with pytest.raises(SecurityError, match="'tls_cert' needs 'tls_key'"):
        parse_security({"tls_cert": pki["client_cert"]}, W)
    with pytest.raises(SecurityError, match="'mtls' needs"):
        parse_security({"tls_root_ca": pki["ca"], "mtls": True}, W)
    with pytest.raises(SecurityError, match="must be a table"):
        parse_security(["user"], W)


def test_apply_security_keys_per_role_and_keeps_transport(pki, dictionary):
    sec = parse_security({"user": "u", "password": "p", "dictionary_file": dictionary, "tls_root_ca": pki["ca"],
                          "tls_cert": pki["client_cert"], "tls_key": pki["client_key"], "mtls": True}, W)
    spec = {"mode": "router", "listen": ["tls/127.0.0.1:7447"], "lowlatency": True}
    router = apply_security(session_config_dict(spec), sec, "router")
    assert router["transport"]["unicast"] == {"lowlatency": True, "qos": {"enabled": False}}
    assert router["transport"]["auth"]["usrpwd"] == {"user": "u", "password": "p", "dictionary_file": dictionary}
    assert router["transport"]["link"] == {"protocols": ["tls"], "tls": {
        "root_ca_certificate": pki["ca"], "listen_private_key": pki["client_key"],
        "listen_certificate": pki["client_cert"], "enable_mtls": True}}
    node = apply_security(session_config_dict(dict(spec, mode="client")), sec, "node")
    assert node["transport"]["auth"]["usrpwd"] == {"user": "u", "password": "p"}
    assert node["transport"]["link"]["tls"] == {"root_ca_certificate": pki["ca"], "enable_mtls": True,
                                                "connect_private_key": pki["client_key"],
                                                "connect_certificate": pki["client_cert"]}
    bare = session_config_dict({"mode": "peer"})
    assert apply_security(bare, parse_security({}, W), "node") == session_config_dict({"mode": "peer"})
    with pytest.raises(SecurityError, match="role"):
        apply_security(bare, sec, "server")
