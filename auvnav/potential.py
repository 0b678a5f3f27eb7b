"""The potential function of the modeled environment (Eq. 2.5-2.6, VGRAD.m, SIGMOID.m, DSIG.m).

    V(x, y) = F(B(x, y) / lambda),   F(z) = (1 - e^-z) / (1 + e^-z) = tanh(z / 2)

V is 0 on every modeled surface, continuous, in [-1, 1]; lambda sets the width of the attractive
region. grad V = F'(B/lambda) grad B / lambda with F'(z) = 2 e^-z / (1 + e^-z)^2, written with
e^-|z| so that it never overflows (the scripts clip z to +-100 instead; the results agree to
float precision, F'(100) ~ 7e-44).
"""

from __future__ import annotations

import math

import numpy as np

from .environment import Environment


def squash(z):
    """F(z) = (1 - e^-z) / (1 + e^-z) = tanh(z/2) (SIGMOID.m)."""
    if isinstance(z, np.ndarray):
        return np.tanh(0.5 * z)
    return math.tanh(0.5 * z)


def squash_derivative(z):
    """F'(z) = 2 e^-z / (1 + e^-z)^2, even in z (DSIG.m)."""
    if isinstance(z, np.ndarray):
        e = np.exp(-np.abs(z))
    else:
        e = math.exp(-abs(z))
    return 2.0 * e / ((1.0 + e) * (1.0 + e))


class Potential:
    """V and grad V of an environment, analytic (no table)."""

    def __init__(self, environment: Environment, lam: float):
        if not (isinstance(lam, (int, float)) and math.isfinite(lam) and lam > 0.0):
            raise ValueError(f"lambda must be > 0, got {lam!r}")
        self.environment = environment
        self.lam = float(lam)

    def value(self, x, y):
        b, _, _ = self.environment.describing(x, y)
        return squash(b / self.lam)

    def value_and_gradient(self, x, y):
        """(V, dV/dx, dV/dy) at (x, y); floats or numpy arrays."""
        b, bx, by = self.environment.describing(x, y)
        z = b / self.lam
        k = squash_derivative(z) / self.lam
        return squash(z), k * bx, k * by
