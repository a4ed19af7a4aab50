"""Link emulator: a user-space TCP relay that adds latency and jitter between one node and the rest.

    python -m aresim.launch.linkem --listen 127.0.0.1:7500 --to 127.0.0.1:7447 [--listen A --to B ...] \\
        --delay-ms 10 [--jitter-ms 2] [--seed 0] [--stats linkem.json]

Why user space: ``tc netem`` is absent from this kernel ("Specified qdisc kind is unknown"), and a
relay needs neither root nor network namespaces: the faulted node connects to the relay instead of
the target. Each chunk read gets a delay ``D + U(-J, +J)`` (clipped at 0; seeded ``random.Random``
per direction) and is written at ``max(previous release, arrival + delay)``: TCP cannot reorder.
Timers: epoll waits in whole ms and an idle vCPU here wakes ~0.25 ms late (plain ``asyncio.sleep``:
~1 ms late at p50), so the loop runs on ``select`` (us timeouts), sleeps until ``SPIN_S`` before the
release and then yields (``sleep(0)`` still serves every socket) until it: hold p50 within ~0.1 ms.
"""
import argparse
import asyncio
import bisect
import collections
import ipaddress
import itertools
import json
import random
import selectors
import signal
import sys

from aresim.argtypes import Parser, non_negative, seed

SPIN_S = 0.001   # the last SPIN_S before a release is a yield loop (covers the wake-up lag)
QUEUE = 1024     # chunks held per direction before reading stops (back-pressure)
SELECTOR = selectors.SelectSelector  # us timeouts (epoll: ms); FD_SETSIZE is plenty for a relay


class AddrError(ValueError, argparse.ArgumentTypeError):
    """A bad ``HOST:PORT`` (argparse shows its message, naming the option)."""


def parse_addr(text, default_host="127.0.0.1"):
    """``HOST:PORT``, ``[V6]:PORT``, ``:PORT``, ``PORT`` or ``tcp/HOST:PORT`` -> ``(host, port)``.

    Raises
    ------
    AddrError (a ValueError)
        When the port is not an integer in 1..65535 or the host is empty.
    """
    text = text.strip().removeprefix("tcp/")
    host, sep, port = text.rpartition(":")
    host = (host.strip("[]") if sep else "") or default_host
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise AddrError(f"bad address {text!r}: need HOST:PORT with a port in 1..65535")
    return host, int(port)


def release_times(arrivals_s, delays_s):
    """Order-preserving release schedule of one direction (what ``Relay.pump`` does per chunk).

    Parameters
    ----------
    arrivals_s, delays_s : sequences of float
        Read time and sampled delay of each chunk, in stream order [s].

    Returns
    -------
    list of float
        ``r[i] = max(r[i-1], arrivals_s[i] + delays_s[i])``: never early, never reordered.
    """
    return list(itertools.accumulate((a + d for a, d in zip(arrivals_s, delays_s)), max))


