"""How result files name their inputs: by file name and SHA-256, and commands with relative paths.

A recording or a campaign result travels to other machines; a path of the machine that made it would
name nothing there and says more about that machine than its owner may want.
"""
import hashlib
import os
import shlex
from pathlib import Path


def file_ref(path, data=None):
    """(name, sha256 hex) of a file; ``data``, if given, is its content already read."""
    data = Path(path).read_bytes() if data is None else data
    return Path(path).name, hashlib.sha256(data).hexdigest()


def portable_path(text, cwd=None):
    """``text`` unchanged unless it is an absolute path: then relative to ``cwd`` (default: the
    working directory) when it lies below it, else its file name."""
    if not os.path.isabs(text):
        return text
    cwd = Path(cwd or os.getcwd()).resolve()
    p = Path(text)
    try:
        return p.resolve().relative_to(cwd).as_posix()
    except ValueError:
        return p.name


def _portable_arg(arg, cwd):
    # option values may be glued on: --out=/x/y.mcap, save:/x/y.rrd
    for sep in ("=", ":"):
        head, found, tail = arg.partition(sep)
        if found and os.path.isabs(tail) and not os.path.isabs(head):
            return head + sep + portable_path(tail, cwd)
    return portable_path(arg, cwd)


def command_line(argv, program=None, cwd=None):
    """A shell-quoted command line with every absolute path made portable (``portable_path``);
    ``program`` (shell words, not quoted again) replaces argv[0], which is often an interpreter or a
    script path."""
    rest = shlex.join(_portable_arg(a, cwd) for a in argv[1:])
    return (program or shlex.quote(Path(argv[0]).name)) + (" " + rest if rest else "")
