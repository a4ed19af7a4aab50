"""``aresim topic list | echo TOPIC | hz TOPIC``: look at a running node set, as ``ros2 topic`` does.

The binary messages are decoded with the contract's codec and printed as text: ``echo`` one message a
line (field: value), ``hz`` the rate and period statistics over a sliding window, ``list`` every key
seen in a listening window with its message type and rate.
"""
import math
import sys
import threading
import time

from aresim.argtypes import endpoint, positive, positive_int, wait_s, window
from aresim.cli.main import UserError


def register(sub):
    p = sub.add_parser("topic", help="list, echo or measure the rate of the node set's topics (ros2 topic)")
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    lst = verbs.add_parser("list", help="the topics heard in a listening window, with type and rate")
    lst.add_argument("--window", type=wait_s, default=1.5, metavar="S", help="seconds to listen (default 1.5)")
    echo = verbs.add_parser("echo", help="print each message of a topic, decoded")
    echo.add_argument("topic", help="a key or key expression, e.g. ares/control/command")
    echo.add_argument("--count", type=positive_int, default=None, metavar="N", help="stop after N messages")
    echo.add_argument("--fields", default=None, metavar="A,B", help="print only these fields")
    echo.add_argument("--duration", type=wait_s, default=None, metavar="S", help="stop after S seconds")
    echo.add_argument("--wait", type=wait_s, default=10.0, metavar="S",
                      help="give up when no message has come in S seconds, at the start or since the last (default 10)")
    echo.add_argument("--type", default=None, metavar="NAME",
                      help="decode keys of no known type (a remapped topic) as this message type, e.g. aresim.Imu")
    hz = verbs.add_parser("hz", help="the rate of a topic over a sliding window")
    hz.add_argument("topic", help="a key, e.g. ares/sensors/imu")
    hz.add_argument("--window", type=window, default=100, metavar="N", help="messages in the window (default 100)")
    hz.add_argument("--duration", type=positive, default=None, metavar="S", help="stop after S seconds")
    hz.add_argument("--wait", type=wait_s, default=10.0, metavar="S",
                    help="give up when no message has come in S seconds, at the start or since the last (default 10)")
    for v in (lst, echo, hz):
        v.add_argument("--connect", action="append", default=[], metavar="ENDPOINT", type=endpoint,
                       help="Zenoh endpoint of a node (default: the running node sets and tools on this machine)")
    p.set_defaults(func=run)


def _session(args):
    from aresim.nodes.common import open_session
    try:
        return open_session(connect=args.connect)
    except ValueError as e:
        raise UserError(str(e)) from None


def _stop_event():
    """(event set on SIGINT/SIGTERM or by the tool itself, list that holds a mark once a signal came)."""
    from aresim.nodes.common import stop_on_signals
    stop, signalled = threading.Event(), []
    stop_on_signals(stop, also=lambda: signalled.append(True))
    return stop, signalled


def _went_silent(args, waited_s):
    print(f"aresim topic {args.verb}: no message on {args.topic} for {waited_s:g} s: stopped (the node set ended?)",
          file=sys.stderr)
    return 0


def _nothing_heard(args, waited_s=None):
    print(f"aresim topic {args.verb}: no message on {args.topic} in {waited_s or args.wait:g} s (aresim topic list "
          f"shows what is published)", file=sys.stderr)
    return 2  # a topic no one publishes is a wrong topic, or no node set: as bad input


def _format(msg, fields=None):
    def val(v):
        if isinstance(v, float):
            return repr(v)
        if isinstance(v, list):
            return "[" + ", ".join(repr(x) for x in v) + "]"
        return str(v)
    keys = fields or [k for k in msg if not k.startswith("_")]
    return "  ".join(f"{k}: {val(msg[k])}" for k in keys)


def run(args):
    from aresim.messages.types import ALL
    if args.verb in ("echo", "hz"):
        from aresim.nodes.common import check_key_expr
        try:
            check_key_expr(args.topic)
        except ValueError as e:
            raise UserError(str(e)) from None
    if args.verb == "hz" and ("*" in args.topic or "$" in args.topic):
        raise UserError(f"topic hz measures one topic: give a key such as ares/sensors/imu, not the expression "
                        f"{args.topic!r}")
    forced = None
    if args.verb == "echo" and args.type is not None:
        forced = next((mt for mt in ALL if args.type in (mt.name, mt.name.split(".")[-1])), None)
        if forced is None:
            raise UserError(f"--type {args.type!r} is none of the contract's types: "
                            f"{', '.join(mt.name for mt in ALL)}")
    stop, signalled = _stop_event()
    session = _session(args)
    lock = threading.Lock()
    try:
        rc = _verb(args, session, stop, lock, forced)
        if signalled:
            print(f"aresim topic {args.verb}: interrupted", file=sys.stderr)
            return 130
        return rc
    finally:
        from aresim.nodes.common import close_quietly, run_bounded
        run_bounded(lambda: close_quietly(session), 0.3)


