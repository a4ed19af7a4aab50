"""``aresim recover IN --out OUT``: rebuild a complete MCAP from one cut short by a crash."""
import sys
from pathlib import Path

from aresim.cli.main import UserError, recording_path


def register(sub):
    p = sub.add_parser("recover", help="recover an MCAP file cut short (recorder killed)")
    p.add_argument("input", help="the damaged MCAP file")
    p.add_argument("--out", required=True, help="MCAP file to write")
    p.set_defaults(func=run)


def run(args):
    from aresim.recording.recover import recover
    src = recording_path(args.input, "input")
    if src.resolve() == Path(args.out).resolve():
        raise UserError("--out must differ from the input file")
    rep = recover(src, args.out)
    topics = ", ".join(f"{t} {n}" for t, n in sorted(rep["per_topic"].items()))
    state = "truncated" if rep["truncated"] else "complete"
    bad = f", {rep['bad_chunks']} bad chunk dropped" if rep["bad_chunks"] else ""
    print(f"aresim recover: {src} ({state}): {rep['messages']} messages in {rep['chunks']} chunks"
          f"{bad} -> {args.out}",
          file=sys.stderr)
    if topics:
        print(f"aresim recover: {topics}", file=sys.stderr)
    return 0
