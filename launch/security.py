"""Zenoh security for the multi-host configuration: user/password authentication and TLS (mTLS).

The launch file's ``[zenoh.security]`` table is checked by :func:`parse_security` and folded into a
session's Zenoh configuration by :func:`apply_security`; :func:`make_test_pki` makes a throwaway
certificate authority for tests and trials. See ``docs/security.md``.
"""
import ipaddress
import subprocess
from pathlib import Path

FIELDS = {"user": str, "password": str, "dictionary_file": str, "tls_root_ca": str, "tls_cert": str,
          "tls_key": str, "mtls": bool}
FILES = ("dictionary_file", "tls_root_ca", "tls_cert", "tls_key")
LISTENERS = ("router", "listener", "peer")
CONNECTORS = ("node", "connector", "peer")


class SecurityError(ValueError):
    """A ``[zenoh.security]`` table that cannot be applied; the text names the table and the field."""


def parse_security(table, where, base=None):
    """Check a ``[zenoh.security]`` table and return it normalized.

    Parameters
    ----------
    table : dict
        The table as read from the launch file.
    where : str
        Where the table comes from (e.g. ``"multihost.toml [zenoh.security]"``), for the messages.
    base : str or Path, optional
        Directory that relative file paths are taken from (the launch file's); default the
        working directory.

    Returns
    -------
    dict
        Every field of ``FIELDS``: absent ones are None (``mtls`` False), files are absolute paths.

    Raises
    ------
    SecurityError
        Unknown field, wrong type, empty string, missing file, or an incomplete pair
        (user/password, tls_cert/tls_key, mtls without its certificates).
    """
    if not isinstance(table, dict):
        raise SecurityError(f"{where}: must be a table")
    sec = {k: None for k in FIELDS}
    sec["mtls"] = False
    for k, v in table.items():
        if k not in FIELDS:
            raise SecurityError(f"{where}: unknown field '{k}' ({', '.join(FIELDS)})")
        # bool is an int in Python, and TOML has no other way to say true: check the exact type
        if type(v) is not FIELDS[k]:
            raise SecurityError(f"{where}: '{k}' must be a {FIELDS[k].__name__}, got {type(v).__name__}")
        if isinstance(v, str) and not v:
            raise SecurityError(f"{where}: '{k}' must not be empty")
        sec[k] = v
    for k in FILES:
        if sec[k] is not None:
            p = Path(sec[k]).expanduser()
            p = p if p.is_absolute() or base is None else Path(base) / p
            if not p.is_file():
                raise SecurityError(f"{where}: '{k}' names no file: {p}")
            # absolute, because node processes may start in another working directory
            sec[k] = str(p.resolve())
    for a, b in (("user", "password"), ("password", "user"), ("tls_cert", "tls_key"), ("tls_key", "tls_cert")):
        if sec[a] is not None and sec[b] is None:
            raise SecurityError(f"{where}: '{a}' needs '{b}'")
    if sec["user"] is not None and ":" in sec["user"]:
        raise SecurityError(f"{where}: 'user' must not contain ':' (the dictionary file's separator)")
    if sec["mtls"] and (sec["tls_root_ca"] is None or sec["tls_cert"] is None):
        raise SecurityError(f"{where}: 'mtls' needs 'tls_root_ca', 'tls_cert' and 'tls_key'")
    return sec


def uses_tls(sec):
    """True when the table configures TLS (the endpoints must then be ``tls/``)."""
    return any(sec.get(k) for k in ("tls_root_ca", "tls_cert", "mtls"))