def _verb(args, session, stop, lock, forced):
    from aresim.messages.types import MessageError, decode, type_for_key
    if args.verb == "list":
        seen = {}

        def on(sample):
            with lock:
                seen.setdefault(str(sample.key_expr), []).append(time.monotonic())
        session.declare_subscriber("ares/**", on)
        stop.wait(args.window)
        if stop.is_set():
            return 130
        if not seen:
            print(f"aresim topic list: no message heard in {args.window:g} s (is a node set running?)",
                  file=sys.stderr)
            return 2
        for key in sorted(seen):
            t = seen[key]
            mt = type_for_key(key)
            rate = f"{(len(t) - 1) / (t[-1] - t[0]):8.2f} Hz" if len(t) > 1 and t[-1] > t[0] else "       - Hz"
            print(f"{key:<28} {rate}  {mt.name if mt else '(no type known here: a remapped topic? echo --type)'}")
        return 0
    if args.verb == "echo":
        fields = args.fields.split(",") if args.fields else None
        mt0 = type_for_key(args.topic) or forced
        if fields and mt0 is not None:
            names = {f.name for f in mt0.fields}
            bad = [f for f in fields if f not in names]
            if bad:
                raise UserError(f"--fields: {args.topic} has no field '{bad[0]}'")
        count = [0]
        last = [None]    # when the newest message came
        said = set()     # keys already described once (no type, no such field)

        def once(key, line):
            if key not in said:
                said.add(key)
                print(f"{key}  {line}", flush=True)

        def on(sample):
            key = str(sample.key_expr)
            with lock:
                last[0] = time.monotonic()
            mt = type_for_key(key) or forced
            if mt is None:
                with lock:
                    once(key, "(no message type known here for this key: a remapped topic? --type NAME decodes it)")
                return
            if fields and not all(f in {x.name for x in mt.fields} for f in fields):
                with lock:
                    once(key, f"({mt.name} has no field '{next(f for f in fields if f not in {x.name for x in mt.fields})}')")
                return
            try:
                line = _format(decode(mt, sample.payload.to_bytes(), key), fields)
            except MessageError as e:
                line = f"(rejected: {e})"
            with lock:
                if args.count is not None and count[0] >= args.count:
                    return
                count[0] += 1
                print(f"{key}  {line}", flush=True)
                if args.count is not None and count[0] >= args.count:
                    stop.set()
        session.declare_subscriber(args.topic, on)
        t0 = time.monotonic()
        while not stop.wait(0.05):
            now = time.monotonic()
            if args.duration is not None and now - t0 >= args.duration:
                break
            with lock:
                t_last = last[0]
            if t_last is None and now - t0 >= args.wait:
                return _nothing_heard(args)
            if t_last is not None and now - t_last >= args.wait:
                return _went_silent(args, args.wait)
        if count[0] or stop.is_set():
            return 0
        return _nothing_heard(args, args.duration if args.duration is not None else args.wait)
    # hz
    times = []

    def on(sample):
        with lock:
            times.append(time.monotonic())
            del times[:-(args.window + 1)]
    session.declare_subscriber(args.topic, on)
    t_start = time.monotonic()
    t_end = None if args.duration is None else t_start + args.duration
    nxt = t_start + 1.0
    heard = False
    printed_upto = None  # the newest message time in the last window printed
    while not stop.is_set():
        until = nxt if t_end is None else min(nxt, t_end)
        stop.wait(max(0.0, until - time.monotonic()))
        if stop.is_set():
            break
        now = time.monotonic()
        if now >= nxt:
            nxt += 1.0
        with lock:
            t = list(times)
        if t and now - t[-1] >= args.wait:  # silent since: a rate of the past is no rate of now
            return _went_silent(args, args.wait)
        if len(t) >= 2 and t[-1] != printed_upto:
            heard = True
            printed_upto = t[-1]
            d = [b - a for a, b in zip(t, t[1:])]
            mean = sum(d) / len(d)
            sd = math.sqrt(sum((x - mean) ** 2 for x in d) / len(d))
            print(f"{args.topic}: average rate {1.0 / mean:.3f} Hz  min {min(d) * 1e3:.2f} ms  max {max(d) * 1e3:.2f} ms"
                  f"  std dev {sd * 1e3:.3f} ms  window {len(d)}", flush=True)
        elif not heard and not t and now - t_start >= args.wait:
            return _nothing_heard(args)
        if t_end is not None and now >= t_end:
            break
    if heard or stop.is_set():
        return 0
    return _nothing_heard(args, min(args.duration or args.wait, args.wait))
