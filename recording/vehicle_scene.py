"""Geometry of the Rerun scene, in feet: the vehicle model, its nozzle and bent centre line, the
instrument unit's slope, and the Earth's surface below the launch site. Pure numpy, no Rerun.

Body axes of the drawing: x = cg_station - station (nose at +x, origin at the lift-off cg), y and z
the paper's body y and z. The site frame is ``site_frame.SiteFrame``: east, north, up at the pad.
"""
import math

import numpy as np

# (station from the top of the vehicle in ft, radius in ft, RGB): LAS tower, Orion, service module,
# upper stage (18 ft), interstage, five-segment first stage (12.2 ft), aft skirt.
PROFILE = (
    (0.0, 0.0, (200, 60, 40)), (3.0, 1.0, (200, 60, 40)), (38.0, 1.3, (200, 60, 40)),
    (40.0, 3.2, (230, 230, 230)), (46.0, 3.4, (230, 230, 230)), (57.0, 8.25, (200, 200, 205)),
    (59.0, 9.0, (200, 200, 205)), (75.0, 9.0, (235, 235, 235)), (190.0, 9.0, (235, 235, 235)),
    (205.0, 6.1, (90, 90, 95)), (210.0, 6.1, (245, 245, 240)), (300.0, 6.1, (245, 245, 240)),
    (309.0, 7.6, (70, 70, 75)),
)
LENGTH_FT = PROFILE[-1][0]
CG_STATION_FT = 220.0
GHOST_RGBA = (120, 200, 255, 110)
# Deflections and gimbal angles of a flight are too small to see at vehicle scale: the drawing
# multiplies them by these factors (the plots and labels give the true values).
BEND_EXAGGERATION = 100.0
GIMBAL_EXAGGERATION = 10.0
# thrust arrow: 1 ft of arrow per THRUST_FT_PER_LBF**-1 lbf (2.6 Mlbf at lift-off: 104 ft)
THRUST_FT_PER_LBF = 1.0 / 25_000.0
NOZZLE_LENGTH_FT, NOZZLE_EXIT_RADIUS_FT, NOZZLE_THROAT_RADIUS_FT = 14.0, 6.3, 2.2


def body_of_revolution(cg_station_ft=CG_STATION_FT, segments=24, ghost=False):
    """Mesh3D arrays (positions, triangles, colours) of the vehicle in body axes."""
    ang = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    pos, col, tri = [], [], []
    for i, (s, r, rgb) in enumerate(PROFILE):
        x = cg_station_ft - s
        for a in ang:
            pos.append((x, r * math.cos(a), r * math.sin(a)))
            col.append(GHOST_RGBA if ghost else (*rgb, 255))
        if i:
            b0, b1 = (i - 1) * segments, i * segments
            for j in range(segments):
                k = (j + 1) % segments
                tri.append((b0 + j, b1 + j, b1 + k))
                tri.append((b0 + j, b1 + k, b0 + k))
    base = len(pos)
    pos.append((cg_station_ft - LENGTH_FT, 0.0, 0.0))
    col.append(GHOST_RGBA if ghost else (60, 60, 60, 255))
    b1 = (len(PROFILE) - 1) * segments
    for j in range(segments):
        tri.append((b1 + j, base, b1 + (j + 1) % segments))
    return np.array(pos, np.float32), np.array(tri, np.uint32), np.array(col, np.uint8)


def nozzle_mesh(gimbal_station_ft, segments=20):
    """Mesh3D arrays of the nozzle in its own frame: origin at the gimbal point, the nozzle's axis
    along -x (aft), throat at the aft end of the drawn vehicle, exit NOZZLE_LENGTH_FT further aft."""
    x0 = gimbal_station_ft - LENGTH_FT
    ang = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    pos = [(x, r * math.cos(a), r * math.sin(a))
           for x, r in ((x0, NOZZLE_THROAT_RADIUS_FT), (x0 - NOZZLE_LENGTH_FT, NOZZLE_EXIT_RADIUS_FT)) for a in ang]
    tri = []
    for j in range(segments):
        k = (j + 1) % segments
        tri += [(j, segments + j, segments + k), (j, segments + k, k)]
    return np.array(pos, np.float32), np.array(tri, np.uint32)


def nozzle_exit_x(gimbal_station_ft):
    """x of the nozzle exit in the nozzle frame (negative: aft of the gimbal)."""
    return gimbal_station_ft - LENGTH_FT - NOZZLE_LENGTH_FT


def gimbal_quat(delta_y_rad, delta_z_rad):
    """Quaternion (x, y, z, w) of the nozzle frame in body axes for pitch and yaw gimbal angles:
    the rotation that takes body +x to the thrust direction of eq. 43, (cos dz cos dy, -sin dz cos dy,
    sin dy), i.e. R3(-dz) R2(-dy) as active rotations."""
    hy, hz = -0.5 * delta_y_rad, -0.5 * delta_z_rad
    cy, sy, cz, sz = math.cos(hy), math.sin(hy), math.cos(hz), math.sin(hz)
    return (-sz * sy, cz * sy, sz * cy, cz * cy)


