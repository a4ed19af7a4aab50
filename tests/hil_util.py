"""Helpers of the HIL-style tests (tests/test_hil.py, tests/test_fuzz.py): a launcher in a
subprocess with its log in a file, the processes of a run from /proc, the listening sockets of a pid."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from aresim.launch.ports import free_port_base

ROOT = Path(__file__).resolve().parent.parent
START_TIMEOUT = 400.0  # a cold numba cache compiles for 30-60 s per process (more on a loaded machine)


class Proc:
    """``python -m aresim.cli ARGS`` in a subprocess, stdout+stderr in a file."""

    def __init__(self, tmp_path, *args, name="launch", env=None):
        self.log = tmp_path / f"{name}.log"
        self._f = open(self.log, "w")
        self.proc = subprocess.Popen([sys.executable, "-m", "aresim.cli", *args], cwd=ROOT, stdout=self._f,
                                     stderr=subprocess.STDOUT, env=env)
        self.t_exit = None

    def text(self):
        return self.log.read_text()

    def wait_for(self, text, timeout=START_TIMEOUT):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if text in self.text():
                return
            if self.proc.poll() is not None:
                raise AssertionError(f"exited ({self.proc.returncode}) before {text!r}:\n{self.text()}")
            time.sleep(0.02)
        self.kill()
        raise AssertionError(f"no {text!r} after {timeout} s:\n{self.text()}")

    def wait(self, timeout=300.0):
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"still running after {timeout} s:\n{self.text()}") from None
        self.t_exit = time.monotonic()
        self._f.close()
        return rc

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def children(self):
        """{module: pid} of the child processes (from /proc)."""
        out = {}
        for d in os.listdir("/proc"):
            if not d.isdigit():
                continue
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
                ppid = int(stat.rsplit(")", 1)[1].split()[1])
                if ppid != self.proc.pid:
                    continue
                argv = Path(f"/proc/{d}/cmdline").read_bytes().split(b"\0")
            except (OSError, IndexError, ValueError):
                continue
            if b"-m" in argv:
                out[argv[argv.index(b"-m") + 1].decode()] = int(d)
        return out


def launch(tmp_path, *args, base=None):
    base = base or free_port_base(9)
    p = Proc(tmp_path, "launch", "--port-base", str(base), "--summary", str(tmp_path / "summary.json"), *args)
    p.base = base
    p.summary = lambda: json.loads((tmp_path / "summary.json").read_text())
    return p


def running(pid):
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def run_id_of(pids):
    for pid in pids:
        try:
            for item in Path(f"/proc/{pid}/environ").read_bytes().split(b"\0"):
                if item.startswith(b"ARESIM_RUN_ID="):
                    return item.split(b"=", 1)[1].decode()
        except OSError:
            pass
    raise AssertionError("no run id")


def processes_of_run(run_id):
    """pids of every live process whose environment carries this run id (an orphan would)."""
    found = []
    want = f"ARESIM_RUN_ID={run_id}".encode()
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                if want in Path(f"/proc/{d}/environ").read_bytes().split(b"\0") and running(int(d)):
                    found.append(int(d))
            except OSError:
                pass
    return found


def _inodes(pid):
    out = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            t = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if t.startswith("socket:["):
            out.add(int(t[8:-1]))
    return out


def _addr(hexaddr):
    ip, port = hexaddr.split(":")
    if len(ip) == 8:
        b = bytes.fromhex(ip)[::-1]
        return ".".join(str(x) for x in b), int(port, 16)
    b = bytes.fromhex(ip)
    words = [b[i:i + 4][::-1].hex() for i in range(0, 16, 4)]
    full = "".join(words)
    return ":".join(full[i:i + 4] for i in range(0, 32, 4)), int(port, 16)


def sockets_of(pid):
    """[(proto, local ip, port, state hex)] of the pid's TCP listening sockets and bound UDP sockets,
    read from /proc/<pid>/net/{tcp,tcp6,udp,udp6} (the pid's network namespace)."""
    ino = _inodes(pid)
    out = []
    for proto in ("tcp", "tcp6", "udp", "udp6"):
        try:
            lines = Path(f"/proc/{pid}/net/{proto}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if int(f[9]) not in ino:
                continue
            ip, port = _addr(f[1])
            state = f[3]
            if proto.startswith("tcp") and state != "0A":  # LISTEN only
                continue
            out.append((proto, ip, port, state))
    return out


LOOPBACK = ("127.", "0000:0000:0000:0000:0000:0000:0000:0001")
