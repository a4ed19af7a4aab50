"""Geodetic latitude and altitude on an ellipsoid, in plain Python floats.

Heikkinen's exact closed form (as given by Zhu, IEEE TAES 1994): no iteration, accurate to well
below a millimetre at any altitude, and it degenerates cleanly to a sphere (f = 0). The plant
compiles this same function (``earth.geodetic_xyz``); the tools that draw frames call it as it is,
so they need no compiled model.
"""
import math


def latitude_altitude(a, f, rho, z):
    """(geodetic latitude rad, altitude ft) at distance rho (ft) from the polar axis and height z (ft)
    above the equatorial plane, for equatorial radius a (ft) and flattening f.

    Deep inside the Earth (within the ellipsoid's evolute, where the closed form has no real root: a
    made-up state, never a flight) it gives the geocentric latitude and the distance from the centre
    less a."""
    if f == 0.0:
        return math.atan2(z, rho), math.sqrt(rho * rho + z * z) - a
    b = a * (1.0 - f)
    e2 = 1.0 - (b * b) / (a * a)
    ep2 = (a * a) / (b * b) - 1.0
    if rho < 1e-6:
        return (math.pi / 2.0 if z >= 0.0 else -math.pi / 2.0), abs(z) - b
    ff = 54.0 * b * b * z * z
    g = rho * rho + (1.0 - e2) * z * z - e2 * (a * a - b * b)
    if g <= 0.0:
        return math.atan2(z, rho), math.sqrt(rho * rho + z * z) - a
    c = e2 * e2 * ff * rho * rho / (g * g * g)
    s = (1.0 + c + math.sqrt(c * c + 2.0 * c)) ** (1.0 / 3.0)
    k = s + 1.0 + 1.0 / s
    p = ff / (3.0 * k * k * g * g)
    qq = math.sqrt(1.0 + 2.0 * e2 * e2 * p)
    r0 = -(p * e2 * rho) / (1.0 + qq) + math.sqrt(
        max(0.0, 0.5 * a * a * (1.0 + 1.0 / qq) - p * (1.0 - e2) * z * z / (qq * (1.0 + qq)) - 0.5 * p * rho * rho))
    uu = math.sqrt((rho - e2 * r0) ** 2 + z * z)
    vv = math.sqrt((rho - e2 * r0) ** 2 + (1.0 - e2) * z * z)
    z0 = b * b * z / (a * vv)
    return math.atan2(z + ep2 * z0, rho), uu * (1.0 - b * b / (a * vv))
