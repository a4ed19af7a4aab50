"""Write an in-process flight to MCAP with the same channels, fields and rates as the node set."""
import os
import time
from pathlib import Path

from aresim.provenance import file_ref
from aresim.messages import from_model
from aresim.messages.types import CONTROL_COMMAND, GUIDANCE_COMMAND, IMU, VEHICLE_STATE, encode

from .writer import McapRecorder


def flight_messages(veh, flight, wall_ns=time.time_ns):
    """Yield (key, message dict, payload, t_s) for every message of a flight, in publication order."""
    seq = {VEHICLE_STATE.key: 0, IMU.key: 0, GUIDANCE_COMMAND.key: 0, CONTROL_COMMAND.key: 0}

    def emit(mt, build, k, *args):
        stamp = wall_ns()
        hdr = from_model.header(flight.t_s[k], k, seq[mt.key], stamp)
        seq[mt.key] += 1
        msg = build(hdr, *args)
        return mt.key, msg, encode(mt, msg), flight.t_s[k]

    n = flight.n_frames
    for k in range(n + 1):
        yield emit(VEHICLE_STATE, from_model.vehicle_state, k, flight.x[k], flight.y[k])
        if k == n:
            break
        yield emit(IMU, from_model.imu, k, flight.imu[k])
        if k % veh.guidance_every == 0:
            yield emit(GUIDANCE_COMMAND, from_model.guidance_command, k, flight.q_cmd[k], flight.phase[k])
        yield emit(CONTROL_COMMAND, from_model.control_command, k, flight.cmd[k])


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
                       attachments=[(file_ref(veh.path, vdata)[0], vdata)], omega_e_rad_s=veh.plant.earth.omega_e_rad_s,
                       chunk_size=chunk_size)
    try:
        for key, msg, payload, t_s in flight_messages(veh, flight):
            t_ns = round(t_s * 1e9)  # the sim clock: log time is sim time
            rec.write(key, payload, t_ns, t_ns, msg["seq"], msg if key == VEHICLE_STATE.key else None)
        rec.close()
        os.replace(tmp, path)
    finally:
        rec.abandon()
        tmp.unlink(missing_ok=True)
    return dict(rec.count)
