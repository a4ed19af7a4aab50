"""Foxglove's well-known schemas beside the contract's: the vehicle's pose as ``foxglove.FrameTransform``
on ``ares/vehicle/transform``, so that Foxglove's 3-D panel shows the flight with no configuration.

Parent frame ``launch_site``: east, north, up (geodetic vertical) at the pad, turning with the Earth
(``site_frame.SiteFrame``); child frame ``body`` (x nose, the paper's body axes). Foxglove's unit of
length is the metre, so the translation is the cg position from its lift-off point in metres (the
message's own convention; the aresim channels keep feet).
"""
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


class SiteTransform:
    """FrameTransform payloads of the vehicle states of one flight (the site is at its first state).
    ``omega_e_rad_s``: the Earth's rate of the vehicle file."""

    def __init__(self, omega_e_rad_s):
        from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
        self._cls = FrameTransform
        self._omega = float(omega_e_rad_s)
        self.site = None

    def payload(self, t_ns, state):
        """``state``: the vehicle state (a dict or the protobuf message)."""
        get = state.__getitem__ if isinstance(state, dict) else state.__getattribute__
        if self.site is None:
            self.site = SiteFrame(self._omega, get("latitude_deg"), get("r_eci_ft"))
        p, (x, y, z, w) = self.site.pose(get("t_s"), get("r_eci_ft"), get("q_bi"))
        m = self._cls()
        m.timestamp.seconds, m.timestamp.nanos = divmod(int(t_ns), 1_000_000_000)
        m.parent_frame_id, m.child_frame_id = PARENT, CHILD
        m.translation.x, m.translation.y, m.translation.z = p[0] * M_PER_FT, p[1] * M_PER_FT, p[2] * M_PER_FT
        m.rotation.x, m.rotation.y, m.rotation.z, m.rotation.w = x, y, z, w
        return m.SerializeToString()
