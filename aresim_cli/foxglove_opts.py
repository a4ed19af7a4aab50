"""``--foxglove [PORT]`` and ``--foxglove-bind ADDRESS``, shared by ``launch`` and ``replay``: the live
stream served to Foxglove (``aresim.recording.foxglove_live``), on 127.0.0.1 unless an address is
named."""
from aresim.argtypes import port
from aresim.cli.main import UserError


def add_foxglove_options(p):
    from aresim.recording.foxglove_live import DEFAULT_PORT
    p.add_argument("--foxglove", nargs="?", type=port, const=DEFAULT_PORT, default=None, metavar="PORT",
                   help=f"serve the live stream to Foxglove over WebSocket (ws://127.0.0.1:PORT, default {DEFAULT_PORT}; "
                        "layout: aresim/data/foxglove-layout.json)")
    p.add_argument("--foxglove-bind", default=None, metavar="ADDRESS",
                   help="listen on this address instead of 127.0.0.1 (the stream has no authentication)")


def foxglove_endpoint(args):
    """(host, port) asked for, or None; UserError (exit 2) naming the option for bad input."""
    from aresim.recording.foxglove_live import LOOPBACK, check_bind
    if args.foxglove is None:
        if args.foxglove_bind is not None:
            raise UserError("--foxglove-bind needs --foxglove")
        return None
    host = args.foxglove_bind or LOOPBACK
    try:
        check_bind(host, args.foxglove)
    except ValueError as e:
        raise UserError(str(e)) from None
    if args.foxglove:  # 0: the server picks one
        _try_bind(host, args.foxglove)
    return host, args.foxglove


def _try_bind(host, port):
    """UserError saying why the server could not listen on (host, port): the port taken, or an
    address this machine does not have."""
    import errno

    from aresim.launch.ports import bind_error
    e = bind_error(host, port)
    if e is None:
        return
    if e.errno == errno.EADDRINUSE:
        raise UserError(f"--foxglove {port}: the port is in use on {host}")
    if e.errno == errno.EADDRNOTAVAIL:
        raise UserError(f"--foxglove-bind {host}: not an address of this machine")
    raise UserError(f"--foxglove-bind {host}: cannot listen on port {port}: {e.strerror}")
