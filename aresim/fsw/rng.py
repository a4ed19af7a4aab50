"""Counter-based Gaussian noise: a pure function of (seed, sample index, channel).

A stateful generator would have to travel inside every node's state and be advanced in the same
order in every host; hashing the sample counter gives the same numbers in the in-process simulation,
the node set and the batched Monte Carlo with nothing to carry.
"""
import math

import numpy as np
from numba import njit, uint64

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_G = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True)
def splitmix64(z):
    z = (z + _G)
    z = (z ^ (z >> uint64(30))) * _M1
    z = (z ^ (z >> uint64(27))) * _M2
    return z ^ (z >> uint64(31))


@njit(cache=True)
def uniform(seed, k, ch):
    """A uniform number in (0, 1) from three non-negative integers."""
    z = splitmix64(uint64(seed) * uint64(0x100000001B3) ^ splitmix64(uint64(k) * uint64(64) + uint64(ch)))
    return (float(z >> uint64(11)) + 0.5) / 9007199254740992.0


@njit(cache=True)
def gauss(seed, k, ch):
    """A standard normal number (Box-Muller on two hashed uniforms)."""
    u1 = uniform(seed, k, 2 * ch)
    u2 = uniform(seed, k, 2 * ch + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
