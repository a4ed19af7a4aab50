"""The ``aresim`` command line. Each ``cmd_*.py`` module beside this one registers one subcommand,
so that a new tool is a new file. Errors the user can fix print one line and exit 2."""
import gc
import importlib
import pkgutil
import sys

import aresim.cli
from aresim.argtypes import Parser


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
    try:
        if not path.is_file():
            raise UserError(f"no such file: {path}" if not path.exists() else f"{option} {path} is not a file")
    except OSError as e:  # a name too long, a loop of links
        raise UserError(f"cannot read {path}: {e.strerror}") from None
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise UserError(f"cannot read {path}: {e.strerror}") from None
    from aresim.recording.scan import MAGIC
    if not head:
        raise UserError(f"{path} is empty, not an MCAP file")
    if not MAGIC.startswith(head):  # a file shorter than the magic but its start: read as cut short
        raise UserError(f"{path} is not an MCAP file (bad magic)")
    return path


NAME_MAX = 255  # bytes of one name in a path, on Linux's file systems


def output_path(text, option, kind="file", inputs=(), writes=()):
    """The Path an output goes to, checked before any work starts, with nothing created (UserError
    naming the option): ``kind`` "file" must not name a directory or an existing file that is not a
    regular one (a device or a pipe: the writer replaces its target with a finished file), "dir"
    must not name a file; the nearest existing folder above must take a new file (tried, so that a
    read-only file system is caught too); ``inputs``, (path or None, what it is) pairs, are the
    command's inputs and other outputs, which the output must not be; for a "dir", ``writes`` are the
    glob patterns of the files the command writes in it ("plots/*.png" in a subfolder), which no
    input may match. The writer creates missing folders (``make_parent``)."""
    import fnmatch
    import os
    import stat
    import tempfile
    from pathlib import Path
    if not str(text).strip():
        raise UserError(f"{option}: empty path")
    path = Path(text)
    try:  # the writers (Rerun, the MCAP library) take UTF-8 names only
        str(text).encode("utf-8")
    except UnicodeEncodeError:
        raise UserError(f"{option} {os.fsencode(text)!r}: the path is not valid UTF-8") from None
    if any(len(os.fsencode(part)) > NAME_MAX for part in path.parts):
        raise UserError(f"{option} {path}: a name in the path is longer than {NAME_MAX} bytes")
    for other, what in inputs:
        if other is not None and str(other).strip() and _same_path(path, Path(other)):
            raise UserError(f"{option} {path} is also {what}: writing it would destroy that")
    for pattern in writes if kind == "dir" else ():
        sub, _, glob = pattern.rpartition("/")
        for other, what in inputs:
            if other is not None and str(other).strip() and fnmatch.fnmatchcase(Path(other).name, glob) \
                    and _same_path(Path(other).parent, path / sub):
                raise UserError(f"{option} {path}: the command writes {Path(sub) / Path(other).name} there, which is "
                                f"{what}: writing it would destroy that")
    if kind == "file":
        if path.is_dir() or str(text).endswith(("/", os.sep)):
            raise UserError(f"{option} {path} is a directory, not a file")
        if path.exists() and not stat.S_ISREG(path.stat().st_mode):
            raise UserError(f"{option} {path} is not a regular file (a device or a pipe)")
        if path.exists() and not os.access(path, os.W_OK):
            raise UserError(f"{option} {path} is not writable")
        if _through_proc(path):  # /dev/stdout redirected to a file: a file descriptor, no file to finish
            raise UserError(f"{option} {path} is a stream of this process, not a file"
                            + (" (- writes to stdout)" if option == "--json" else ""))
    elif path.exists() and not path.is_dir():
        raise UserError(f"{option} {path} is a file, not a directory")
    above = path if kind == "dir" else path.parent
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise UserError(f"{option} {path}: {above} is a file, not a directory")
    try:
        with tempfile.TemporaryFile(dir=above):
            pass
    except OSError as e:
        raise UserError(f"{option} {path}: cannot write in {above}: {e.strerror}") from None
    return path


