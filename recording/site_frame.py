"""Frames at the launch site and the body attitude in them.

``launch_frame``: ENU at the pad at lift-off, fixed in inertial space (over a 130 s ascent the Earth
turns 0.54 deg under it). ``SiteFrame``: ENU at the pad, turning with the Earth (the Rerun view and
the Foxglove transform: downrange, crossrange and altitude as a range officer sees them).
"""
import math

import numpy as np

from aresim.models.ellipsoid import latitude_altitude


def dcm_bi(q):
    """C^{B/I} (inertial -> body components) of a scalar-last quaternion, as aresim.models.quat.dcm."""
    q1, q2, q3, q4 = q
    return np.array([
        [1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 + q3 * q4), 2 * (q1 * q3 - q2 * q4)],
        [2 * (q1 * q2 - q3 * q4), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 + q1 * q4)],
        [2 * (q1 * q3 + q2 * q4), 2 * (q2 * q3 - q1 * q4), 1 - 2 * (q1 * q1 + q2 * q2)]])


def launch_frame(r_eci):
    """C^{L/I}: rows east, north, up at the position r_eci (ECI, z the Earth's axis)."""
    up = np.asarray(r_eci, float)
    up = up / np.linalg.norm(up)
    east = np.cross([0.0, 0.0, 1.0], up)
    if np.linalg.norm(east) < 1e-9:
        east = np.array([1.0, 0.0, 0.0])
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    return np.vstack([east, north, up])


def quat_xyzw(m):
    """Unit quaternion (x, y, z, w) of a rotation matrix (active: v_parent = m v_child)."""
    t = np.trace(m)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    return q / np.linalg.norm(q)




def geodetic(re_ft, flattening, r_eci_ft):
    """(geodetic latitude deg, altitude ft) of an ECI position: the plant's closed form
    (``aresim.models.ellipsoid``; neither depends on the Earth's turn), in plain floats."""
    x, y, z = (float(v) for v in r_eci_ft)
    lat, h = latitude_altitude(float(re_ft), float(flattening), math.sqrt(x * x + y * y), z)
    return math.degrees(lat), h


def _qmul(a, b):
    """Hamilton product of scalar-last quaternions (x, y, z, w): R(a) R(b) = R(a * b)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


class SiteFrame:
    """The Earth-fixed launch site: east, north, up (geodetic vertical) at the vehicle's first
    position, its origin. ``omega_e_rad_s``: the Earth's rate of the vehicle file; ``lat_deg``: the
    first state's geodetic latitude; ``r0_eci_ft``: its position. The frame's axes in ECI at t = 0 put
    east at the pad's right ascension; after t they have turned by omega_e t about the polar axis.

    ``pose`` runs once per recorded state, so it works on plain floats: the attitude as the product
    of three quaternions (site at lift-off, the Earth's turn, the body's q_bi, for which
    ``dcm_bi(q).T`` is the active rotation of q itself), not as matrices.
    """

    def __init__(self, omega_e_rad_s, lat_deg, r0_eci_ft, t0_s=0.0):
        self.w = float(omega_e_rad_s)
        r0 = [float(v) for v in r0_eci_ft]
        if t0_s:  # a position at t0: the point of the Earth under it, where it was at t = 0
            c, s = math.cos(self.w * t0_s), math.sin(self.w * t0_s)
            r0 = [c * r0[0] + s * r0[1], -s * r0[0] + c * r0[1], r0[2]]
        la, ra = math.radians(lat_deg), math.atan2(r0[1], r0[0])
        self.c_li0 = ((-math.sin(ra), math.cos(ra), 0.0),
                      (-math.sin(la) * math.cos(ra), -math.sin(la) * math.sin(ra), math.cos(la)),
                      (math.cos(la) * math.cos(ra), math.cos(la) * math.sin(ra), math.sin(la)))
        self.p0 = tuple(sum(c * v for c, v in zip(row, r0)) for row in self.c_li0)
        self.q0 = tuple(float(v) for v in quat_xyzw(np.array(self.c_li0)))

    @classmethod
    def at(cls, earth, r0_eci_ft, t0_s=0.0):
        """The site at the first position ``r0_eci_ft``, of sim time ``t0_s`` (the pad when that is the
        lift-off state; for a recording that starts later, the ground under its first state, turning
        with the Earth from there); ``earth``: the vehicle file's ``omega_e_rad_s``, ``re_ft`` and
        ``flattening`` (a mapping, as ``vehicle_scene.vehicle_numbers``)."""
        lat, _alt = geodetic(earth["re_ft"], earth["flattening"], r0_eci_ft)
        return cls(earth["omega_e_rad_s"], lat, r0_eci_ft, t0_s)

    def pose(self, t_s, r_eci_ft, q_bi):
        """(position in the site frame [ft], quaternion (x, y, z, w) of C^{L/B}) at sim time t_s."""
        th = self.w * t_s
        c, s = math.cos(th), math.sin(th)
        x, y, z = r_eci_ft
        r0, r1, r2 = c * x + s * y, -s * x + c * y, z  # ECI components in the axes turned with the Earth
        # unrolled, in the order of a row-times-vector sum: the same bits as pose_matrix's loops
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = self.c_li0
        p = (a0 * r0 + a1 * r1 + a2 * r2 - self.p0[0], b0 * r0 + b1 * r1 + b2 * r2 - self.p0[1],
             c0 * r0 + c1 * r1 + c2 * r2 - self.p0[2])
        turn = (0.0, 0.0, -math.sin(0.5 * th), math.cos(0.5 * th))  # R(turn) = R3(th) of those axes
        q1, q2, q3, q4 = _qmul(_qmul(self.q0, turn), tuple(q_bi))
        n = math.sqrt(q1 * q1 + q2 * q2 + q3 * q3 + q4 * q4)
        return p, (q1 / n, q2 / n, q3 / n, q4 / n)

    def pose_matrix(self, t_s, r_eci_ft, q_bi):
        """The same pose as (position, C^{L/B}) by matrices: the slow reference ``pose`` is tested on."""
        th = self.w * t_s
        c, s = math.cos(th), math.sin(th)
        c_li = np.array(self.c_li0) @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        return c_li @ np.asarray(r_eci_ft, float) - np.array(self.p0), c_li @ dcm_bi(q_bi).T
