"""The C flight software built with cc for a test session, and its step called through ctypes."""
import ctypes
import shutil

import numpy as np
import pytest

from aresim.build_c import build_library, build_program
from aresim.fsw.export_c import param_block


def need_cc():
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc) on this machine")


def program(tmp_path_factory):
    need_cc()
    return build_program(tmp_path_factory.mktemp("fsw") / "aresim_fc")


def library(tmp_path_factory):
    need_cc()
    lib = ctypes.CDLL(str(build_library(tmp_path_factory.mktemp("fswlib") / "libaresim_fsw.so")))
    dp = ctypes.POINTER(ctypes.c_double)
    lib.fsw_run_sequence.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_int, dp, dp, dp, dp,
                                     ctypes.c_char_p, ctypes.c_size_t]
    lib.fsw_run_sequence.restype = ctypes.c_int
    return lib


def run_sequence(lib, cp, t_s, imu, q_cmd, block=None):
    """The C controller's outputs (n, 8) over the sequence, from the reset state."""
    block = param_block(cp) if block is None else block
    t_s, imu, q_cmd = (np.ascontiguousarray(a, dtype=np.float64) for a in (t_s, imu, q_cmd))
    out = np.zeros((t_s.size, 8))
    why = ctypes.create_string_buffer(160)
    dp = ctypes.POINTER(ctypes.c_double)
    rc = lib.fsw_run_sequence(block, len(block), t_s.size, t_s.ctypes.data_as(dp), imu.ctypes.data_as(dp),
                              q_cmd.ctypes.data_as(dp), out.ctypes.data_as(dp), why, len(why))
    if rc != 0:
        raise ValueError(why.value.decode())
    return out