def _through_proc(path):
    """Whether a path is in /proc or reaches it through its links (/dev/stdout, /dev/fd/1)."""
    import os
    p = os.path.abspath(path)
    for _ in range(40):
        p = os.path.join(os.path.realpath(os.path.dirname(p)), os.path.basename(p))
        if p.startswith("/proc/"):
            return True
        if not os.path.islink(p):
            return False
        p = os.path.normpath(os.path.join(os.path.dirname(p), os.readlink(p)))
    return False


def _same_path(a, b):
    """Whether two paths name one file: the same inode when both exist, else the same absolute path."""
    import os
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except OSError:
        return False


def make_parent(path):
    """Create the folder an output file goes to (checked by ``output_path`` beforehand)."""
    from pathlib import Path
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return path


def rerun_save_path(mode, option="--rerun", inputs=()):
    """The checked output path of a ``save:PATH`` Rerun mode, or None for the other modes."""
    from aresim.recording.rerun_log import parse_mode
    try:
        kind, path = parse_mode(mode)
    except ValueError as e:
        raise UserError(str(e)) from None
    return output_path(path, f"{option} save:", inputs=inputs) if kind == "save" else None


def say_read(command, path, report, complete=True, refused=None):
    """One line on stderr saying how much of a recording was read and what was skipped (a
    ``ScanReport``; ``complete``: whether the file has its summary; ``refused``: a Counter of the
    messages per topic whose payload the contract refused); not one message read is a UserError."""
    damage = report.describe()
    hint = "" if report.intact else "; aresim recover writes a complete file of what is readable"
    if report.intact and not complete:  # the messages are whole, the index after them is not
        damage, hint = "every message intact, the summary missing", "; aresim recover rebuilds it"
    if refused:  # framed and CRC-checked, yet not a valid message of its topic: a writer's fault
        per = ", ".join(f"{t} {k:,}" for t, k in sorted(refused.items()))
        bad = f"{sum(refused.values()):,} messages skipped whose payload the contract refuses ({per})"
        damage = bad if damage == "intact" else f"{damage}; {bad}"
    if not report.messages:
        # (nothing to recover either: no hint)
        raise UserError(f"{path} holds no message" if report.intact else f"{path}: no readable message ({damage})")
    print(f"aresim {command}: read {report.messages:,} messages of {path} ({damage}){hint}", file=sys.stderr)


def add_fault_options(p):
    """--fault and --restart of `aresim launch` and `aresim timing` (launch/faults.py, docs/hil.md)."""
    p.add_argument("--fault", action="append", default=[], metavar="NODE:KEY=VALUE",
                   help="inject a fault, as a [[fault]] table of the launch file: compute_ms (busy time per tick), "
                        "drop (loss probability of each publish), delay_ms (sleep before each publish), "
                        "link_delay_ms / link_jitter_ms (delay line on the node's Zenoh links), kill_at_s / "
                        "stop_at_s (SIGKILL / SIGSTOP at that flight time); repeatable")
    p.add_argument("--restart", choices=("never", "on-failure"), default=None,
                   help="restart policy of every flight node (realtime clock; default: the launch file's, never)")


def build_parser(command=None):
    """The parser of every subcommand, or of ``command`` alone when it names one (``cmd_<name>.py``,
    dashes as underscores): a command line that names its command imports only that module."""
    parser = Parser(prog="aresim", description="Ares-I ascent simulation and analysis")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    mods = sorted(m.name for m in pkgutil.iter_modules(aresim.cli.__path__) if m.name.startswith("cmd_"))
    if command is not None and f"cmd_{command.replace('-', '_')}" in mods:
        mods = [f"cmd_{command.replace('-', '_')}"]
    for mod in mods:
        importlib.import_module(f"aresim.cli.{mod}").register(sub)
    return parser


