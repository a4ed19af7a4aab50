"""One output file written whole or not at all.

A command's result file (a JSON table, a C header, a figure, a saved Rerun view) is written beside
its target and renamed once complete, so that a full disk or a killed process leaves neither a cut
file that reads as a result nor the partial one. Recordings have their own writers
(``aresim.recording.writer``), which put what is already recorded on disk as they go.
"""
import io
import os
from pathlib import Path


def write_whole(path, data):
    """Write ``data`` (bytes or str) to ``path``; an OSError (a full disk) is re-raised, nothing left.
    A symbolic link's target is written (the finished file replaces the target, not the link)."""
    path = Path(os.path.realpath(path)) if Path(path).is_symlink() else Path(path)
    tmp = path.with_name(path.name + ".part")
    try:
        with open(tmp, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def save_figure(fig, path, **savefig_options):
    """A matplotlib figure to ``path``, whole or not at all (the format from the file's suffix)."""
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", **savefig_options)
    write_whole(path, buf.getvalue())
