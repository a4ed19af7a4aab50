"""Recorder node: subscribes ``ares/**`` on Zenoh and writes every message to MCAP.

- One channel per topic, its JSON Schema registered once; the payload bytes exactly as received.
- Log time = wall-clock receive time; publish time = sim time (the payload's ``t_s``, in ns).
- Chunked (zstd); the chunk in progress is closed and pushed to the OS every ``--flush-interval``
  seconds (0.05 s) and whenever a new channel appears, so a SIGKILL loses at most that much:
  ``aresim recover`` rebuilds an indexed file from what is on disk.
- A metadata record ``aresim.run`` holds the run's configuration (launch file, vehicle data file and
  its sha256, package version, git commit); the vehicle data file (and the launch file) are attached.
- SIGINT/SIGTERM, or ``--duration``, end the file properly; a second metadata record
  ``aresim.recorder`` then holds the per-topic counts and the sequence gaps seen (messages missed).
- Keys of no known message type are counted and skipped; a payload of a known key that does not
  decode from its schema is counted as rejected and skipped, so every recorded message decodes.

Each subscription is a Zenoh FIFO channel: the samples wait on Zenoh's side (no Python runs on
Zenoh's threads per sample, and no publisher waits on the recorder's work); a writer thread takes
them in order, stamps the receive time as it takes them, validates and writes.

Run as ``python -m aresim.nodes.recorder --out FILE`` (the launcher) or ``aresim record --out FILE``.
"""
import collections
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

from aresim.argtypes import Parser, endpoint, positive, positive_int
from aresim.nodes.common import (LaunchContext, check_key_expr, close_quietly, open_session, run_bounded,
                                 stop_on_signals, undeclare_all)
from aresim.provenance import command_line, file_ref

MODULE = "aresim.nodes.recorder"
DEFAULT_TOPICS = ("ares/**",)
INPUTS, OUTPUTS = DEFAULT_TOPICS, ()  # the node's graph (launch/graph.py): it reads everything
DEFAULT_FLUSH_S = 0.05
DEFAULT_CHUNK = 256 * 1024
QUEUE_MAX = 2_000_000
GAPS_KEPT = 20   # gaps listed per topic in the statistics (all are counted)
QUIET_S = 0.15   # close(): the recorder stops taking samples once none has come for this long
PULL_MAX = 4096  # samples taken from a subscriber at a time (the queue is drained between pulls)
IDLE_S = 0.001   # the writer's poll of an empty queue: the receive times are this late at most, idle


# --- Zenoh session (loopback peer, no multicast scouting) --------------------------------------------

def add_zenoh_args(p):
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT", type=endpoint,
                   help="Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT", type=endpoint,
                   help="Zenoh endpoint to listen on (repeatable; default tcp/127.0.0.1:0)")


def join_launch(session, name, stop):
    """Under the launcher (ARESIM_RUN_ID set): declare the ``alive/<name>`` liveliness token of the
    launch protocol (nodes/common.py) and set ``stop`` when the launcher puts ``stop``. Returns the
    objects to keep alive (an empty list when standalone)."""
    run_id = os.environ.get("ARESIM_RUN_ID")
    if not run_id:
        return []
    base = f"aresctl/{run_id}"
    held = [session.declare_subscriber(f"{base}/stop", lambda _s: stop.set())]
    try:
        held.append(session.liveliness().declare_token(f"{base}/alive/{name}"))
    except Exception:  # noqa: BLE001
        pass
    return held


def node_name(default):
    return os.environ.get("ARESIM_NODE") or default


def serve_as_sink(session, name, stop, duration_s, close):
    """The life of a node that only listens (viewer, Foxglove bridge): join the launch, say ready,
    wait for ``stop`` or ``duration_s`` (wall), then ``close()`` its own work and leave the session."""
    held = join_launch(session, node_name(name), stop)
    print("ready", flush=True)
    t_end = None if duration_s is None else time.monotonic() + duration_s
    try:
        while not stop.is_set():
            if t_end is not None and time.monotonic() >= t_end:
                break
            stop.wait(0.1)
    finally:
        close()
        run_bounded(lambda: (undeclare_all(held), close_quietly(session)), 1.0)


