"""The ``aresim`` command line. Each ``cmd_*.py`` module beside this one registers one subcommand,
so that a new tool is a new file. Errors the user can fix print one line and exit 2."""
import argparse
import importlib
import pkgutil
import sys

import aresim.cli


# the commands that run compiled code: a cold cache is filled first, with a progress line per target
COMPILED = frozenset(("run", "launch", "montecarlo", "checkcase", "linearize", "margins", "timing",
                      "timing-effect"))


class UserError(Exception):
    """A problem with the user's input: printed without a traceback, exit status 2."""


def recording_path(text, option="file"):
    """The Path of an MCAP recording named on the command line, or UserError: missing, not a file,
    unreadable, or not an MCAP file (its magic)."""
    from pathlib import Path
    path = Path(text)
    if not path.is_file():
        raise UserError(f"no such file: {path}" if not path.exists() else f"{option} {path} is not a file")
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise UserError(f"cannot read {path}: {e.strerror}") from None
    if head != b"\x89MCAP0\r\n":
        raise UserError(f"{path} is not an MCAP file (bad magic)")
    return path


def add_fault_options(p):
    """--fault and --restart of `aresim launch` and `aresim timing` (launch/faults.py, docs/hil.md)."""
    p.add_argument("--fault", action="append", default=[], metavar="NODE:KEY=VALUE",
                   help="inject a fault, as a [[fault]] table of the launch file: compute_ms (busy time per tick), "
                        "drop (loss probability of each publish), delay_ms (sleep before each publish), "
                        "link_delay_ms / link_jitter_ms (delay line on the node's Zenoh links), kill_at_s / "
                        "stop_at_s (SIGKILL / SIGSTOP at that flight time); repeatable")
    p.add_argument("--restart", choices=("never", "on-failure"), default=None,
                   help="restart policy of every flight node (realtime clock; default: the launch file's, never)")


class Parser(argparse.ArgumentParser):
    """argparse with its errors in one line naming the command and the option (its own prints the
    usage first); exit status 2 as before. Subcommands' parsers are of this class too."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser():
    parser = Parser(prog="aresim", description="Ares-I ascent simulation and analysis")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in sorted(m.name for m in pkgutil.iter_modules(aresim.cli.__path__) if m.name.startswith("cmd_")):
        importlib.import_module(f"aresim.cli.{mod}").register(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    from aresim.provenance import command_line
    args.command_line = command_line(["aresim", *(sys.argv[1:] if argv is None else argv)])
    from aresim.vehicle import VehicleDataError
    try:
        if args.command in COMPILED:
            from aresim.warm import ensure_compiled
            ensure_compiled(lambda line: print(line, file=sys.stderr, flush=True))
        return int(args.func(args) or 0)
    except (UserError, VehicleDataError) as e:
        print(f"aresim {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"aresim {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output left (aresim info F --json | head): not an error
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
