"""aresim.launch.linkem: the order-preserving schedule, the CLI, TCP round trips, a Zenoh link through it."""
import json
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from aresim.launch import linkem

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_relay(*args):
    proc = subprocess.Popen([sys.executable, "-m", "aresim.launch.linkem", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if line.strip() != "ready":
        proc.kill()
        raise AssertionError(f"relay not ready: {line!r} {proc.stderr.read()}")
    return proc


def stop_relay(proc):
    """SIGTERM; returns the exit code after checking the relay logged no traceback."""
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
    proc.err = err
    assert "Traceback" not in err, err
    return proc.returncode


class EchoServer(threading.Thread):
    def __init__(self, port=0):
        super().__init__(daemon=True)
        self.sock = socket.create_server(("127.0.0.1", port))
        self.port = self.sock.getsockname()[1]

    def run(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            threading.Thread(target=self.echo, args=(conn,), daemon=True).start()

    @staticmethod
    def echo(conn):
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with conn:
            while data := conn.recv(65536):
                conn.sendall(data)

    def close(self):
        self.sock.close()


def recv_exactly(sock, n):
    buf = b""
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        assert chunk, "relay closed the stream early"
        buf += chunk
    return buf


# --- unit -----------------------------------------------------------------------------------------

def test_release_times_keep_order_and_never_early():
    rng = random.Random(1)
    arrivals = np.cumsum([rng.uniform(0, 0.004) for _ in range(2000)])
    delays = [max(0.0, 0.010 + rng.uniform(-0.008, 0.008)) for _ in arrivals]
    r = np.array(linkem.release_times(arrivals, delays))
    assert np.all(np.diff(r) >= 0)
    assert np.all(r >= arrivals + delays)
    # tight: each release is its own arrival + delay or the previous release
    own = arrivals + delays
    assert np.all((r == own) | (r == np.concatenate([[-np.inf], r[:-1]])))
    assert linkem.release_times([0.0, 0.001], [0.010, 0.002]) == [0.010, 0.010]
    assert linkem.release_times([], []) == []


@pytest.mark.parametrize("text, want", [("127.0.0.1:7447", ("127.0.0.1", 7447)),
                                        ("tcp/127.0.0.1:80", ("127.0.0.1", 80)),
                                        ("[::1]:9000", ("::1", 9000)), (":81", ("127.0.0.1", 81)),
                                        ("82", ("127.0.0.1", 82))])
def test_parse_addr(text, want):
    assert linkem.parse_addr(text) == want


@pytest.mark.parametrize("text", ["", "host:", "host:x", "127.0.0.1:0", "127.0.0.1:70000", "a:-1"])
def test_parse_addr_errors(text):
    with pytest.raises(ValueError):
        linkem.parse_addr(text)


@pytest.mark.parametrize("argv, option", [
    (["--listen", "1:x", "--to", "2", "--delay-ms", "1"], "--listen"),
    (["--listen", "1", "--to", "2", "--delay-ms", "x"], "--delay-ms"),
    (["--listen", "1", "--to", "2", "--delay-ms", "-1"], "--delay-ms"),
    (["--listen", "1", "--to", "2", "--delay-ms", "1", "--jitter-ms", "nan"], "--jitter-ms"),
    (["--listen", "1", "--listen", "3", "--to", "2", "--delay-ms", "1"], "--to"),
    (["--listen", "10.1.2.3:1", "--to", "2", "--delay-ms", "1"], "--listen"),
    (["--to", "2", "--delay-ms", "1"], "--listen"),
    (["--listen", "1", "--to", "2", "--delay-ms", "1", "--seed", "a"], "--seed")])
def test_bad_arguments(argv, option, capsys):
    with pytest.raises(SystemExit) as e:
        linkem.main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and option in err, err


def test_bad_arguments_process_no_traceback():
    r = subprocess.run([sys.executable, "-m", "aresim.launch.linkem", "--listen", "1", "--to", "2",
                        "--delay-ms", "fast"], cwd=ROOT, capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "--delay-ms" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


# --- process: TCP round trips ---------------------------------------------------------------------

def test_round_trip_through_relay(tmp_path):
    delay, jitter = 10.0, 2.0
    echo = EchoServer()
    echo.start()
    port, stats = free_port(), tmp_path / "stats.json"
    proc = start_relay("--listen", f"127.0.0.1:{port}", "--to", f"127.0.0.1:{echo.port}",
                       "--delay-ms", delay, "--jitter-ms", jitter, "--seed", 7, "--stats", stats)
    try:
        rtt = []
        with socket.create_connection(("127.0.0.1", port)) as s:
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            for i in range(200):
                msg = f"{i:06d}:".encode() + bytes(range(i % 50, i % 50 + 40))
                t0 = time.perf_counter()
                s.sendall(msg)
                assert recv_exactly(s, len(msg)) == msg  # intact and in order
                rtt.append((time.perf_counter() - t0) * 1e3)
        assert stop_relay(proc) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        echo.close()
    p50 = float(np.median(rtt))
    print(f"RTT ms: min {min(rtt):.2f} p50 {p50:.2f} p99 {np.percentile(rtt, 99):.2f}")
    assert 2 * delay - 1 <= p50 <= 2 * delay + 3
    assert min(rtt) >= 2 * delay - 2 * jitter - 0.5
    st = json.loads(stats.read_text())
    print("stats", st)
    assert st["connections"] == 1 and st["chunks"] == 400 and st["bytes"] == 2 * 200 * 47
    assert abs(st["added_delay_ms"]["p50"] - delay) <= 1.0
    held = st["added_delay_ms"]
    assert delay - jitter <= held["p50"] <= held["p99"] <= held["max"]  # the tail is host scheduling
    assert st["pairs"] == [{"listen": f"127.0.0.1:{port}", "to": f"127.0.0.1:{echo.port}"}]


def test_two_pairs_burst_order_and_sigint(tmp_path):
    """Two pairs in one process; a burst under jitter > spacing stays in order; SIGINT exits 0."""
    echoes = [EchoServer(), EchoServer()]
    for e in echoes:
        e.start()
    ports, stats = [free_port(), free_port()], tmp_path / "stats.json"
    pairs = [x for p, e in zip(ports, echoes) for x in ("--listen", p, "--to", e.port)]
    proc = start_relay(*pairs, "--delay-ms", 5, "--jitter-ms", 5, "--seed", 3, "--stats", stats)
    try:
        for port in ports:
            with socket.create_connection(("127.0.0.1", port)) as s:
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                sent = b"".join(f"<{i:04d}>".encode() for i in range(100))
                for i in range(100):  # 0.5 ms apart: delays 0..10 ms would reorder without the max()
                    s.sendall(sent[6 * i:6 * i + 6])
                    time.sleep(0.0005)
                assert recv_exactly(s, len(sent)) == sent
        with socket.create_connection(("127.0.0.1", ports[0])) as idle:  # open while it exits
            idle.sendall(b"x")
            assert recv_exactly(idle, 1) == b"x"
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=5)
        assert proc.returncode == 0 and "Traceback" not in err, err
    finally:
        if proc.poll() is None:
            proc.kill()
        for e in echoes:
            e.close()
    st = json.loads(stats.read_text())
    assert st["connections"] == 3 and st["bytes"] == 2 * 2 * 600 + 2 and len(st["pairs"]) == 2


def test_listen_in_use_exits_2():
    with socket.create_server(("127.0.0.1", 0)) as busy:
        argv = ["--listen", str(busy.getsockname()[1]), "--to", "2", "--delay-ms", "1"]
        r = subprocess.run([sys.executable, "-m", "aresim.launch.linkem", *argv], cwd=ROOT,
                           capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "--listen" in r.stderr and "Traceback" not in r.stderr


def test_refused_target_then_retry():
    """A target that refuses: the accepted connection is closed (logged once); later accepts work."""
    target, port = free_port(), free_port()
    proc = start_relay("--listen", port, "--to", target, "--delay-ms", 1)
    try:
        for _ in range(3):
            with socket.create_connection(("127.0.0.1", port)) as s:
                s.settimeout(5)
                assert s.recv(10) == b""  # closed by the relay
        echo = EchoServer(target)
        echo.start()
        with socket.create_connection(("127.0.0.1", port)) as s:
            s.settimeout(5)
            s.sendall(b"hello")
            assert recv_exactly(s, 5) == b"hello"
        echo.close()
        assert stop_relay(proc) == 0
        assert proc.err.count("unreachable") == 1, proc.err
    finally:
        if proc.poll() is None:
            proc.kill()


# --- Zenoh: one-way latency of a link through the relay -------------------------------------------

def test_zenoh_link_latency():
    zenoh = pytest.importorskip("zenoh")
    from aresim.nodes.common import session_config_dict

    delay = 20.0
    pa, pr = free_port(), free_port()
    proc = start_relay("--listen", pr, "--to", pa, "--delay-ms", delay)  # before any session opens

    def session(listen, connect):
        conf = session_config_dict({"mode": "peer", "listen": listen, "connect": connect})
        return zenoh.open(zenoh.Config.from_json5(json.dumps(conf)))

    lat, got = [], threading.Event()

    def on_sample(sample):
        tag, stamp = bytes(sample.payload.to_bytes()).decode().split(":")
        if tag == "m":
            lat.append((time.time_ns() - int(stamp)) * 1e-6)
        got.set()

    a = session([f"tcp/127.0.0.1:{pa}"], [])
    b = None
    try:
        sub = a.declare_subscriber("linkem/test", on_sample)
        b = session([], [f"tcp/127.0.0.1:{pr}"])
        pub = b.declare_publisher("linkem/test")
        deadline = time.monotonic() + 8
        while not got.is_set():  # warm-up until the subscription is known to B and a sample went through
            assert time.monotonic() < deadline, "no sample through the relay"
            pub.put(f"w:{time.time_ns()}")
            time.sleep(0.02)
        time.sleep(3 * delay * 1e-3)
        for _ in range(50):
            pub.put(f"m:{time.time_ns()}")
            time.sleep(0.02)
        deadline = time.monotonic() + 2
        while len(lat) < 50 and time.monotonic() < deadline:
            time.sleep(0.01)
        sub.undeclare()
        pub.undeclare()
    finally:
        if b is not None:
            b.close()
        a.close()
        assert stop_relay(proc) == 0
    assert len(lat) == 50
    p50 = float(np.median(lat))
    print(f"zenoh one-way ms: min {min(lat):.2f} p50 {p50:.2f} max {max(lat):.2f}")
    assert delay - 1 <= p50 <= delay + 5
    assert min(lat) >= delay - 0.5
