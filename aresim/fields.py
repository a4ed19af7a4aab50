"""Unknown fields in configuration files (launch, campaign, vehicle): one rule and one message, with
the nearest valid name, so that a typo is an error that says what was meant."""
import difflib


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
