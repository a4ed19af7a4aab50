"""Rigid-body equations of motion in ECI: translation (eq. 55), Euler's equation with the full inertia
tensor (eq. 56) and quaternion kinematics (eq. 57). Shared by every vehicle (Ares-I, NESC cases)."""
import numpy as np
from numba import njit

from . import layout as lo
from .quat import dcm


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
def cross(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def rigid_body_rates(mass, inertia, force_b, torque_b, g_eci, q, w, out):
    """Write d/dt of (v, q, omega) into out, the derivative of a state laid out as the rigid-body part
    of ``layout`` (every vehicle's state begins with it), given the state's q and w.

    out's r_dot must already hold the velocity.
    force_b, torque_b: total external force (lbf) and torque about the cg (ft-lbf), body axes.
    """
    rigid_body_rates_dcm(dcm(q), mass, inertia, force_b, torque_b, g_eci, q, w, out)


@njit(cache=True)
def rigid_body_rates_dcm(c, mass, inertia, force_b, torque_b, g_eci, q, w, out):
    """``rigid_body_rates`` for a caller that already holds c = C^{B/I}(q)."""
    rigid_body_core(c, mass, inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
                    inertia[1, 2], force_b[0], force_b[1], force_b[2], torque_b[0], torque_b[1], torque_b[2],
                    g_eci[0], g_eci[1], g_eci[2], q, w, out)


@njit(cache=True)
def rigid_body_core(c, mass, ixx, iyy, izz, ixy, ixz, iyz, fx, fy, fz, tx, ty, tz, gx, gy, gz, q, w, out):
    """Eq. 55-57 on scalars: writes v_dot (ECI), q_dot and omega_dot into out (see ``rigid_body_rates``).

    Every vehicle's derivative ends here (through ``rigid_body_rates`` or directly); scalars keep
    the hot path free of small temporary arrays.
    """
    v_dot, q_dot, w_dot = out[lo.X_V_ECI_FT_S], out[lo.X_Q_BI], out[lo.X_OMEGA_B_RAD_S]
    v_dot[0] = (c[0, 0] * fx + c[1, 0] * fy + c[2, 0] * fz) / mass + gx
    v_dot[1] = (c[0, 1] * fx + c[1, 1] * fy + c[2, 1] * fz) / mass + gy
    v_dot[2] = (c[0, 2] * fx + c[1, 2] * fy + c[2, 2] * fz) / mass + gz
    p, qq, r = w[0], w[1], w[2]
    q_dot[0] = 0.5 * (r * q[1] - qq * q[2] + p * q[3])
    q_dot[1] = 0.5 * (-r * q[0] + p * q[2] + qq * q[3])
    q_dot[2] = 0.5 * (qq * q[0] - p * q[1] + r * q[3])
    q_dot[3] = 0.5 * (-p * q[0] - qq * q[1] - r * q[2])
    # I omega_dot = T - omega x (I omega), solved by cofactors (I symmetric)
    hx = ixx * p + ixy * qq + ixz * r
    hy = ixy * p + iyy * qq + iyz * r
    hz = ixz * p + iyz * qq + izz * r
    bx = tx - (qq * hz - r * hy)
    by = ty - (r * hx - p * hz)
    bz = tz - (p * hy - qq * hx)
    c00 = iyy * izz - iyz * iyz
    c01 = ixz * iyz - ixy * izz
    c02 = ixy * iyz - ixz * iyy
    c11 = ixx * izz - ixz * ixz
    c12 = ixz * ixy - ixx * iyz
    c22 = ixx * iyy - ixy * ixy
    det = ixx * c00 + ixy * c01 + ixz * c02
    w_dot[0] = (c00 * bx + c01 * by + c02 * bz) / det
    w_dot[1] = (c01 * bx + c11 * by + c12 * bz) / det
    w_dot[2] = (c02 * bx + c12 * by + c22 * bz) / det
