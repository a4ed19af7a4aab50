"""Compare a node-set recording with the in-process run: message for message, field for field.

    python -m aresim.launch.verify RECORDING.mcap [--vehicle F] [--wind W] [--controller C] [--duration S]

The wind, the controller option and the sensor noise default to those the recording's ``aresim.run``
metadata names (still air, the paper's controller and no noise if it names none).

Every numeric field of every message of the five data topics is compared with the message the
in-process run (``aresim.flight.simulate`` through ``aresim.messages.from_model``) publishes for the same
frame; seq and stamp_ns are left out (per-publisher counters and wall clock). Prints the largest
difference per topic and exits 1 unless they are all exactly 0. A recording that is not a whole,
undamaged aresim recording (a chunk failing its CRC, a file cut short or without its summary, no
message of the data topics) is refused in one line, exit 2, before anything is compared.
"""
import json
import sys

import numpy as np
from mcap.records import Channel, Message, Metadata, Schema

from aresim.argtypes import Parser, positive
from aresim.messages import from_model
from aresim.messages.types import CONTROL_COMMAND, GUIDANCE_COMMAND, IMU, VEHICLE_CONDITION, VEHICLE_STATE, decode

SKIP = ("seq", "stamp_ns")
TOPICS = (VEHICLE_STATE, VEHICLE_CONDITION, IMU, GUIDANCE_COMMAND, CONTROL_COMMAND)


def reference_messages(veh, flight):
    """{topic: {frame: message dict}} of the in-process flight (the messages 'aresim run' records)."""
    out = {mt.key: {} for mt in TOPICS}
    n = flight.n_frames
    every = from_model.condition_every(veh.dt_frame_s)
    for k in range(n + 1):
        hdr = from_model.header(flight.t_s[k], k, 0, 0)
        out[VEHICLE_STATE.key][k] = from_model.vehicle_state(hdr, flight.x[k])
        if k % every == 0:
            out[VEHICLE_CONDITION.key][k] = from_model.vehicle_condition(hdr, flight.y[k])
        if k == n:
            break
        out[IMU.key][k] = from_model.imu(hdr, flight.imu[k], veh.aft_gyros_fitted)
        if k % veh.guidance_every == 0:
            out[GUIDANCE_COMMAND.key][k] = from_model.guidance_command(hdr, flight.q_cmd[k], flight.phase[k])
        out[CONTROL_COMMAND.key][k] = from_model.control_command(hdr, flight.cmd[k])
    return out


def read_recording(path):
    """(the ``aresim.run`` metadata, {topic: [message dict, ...]} in recorded order) of a complete,
    undamaged recording, read by the project's one scanner of MCAP damage (``recording.scan``). A
    recording is compared whole or not at all: a file cut short, without its summary, with a chunk,
    region, attachment or summary that fails its check, is a RecordingError naming the damage, raised
    before any message is decoded; so is one with no message of the data topics."""
    from aresim.recording.reader import iter_records
    from aresim.recording.scan import RecordingError, ScanReport
    report = ScanReport()
    by = {mt.key: mt for mt in TOPICS}
    raw = {t: [] for t in by}
    run, schemas, channels = None, {}, {}
    for rec in iter_records(path, report):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        elif isinstance(rec, Metadata) and rec.name == "aresim.run" and run is None:
            run = dict(rec.metadata)
        elif isinstance(rec, Message) and channels[rec.channel_id].topic in by:
            raw[channels[rec.channel_id].topic].append((rec.data, channels[rec.channel_id]))
    if report.bad_chunks or report.damaged or report.bad_attachments or report.summary_damaged:
        where = report.first_damage()
        what = f"{where} ({report.describe()})" if where else report.describe()
        raise RecordingError(f"{path}: damaged, not compared: {what}; aresim recover writes a complete file of what "
                             f"is readable")
    if not report.intact or report.summary != "whole":  # cut short, or extra bytes after its end
        hint = "rebuilds it" if report.intact else "writes a complete file of what is readable"
        raise RecordingError(f"{path}: not a complete recording ({report.describe()}); aresim recover {hint}")
    if not any(raw.values()):
        raise RecordingError(f"{path} holds no message of the contract's data topics to verify")
    out = {t: [] for t in by}
    for topic, msgs in raw.items():
        mt = by[topic]
        for data, ch in msgs:
            sc = schemas.get(ch.schema_id)
            if ch.message_encoding != "protobuf" or sc is None or sc.name != mt.name:
                raise RecordingError(f"{path}: {topic}: its channel holds {ch.message_encoding} messages of schema "
                                     f"{sc.name if sc else ''!r}, not the contract's protobuf {mt.name}")
            out[topic].append(decode(mt, data, topic))
    return run or {}, out


