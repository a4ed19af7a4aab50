"""Write an in-process flight to MCAP with the same channels, fields and rates as the node set."""
import os
import time
from pathlib import Path

from aresim.provenance import file_ref
from aresim.messages import from_model
from aresim.messages.types import (CONTROL_COMMAND, GUIDANCE_COMMAND, IMU, VEHICLE_CONDITION, VEHICLE_STATE,
                                   RowEncoder, encode)
from aresim.models import layout as lo

from .writer import McapRecorder


def flight_messages(veh, flight, wall_ns=time.time_ns):
    """Yield (key, payload, t_s, seq, state) for every message of a flight, in publication order;
    ``state``: for a vehicle state, what its Foxglove transform needs, else None.

    Every message's stamp_ns is the one wall-clock instant the messages are made: in process
    nothing is published, and a stamp per message would hold only the encoder's pace, in low bytes
    that are noise to the compressor (docs/recording.md, how large a recording is).

    The vehicle states, conditions, IMU samples and control commands are encoded a flight at a time
    (``RowEncoder``, the same bytes and checks as ``encode``), each message's header as it goes out."""
    seq = {mt.key: 0 for mt in (VEHICLE_STATE, VEHICLE_CONDITION, IMU, GUIDANCE_COMMAND, CONTROL_COMMAND)}
    every = from_model.condition_every(veh.dt_frame_s)
    states = RowEncoder(VEHICLE_STATE, from_model.vehicle_state_rows(flight.x))
    conditions = RowEncoder(VEHICLE_CONDITION, from_model.vehicle_condition_rows(flight.y[::every]))
    aft = veh.aft_gyros_fitted
    imus = RowEncoder(IMU, from_model.imu_rows(flight.imu, aft), empty=() if aft else (from_model.AFT_GYROS,))
    cmd_doubles, cmd_ints = from_model.control_command_rows(flight.cmd[:flight.n_frames])
    commands = RowEncoder(CONTROL_COMMAND, cmd_doubles, ints=cmd_ints)
    t_all = flight.t_s.tolist()
    x = flight.x
    stamp = wall_ns()

    def emit(mt, build, k, *args):
        hdr = from_model.header(t_all[k], k, seq[mt.key], stamp)
        seq[mt.key] += 1
        return mt.key, encode(mt, build(hdr, *args), mt.key), t_all[k], hdr["seq"], None

    def row(rows, mt, k, i, state=None):
        s = seq[mt.key]
        seq[mt.key] += 1
        return mt.key, rows.payload(i, t_all[k], k, s, stamp), t_all[k], s, state

    n = flight.n_frames
    for k in range(n + 1):
        if k % every == 0:
            yield row(conditions, VEHICLE_CONDITION, k, k // every)
        yield row(states, VEHICLE_STATE, k, k, {"t_s": t_all[k], "r_eci_ft": x[k, lo.X_R_ECI_FT].tolist(),
                                                "q_bi": x[k, lo.X_Q_BI].tolist()})
        if k == n:
            break
        yield row(imus, IMU, k, k)
        if k % veh.guidance_every == 0:
            yield emit(GUIDANCE_COMMAND, from_model.guidance_command, k, flight.q_cmd[k], flight.phase[k])
        yield row(commands, CONTROL_COMMAND, k, k)


def run_metadata(veh, config):
    import aresim
    meta = {"vehicle_name": veh.name, "vehicle_file": file_ref(veh.path)[0], "vehicle_sha256": veh.sha256,
            "aresim_version": getattr(aresim, "__version__", "0"), "host": "in-process"}
    meta.update({k: str(v) for k, v in config.items()})
    return meta


def write_flight(veh, flight, path, config=None, chunk_size=1 << 20):
    """Record a flight to an MCAP file; the vehicle data file is attached. Returns message counts.

    The file appears only once it is finished (written beside it, then renamed): an interrupted
    write leaves no file that would read as a complete recording."""
    with open(veh.path, "rb") as fh:
        vdata = fh.read()
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    rec = McapRecorder(tmp, metadata=run_metadata(veh, config or {}),
                       attachments=[(file_ref(veh.path, vdata)[0], vdata)], earth=veh.plant.earth._asdict(),
                       chunk_size=chunk_size)
    try:
        for key, payload, t_s, seq, state in flight_messages(veh, flight):
            t_ns = round(t_s * 1e9)  # the sim clock: log time is sim time
            rec.write(key, payload, t_ns, t_ns, seq, state)
        rec.close()
        os.replace(tmp, path)
    finally:
        rec.abandon()
        tmp.unlink(missing_ok=True)
    return dict(rec.count)