def main(argv=None):
    words = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser(words[0] if words and not words[0].startswith("-") else None)
        args = parser.parse_args(argv)
        from aresim.provenance import command_line
        from aresim.recording.scan import RecordingError
        from aresim.vehicle import VehicleDataError
    except SystemExit as e:  # a usage error (one line, printed) or --help: its status, as a return value
        return e.code if isinstance(e.code, int) else 2
    except KeyboardInterrupt:  # while the command's modules load
        print("aresim: interrupted", file=sys.stderr)
        return 130
    args.command_line = command_line(["aresim", *(sys.argv[1:] if argv is None else argv)])
    try:
        if getattr(args, "precheck", None) is not None:  # the options, before a cold cache compiles
            args.precheck(args)
        if args.command in COMPILED:
            from aresim.warm import ensure_compiled
            ensure_compiled(lambda line: print(line, file=sys.stderr, flush=True))
        return int(args.func(args) or 0)
    except (UserError, VehicleDataError, RecordingError) as e:
        print(f"aresim {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"aresim {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output left (aresim info F --json | head): not an error
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:
        why = _environment_error(e, args)
        if why is None:
            return _internal_error(args, e)
        print(f"aresim {args.command}: error: {why}", file=sys.stderr)
        return 2
    except Exception as e:  # noqa: BLE001
        if type(e).__name__ == "ZError":  # Zenoh refused what it was given (an endpoint in use, a bad one)
            print(f"aresim {args.command}: error: Zenoh: {str(e).split(' at /')[0]}", file=sys.stderr)
            return 2
        return _internal_error(args, e)


# the machine refused a write or a name: not a bug of the command, and no traceback helps
_ENVIRONMENT_ERRNOS = ("ENOSPC", "EDQUOT", "EFBIG", "EROFS", "ENAMETOOLONG", "EACCES", "EPERM", "EIO")


def _environment_error(e, args):
    """The one line for an OSError the machine raised (disk full, a file too large, a read-only file
    system, a name too long, no permission), or None for another (a bug). Without the file's name in
    the error (image and table writers drop it), the line names the command's outputs."""
    import errno
    import os
    codes = {getattr(errno, n) for n in _ENVIRONMENT_ERRNOS if hasattr(errno, n)}
    text = e.strerror or str(e)
    if e.errno not in codes and "No space left on device" not in text:  # pyarrow's errors carry no errno
        return None
    if e.filename:
        where = f"{e.filename}: "
    else:
        given = [f"--{a.replace('_', '-')} {v}" for a in ("out", "rrd", "json", "plots", "summary", "rerun")
                 if isinstance(v := getattr(args, a, None), (str, os.PathLike))
                 and (a != "rerun" or str(v).startswith("save:"))]
        where = f"writing {', '.join(given)}: " if given else ""
    return f"{where}{text}; the command stopped there"


def _internal_error(args, e):
    """A bug, not bad input: a short report, the trace on request."""
    import os
    if os.environ.get("ARESIM_DEBUG"):
        raise e
    where = _innermost_frame(e)
    print(f"aresim {args.command}: internal error: {type(e).__name__}: {e} (at {where}); this is a bug: "
          f"please report it with the command line (ARESIM_DEBUG=1 shows the traceback)", file=sys.stderr)
    return 1


def console(argv=None):
    """The ``aresim`` command and ``python -m aresim.cli``: ``main`` in a process of its own.

    The cyclic collector is tuned for such a process: young collections come every 50,000
    allocations instead of 700, and at exit nothing is left for a last pass. A command makes and
    drops tens of thousands of acyclic messages among the hundreds of thousands of long-lived
    objects that numba and scipy build, and the default thresholds walk those again and again.
    The process frees everything at once when it ends. ``main`` itself leaves the collector alone:
    the tests call it in their own process.
    """
    aresim.started()
    gc.set_threshold(50_000, 20, 10)
    rc = main(argv)
    gc.freeze()
    if rc == 130:  # interrupted: what the interrupt cut short (a Zenoh session half open) must not hold the exit
        import os
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    return rc


def _innermost_frame(exc):
    import traceback
    tb = traceback.extract_tb(exc.__traceback__)
    if not tb:
        return "?"
    from pathlib import Path
    return f"{Path(tb[-1].filename).name}:{tb[-1].lineno}"


if __name__ == "__main__":
    sys.exit(main())