# --- run configuration --------------------------------------------------------------------------------

def default_vehicle_path():
    from aresim.vehicle import DEFAULT_VEHICLE
    return str(DEFAULT_VEHICLE)


def git_commit():
    """(commit, dirty) of the source tree, or ("", "") outside git; ARESIM_GIT_COMMIT overrides."""
    env = os.environ.get("ARESIM_GIT_COMMIT")
    if env:
        return env, os.environ.get("ARESIM_GIT_DIRTY", "")
    root = Path(__file__).resolve().parent.parent
    try:
        c = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                           timeout=5)
        if c.returncode != 0:
            return "", ""
        d = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True, timeout=5)
        return c.stdout.strip(), ("1" if d.stdout.strip() else "0")
    except (OSError, subprocess.SubprocessError):
        return "", ""


def run_metadata(vehicle_path=None, launch_file=None, extra=None, topics=DEFAULT_TOPICS, command=None):
    """(metadata dict, attachments) describing the run being recorded; ``command``: the command line
    as the user typed it (``aresim record ...``), else this process' own."""
    try:
        from importlib.metadata import version
        pkg = version("aresim")
    except Exception:  # noqa: BLE001
        pkg = "unknown"
    vehicle_path = vehicle_path or os.environ.get("ARESIM_VEHICLE") or default_vehicle_path()
    launch_file = launch_file or os.environ.get("ARESIM_LAUNCH_FILE")
    commit, dirty = git_commit()
    meta = {"recorder": "aresim.nodes.recorder", "aresim_version": pkg, "git_commit": commit, "git_dirty": dirty,
            "start_wall_ns": str(time.time_ns()), "topics": " ".join(topics), "host": "node set",
            "command": command or command_line(sys.argv, "python -m aresim.nodes.recorder")}
    attachments = []
    vdata = Path(vehicle_path).read_bytes()
    meta["vehicle_file"], meta["vehicle_sha256"] = file_ref(vehicle_path, vdata)
    attachments.append((meta["vehicle_file"], vdata))
    if launch_file:
        ldata = Path(launch_file).read_bytes()
        meta["launch_file"], meta["launch_sha256"] = file_ref(launch_file, ldata)
        meta["launch_text"] = ldata.decode("utf-8", "replace")
        attachments.append(("launch/" + meta["launch_file"], ldata))
    # the run's environment as the launcher set it (its command line may override the launch file's)
    for key, env in (("wind", "ARESIM_WIND"), ("controller", "ARESIM_CONTROLLER"), ("sensor_noise", "ARESIM_SENSOR_NOISE"),
                     ("noise_seed", "ARESIM_NOISE_SEED")):
        if os.environ.get(env):
            meta[key] = os.environ[env]
    if os.environ.get("ARESIM_FAULT_PLAN"):  # the launcher's fault plan (JSON), for the view's fault lanes
        meta["faults"] = os.environ["ARESIM_FAULT_PLAN"]
    for k, v in (extra or {}).items():
        meta[str(k)] = str(v)
    return meta, attachments


# --- the recorder -----------------------------------------------------------------------------------

