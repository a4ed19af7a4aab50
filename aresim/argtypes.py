"""argparse types for the numbers the commands take: finite, in range, or a one-line error naming
the option (argparse adds the option's name). ``float`` alone takes "nan" and "inf", and a
``--duration nan`` then records forever."""
import argparse
import math


class Parser(argparse.ArgumentParser):
    """argparse with its errors in one line naming the command and the option (its own prints the
    usage first); exit status 2 as before. Subcommands' parsers are of this class too."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args=None, namespace=None):
        """As argparse's, and an empty value (``--out ""``) is an error naming the option: no option
        takes one, and a truthiness test would otherwise read it as "not given" and use a default."""
        ns, rest = super().parse_known_args(args, namespace)
        for a in self._actions:
            v = getattr(ns, a.dest, None)
            given = v if isinstance(v, list) else [v]
            if a.default != v and any(isinstance(x, str) and not x.strip() for x in given):
                self.error(f"argument {'/'.join(a.option_strings) or a.dest}: empty value")
        return ns, rest


def _number(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def positive(text):
    """A finite number > 0 (durations, rates, intervals)."""
    v = _number(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return v


def at_most(hi, unit, zero=False):
    """The type of a positive number (``zero``: or 0) up to ``hi`` (a wait, a timeout: beyond it the
    node would hang)."""
    def parse(text):
        v = non_negative(text) if zero else positive(text)
        if v > hi:
            raise argparse.ArgumentTypeError(f"must be at most {hi:g}{' ' + unit if unit else ''}, got {text!r}")
        return v
    return parse


wait_s = at_most(3600.0, "s")  # a wait or listening time: longer than an hour is a hang, not a wait
wait_or_zero_s = at_most(3600.0, "s", zero=True)  # the same, where 0 (do not wait) means something
log_rate_hz = at_most(1000.0, "Hz")  # a viewer's logging rate: above the fastest topic's 100 Hz, every message


def non_negative(text):
    """A finite number >= 0 (times on the sim timeline, waits)."""
    v = _number(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def _integer(text, lo, hi, words):
    """An integer in [lo, hi] (hi None: no upper bound), else an error saying ``words``."""
    try:
        v = int(text, 10)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < lo or (hi is not None and v > hi):
        raise argparse.ArgumentTypeError(f"must be {words}, got {text!r}")
    return v


INT64_MAX = 2 ** 63 - 1  # indices and counts travel as 64-bit integers (numpy, the messages, numba)


def count(text):
    """An integer >= 0 that fits 64 bits (indices, counts)."""
    return _integer(text, 0, INT64_MAX, "in [0, 2**63)")


def positive_int(text):
    """An integer >= 1 that fits 64 bits (run counts, sizes)."""
    return _integer(text, 1, INT64_MAX, "in [1, 2**63)")


def threads(text):
    """A number of threads or workers: 1 .. 1024."""
    return _integer(text, 1, 1024, "in 1 .. 1024")


def seed(text):
    """A random seed: an integer in [0, 2**63)."""
    return _integer(text, 0, 2 ** 63 - 1, "in [0, 2**63)")


def port(text):
    """A TCP/UDP port number, 1..65535."""
    return _integer(text, 1, 65535, "a port in 1..65535")


def rt_priority(text):
    """A SCHED_FIFO priority, 1..99, or 0 for none."""
    return _integer(text, 0, 99, "a real-time priority in 0..99")


def window(text):
    """A message window for rates: an integer >= 2 (a rate needs two messages)."""
    return _integer(text, 2, None, ">= 2")


def time_or_max_q(text):
    """A time on the sim timeline (>= 0), or ``max-q``: the nominal flight's peak dynamic pressure."""
    if text.strip().lower() in ("max-q", "maxq"):
        return "max-q"
    return non_negative(text)


def time_list(text):
    """Comma-separated times on the sim timeline (each a finite number >= 0), in increasing order."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"no times in {text!r}")
    out = [non_negative(p) for p in parts]
    if any(b <= a for a, b in zip(out, out[1:])):
        raise argparse.ArgumentTypeError(f"times must increase, got {text!r}")
    return out


def is_loopback_endpoint(ep):
    """Whether a Zenoh endpoint (``tcp/127.0.0.1:7447``, ``udp/[::1]:7447``, ``tcp/localhost:0``)
    names this machine's loopback interface."""
    import ipaddress
    host = ep.split("/", 1)[-1].split("#", 1)[0].rsplit(":", 1)[0].strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def endpoint_problem(ep):
    """What is wrong with the form of a Zenoh endpoint ``PROTOCOL/HOST:PORT[?metadata][#config]``, or
    None."""
    proto, sep, rest = ep.partition("/")
    if not sep or not proto or not rest:
        return "an endpoint has the form PROTOCOL/HOST:PORT, e.g. tcp/127.0.0.1:7447"
    port = rest.split("#", 1)[0].split("?", 1)[0].rsplit(":", 1)[-1]
    if ":" not in rest or not port.isdigit() or int(port) > 65535:
        return f"the port must be a number from 0 to 65535, got {port!r}"
    return None


def check_endpoint(ep):
    """A standalone tool's Zenoh endpoint: on loopback, with a port of 0-65535 (ValueError naming it)."""
    why = endpoint_problem(ep)
    if why is not None:
        raise ValueError(f"endpoint {ep!r}: {why}")
    if not is_loopback_endpoint(ep):
        raise ValueError(f"endpoint {ep!r} is not on loopback (standalone tools talk to this machine only)")
    return ep


def endpoint(text):
    """``check_endpoint`` as an option type: the error before anything starts."""
    try:
        return check_endpoint(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
