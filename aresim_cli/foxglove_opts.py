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
    from aresim.launch.ports import port_free
    if args.foxglove and not port_free(host, args.foxglove):  # 0: the server picks one
        raise UserError(f"--foxglove {args.foxglove}: the port is in use on {host}")
    return host, args.foxglove