def apply_security(conf, sec, role):
    """Add the authentication and TLS settings of ``sec`` to a Zenoh 1.x configuration dict.

    Parameters
    ----------
    conf : dict
        A configuration as built by ``aresim.nodes.common.session_config_dict``; changed in place, and
        whatever it already holds under ``transport`` is kept.
    sec : dict
        The result of :func:`parse_security`.
    role : str
        ``"router"``/``"listener"`` (accepts links: dictionary file, server certificate),
        ``"node"``/``"connector"`` (opens links: credentials, client certificate), or ``"peer"``
        (both).

    Returns
    -------
    dict
        ``conf``.
    """
    if role not in LISTENERS + CONNECTORS:
        raise SecurityError(f"role must be router, listener, node, connector or peer, got {role!r}")
    transport = conf.setdefault("transport", {})  # taken back below if nothing went in
    if sec.get("user") or (sec.get("dictionary_file") and role in LISTENERS):
        usrpwd = transport.setdefault("auth", {}).setdefault("usrpwd", {})
        if sec.get("user"):  # a router's own credentials serve when it opens a link itself
            usrpwd.update(user=sec["user"], password=sec["password"])
        if sec.get("dictionary_file") and role in LISTENERS:
            usrpwd["dictionary_file"] = sec["dictionary_file"]
    if uses_tls(sec):
        link = transport.setdefault("link", {})
        # fail closed: a tcp/ endpoint left in the launch file must not carry the run in clear text
        link["protocols"] = ["tls"]
        tls = link.setdefault("tls", {})
        if sec.get("tls_root_ca"):
            tls["root_ca_certificate"] = sec["tls_root_ca"]
        if sec.get("tls_cert") and role in LISTENERS:
            tls.update(listen_private_key=sec["tls_key"], listen_certificate=sec["tls_cert"])
        if sec.get("tls_cert") and role in CONNECTORS:
            tls.update(connect_private_key=sec["tls_key"], connect_certificate=sec["tls_cert"])
        tls["enable_mtls"] = bool(sec.get("mtls"))
    if not transport:
        del conf["transport"]
    return conf


def _is_ip(host):
    try:
        ipaddress.ip_address(host)
        return True
    except ValueError:
        return False


def _openssl(*args):
    subprocess.run(["openssl", *args], check=True, capture_output=True, timeout=30)


def _ca(d, name):
    key, crt = d / f"{name}.key", d / f"{name}.crt"
    _openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
             "-keyout", str(key), "-out", str(crt), "-days", "1", "-subj", f"/CN={name}",
             "-addext", "basicConstraints=critical,CA:TRUE",
             "-addext", "keyUsage=critical,keyCertSign,cRLSign")
    return key, crt


def _leaf(d, name, ca, ext):
    key, csr, crt, extfile = (d / f"{name}.{s}" for s in ("key", "csr", "crt", "ext"))
    _openssl("req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
             "-keyout", str(key), "-out", str(csr), "-subj", f"/CN={name}")
    # rustls (webpki) rejects v1 certificates and a leaf without SAN: the extensions are the point
    extfile.write_text("basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature\n" + ext)
    _openssl("x509", "-req", "-in", str(csr), "-CA", str(ca[1]), "-CAkey", str(ca[0]), "-CAcreateserial",
             "-out", str(crt), "-days", "1", "-sha256", "-extfile", str(extfile))
    csr.unlink()
    extfile.unlink()
    return key, crt


def make_test_pki(directory, hosts=("localhost", "127.0.0.1")):
    """Make a throwaway PKI with the ``openssl`` command (P-256 keys, valid one day).

    Parameters
    ----------
    directory : str or Path
        Where the files go (created if needed).
    hosts : sequence of str
        Names and addresses the router's certificate is valid for (its SAN): Zenoh checks the
        host of a ``tls/`` endpoint against it.

    Returns
    -------
    dict
        Paths (str): ``ca``, ``server_cert``, ``server_key`` (CN aresim-router, SAN ``hosts``, usable
        as client certificate too, so that one ``[zenoh.security]`` table serves router and
        nodes), ``client_cert``, ``client_key`` (CN aresim-node) signed by ``ca``; and
        ``rogue_ca``, ``rogue_cert``, ``rogue_key``: an unrelated CA and a client certificate of
        its own, with the same CN, that a router trusting ``ca`` must refuse.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    ca, rogue = _ca(d, "aresim-ca"), _ca(d, "rogue-ca")
    san = ",".join(f"IP:{h}" if _is_ip(h) else f"DNS:{h}" for h in hosts)
    server = _leaf(d, "aresim-router", ca, f"subjectAltName={san}\nextendedKeyUsage=serverAuth,clientAuth\n")
    client = _leaf(d, "aresim-node", ca, "subjectAltName=DNS:aresim-node\nextendedKeyUsage=clientAuth\n")
    d_rogue = d / "rogue"
    d_rogue.mkdir(exist_ok=True)
    bad = _leaf(d_rogue, "aresim-node", rogue, "subjectAltName=DNS:aresim-node\nextendedKeyUsage=clientAuth\n")
    return {"ca": str(ca[1]), "server_cert": str(server[1]), "server_key": str(server[0]),
            "client_cert": str(client[1]), "client_key": str(client[0]),
            "rogue_ca": str(rogue[1]), "rogue_cert": str(bad[1]), "rogue_key": str(bad[0])}
