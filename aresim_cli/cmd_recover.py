"""``aresim recover IN --out OUT``: rebuild a complete MCAP from one cut short by a crash."""
import sys

from aresim.cli.main import output_path, recording_path


def register(sub):
    p = sub.add_parser("recover", help="recover an MCAP file cut short (recorder killed)")
    p.add_argument("input", help="the damaged MCAP file")
    p.add_argument("--out", required=True, help="MCAP file to write")
    p.set_defaults(func=run)


def run(args):
    from aresim.recording.recover import recover
    src = recording_path(args.input, "input")
    out = output_path(args.out, "--out", inputs=((src, "the input file"),))
    from aresim.recording.reader import has_summary
    rep = recover(src, out)
    lost = f", {rep['lost']:,} lost" if rep["lost"] else ""
    damage = rep["damage"]
    if damage == "intact" and not has_summary(src):  # whole messages, the index after them torn off
        damage = "every message intact, the summary missing"
    print(f"aresim recover: {src}: {damage}; kept {rep['messages']:,} messages{lost} -> {out}",
          file=sys.stderr)
    topics = ", ".join(f"{t} {n:,}" for t, n in sorted(rep["per_topic"].items()))
    print(f"aresim recover: kept {topics}", file=sys.stderr)
    return 0
