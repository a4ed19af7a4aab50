"""Foxglove's well-known schemas beside the contract's: the vehicle's pose as ``foxglove.FrameTransform``
on ``ares/vehicle/transform``, so that Foxglove's 3-D panel shows the flight with no configuration.

Parent frame ``launch_site``: east, north, up (geodetic vertical) at the pad, turning with the Earth
(``site_frame.SiteFrame``); child frame ``body`` (x nose, the paper's body axes). Foxglove's unit of
length is the metre, so the translation is the cg position from its lift-off point in metres (the
message's own convention; the aresim channels keep feet).
"""
import math
import struct

from aresim.messages.types import varint

from .site_frame import SiteFrame

TOPIC = "ares/vehicle/transform"
SCHEMA = "foxglove.FrameTransform"
PARENT, CHILD = "launch_site", "body"
M_PER_FT = 0.3048  # exact, by definition of the international foot


def schema_bytes():
    """The FrameTransform FileDescriptorSet (the maintained foxglove-schemas-protobuf package's)."""
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

    from aresim.messages.types import descriptor_set
    return descriptor_set(FrameTransform.DESCRIPTOR.file)


# FrameTransform's wire form after the timestamp, every field written (a decoder reads the values
# protobuf's serializer gives; it only leaves zeros out): frame ids, then translation (Vector3, tags
# x 1, y 2, z 3) and rotation (Quaternion, x 1 .. w 4) as packed doubles behind their tags
_FRAMES = b"\x12" + bytes([len(PARENT)]) + PARENT.encode() + b"\x1a" + bytes([len(CHILD)]) + CHILD.encode()
_NANOS = {}  # varints of the nanoseconds field
_POSE = struct.Struct("<BB" + "Bd" * 3 + "BB" + "Bd" * 4)


# The transform's rate: Foxglove's 3-D panel draws the newest pose at or before its time, and 25 poses
# a sim second move it smoothly; one per 100 Hz state would be four times the bytes for the same view.
TRANSFORM_HZ = 25.0


class SiteTransform:
    """FrameTransform payloads of the vehicle states of one flight (the site is at its first state).
    ``earth``: the vehicle file's ``omega_e_rad_s``, ``re_ft`` and ``flattening`` (a mapping).

    The payload is packed by hand (``struct``) rather than built as a protobuf message: it is made
    once per recorded state, and the message object's field assignments cost more than the pose."""

    def __init__(self, earth):
        self._earth = {k: float(earth[k]) for k in ("omega_e_rad_s", "re_ft", "flattening")}
        self.site = None
        self._slot = None

    def due(self, t_s):
        """Whether the state of sim time t_s gets a transform: the first of each 1/TRANSFORM_HZ slot."""
        slot = math.floor(t_s * TRANSFORM_HZ + 1e-6)
        if slot == self._slot:
            return False
        self._slot = slot
        return True

    def payload(self, t_ns, state):
        """``state``: the vehicle state (a dict or the protobuf message)."""
        get = state.__getitem__ if isinstance(state, dict) else state.__getattribute__
        if self.site is None:
            self.site = SiteFrame.at(self._earth, get("r_eci_ft"), get("t_s"))
        (px, py, pz), (x, y, z, w) = self.site.pose(get("t_s"), get("r_eci_ft"), get("q_bi"))
        sec, nanos = divmod(int(t_ns), 1_000_000_000)
        ns = _NANOS.get(nanos)
        if ns is None:
            ns = varint(nanos)
            if len(_NANOS) < 4096:  # sim-time stamps come back every second; wall-clock ones do not
                _NANOS[nanos] = ns
        stamp = b"\x08" + varint(sec) + b"\x10" + ns
        return b"".join((b"\x0a", bytes([len(stamp)]), stamp, _FRAMES, _POSE.pack(
            0x22, 27, 0x09, px * M_PER_FT, 0x11, py * M_PER_FT, 0x19, pz * M_PER_FT,
            0x2a, 36, 0x09, x, 0x11, y, 0x19, z, 0x21, w)))
