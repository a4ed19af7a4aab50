"""A minimal recorder node: subscribes ``ares/**`` and writes every message, bytes as received, to
MCAP (``recording.writer.McapRecorder``); finishes the file on SIGINT/SIGTERM. Log time is when the
batch holding the message was taken (within 5 ms of its arrival), publish time the payload's t_s.

The launcher uses ``nodes.recorder`` (the full recorder) when it is installed; this one speaks the
node protocol of ``nodes.common`` (alive token, 10 Hz status with cycles = messages written) and is
the fallback: ``python -m nodes.basic_recorder --out FILE``. It drains a FIFO subscriber in batches
every 5 ms instead of waking up for every message: recording costs the flight little CPU.
"""
import argparse
import collections
import os
import signal
import sys
import threading
import time

import zenoh

from messages import from_model
from messages.types import STATUS, type_for_key
from recording.writer import McapRecorder

from .common import Codec, LaunchContext, parent_guard, peek_frame, say, wait_tokens, zenoh_open


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m nodes.basic_recorder", description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="MCAP file to write")
    p.add_argument("--topics", default="ares/**", help="key expression to record")
    a = p.parse_args(argv)
    ctx = LaunchContext()
    name = ctx.name or "recorder"
    parent_guard(signal.SIGTERM)
    stop = threading.Event()
    for s in (signal.SIGTERM, signal.SIGINT):
        signal.signal(s, lambda *_: stop.set())
    rec = McapRecorder(a.out, metadata={"recorder": "nodes.basic_recorder", "run_id": ctx.run_id,
                                        "clock": ctx.clock})
    unknown = collections.Counter()
    written = [0]

    def drain(sub):
        """Write whatever has arrived. Waking up every few ms and taking the messages in a batch
        costs far less than a wake-up per message (the flight competes for the same cores)."""
        n = 0
        while True:
            sample = sub.try_recv()
            if sample is None:
                return n
            rx = time.time_ns()
            key = str(sample.key_expr)
            if type_for_key(key) is None:
                unknown[key] += 1
                continue
            data = sample.payload.to_bytes()
            t_s = peek_frame(data, b'"t_s":', float)
            pub = round(t_s * 1e9) if t_s is not None and 0 <= t_s < 1e9 else rx
            seq = peek_frame(data, b'"seq":')
            rec.write(key, data, rx, pub, written[0] if seq is None else seq)
            written[0] += 1
            n += 1

    session = zenoh_open(ctx.zenoh)
    tokens = [session.liveliness().declare_token(ctx.key("up", name))]
    sub = session.declare_subscriber(a.topics, zenoh.handlers.FifoChannel(200_000))
    missing = wait_tokens(session, ctx.key("up"), ctx.peers, 300.0, stop)
    if missing and not stop.is_set():
        say(name, f"peers never came up: {', '.join(missing)}")
    tokens.append(session.liveliness().declare_token(ctx.key("alive", name)))
    status = session.declare_publisher(f"ares/{name}/status")
    codec = Codec(STATUS)
    seq = 0
    period = 1.0 / max(ctx.status_hz, 1.0)
    next_status = time.monotonic()
    while not stop.is_set():
        drain(sub)
        now = time.monotonic()
        if now >= next_status:
            msg = from_model.header(0.0, 0, seq, time.time_ns())
            msg.update({"node": name, "pid": os.getpid(), "rate_hz": float(ctx.status_hz), "cycles": written[0],
                        "overruns": 0, "rejected": sum(unknown.values())})
            seq += 1
            status.put(codec.encode(msg))
            next_status += period
        stop.wait(0.005)
    time.sleep(0.05)
    drain(sub)  # what arrived before the stop
    rec.close()
    say(name, f"wrote {written[0]} messages to {a.out}")
    del tokens
    sys.stdout.flush()
    sys.stderr.flush()
    close = threading.Thread(target=session.close, daemon=True)  # bounded: a close can hang
    close.start()
    close.join(1.0)
    os._exit(0)


if __name__ == "__main__":
    main()
