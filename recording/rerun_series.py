"""The scalar series of the Rerun view: one entity, ``ENTITY`` (the vehicle's), one Scalars instance
per series.

A single entity because a live web viewer's cost is per chunk received, and the batcher makes one
chunk per entity and flush: an entity per group kept a headless web viewer far behind a real-time
run, where one entity of all the series keeps up. The vehicle's entity, because a live sink logs
the series row in the row of the vehicle's transform and strips: one chunk a flush for both. Each
plot panel shows its group (``GROUPS``) by overriding ``visible_series``.
"""

RED, GREEN, BLUE = (230, 70, 70), (70, 190, 70), (70, 110, 240)
ORANGE, CYAN, PURPLE, BROWN, NAVY = (240, 150, 40), (60, 190, 220), (180, 70, 190), (150, 75, 20), (20, 50, 140)
GREY, YELLOW = (170, 170, 170), (230, 200, 40)
# mode pairs: pitch-plane modes 1, 3, 5 warm, yaw-plane modes 2, 4, 6 cool
MODE_RGB = (RED, BLUE, ORANGE, CYAN, PURPLE, GREEN)

# (group, series name with unit, colour, line width)
SERIES = (
    # the achieved gimbal first: `rerun rrd print -vvv` shows the first few values of a row
    ("gimbal", "pitch achieved [deg]", BROWN, 2.5), ("gimbal", "yaw achieved [deg]", NAVY, 2.5),
    ("gimbal", "pitch cmd [deg]", ORANGE, 1.5), ("gimbal", "yaw cmd [deg]", CYAN, 1.5),
    ("attitude", "roll error [deg]", RED, 1.5), ("attitude", "pitch error [deg]", GREEN, 1.5),
    ("attitude", "yaw error [deg]", BLUE, 1.5),
    ("rates", "p [deg/s]", RED, 1.5), ("rates", "q [deg/s]", GREEN, 1.5), ("rates", "r [deg/s]", BLUE, 1.5),
    *(("eta", f"eta{i} [in]", MODE_RGB[i - 1], 1.5) for i in range(1, 7)),
    *(("eta_dot", f"eta_dot{i} [in/s]", MODE_RGB[i - 1], 1.5) for i in range(1, 7)),
    ("iu", "IU slope about y [deg]", RED, 1.5), ("iu", "IU slope about z [deg]", BLUE, 1.5),
    ("qbar", "qbar [psf]", PURPLE, 2.0),
    ("mach", "Mach [-]", BLUE, 2.0),
    ("aero_angles", "alpha [deg]", RED, 1.5), ("aero_angles", "beta [deg]", BLUE, 1.5),
    ("distance", "altitude [kft]", GREEN, 2.0), ("distance", "downrange [kft]", ORANGE, 2.0),
    ("mass", "weight [klbf]", GREY, 2.0), ("mass", "thrust [klbf]", RED, 2.0),
    ("modes", "phase (0 rise, 1 roll, 2 pitch, 3 hold)", CYAN, 2.0), ("modes", "held (1)", RED, 2.0),
    ("modes", "gimbal cmd at limit (1)", YELLOW, 2.0), ("modes", "IU sample age [frames]", GREY, 1.0),
    ("modes", "faults begun [count]", PURPLE, 2.0),
)
ENTITY = "/world/vehicle"
FAULT_SERIES = SERIES[-1][1]
NAMES = tuple(s[1] for s in SERIES)
# a panel's legend names its series short (the title has the quantity and unit; hovering a line
# gives its full name): narrow legends need little room beside the data
LEGEND = {
    "pitch achieved [deg]": "pitch", "yaw achieved [deg]": "yaw", "pitch cmd [deg]": "pitch cmd",
    "yaw cmd [deg]": "yaw cmd", "roll error [deg]": "roll", "pitch error [deg]": "pitch", "yaw error [deg]": "yaw",
    "p [deg/s]": "p", "q [deg/s]": "q", "r [deg/s]": "r",
    **{f"eta{i} [in]": f"mode {i}" for i in range(1, 7)}, **{f"eta_dot{i} [in/s]": f"mode {i}" for i in range(1, 7)},
    "IU slope about y [deg]": "about y", "IU slope about z [deg]": "about z", "qbar [psf]": "qbar",
    "Mach [-]": "Mach", "alpha [deg]": "alpha", "beta [deg]": "beta", "altitude [kft]": "altitude",
    "downrange [kft]": "downrange", "weight [klbf]": "weight", "thrust [klbf]": "thrust",
    "phase (0 rise, 1 roll, 2 pitch, 3 hold)": "phase", "held (1)": "held", "gimbal cmd at limit (1)": "at limit",
    "IU sample age [frames]": "IU age", "faults begun [count]": "faults",
}
INDEX = {name: i for i, name in enumerate(NAMES)}

# (group, panel title): the title names the quantity and unit; the colours follow one rule (first
# of a group red, then green or blue; x/y/z, roll/pitch/yaw and p/q/r are red, green, blue; pitch-
# plane modes warm, yaw-plane cool), the legend names them and hovering a line gives its full name
GROUPS = (
    ("attitude", "Attitude error roll, pitch, yaw [deg]"),
    ("rates", "Body rates p, q, r [deg/s]"),
    ("gimbal", "Gimbal cmd (thin), achieved (thick) [deg]"),
    ("eta", "Bending eta, modes 1-6 [in]"),
    ("eta_dot", "Bending rates eta_dot 1-6 [in/s]"),
    ("iu", "IU slope psi eta about y, z [deg]"),
    ("qbar", "Dynamic pressure [psf]"),
    ("mach", "Mach number [-]"),
    ("aero_angles", "Alpha, beta [deg]"),
    ("distance", "Altitude, downrange [kft]"),
    ("mass", "Weight, thrust [klbf]"),
    ("modes", "Phase 0-3, held, limit, faults, IU age [frames]"),
)


def legend_names(group):
    """Names of every series as a group's panel shows them: its own by their legend names, the
    others (hidden in the panel) empty: Rerun lists hidden series in a legend too, and the empty
    name makes them one blank row."""
    return [LEGEND[s[1]] if s[0] == group else "" for s in SERIES]


def visible(group):
    """visible_series mask of a group."""
    return [s[0] == group for s in SERIES]
