"""Quaternions (scalar last, as in the paper), direction cosine matrices and 1-2-3 Euler angles.

Convention: q = (q1, q2, q3, q4), q4 the scalar part; ``dcm(q)`` is C^{B/I} of eq. 14, which maps
inertial components into body components.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def dcm(q):
    """C^{B/I} of eq. 14 from a unit quaternion (scalar last)."""
    q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
    c = np.empty((3, 3))
    c[0, 0] = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    c[0, 1] = 2.0 * (q1 * q2 + q3 * q4)
    c[0, 2] = 2.0 * (q1 * q3 - q2 * q4)
    c[1, 0] = 2.0 * (q1 * q2 - q3 * q4)
    c[1, 1] = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
    c[1, 2] = 2.0 * (q2 * q3 + q1 * q4)
    c[2, 0] = 2.0 * (q1 * q3 + q2 * q4)
    c[2, 1] = 2.0 * (q2 * q3 - q1 * q4)
    c[2, 2] = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
    return c


@njit(cache=True)
def qdot(q, w):
    """Quaternion kinematics of eq. 12 / 57 for body rates w = (p, q, r)."""
    p, qq, r = w[0], w[1], w[2]
    out = np.empty(4)
    out[0] = 0.5 * (r * q[1] - qq * q[2] + p * q[3])
    out[1] = 0.5 * (-r * q[0] + p * q[2] + qq * q[3])
    out[2] = 0.5 * (qq * q[0] - p * q[1] + r * q[3])
    out[3] = 0.5 * (-p * q[0] - qq * q[1] - r * q[2])
    return out


@njit(cache=True)
def qmul(a, b):
    """Composition with dcm(qmul(a, b)) == dcm(a) @ dcm(b): rotation b first, then a."""
    out = np.empty(4)
    a1, a2, a3, a4 = a[0], a[1], a[2], a[3]
    out[0] = a4 * b[0] + a3 * b[1] - a2 * b[2] + a1 * b[3]
    out[1] = -a3 * b[0] + a4 * b[1] + a1 * b[2] + a2 * b[3]
    out[2] = a2 * b[0] - a1 * b[1] + a4 * b[2] + a3 * b[3]
    out[3] = -a1 * b[0] - a2 * b[1] - a3 * b[2] + a4 * b[3]
    return out


@njit(cache=True)
def qerr(qc, q):
    """Attitude-error quaternion of eq. 45: dcm(qerr(qc, q)) == dcm(q) @ dcm(qc).T."""
    out = np.empty(4)
    q1c, q2c, q3c, q4c = qc[0], qc[1], qc[2], qc[3]
    out[0] = q4c * q[0] + q3c * q[1] - q2c * q[2] - q1c * q[3]
    out[1] = -q3c * q[0] + q4c * q[1] + q1c * q[2] - q2c * q[3]
    out[2] = q2c * q[0] - q1c * q[1] + q4c * q[2] - q3c * q[3]
    out[3] = q1c * q[0] + q2c * q[1] + q3c * q[2] + q4c * q[3]
    return out


@njit(cache=True)
def from_rotvec(phi):
    """Quaternion of a rotation by the vector phi (rad), frame rotation convention of eq. 14."""
    ang = math.sqrt(phi[0] ** 2 + phi[1] ** 2 + phi[2] ** 2)
    out = np.empty(4)
    if ang < 1e-12:
        out[0] = 0.5 * phi[0]
        out[1] = 0.5 * phi[1]
        out[2] = 0.5 * phi[2]
        out[3] = 1.0
        n = math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + 1.0)
        for i in range(4):
            out[i] /= n
        return out
    s = math.sin(0.5 * ang) / ang
    out[0] = phi[0] * s
    out[1] = phi[1] * s
    out[2] = phi[2] * s
    out[3] = math.cos(0.5 * ang)
    return out


@njit(cache=True)
def from_dcm(c):
    """Unit quaternion (scalar last, q4 >= 0) of a direction cosine matrix C^{B/I}."""
    tr = c[0, 0] + c[1, 1] + c[2, 2]
    out = np.empty(4)
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        out[3] = 0.25 * s
        out[0] = (c[1, 2] - c[2, 1]) / s
        out[1] = (c[2, 0] - c[0, 2]) / s
        out[2] = (c[0, 1] - c[1, 0]) / s
    elif c[0, 0] > c[1, 1] and c[0, 0] > c[2, 2]:
        s = 2.0 * math.sqrt(1.0 + c[0, 0] - c[1, 1] - c[2, 2])
        out[0] = 0.25 * s
        out[3] = (c[1, 2] - c[2, 1]) / s
        out[1] = (c[0, 1] + c[1, 0]) / s
        out[2] = (c[0, 2] + c[2, 0]) / s
    elif c[1, 1] > c[2, 2]:
        s = 2.0 * math.sqrt(1.0 + c[1, 1] - c[0, 0] - c[2, 2])
        out[1] = 0.25 * s
        out[3] = (c[2, 0] - c[0, 2]) / s
        out[0] = (c[0, 1] + c[1, 0]) / s
        out[2] = (c[1, 2] + c[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + c[2, 2] - c[0, 0] - c[1, 1])
        out[2] = 0.25 * s
        out[3] = (c[0, 1] - c[1, 0]) / s
        out[0] = (c[0, 2] + c[2, 0]) / s
        out[1] = (c[1, 2] + c[2, 1]) / s
    if out[3] < 0.0:
        for i in range(4):
            out[i] = -out[i]
    return out


@njit(cache=True)
def euler123(q):
    """Euler angles (phi, theta, psi) in rad of the sequence C1(phi) C2(theta) C3(psi), eq. 10."""
    c = dcm(q)
    out = np.empty(3)
    out[0] = math.atan2(c[1, 2], c[2, 2])
    out[1] = -math.asin(min(1.0, max(-1.0, c[0, 2])))
    out[2] = math.atan2(c[0, 1], c[0, 0])
    return out


@njit(cache=True)
def from_euler123(phi, theta, psi):
    """Quaternion of eq. 13 from 1-2-3 Euler angles (rad)."""
    cf, sf = math.cos(0.5 * phi), math.sin(0.5 * phi)
    ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cp, sp = math.cos(0.5 * psi), math.sin(0.5 * psi)
    out = np.empty(4)
    out[0] = sf * ct * cp - cf * st * sp
    out[1] = cf * st * cp + sf * ct * sp
    out[2] = cf * ct * sp - sf * st * cp
    out[3] = cf * ct * cp + sf * st * sp
    return out


@njit(cache=True)
def normalize(q):
    n = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    out = np.empty(4)
    for i in range(4):
        out[i] = q[i] / n
    return out


@njit(cache=True)
def slerp(a, b, u):
    """Shortest-path spherical interpolation from a (u = 0) to b (u = 1)."""
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    bb = b.copy()
    if d < 0.0:
        d = -d
        bb = -bb
    out = np.empty(4)
    if d > 0.9999995:
        for i in range(4):
            out[i] = a[i] + u * (bb[i] - a[i])
        return normalize(out)
    th = math.acos(d)
    s0 = math.sin((1.0 - u) * th) / math.sin(th)
    s1 = math.sin(u * th) / math.sin(th)
    for i in range(4):
        out[i] = s0 * a[i] + s1 * bb[i]
    return out
