"""Configuration files (launch, campaign, vehicle, check-case data): reading them, and unknown fields,
each with one rule and one message; an unknown field names the nearest valid one, so that a typo is
an error that says what was meant."""
import difflib
import tomllib
from pathlib import Path


def not_regular(path):
    """Whether a path names something that exists and is neither a file nor a folder (a pipe, a
    device): reading it would block for ever."""
    path = Path(path)
    return path.exists() and not path.is_dir() and not path.is_file()


def read_toml(path, kind, error=ValueError):
    """(table, bytes) of a TOML file; ``error`` in one line naming the file when it cannot be read or
    is not UTF-8 TOML. ``kind``: what the file is, for the message ("vehicle file"; "" for none)."""
    path = Path(path)
    try:
        if not_regular(path):
            raise error(f"cannot read {kind + ' ' if kind else ''}{path}: not a regular file (a device or a pipe)")
        raw = path.read_bytes()
    except OSError as e:
        raise error(f"cannot read {kind + ' ' if kind else ''}{path}: {e.strerror}") from None
    try:
        return tomllib.loads(raw.decode("utf-8")), raw
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise error(f"{path.name}: not valid TOML: {e}") from None


def unknown_field(table, known, where):
    """The message for the first key of ``table`` that is not in ``known``, or None."""
    for key in table:
        if key not in known:
            near = difflib.get_close_matches(str(key), sorted(known), n=1, cutoff=0.6) or sorted(
                (k for k in known if str(key).startswith(k) or k.startswith(str(key))), key=len, reverse=True)
            hint = f"did you mean '{near[0]}'?" if near else "valid: " + ", ".join(sorted(known))
            return f"{where}: unknown field '{key}' ({hint})"
    return None


def check_fields(table, known, where, error=ValueError):
    """Raise ``error`` naming the first unknown key of ``table`` and the nearest valid name."""
    msg = unknown_field(table, known, where)
    if msg is not None:
        raise error(msg)