class Recorder:
    """Zenoh subscribers (FIFO channels) -> writer thread -> McapRecorder."""

    def __init__(self, session, out, topics=DEFAULT_TOPICS, metadata=None, attachments=(),
                 flush_interval=DEFAULT_FLUSH_S, chunk_size=DEFAULT_CHUNK, name="recorder", status=True,
                 sim_log_time=False, earth=None):
        from aresim.recording.writer import McapRecorder
        self.session = session
        self.out = str(out)
        self.topics = tuple(topics)
        self.flush_interval = float(flush_interval)
        self.sim_log_time = bool(sim_log_time)  # log time = sim time (a lockstep run), else receipt
        self.name = name
        self._pending = 0                      # messages of the pull in hand not yet written
        self._types = {}                       # key -> message type (None: not a topic of the contract)
        self._stop = threading.Event()
        self._done = threading.Event()
        self.rec = McapRecorder(self.out, metadata=metadata, attachments=attachments, chunk_size=chunk_size,
                                flush_new_channels=True, earth=earth)
        self.rec.flush()  # header, metadata and attachments on disk before the first message
        self.received = 0
        self.written = 0
        self.unknown = collections.Counter()
        self.rejected = collections.Counter()
        self.overflow = 0
        self.missed = collections.Counter()    # sequence-number gaps per topic
        self.restarts = collections.Counter()  # sequence numbers going back (a publisher restarted)
        self.unpublished = collections.Counter()   # messages a restarted publisher never sent (by its frames)
        self.restart_gaps = collections.defaultdict(list)  # topic -> [t_before_s, t_after_s, unpublished]
        self.before_first = {}                 # topic -> the first seq heard, where it is not 0 (sequences start at 0)
        self._state_seen = False
        self._last_seq = {}
        self._last_t = {}
        self._last_frame = {}                  # key -> frame of its newest message
        self._frame_step = {}                  # key -> frames between two messages in sequence
        self.gaps = collections.defaultdict(list)  # topic -> [t_before_s, t_after_s, missing], the first GAPS_KEPT
        self._owner = {}                       # key -> index of the first pattern matching it
        self.first_rx_ns = None
        self.last_write_ns = None
        self.busy_s = 0.0                      # writer-thread time with a non-empty queue
        self.error = None
        self.last_t_s = 0.0
        self.last_frame = 0
        self.t_start = time.monotonic()
        self._subs = []
        self._last_rx_ns = 0
        # Zenoh's own FIFO channel per pattern: samples wait on the Rust side, no Python runs on
        # Zenoh's threads per sample (a callback would take the GIL from the writer for each), and
        # the writer takes them in order; the capacity is the queue bound (it never fills at the rates
        # of a flight: a writer that stops is seen first)
        import zenoh
        for pat in self.topics:
            self._subs.append(session.declare_subscriber(pat, zenoh.handlers.FifoChannel(QUEUE_MAX)))
        self._thread = threading.Thread(target=self._writer, name="mcap-writer", daemon=True)
        self._thread.start()
        self._status_pub = None
        self._status_seq = 0
        if status:
            self._status_pub = session.declare_publisher(f"ares/{name}/status")

    def _pull(self):
        """What the subscribers hold, in order, as a list of (key, payload, time taken in ns)."""
        batch = []
        add = batch.append
        now = time.time_ns
        got = False
        multi = len(self._subs) > 1
        for index, sub in enumerate(self._subs):
            for _ in range(PULL_MAX):
                sample = sub.try_recv()
                if sample is None:
                    break
                got = True
                key = str(sample.key_expr)
                if multi and self._owner_of(key, index) != index:
                    continue
                add((key, sample.payload.to_bytes(), now()))
        if got:
            self._last_rx_ns = now()
        self._pending = len(batch)
        return batch

    def _owner_of(self, key, index):
        """Overlapping patterns: the first pattern that matches a key owns it."""
        o = self._owner.get(key)
        if o is None:
            from aresim.recording.reader import key_matches
            o = self._owner[key] = next((j for j, p in enumerate(self.topics) if key_matches(p, key)), index)
        return o

    # writer thread
    def _writer(self):
        try:
            self._write_loop()
        except Exception as e:  # noqa: BLE001  (disk full, ...): say so, stop writing, let close() finish
            self.error = f"{type(e).__name__}: {e}"
            print(f"recorder: writer stopped: {self.error}", file=sys.stderr, flush=True)
        finally:
            self._done.set()

    def _write_loop(self):
        rec = self.rec
        monotonic = time.monotonic
        last_flush = monotonic()
        dirty = False
        busy_since = None
        pulled_after_stop = False
        while True:
            # what came before the stop is kept: one pull after it, then what it took is written
            stopping = self._stop.is_set()
            batch = () if pulled_after_stop else self._pull()
            pulled_after_stop = pulled_after_stop or stopping
            if batch:
                if busy_since is None:
                    busy_since = time.perf_counter()
                last_flush = self._write_batch(batch, last_flush)
                dirty = True
                continue
            if busy_since is not None:  # the subscribers ran dry: account the time spent draining them
                self.busy_s += time.perf_counter() - busy_since
                busy_since = None
                self.last_write_ns = time.time_ns()
            if dirty and monotonic() - last_flush >= self.flush_interval:
                rec.flush()
                last_flush = monotonic()
                dirty = False
            if stopping:
                break
            time.sleep(IDLE_S)
        if busy_since is not None:
            self.busy_s += time.perf_counter() - busy_since

    def _write_batch(self, batch, last_flush):
        """Check and write one pull's messages; returns the time of the last flush."""
        from aresim.messages.types import VEHICLE_STATE, MessageError, parse, type_for_key
        rec, types = self.rec, self._types
        last_seq, last_t, missed = self._last_seq, self._last_t, self.missed
        last_frame, frame_step = self._last_frame, self._frame_step
        sim_log, flush_interval, monotonic = self.sim_log_time, self.flush_interval, time.monotonic
        if self.first_rx_ns is None:
            self.first_rx_ns = batch[0][2]
        self.received += len(batch)
        for key, data, rx_ns in batch:
            self._pending -= 1
            mt = types.get(key, 0)
            if mt == 0:
                mt = types[key] = type_for_key(key)
            if mt is None:
                self.unknown[key] += 1
                continue
            try:
                msg = parse(mt, data, key)
            except MessageError:
                self.rejected[key] += 1
                continue
            t_s, seq, frame = msg.t_s, msg.seq, msg.frame
            last = last_seq.get(key)
            if last is None:
                if seq > 0:
                    self.before_first[key] = seq
            elif seq != last + 1:
                if seq > last:
                    missed[key] += seq - last - 1
                    if len(self.gaps[key]) < GAPS_KEPT:
                        self.gaps[key].append([last_t.get(key, 0.0), t_s, seq - last - 1])
                else:  # a publisher restarted, its sequence from 0: the frames it was down for were never sent
                    self.restarts[key] += 1
                    step = frame_step.get(key)
                    down = (frame - last_frame[key]) // step - 1 if step and frame > last_frame[key] else 0
                    if down > 0:
                        self.unpublished[key] += down
                        if len(self.restart_gaps[key]) < GAPS_KEPT:
                            self.restart_gaps[key].append([last_t.get(key, 0.0), t_s, down])
            elif frame > last_frame[key]:
                frame_step[key] = frame - last_frame[key]
            last_seq[key] = seq
            last_t[key] = t_s
            last_frame[key] = frame
            if 0.0 <= t_s < 1e9:
                # the status' header: the newest vehicle state's (the flight's clock; the guidance runs
                # ahead of it in lockstep), the newest sample's until a state comes
                if mt is VEHICLE_STATE:
                    self._state_seen = True
                    self.last_t_s, self.last_frame = t_s, msg.frame
                elif not self._state_seen and t_s > self.last_t_s:
                    self.last_t_s, self.last_frame = t_s, msg.frame
                pub_ns = round(t_s * 1e9)  # recording.reader.sim_time_ns
            else:
                pub_ns = rx_ns
            rec.write(key, data, pub_ns if sim_log else rx_ns, pub_ns, seq, msg if mt is VEHICLE_STATE else None)
            self.written += 1
            now = monotonic()
            if now - last_flush >= flush_interval:
                rec.flush()
                last_flush = now
        return last_flush

    def publish_status(self, rate_hz=1.0):
        if self._status_pub is None:
            return
        from aresim.messages.types import STATUS, encode
        msg = {"t_s": self.last_t_s, "frame": self.last_frame, "seq": self._status_seq, "stamp_ns": time.time_ns(),
               "node": self.name, "pid": os.getpid(), "rate_hz": float(rate_hz), "cycles": self.written,
               "overruns": self.overflow, "rejected": sum(self.rejected.values())}
        self._status_seq += 1
        try:
            self._status_pub.put(encode(STATUS, msg))
        except Exception:  # noqa: BLE001  status is best effort
            pass

    def stats(self):
        return {"received": self.received, "written": self.written, "counts": dict(self.rec.count),
                "unknown_keys": dict(self.unknown), "rejected": dict(self.rejected),
                "missed_by_seq": dict(self.missed), "before_first": dict(self.before_first), "gaps": {k: list(v) for k, v in self.gaps.items()},
                "seq_restarts": dict(self.restarts), "unpublished_at_restart": dict(self.unpublished),
                "restart_gaps": {k: list(v) for k, v in self.restart_gaps.items()},
                "overflow": self.overflow, "queued": self._pending, "busy_s": round(self.busy_s, 4),
                "elapsed_s": round(time.monotonic() - self.t_start, 3),
                "first_rx_ns": self.first_rx_ns or 0, "last_write_ns": self.last_write_ns or 0,
                "error": self.error or ""}

    def close(self):
        """Stop subscribing, drain the queue, write the statistics record and finish the file."""
        # no undeclare: with a peer just killed it waits for its link to time out (seen: a recorder
        # not finished 3 s after its launcher was SIGKILLed); what comes after the writer's last pull
        # stays in the subscribers' channels and goes with the session
        # what is still on its way is kept: wait until nothing has come for QUIET_S (at most 0.5 s)
        end = time.monotonic() + 0.5
        while time.monotonic() < end and time.time_ns() - self._last_rx_ns < QUIET_S * 1e9:
            time.sleep(0.02)
        self._stop.set()
        self._done.wait()
        st = self.stats()
        try:
            # every value JSON-encoded (numbers, dicts, strings alike)
            self.rec.add_metadata("aresim.recorder", {k: json.dumps(v) for k, v in st.items()})
            self.rec.close()
        except OSError as e:
            st["error"] = st["error"] or f"{type(e).__name__}: {e}"
        return st


