"""``aresim info FILE.mcap``: what a recording holds, as ``ros2 bag info`` says it: topics, message
counts, rates, sim-time span, schemas and metadata."""
import json
import sys

from aresim.cli.main import recording_path, say_read


def register(sub):
    p = sub.add_parser("info", help="topics, counts, rates, duration and schemas of an MCAP recording")
    p.add_argument("file", help="MCAP recording")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def recorder_counts(metadata, key):
    """{topic: n} of the recorder's own count ``key`` (``missed_by_seq``, ``rejected``) in a
    recording's ``aresim.recorder`` metadata; None when the file has none or it does not read (a
    damaged record is left out, not trusted)."""
    try:
        counts = json.loads(metadata["aresim.recorder"][key])
    except (KeyError, TypeError, ValueError):
        return None
    if not isinstance(counts, dict) or not all(isinstance(k, str) and type(v) is int and v >= 0
                                               for k, v in counts.items()):
        return None
    return {k: v for k, v in sorted(counts.items()) if v}


def restart_spans(metadata):
    """{topic: ["a-b s", ...]} of the sim-time gaps a restarted publisher left (``restart_gaps`` of the
    ``aresim.recorder`` metadata: [t_before_s, t_after_s, unpublished] entries); an entry or a record
    that does not read so is left out, as ``recorder_counts`` leaves out a damaged count."""
    try:
        gaps = json.loads(metadata["aresim.recorder"]["restart_gaps"])
    except (KeyError, TypeError, ValueError):
        return {}
    if not isinstance(gaps, dict):
        return {}

    def real(v):
        return type(v) in (int, float) and v == v and abs(v) != float("inf")

    return {topic: [f"{g[0]:.2f}-{g[1]:.2f} s" for g in entries
                    if isinstance(g, list) and len(g) == 3 and real(g[0]) and real(g[1])]
            for topic, entries in gaps.items() if isinstance(entries, list)}


def run(args):
    from aresim.recording.reader import info
    path = recording_path(args.file)
    rep = info(path)
    if not rep["messages"]:
        say_read("info", path, rep["scan"], rep["complete"])
    span = (rep["t_last_s"] - rep["t_first_s"]) if rep["t_first_s"] is not None else 0.0
    rows = []
    for topic in sorted(rep["counts"]):
        n = rep["counts"][topic]
        first, last = rep["spans"][topic]
        rate = (n - 1) / (last - first) if n > 1 and last > first else None
        rows.append({"topic": topic, "messages": n, "rate_hz": rate, "schema": rep["schemas"][topic],
                     "encoding": rep["encodings"][topic]})
    missed = recorder_counts(rep["metadata"], "missed_by_seq")
    refused = recorder_counts(rep["metadata"], "rejected")
    early = recorder_counts(rep["metadata"], "before_first")
    unpublished = recorder_counts(rep["metadata"], "unpublished_at_restart")
    if args.json:
        json.dump({"file": path.name, "complete": rep["complete"], "truncated": rep["truncated"],
                   "damage": rep["damage"], "lost_messages": rep["scan"].lost,
                   "missed_by_recorder": missed, "before_first_by_recorder": early,
                   "rejected_by_recorder": refused, "unpublished_at_restart": unpublished,
                   "messages": rep["messages"], "sim_time_s": [rep["t_first_s"], rep["t_last_s"]],
                   "topics": rows, "metadata": rep["metadata"],
                   "attachments": [{"name": n, "bytes": b} for n, b in rep["attachments"]]}, sys.stdout, indent=1)
        print()
        return 0
    scan = rep["scan"]
    state = ("complete" if rep["complete"] else
             f"summary {scan.summary} (aresim recover rebuilds it)" if scan.summary_damaged else
             "cut short (aresim recover rebuilds it)" if scan.truncated_at is not None else
             "no summary (aresim recover rebuilds it)")
    print(f"file:        {path.name} ({path.stat().st_size:,} bytes, {state})")
    print(f"messages:    {rep['messages']:,}")
    if not rep["scan"].intact:
        print(f"damage:      {rep['damage']}")
    for what, counts, how in (("missed:", missed, "never reached the recorder (gaps in their sequence numbers; "
                                                  "node status goes out best effort)"),
                              ("not heard:", early, "went out before the first one the recorder heard on their "
                                                    "topic (published before it subscribed, or lost)"),
                              ("rejected:", refused, "refused by the recorder's contract checks, not written")):
        if counts:
            per = ", ".join(f"{t} {n:,}" for t, n in counts.items())
            print(f"{what:<13}{sum(counts.values()):,} messages {how}: {per}")
    if unpublished:
        spans = restart_spans(rep["metadata"])
        per = ", ".join(f"{t} {n:,}" + (f" ({', '.join(spans[t])})" if spans.get(t) else "")
                        for t, n in unpublished.items())
        print(f"{'unpublished:':<13}{sum(unpublished.values()):,} messages skipped by a publisher that restarted "
              f"(the frames it was down for): {per}")
    print(f"sim time:    {rep['t_first_s']:.3f} .. {rep['t_last_s']:.3f} s ({span:.3f} s)")
    run_meta = rep["metadata"].get("aresim.run", {})
    for key in ("vehicle_file", "command"):
        if key in run_meta:
            print(f"{key + ':':<13}{run_meta[key]}")
    width = max(len(r["topic"]) for r in rows)
    # per second of sim time (a lockstep run's status, paced by the wall clock, shows below its rate)
    print(f"\n{'topic':<{width}}  {'messages':>9}  {'rate (Hz)':>9}  schema (rates per second of sim time)")
    for r in rows:
        rate = f"{r['rate_hz']:9.2f}" if r["rate_hz"] is not None else f"{'-':>9}"
        print(f"{r['topic']:<{width}}  {r['messages']:>9,}  {rate}  {r['schema']} ({r['encoding']})")
    if rep["attachments"]:
        print("\nattachments: " + ", ".join(f"{n} ({b:,} bytes)" for n, b in rep["attachments"]))
    return 0
