"""The C flight software's parameter block (fsw_c/params.h): the controller's gains, limits and
bending-filter sections of a vehicle data file, as the C program loads and checks them.

Little-endian: magic ``AFSW``, u16 version, u16 zero, u32 counts (gain breakpoints, pitch and yaw
sections, filter-schedule breakpoints, rate-difference sections), u32 payload bytes, the payload of
doubles, then zlib's CRC-32 of every byte before it.
"""
import struct
import zlib

import numpy as np

MAGIC = b"AFSW"
VERSION = 4
_HEADER = struct.Struct("<4sHHIIIIII")


def param_block(cp):
    """The bytes of the block for ControllerParams cp (aresim.fsw.controller)."""
    payload = np.concatenate([
        [cp.dt_s, cp.int_limit_rad_s, cp.delta_max_rad, cp.rcs_max_ftlbf],
        cp.gain_t_s, np.ravel(cp.kp), np.ravel(cp.ki), np.ravel(cp.kd),
        cp.filter_t_s, np.ravel(cp.sos_pitch), np.ravel(cp.sos_yaw),
        np.ravel(cp.blend_rate), np.ravel(cp.blend_att), [cp.blend_leak], np.ravel(cp.sos_blend[0])]).astype("<f8").tobytes()
    head = _HEADER.pack(MAGIC, VERSION, 0, cp.gain_t_s.size, cp.sos_pitch.shape[1], cp.sos_yaw.shape[1],
                        cp.filter_t_s.size, cp.sos_blend.shape[1], len(payload))
    body = head + payload
    return body + struct.pack("<I", zlib.crc32(body))
