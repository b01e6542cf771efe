"""Airy (linear) wave in finite depth.

η = a cos θ,  u = a ω cosh(k(z+h))/sinh(kh) cos θ,  w = a ω sinh(k(z+h))/sinh(kh) sin θ,
with a = H/2 and θ = k (d·x) − ω t + φ0.
"""
from __future__ import annotations

import numpy as np

from model.waves.base import Array, Field, Wave, cosh_over_sinh, sinh_over_sinh


class AiryWave(Wave):
    """Linear wave theory, valid for small steepness (H/L << 1) in any depth."""

    theory = "airy"
    has_compiled = True

    def kernel_constants(self) -> tuple[float, ...]:
        a = 0.5 * self.height
        return a, a * self.omega, 0.0, 0.0, a * self.omega, 0.0, 0.0

    def _surface(self, theta: Array) -> tuple[Array, Array]:
        a = 0.5 * self.height
        return a * np.cos(theta), a * self.omega * np.sin(theta)

    def _field(self, theta: Array, z: Array) -> Field:
        a, w0, k, kh = 0.5 * self.height, self.omega, self.k, self.k * self.depth
        kzeta = k * (z + self.depth)
        ch, sh = cosh_over_sinh(kzeta, kh), sinh_over_sinh(kzeta, kh)
        c, s = np.cos(theta), np.sin(theta)
        aw = a * w0
        return (aw * ch * c, aw * sh * s,
                aw * w0 * ch * s, -aw * w0 * sh * c,
                aw * k * sh * c, aw * k * ch * s)