def thrust_direction(delta_y_rad, delta_z_rad):
    """Unit thrust direction in body axes (force on the vehicle at the gimbal)."""
    dy, dz = delta_y_rad, delta_z_rad
    return np.array([math.cos(dz) * math.cos(dy), -math.sin(dz) * math.cos(dy), math.sin(dy)])


def free_free_roots(n=3):
    """The first n roots beta L of a uniform free-free beam's frequency equation cos x cosh x = 1
    (its elastic modes), by Newton from the asymptote (2k + 1) pi / 2."""
    roots = []
    for k in range(1, n + 1):
        x = (2 * k + 1) * math.pi / 2
        for _ in range(50):
            f = math.cos(x) * math.cosh(x) - 1.0
            x -= f / (math.cos(x) * math.sinh(x) - math.sin(x) * math.cosh(x))
        roots.append(x)
    return tuple(roots)


def _beam_shape(bl, xi):
    s = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    return np.cosh(bl * xi) + np.cos(bl * xi) - s * (np.sinh(bl * xi) + np.sin(bl * xi))


class BentShape:
    """The bent centre line: the six modes (pitch/yaw pairs of the first three bending modes) drawn
    with the vehicle file's ``viewer.mode_shape`` (a uniform free-free beam over the drawn length),
    each scaled so that its deflection at the aft end is the vehicle file's phi at the gimbal (eq.
    59). Deflection in inches of eta, drawn in ft times BEND_EXAGGERATION. ``iu_slope``: the
    instrument unit's slope psi eta (eq. 51-52), in rad, drawn at ``viewer.iu_station_ft``."""

    def __init__(self, phi, psi=None, cg_station_ft=CG_STATION_FT, n=40, iu_station_ft=None):
        self.phi = np.asarray(phi, float)  # (3, 6)
        self.psi = None if psi is None else np.asarray(psi, float)
        self.iu_station_ft = vehicle_drawing()["iu_station_ft"] if iu_station_ft is None else float(iu_station_ft)
        self.s = np.linspace(0.0, LENGTH_FT, n)
        xi = self.s / LENGTH_FT
        self.shapes = np.empty((6, n))
        beam = free_free_roots(3)
        for i in range(6):
            bl = beam[min(i // 2, 2)]
            # normalised at the aft end: a station inside the beam can sit near a node of a mode
            self.shapes[i] = _beam_shape(bl, xi) / _beam_shape(bl, np.array([1.0]))[0]
        self.x = cg_station_ft - self.s
        self.cg_station_ft = cg_station_ft

    def deflection_in(self, eta):
        """(3, n) deflection of the centre line at the stations self.s, in inches (not exaggerated)."""
        eta = np.asarray(eta, float)
        return (self.phi[:, :, None] * (eta[None, :, None] * self.shapes[None, :, :])).sum(axis=1)

    def line(self, eta):
        d = self.deflection_in(eta) * (BEND_EXAGGERATION / 12.0)
        return np.stack([self.x, d[1], d[2]], axis=1).astype(np.float32)

    def iu_slope(self, eta):
        """(rotation about body x, y, z) at the instrument unit, rad: psi eta."""
        if self.psi is None:
            return np.zeros(3)
        return self.psi @ np.asarray(eta, float)

    def iu_point(self, eta):
        """The instrument unit on the drawn (exaggerated) bent line, body axes, ft."""
        ln = self.line(eta)
        return np.array([np.interp(self.iu_station_ft, self.s, ln[:, k]) for k in range(3)])

    def iu_arrow(self, eta, length_ft=45.0):
        """(origin, vector) of the instrument unit's axis tilted by its slope (exaggerated): a small
        rotation theta takes body x to x + theta x x = (1, theta_z, -theta_y)."""
        th = self.iu_slope(eta) * BEND_EXAGGERATION
        v = np.array([1.0, th[2], -th[1]])
        v = v / np.linalg.norm(v) * length_ft
        o = self.iu_point(eta) - 0.5 * v
        return o, v


def _vehicle_values(vehicle_toml, pick):
    """pick(doc) of the vehicle data file's text; the reference vehicle's where the text is missing or
    unreadable (the attachment of a damaged recording) or lacks a value (VehicleDataError is a
    ValueError)."""
    import tomllib

    from aresim.vehicle import DEFAULT_VEHICLE
    if vehicle_toml is not None:
        try:
            return pick(tomllib.loads(vehicle_toml.decode("utf-8")))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError):
            pass
    return pick(tomllib.loads(DEFAULT_VEHICLE.read_text()))


def vehicle_flex(vehicle_toml=None):
    """(phi, psi) (3, 6) each: mode shapes at the gimbal and slopes at the instrument unit (psi
    times its printed scale) from the vehicle data file's text (default: the reference vehicle)."""
    def pick(doc):
        flex = doc["flex"]
        phi = np.asarray(flex["phi"]["value"], float).reshape(3, 6)
        psi = np.asarray(flex["psi"]["value"], float).reshape(3, 6) * float(flex.get("psi_scale", {}).get("value", 1.0))
        return phi, psi
    return _vehicle_values(vehicle_toml, pick)


def vehicle_drawing(vehicle_toml=None):
    """The vehicle file's ``[viewer]`` values as ``aresim.vehicle.drawing_values`` checks them
    (instrument-unit station, mode shape); the reference vehicle's where the file has none."""
    from aresim.vehicle import DataDoc, drawing_values

    def pick(doc):
        return drawing_values(DataDoc(doc, "vehicle"))
    return _vehicle_values(vehicle_toml, pick)


def vehicle_numbers(vehicle_toml=None):
    """The constants the scene draws with, from the vehicle file: Earth rate, radius and flattening,
    gimbal station and limit."""
    def pick(doc):  # checked as the vehicle file is (a damaged attachment falls back to the reference)
        from aresim.vehicle import DataDoc, checked_earth
        d = DataDoc(doc, "the attached vehicle file")
        limit = d.num("propulsion.gimbal_limit_deg", positive=True)
        if limit > 45.0:
            raise ValueError("gimbal limit out of range")
        return {**checked_earth(d), "gimbal_station_ft": d.num("propulsion.gimbal_station_ft", positive=True),
                "gimbal_limit_rad": math.radians(limit)}
    return _vehicle_values(vehicle_toml, pick)


def ground_point(p_site_ft, altitude_ft, centre_depth_ft):
    """The ground track's point below p: p moved down its local vertical by its (recorded, geodetic)
    altitude; the vertical is a sphere's, its centre centre_depth_ft (the Earth's radius plus the
    first cg's altitude) below the site origin."""
    p = np.asarray(p_site_ft, float)
    u = p - np.array([0.0, 0.0, -centre_depth_ft])
    return p - float(altitude_ft) * u / np.linalg.norm(u)


def earth_patch(radius_ft, pad_altitude_ft, half_width_ft=250_000.0, centre=(80_000.0, 80_000.0), n=25):
    """Mesh3D arrays (positions, triangles) of the Earth's surface around the pad: a sphere of
    radius_ft whose surface is pad_altitude_ft below the site origin (the vehicle's first cg)."""
    xs = np.linspace(centre[0] - half_width_ft, centre[0] + half_width_ft, n)
    ys = np.linspace(centre[1] - half_width_ft, centre[1] + half_width_ft, n)
    zc = -(radius_ft + pad_altitude_ft)
    pos = []
    for y in ys:
        for x in xs:
            pos.append((x, y, zc + math.sqrt(radius_ft * radius_ft - x * x - y * y)))
    tri = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            tri += [(a, a + 1, a + n + 1), (a, a + n + 1, a + n)]
    return np.array(pos, np.float32), np.array(tri, np.uint32)


def quat_matrix(q):
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def nozzle_strips(gimbal_station_ft, delta_y_rad, delta_z_rad, segments=12):
    """Wire frame of the nozzle turned by the gimbal angles, in body axes: its exit rim, throat rim
    and generatrices, and its axis from the gimbal point to the exit."""
    pos, tri = nozzle_mesh(gimbal_station_ft, segments)
    r = quat_matrix(gimbal_quat(delta_y_rad, delta_z_rad))
    g = np.array([CG_STATION_FT - gimbal_station_ft, 0.0, 0.0])
    p = pos.astype(float) @ r.T + g
    throat, exit_ = p[:segments], p[segments:]
    strips = [np.vstack([throat, throat[:1]]), np.vstack([exit_, exit_[:1]])]
    strips += [np.vstack([throat[j], exit_[j]]) for j in range(0, segments, 2)]
    axis = np.vstack([g, g + r @ np.array([nozzle_exit_x(gimbal_station_ft), 0.0, 0.0])])
    return strips, axis


def ghost_strips(rotation, offset, cg_station_ft=CG_STATION_FT, lines=6):
    """Outline of the vehicle (profile lines along its length, rims at its steps) turned by
    ``rotation`` and moved by ``offset``: the commanded-attitude ghost in the vehicle's body axes."""
    ang = np.linspace(0.0, 2 * np.pi, lines, endpoint=False)
    prof = [(cg_station_ft - s, r) for s, r, _ in PROFILE]
    strips = [np.array([(x, r * math.cos(a), r * math.sin(a)) for x, r in prof]) for a in ang]
    ring = np.linspace(0.0, 2 * np.pi, 13)
    for x, r in prof[3::3]:
        strips.append(np.array([(x, r * math.cos(a), r * math.sin(a)) for a in ring]))
    strips.append(np.array([(cg_station_ft, 0.0, 0.0), (cg_station_ft + 40.0, 0.0, 0.0)]))  # nose: commanded x
    rot = np.asarray(rotation, float)
    off = np.asarray(offset, float)
    return [s @ rot.T + off for s in strips]