# --- command line -----------------------------------------------------------------------------------

def build_parser(p=None):
    p = p or Parser(prog="python -m aresim.nodes.recorder", description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="MCAP file to write")
    p.add_argument("--duration", type=positive, default=None, help="stop after this many seconds (wall)")
    p.add_argument("--topics", nargs="+", default=list(DEFAULT_TOPICS), metavar="PATTERN",
                   help="Zenoh key expressions to record (default ares/**)")
    p.add_argument("--vehicle", default=None, help="vehicle data file to describe and attach "
                   "(default $ARESIM_VEHICLE or aresim/data/ares_i.toml)")
    p.add_argument("--launch-file", default=None, help="launch file of the run (default $ARESIM_LAUNCH_FILE)")
    p.add_argument("--meta", action="append", default=[], metavar="KEY=VALUE", help="extra run metadata")
    p.add_argument("--flush-interval", type=positive, default=DEFAULT_FLUSH_S,
                   help="seconds between chunk flushes (what a crash can lose; default 0.05)")
    p.add_argument("--chunk-size", type=positive_int, default=DEFAULT_CHUNK, help="max uncompressed chunk bytes")
    p.add_argument("--name", default=None, help="node name (status key ares/<name>/status; default "
                   "$ARESIM_NODE or recorder)")
    p.add_argument("--no-status", action="store_true", help="publish no status messages")
    p.add_argument("--quiet", action="store_true")
    add_zenoh_args(p)
    return p


