"""``aresim record --out FILE``: record the node set's Zenoh traffic to MCAP until SIGINT or --duration."""
from aresim.cli.main import UserError, output_path


def register(sub):
    from aresim.nodes.recorder import build_parser
    p = sub.add_parser("record", help="record ares/** from Zenoh to an MCAP file",
                       description="Record Zenoh messages to MCAP: one channel per topic, the bytes as "
                                   "received, log time = receive time, publish time = sim time. "
                                   "Stops on SIGINT/SIGTERM or after --duration.")
    build_parser(p)
    p.set_defaults(func=run)


def run(args):
    from aresim.nodes.recorder import run as record
    output_path(args.out, "--out", inputs=((args.vehicle, "the vehicle file"), (args.launch_file, "the launch file")))
    args.drop_lonely = True  # a file of its own heartbeat is deleted below, so the recorder does not report it
    try:
        st = record(args)
    except ValueError as e:
        raise UserError(str(e)) from None
    except FileNotFoundError as e:
        raise UserError(f"no such file: {e.filename}") from None
    if not st["error"] and not st["heard_others"]:  # a file of its own heartbeat would pass for a recording
        from pathlib import Path
        Path(args.out).unlink(missing_ok=True)
        where = f" at {', '.join(args.connect)}" if args.connect else ""
        raise UserError(f"no other process published{where} in {st['elapsed_s']:.1f} s: is a node set running? "
                        f"(aresim topic list shows what is published); {args.out} not kept")
    return 1 if st["error"] else 0
