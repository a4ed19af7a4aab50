"""Build the C flight computer (fsw_c/) with the system's ``cc``: C99, no contraction of a*b+c into
a fused multiply-add (which rounds once instead of twice and so departs from the Python step), every
warning an error. ``make fsw-c`` and the tests build through here, so the flags live in one place.

    python -m aresim.build_c [--out build/fsw/aresim_fc]
"""
import os
import shutil
import subprocess
from pathlib import Path
from aresim.argtypes import Parser

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ROOT / "fsw_c"
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-pedantic")
PROGRAM_SOURCES = ("fc_main.c", "fc_cycle.c", "fc_link.c", "controller.c", "params.c", "crc32.c")
LIBRARY_SOURCES = ("batch.c", "fc_link.c", "controller.c", "params.c", "crc32.c")
DEFAULT_OUT = ROOT / "build" / "fsw" / "aresim_fc"


class BuildError(RuntimeError):
    """cc is missing or refused the sources (the text holds its first lines)."""


def _cc(args, what):
    cc = shutil.which("cc")
    if cc is None:
        raise BuildError("no C compiler: 'cc' is not on PATH")
    p = subprocess.run([cc, *CFLAGS, *args, "-lm"], capture_output=True, text=True, timeout=300)
    if p.returncode != 0:
        raise BuildError(f"cc failed building {what}: " + " | ".join(p.stderr.strip().splitlines()[:5]))


def out_of_date(out):
    """Whether the program at out is missing or older than a source it is built from."""
    out = Path(out)
    if not out.exists():
        return True
    sources = [*SOURCES.glob("*.[ch]"), ROOT / "messages" / "c" / "aresim_msgs.h"]
    return max(p.stat().st_mtime for p in sources) > out.stat().st_mtime


def build_program(out=DEFAULT_OUT):
    """The flight computer's executable; returns its path."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}")  # two bridges building at once never see half a program
    try:
        _cc(["-o", str(tmp), *(str(SOURCES / s) for s in PROGRAM_SOURCES)], out.name)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def build_library(out):
    """The same sources, without the UDP loop, as a shared library (the step tests call it)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    _cc(["-shared", "-fPIC", "-o", str(out), *(str(SOURCES / s) for s in LIBRARY_SOURCES)], out.name)
    return out


def main(argv=None):
    p = Parser(prog="python -m aresim.build_c", description=__doc__.split("\n")[0])
    p.add_argument("--out", default=str(DEFAULT_OUT))
    a = p.parse_args(argv)
    try:
        out = build_program(a.out)
    except BuildError as e:
        raise SystemExit(f"build_c: {e}") from None
    print(out)


if __name__ == "__main__":
    main()
