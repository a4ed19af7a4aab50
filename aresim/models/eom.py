"""Rigid-body equations of motion in ECI: translation (eq. 55), Euler's equation with the full inertia
tensor (eq. 56) and quaternion kinematics (eq. 57). Shared by every vehicle (Ares-I, NESC cases)."""
import numpy as np
from numba import njit

from .quat import dcm, qdot


@njit(cache=True)
def inertia_matrix(ixx, iyy, izz, ixy, ixz, iyz):
    """The inertia matrix of eq. 21 as the paper writes it (products entered with a plus sign)."""
    m = np.empty((3, 3))
    m[0, 0] = ixx
    m[1, 1] = iyy
    m[2, 2] = izz
    m[0, 1] = m[1, 0] = ixy
    m[0, 2] = m[2, 0] = ixz
    m[1, 2] = m[2, 1] = iyz
    return m


@njit(cache=True)
def solve3(a, b):
    """a^-1 b for a symmetric positive-definite 3x3 by cofactors (cheaper than LAPACK here)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    c02 = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    c11 = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    c12 = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    c22 = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    det = a[0, 0] * c00 + a[0, 1] * (a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]) + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0])
    out = np.empty(3)
    out[0] = (c00 * b[0] + c01 * b[1] + c02 * b[2]) / det
    out[1] = (c01 * b[0] + c11 * b[1] + c12 * b[2]) / det
    out[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det
    return out


@njit(cache=True)
def matvec(m, v):
    """m @ v for small dense arrays, written out: numba would call BLAS, which costs more here."""
    out = np.zeros(m.shape[0])
    for i in range(m.shape[0]):
        acc = 0.0
        for j in range(m.shape[1]):
            acc += m[i, j] * v[j]
        out[i] = acc
    return out


@njit(cache=True)
def tmatvec(m, v):
    """m.T @ v, written out like ``matvec``."""
    out = np.zeros(m.shape[1])
    for j in range(m.shape[1]):
        acc = 0.0
        for i in range(m.shape[0]):
            acc += m[i, j] * v[i]
        out[j] = acc
    return out


@njit(cache=True)
def cross(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def rigid_body_rates(mass, inertia, force_b, torque_b, g_eci, q, w, out):
    """Write d/dt of (r, v, q, omega) into out[0:13], given the state slices q, w and v in out.

    out[0:3] must already hold the velocity (it becomes r_dot as is).
    force_b, torque_b: total external force (lbf) and torque about the cg (ft-lbf), body axes.
    """
    rigid_body_rates_dcm(dcm(q), mass, inertia, force_b, torque_b, g_eci, q, w, out)


@njit(cache=True)
def rigid_body_rates_dcm(c, mass, inertia, force_b, torque_b, g_eci, q, w, out):
    """``rigid_body_rates`` for a caller that already holds c = C^{B/I}(q)."""
    for i in range(3):
        out[3 + i] = (c[0, i] * force_b[0] + c[1, i] * force_b[1] + c[2, i] * force_b[2]) / mass + g_eci[i]
    out[6:10] = qdot(q, w)
    hw = matvec(inertia, w)
    rhs = torque_b - cross(w, hw)
    out[10:13] = solve3(inertia, rhs)
