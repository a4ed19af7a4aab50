"""Instrument-unit measurement (eq. 51-52): attitude and rate at the IU location, bending included,
and the rates of the aft-skirt rate gyros (beyond the paper, read by the blended controller only).

The IU sees the rigid attitude rotated by the local bending slope Psi eta and the rigid rate plus
Psi eta_dot. Composing the slope as a small rotation is the exact form of eq. 51: for small angles the
controller's 2 q_e of the measured quaternion equals 2 q_e + Psi eta of the paper. The aft gyros see
the rigid rate plus Psi_aft eta_dot, with the IU gyros' bias and noise level (their own draws).
"""
import numpy as np
from numba import njit

from ..models import layout as lo
from ..models.layout import N_IMU
from ..models.plant import D_ATT_N, D_BX, D_BY, D_BZ, D_GYRO_N, D_SEED
from ..models.eom import matvec
from ..models.quat import from_rotvec, normalize, qmul
from .rng import gauss


@njit(cache=True)
def sensor_sample(psi, psi_aft, d, k, x):
    """Measurement at frame k of plant state x: (q_meas_bi[4], omega_meas_b_rad_s[3],
    omega_aft_meas_b_rad_s[3]) as one array.

    psi, psi_aft: (3, 6) mode slopes at the IU and at the aft skirt; d: dispersion vector (noise
    levels, biases, seed).
    """
    slope = matvec(psi, x[lo.X_ETA])
    rate = matvec(psi, x[lo.X_ETA_DOT])
    seed = int(d[D_SEED])
    sig_a = d[D_ATT_N]
    sig_g = d[D_GYRO_N]
    if sig_a > 0.0:
        for i in range(3):
            slope[i] += sig_a * gauss(seed, k, i)
    out = np.empty(N_IMU)
    out[lo.IMU_Q_MEAS_BI] = normalize(qmul(from_rotvec(slope), x[lo.X_Q_BI]))
    bias = (d[D_BX], d[D_BY], d[D_BZ])
    omega = x[lo.X_OMEGA_B_RAD_S]
    meas = out[lo.IMU_OMEGA_MEAS_B_RAD_S]
    for i in range(3):
        meas[i] = omega[i] + rate[i] + bias[i]
        if sig_g > 0.0:
            meas[i] += sig_g * gauss(seed, k, 3 + i)
    rate_aft = matvec(psi_aft, x[lo.X_ETA_DOT])
    aft = out[lo.IMU_OMEGA_AFT_MEAS_B_RAD_S]
    for i in range(3):
        aft[i] = omega[i] + rate_aft[i] + bias[i]
        if sig_g > 0.0:
            aft[i] += sig_g * gauss(seed, k, 6 + i)
    return out