def recorded_messages(path):
    """{topic: [message dict, ...]} of a complete recording, in recorded order."""
    return read_recording(path)[1]


def _flat(mt, msg):
    vals = []
    for name, kind, _u, _d in mt.all_fields:
        if name in SKIP or kind == "str":
            continue
        v = msg[name]
        vals.extend(v if isinstance(v, list) else [v])
    return np.array(vals, dtype=float)


def compare(recorded, reference):
    """Per topic: count, missing/extra frames, max |difference|, and strings that differ."""
    res = {}
    for mt in TOPICS:
        ref = reference[mt.key]
        rec = recorded.get(mt.key, [])
        by_frame = {}
        dup = 0
        for m in rec:
            if m["frame"] in by_frame:
                dup += 1
            by_frame[m["frame"]] = m
        common = sorted(set(by_frame) & set(ref))
        maxdiff = 0.0
        worst = None
        str_diff = 0
        for k in common:
            a, b = _flat(mt, by_frame[k]), _flat(mt, ref[k])
            if a.shape != b.shape:  # an array empty on one side only (equipment fitted on one side)
                if maxdiff != float("inf"):
                    maxdiff, worst = float("inf"), k
                continue
            same = (a == b) | (np.isnan(a) & np.isnan(b))
            if not same.all():
                d = float(np.nanmax(np.where(same, 0.0, np.abs(a - b))))
                d = d if d == d else float("inf")
                if d > maxdiff or worst is None:
                    maxdiff, worst = max(maxdiff, d), k
            for name, kind, _u, _d in mt.all_fields:
                if kind == "str" and by_frame[k][name] != ref[k][name]:
                    str_diff += 1
        res[mt.key] = {"recorded": len(rec), "reference": len(ref), "compared": len(common),
                       "missing": len(set(ref) - set(by_frame)), "extra": len(set(by_frame) - set(ref)),
                       "duplicates": dup, "worst_frame": worst, "string_diffs": str_diff,
                       # null: a difference that is no number (NaN against a number, an array empty on one side)
                       "max_abs_diff": maxdiff if maxdiff != float("inf") else None,
                       "identical": len(common) == len(ref) and not dup and maxdiff == 0.0 and worst is None
                       and not str_diff and len(set(by_frame) - set(ref)) == 0}
    return res


def main(argv=None):
    p = Parser(prog="python -m aresim.launch.verify", description=__doc__.split("\n")[0])
    p.add_argument("recording")
    p.add_argument("--vehicle", default=None)
    p.add_argument("--wind", default=None, help="wind profile (default: the recording's)")
    p.add_argument("--controller", default=None, help="controller option (default: the recording's)")
    p.add_argument("--duration", type=positive, default=None)
    a = p.parse_args(argv)
    from aresim import vehicle
    from aresim.cli.main import UserError, recording_path
    from aresim.flight import simulate
    from aresim.recording.scan import RecordingError
    try:
        path = recording_path(a.recording)
    except UserError as e:
        print(f"verify: {e}", file=sys.stderr)
        return 2
    try:
        run, rec = read_recording(path)
        wind = a.wind or run.get("wind") or "none"
        controller = a.controller or run.get("controller") or "paper"
        noise_seed = int(run.get("noise_seed", "1")) if run.get("sensor_noise") == "1" else None
    except RecordingError as e:  # the message names the file
        print(f"verify: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:  # a payload the contract refuses (MessageError), a read error
        print(f"verify: {a.recording}: {e.strerror if isinstance(e, OSError) and e.strerror else e}", file=sys.stderr)
        return 2
    if controller not in vehicle.CONTROLLERS:
        print(f"verify: {a.recording}: controller {controller!r} is not one of {', '.join(vehicle.CONTROLLERS)}",
              file=sys.stderr)
        return 2
    try:
        veh = vehicle.load(a.vehicle, wind=wind, controller=controller)
    except (OSError, ValueError) as e:
        print(f"verify: {e}", file=sys.stderr)
        return 2
    d = None if noise_seed is None else vehicle.sensor_dispersion(veh, noise_seed)
    duration = a.duration
    if duration is None:
        frames = [m["frame"] for m in rec[VEHICLE_STATE.key]]
        duration = (max(frames) if frames else 0) * veh.dt_frame_s
    res = compare(rec, reference_messages(veh, simulate(veh, duration, d)))
    print(json.dumps(res, indent=1))
    return 0 if all(r["identical"] for r in res.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
