"""aresim: Ares-I flexible launch vehicle ascent simulation (Du, Wie & Whorton, AIAA 2008-6620)."""
import hashlib
import os
import signal
import sys
from pathlib import Path

__version__ = "0.1.0"

# A Ctrl-C while a command starts (importing numba here takes most of its 0.3 s) ends the process by
# the signal, as it would a C program, instead of printing Python's trace of the import it cut. Only
# in a process started to run aresim (the ``aresim`` script, ``python -m aresim...``), not in one
# that imports it (a REPL, a notebook, pytest). The interrupt comes back when the command line's
# ``console`` starts, or for another module run with -m at the end of this file.
_ARGV0 = Path(sys.argv[0] if sys.argv else "").name
_CONSOLE = _ARGV0 == "aresim" or "aresim.cli" in getattr(sys, "orig_argv", [])[1:3]
_STARTING = signal.getsignal(signal.SIGINT) is signal.default_int_handler and (_CONSOLE or _ARGV0 == "-m")
if _STARTING:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def started():
    """Give a command back Python's KeyboardInterrupt (after the start-up that ends on a Ctrl-C)."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_DFL and _STARTING:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _numba_cache_dir():
    """A numba cache folder keyed by the hash of every compiled source of the project.

    numba invalidates a cached function only when its own file changes, not when a function it calls
    (and compiled into itself) does: after an edit of plant.py the cached flight loop of flight.py
    would keep flying the old physics. Keying the folder by the sources that other compiled code
    calls into (models, flight software, the flight loop, the check-case vehicles) makes any edit of
    them recompile everything; a compiled function elsewhere is still invalidated by numba when its
    own file changes.
    """
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    # numba names its cache entries by the source file's full path, so two checkouts of the same
    # sources hold different entries: the folder (and ``aresim.warm``'s completion mark) is per checkout
    h.update(str(root).encode())
    for part in ("models", "fsw", "flight.py", "checkcases"):
        p = root / part
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "aresim" / "numba"
    return str(base / h.hexdigest()[:16])


class _NoScipyForNumbasBlasProbe:
    """Refuse ``scipy.linalg`` to numba's BLAS probe, and to nobody else.

    When numba sets up its CPU target (the first call of any compiled function) it imports
    scipy.linalg only to learn whether np.dot may call BLAS (``numba.np.arraymath._check_blas``);
    that import is about 0.2 s of every command that flies. aresim's compiled code asks no such
    answer of it (the small products are written out, models/eom.py); code that calls BLAS still
    imports it itself when it is compiled or run, and scipy.linalg stays importable for everyone.
    No library offers this switch, hence the import hook."""

    def find_spec(self, name, path=None, target=None):
        if name != "scipy.linalg":
            return None
        f = sys._getframe(1)
        for _ in range(12):  # the import machinery's frames, then ensure_blas, then the probe
            if f is None:
                break
            if f.f_code.co_name == "_check_blas" and f.f_globals.get("__name__") == "numba.np.arraymath":
                raise ModuleNotFoundError("scipy.linalg is not offered to numba's BLAS probe (aresim/__init__.py)")
            f = f.f_back
        return None


sys.meta_path.insert(0, _NoScipyForNumbasBlasProbe())

def _writable(folder):
    """Whether a folder exists or can be made, and takes new files."""
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK | os.X_OK)


CACHE_UNWRITABLE = None  # the cache folder that could not be written, when a temporary one serves instead
if "NUMBA_CACHE_DIR" not in os.environ:
    try:
        import numba

        _dir = _numba_cache_dir()
        if not _writable(_dir):
            # numba cannot compile a cached function without somewhere to write it (every command would
            # stop at import): this process compiles into a private temporary folder, and says so
            import tempfile
            CACHE_UNWRITABLE = _dir
            _dir = str(Path(tempfile.gettempdir()) / f"aresim-{os.getuid()}" / "numba" / Path(_dir).name)
        numba.config.CACHE_DIR = _dir
    except OSError:  # an unreadable source tree: fall back to numba's default locations
        pass

if not _CONSOLE:
    started()