def is_loopback(host):
    try:
        return host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class Relay:
    """All relay pairs of one process on one event loop, with the counters of ``--stats``."""

    def __init__(self, pairs, delay_s, jitter_s, seed):
        self.pairs, self.delay_s, self.jitter_s, self.seed = pairs, delay_s, jitter_s, seed
        self.chunks = self.bytes = self.connections = 0
        self.hold_hist = collections.Counter()  # hold time in 10 us bins: bounded memory
        self.refused, self.tasks = set(), set()

    async def pump(self, reader, writer, rng):
        """Read chunks, stamp them, and write each at its release time (one direction)."""
        loop, queue = asyncio.get_running_loop(), asyncio.Queue(QUEUE)
        async def send():
            while (item := await queue.get()) is not None:
                data, t_read, release = item
                while (dt := release - loop.time()) > 0:
                    await asyncio.sleep(dt - SPIN_S if dt > SPIN_S else 0)
                writer.write(data)
                self.hold_hist[round((loop.time() - t_read) * 1e5)] += 1
                self.chunks, self.bytes = self.chunks + 1, self.bytes + len(data)
                await writer.drain()
            writer.write_eof()  # half-close: the other direction goes on

        async def receive(last=float("-inf")):
            while data := await reader.read(1 << 16):  # one read = one chunk = one delay
                now = loop.time()
                delay = max(0.0, self.delay_s + rng.uniform(-self.jitter_s, self.jitter_s))
                last = max(last, now + delay)
                await queue.put((data, now, last))
            await queue.put(None)

        async with asyncio.TaskGroup() as tg:  # an error in either cancels the other
            tg.create_task(receive())
            tg.create_task(send())

    async def handle(self, index, reader_a, writer_a):
        """One accepted connection of pair ``index``: connect to its target, relay both ways."""
        host, port = self.pairs[index][1]
        try:
            reader_b, writer_b = await asyncio.open_connection(host, port)
        except OSError as e:
            if (host, port) not in self.refused:
                self.refused.add((host, port))
                print(f"linkem: target {host}:{port} unreachable ({e.strerror or e}); closing "
                      "accepted connections until it listens", file=sys.stderr, flush=True)
            writer_a.close()
            return
        n, self.connections = self.connections, self.connections + 1
        try:  # a reset in one direction ends both (the TaskGroup cancels the other)
            async with asyncio.TaskGroup() as tg:
                for d, (r, w) in enumerate(((reader_a, writer_b), (reader_b, writer_a))):
                    tg.create_task(self.pump(r, w, random.Random(f"{self.seed}/{n}/{d}")))
        except* OSError:
            pass
        finally:
            writer_a.close()
            writer_b.close()

    def accept(self, index):
        """The ``start_server`` callback of pair ``index``: one task per connection, kept for exit."""
        def on_accept(reader, writer):  # (a coroutine callback's task, cancelled, logs on 3.11)
            self.tasks.add(task := asyncio.ensure_future(self.handle(index, reader, writer)))
            task.add_done_callback(self.tasks.discard)
        return on_accept

    def stats(self):
        """The ``--stats`` dict: counters and the hold time (write - read) quantiles [ms]."""
        keys, n = sorted(self.hold_hist), sum(self.hold_hist.values())
        cum = list(itertools.accumulate(self.hold_hist[k] for k in keys))
        q = lambda f: round(keys[bisect.bisect_right(cum, f * (n - 1))] / 100, 3) if n else None
        return {"pairs": [{"listen": f"{lh}:{lp}", "to": f"{th}:{tp}"}
                          for (lh, lp), (th, tp) in self.pairs],
                "delay_ms": self.delay_s * 1e3, "jitter_ms": self.jitter_s * 1e3, "seed": self.seed,
                "chunks": self.chunks, "bytes": self.bytes, "connections": self.connections,
                "added_delay_ms": {"p50": q(0.5), "p99": q(0.99),
                                   "max": keys[-1] / 100 if n else None}}


async def serve(relay, stats_file):
    loop, stop = asyncio.get_running_loop(), asyncio.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    servers = [await asyncio.start_server(relay.accept(i), host, port)
               for i, ((host, port), _) in enumerate(relay.pairs)]
    print("ready", flush=True)
    await stop.wait()
    for server in servers:
        server.close()
    for task in list(relay.tasks):  # each closes its two sockets
        task.cancel()
    await asyncio.gather(*relay.tasks, return_exceptions=True)
    if stats_file:
        with stats_file:
            json.dump(relay.stats(), stats_file, indent=1)


def main(argv=None):
    p = Parser(prog="python -m aresim.launch.linkem", description=__doc__.splitlines()[0])
    p.error = lambda message: p.exit(2, f"linkem: error: {message}\n")  # one line, no usage block
    for opt, what in (("--listen", "accept on"), ("--to", "connect to (pairs match in order)")):
        p.add_argument(opt, type=parse_addr, action="append", required=True, help=f"HOST:PORT to {what}")
    p.add_argument("--delay-ms", type=non_negative, required=True, help="added one-way delay per chunk")
    p.add_argument("--jitter-ms", type=non_negative, default=0.0, help="uniform +- jitter on the delay")
    p.add_argument("--seed", type=seed, default=0, help="seed of the delay draws (deterministic)")
    p.add_argument("--stats", type=argparse.FileType("w"), help="write JSON stats here on exit")
    p.add_argument("--allow-remote", action="store_true", help="allow a non-loopback listen host")
    a = p.parse_args(argv)
    if len(a.listen) != len(a.to):
        p.error(f"argument --to: {len(a.listen)} --listen but {len(a.to)} --to (pairs match in order)")
    for name, v in (("--delay-ms", a.delay_ms), ("--jitter-ms", a.jitter_ms)):
        if not 0 <= v < 1e6:
            p.error(f"argument {name}: must be >= 0 ms and finite, got {v}")
    remote = [host for host, _ in a.listen if not is_loopback(host)]
    if remote and not a.allow_remote:
        p.error(f"argument --listen: {remote[0]} is not loopback (pass --allow-remote to listen there)")
    from aresim.nodes.common import parent_guard
    parent_guard(signal.SIGTERM)  # started by the launcher: leave with it (ARESIM_PARENT_PID)
    relay = Relay(list(zip(a.listen, a.to)), a.delay_ms * 1e-3, a.jitter_ms * 1e-3, a.seed)
    try:
        with asyncio.Runner(loop_factory=lambda: asyncio.SelectorEventLoop(SELECTOR())) as runner:
            runner.run(serve(relay, a.stats))
    except OSError as e:  # a listen address in use or not local
        p.exit(2, f"linkem: error: argument --listen: {e}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
