"""argparse types for the numbers the commands take: finite, in range, or a one-line error naming
the option (argparse adds the option's name). ``float`` alone takes "nan" and "inf", and a
``--duration nan`` then records forever."""
import argparse
import math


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


def non_negative(text):
    """A finite number >= 0 (times on the sim timeline, waits)."""
    v = _number(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v
