"""``aresim plot FILE --out DIR``: Figs. 3-20 of the paper from any recording."""

from aresim.cli.main import UserError, output_path, recording_path, say_read


def register(sub):
    p = sub.add_parser("plot", help="draw Figs. 3-20 from a recording")
    p.add_argument("file", help="MCAP recording")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the PNG figures")
    p.set_defaults(func=run)


def run(args):
    from aresim.recording.plots import plot_recording
    from aresim.recording.reader import has_summary
    from aresim.recording.scan import RecordingError, ScanReport
    path = recording_path(args.file)
    out = output_path(args.out, "--out", kind="dir", inputs=((path, "the recording"),), writes=("fig[0-9][0-9].png",))
    report = ScanReport()
    whole = has_summary(path)
    try:
        files = plot_recording(str(path), out, report=report,
                               before_drawing=lambda: say_read("plot", path, report, whole))
    except RecordingError:
        raise
    except ValueError as e:
        raise UserError(str(e)) from None
    print(f"wrote {len(files)} figures to {out}")
    return 0
