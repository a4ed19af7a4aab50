"""Tools that find each other on this machine with no endpoint options, as ``ros2 bag record`` and
``ros2 bag play`` do: every standalone tool and every launched node set writes the loopback endpoints
it listens on to a registry folder (one file per process, removed at exit), and a tool started with
no ``--connect`` connects to every live entry.

Zenoh's own discovery (multicast scouting) is off here, and could not help anyway: Linux's loopback
interface carries no multicast. The registry is ``$ARESIM_REGISTRY``, else ``aresim-<uid>`` in
``$XDG_RUNTIME_DIR`` or the temporary folder; only the owner can read or write it.
"""
import atexit
import json
import os
import socket
import tempfile
from pathlib import Path


def registry_dir():
    env = os.environ.get("ARESIM_REGISTRY")
    if env:
        return Path(env)
    base = os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir()
    return Path(base) / f"aresim-{os.getuid()}"


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def free_loopback_endpoint():
    """A ``tcp/127.0.0.1:P`` endpoint on a port free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def register(endpoints, pid=None):
    """Announce the endpoints this process (or ``pid``) listens on; the entry goes at exit."""
    d = registry_dir()
    try:
        d.mkdir(mode=0o700, parents=True, exist_ok=True)
        pid = os.getpid() if pid is None else pid
        path = d / f"{pid}.json"
        tmp = d / f".{pid}.tmp"
        tmp.write_text(json.dumps({"pid": pid, "endpoints": list(endpoints)}))
        os.replace(tmp, path)
    except OSError:
        return None  # a read-only or full temp folder: the tool still works with explicit endpoints
    atexit.register(unregister, path)
    return path


def unregister(path):
    try:
        Path(path).unlink()
    except OSError:
        pass


def known_endpoints():
    """The endpoints of every live registered process but this one; stale entries are removed."""
    out = []
    d = registry_dir()
    try:
        entries = sorted(d.glob("*.json"))
    except OSError:
        return out
    for path in entries:
        try:
            entry = json.loads(path.read_text())
            pid = int(entry["pid"])
            eps = [str(e) for e in entry["endpoints"]]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if pid == os.getpid():
            continue
        if not _alive(pid):
            unregister(path)
            continue
        out.extend(e for e in eps if e not in out)
    return out