def run(args):
    """Record until SIGINT/SIGTERM or --duration; returns the statistics dict."""
    extra = {}
    for kv in args.meta:
        k, eq, v = kv.partition("=")
        if not eq or not k.strip():
            raise ValueError(f"--meta takes KEY=VALUE, got {kv!r}")
        if k in extra:
            raise ValueError(f"--meta {k} given twice ({extra[k]!r} and {v!r})")
        extra[k] = v
    from aresim.vehicle import VehicleDataError, earth_numbers
    vehicle_path = args.vehicle or os.environ.get("ARESIM_VEHICLE") or default_vehicle_path()
    try:
        earth = earth_numbers(vehicle_path)
        if args.vehicle and not LaunchContext().launched:  # named by hand: a file that cannot fly is not attached
            from aresim import vehicle
            vehicle.load(args.vehicle)
    except VehicleDataError as e:
        raise ValueError(str(e)) from None
    for pat in args.topics:  # before the file is opened: a pattern Zenoh refuses leaves nothing behind
        check_key_expr(pat, "--topics")
    if args.launch_file and not LaunchContext().launched:  # by hand (the launcher checked its own before)
        from aresim.launch.spec import LaunchError, load_spec
        try:
            load_spec(args.launch_file)
        except LaunchError as e:
            raise ValueError(f"--launch-file: {e}") from None
    if args.name is not None and not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", args.name):
        raise ValueError(f"--name is a word of the status key ares/<name>/status (letters, digits, '_', '-'), "
                         f"got {args.name!r}")
    meta, attachments = run_metadata(vehicle_path, args.launch_file, extra, tuple(args.topics),
                                     getattr(args, "command_line", None))
    out = Path(args.out)
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    stop = threading.Event()
    restore = stop_on_signals(stop)
    name = args.name or node_name("recorder")
    session = open_session(args.connect, args.listen)
    held = []
    try:
        ctx = LaunchContext()
        rec = Recorder(session, out, args.topics, meta, attachments, args.flush_interval, args.chunk_size,
                       name=name, status=not args.no_status, sim_log_time=ctx.launched and ctx.clock == "lockstep",
                       earth=earth)
        held = join_launch(session, name, stop)
        status_period = 1.0 / max(0.1, float(os.environ.get("ARESIM_STATUS_HZ", "1")))
        say = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
        say(f"aresim record: recording {' '.join(args.topics)} to {out}")
        print("ready", flush=True)  # for whoever waits on our stdout (launcher, tests)
        t_end = None if args.duration is None else time.monotonic() + args.duration
        next_status = time.monotonic()
        while not stop.is_set():
            now = time.monotonic()
            if t_end is not None and now >= t_end:
                break
            if now >= next_status:
                rec.publish_status(1.0 / status_period)
                next_status = now + status_period
            stop.wait(0.05 if t_end is None else max(0.0, min(0.05, t_end - now)))
        st = rec.close()
    finally:
        # the file is finished: the session's close is a courtesy (with a peer just killed it can wait
        # for the link), so it gets 0.3 s: a recorder whose launcher died must be gone within ~1 s
        run_bounded(lambda: (undeclare_all(held), close_quietly(session)), 0.3)
        restore()
    total_missed = sum(st["missed_by_seq"].values())
    # where they were missed: the nodes' status goes out best-effort (a loaded machine drops some),
    # the data topics reliably
    st["heard_others"] = bool(set(st["counts"]) - {f"ares/{name}/status"})  # more than its own heartbeat
    where = ", ".join(f"{k} {n}" for k, n in sorted(st["missed_by_seq"].items()) if n)
    if not st["error"] and not st["heard_others"] and getattr(args, "drop_lonely", False):
        return st  # the caller deletes the file and says why: a count of what it held would read as kept
    total = sum(st["counts"].values())
    made = f"{st['written']} received, {total - st['written']} Foxglove transforms made from the states; " \
        if total != st["written"] else ""
    say(f"aresim record: wrote {total} messages on {len(st['counts'])} topics to {out} "
        f"({made}missed by seq {total_missed}{': ' + where if where else ''}, "
        f"unknown keys {sum(st['unknown_keys'].values())}, "
        f"rejected {sum(st['rejected'].values())}, overflow {st['overflow']})")
    if st["error"]:
        print(f"aresim record: error: {st['error']}", file=sys.stderr)
    elif not st["heard_others"]:
        where = f" at {', '.join(args.connect)}" if args.connect else ""
        say(f"aresim record: warning: no other process published{where}: is a node set running?")
    return st


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        st = run(args)
    except (ValueError, OSError) as e:
        print(f"recorder: error: {e}", file=sys.stderr)
        return 2
    return 1 if st["error"] else 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # the file is finished: do not wait on Zenoh's teardown at interpreter exit
