"""Second-order Stokes wave in finite depth, in the notation of Fenton (1985), "A fifth-order
Stokes theory for steady waves", J. Waterway Port Coastal Ocean Eng. 111(2), 216-234.

With ε = kH/2, θ = k (d·x) − ω t + φ0 and z measured from the SWL (d = h the depth):

    k η = ε cos θ + ε² B22 cos 2θ
    φ   = C0 √(g/k³) [ε A11 cosh(k(z+h)) sin θ + ε² A22 cosh(2k(z+h)) sin 2θ]

    A11 = csch(kd),  A22 = 3/8 csch⁴(kd),  B22 = coth(kd) (1 + 2S) / (2 (1 − S)),
    C0 = √tanh(kd),  S = sech(2kd).

Celerity: Stokes' first definition (Eulerian mean current zero), so the lab-frame velocity is
∇φ with no uniform term and c = C0 √(g/k): second order does not change the dispersion
relation. The mass-transport (Stokes drift) is not a current and is not added.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from model.waves.base import Array, Field, StokesRangeWarning, Wave, cosh_over_sinh, sinh_over_sinh

#: Ursell number above which the theory is flagged. In shallow water the ratio of the
#: second- to the first-order amplitude (of η, and of u at the bed) is 3U/(32π²); it reaches
#: 1/4 at U = 8π²/3 ≈ 26.3, the commonly quoted Stokes-2 limit U ≈ 26.
URSELL_LIMIT = 8.0 * math.pi**2 / 3.0


def _csch_coth(b: float) -> tuple[float, float]:
    """(csch b, coth b) without overflow for large b > 0."""
    e2 = math.exp(-2.0 * b)
    den = -math.expm1(-2.0 * b)
    return 2.0 * math.exp(-b) / den, (1.0 + e2) / den


def stokes2_coefficients(kd: float) -> dict[str, float]:
    """Fenton's (1985) dimensionless A11, A22, B22, C0 for the relative depth kd [-].

    B22 is computed as coth(kd)(2 + 3 csch²kd)/4, the same expression without the
    cancellation in 1 − S at small kd.
    """
    csch, coth = _csch_coth(kd)
    return {"A11": csch,
            "A22": 0.375 * csch**4,
            "B22": 0.25 * coth * (2.0 + 3.0 * csch * csch),
            "C0": math.sqrt(math.tanh(kd))}


class Stokes2Wave(Wave):
    """Second-order Stokes wave (the theory of the paper's wave loads).

    ``check()`` adds to the breaking limit a :class:`StokesRangeWarning` when the Ursell
    number U = H L²/h³ exceeds :data:`URSELL_LIMIT` (shallow, steep waves: use cnoidal or
    stream-function theory there).
    """

    theory = "stokes2"
    has_compiled = True

    def check(self) -> None:
        super().check()
        U = self.ursell
        if U > URSELL_LIMIT:
            warnings.warn(
                f"Stokes-2 wave H = {self.height:g} m, L = {self.wavelength:.4g} m in depth "
                f"{self.depth:g} m has Ursell number H L²/h³ = {U:.3g} > {URSELL_LIMIT:.3g}: "
                f"the second-order term exceeds ~1/4 of the first (outside Stokes-2 range)",
                StokesRangeWarning, stacklevel=3)

    @property
    def ursell(self) -> float:
        """Ursell number U = H L² / h³ [-]."""
        return self.height * self.wavelength**2 / self.depth**3

    @property
    def epsilon(self) -> float:
        """Steepness ε = kH/2 [-]."""
        return 0.5 * self.k * self.height

    def coefficients(self) -> dict[str, float]:
        """Fenton's A11, A22, B22, C0 for this wave's kd (see :func:`stokes2_coefficients`)."""
        return stokes2_coefficients(self.k * self.depth)

    def kernel_constants(self) -> tuple[float, ...]:
        eps, k, om = self.epsilon, self.k, self.omega
        B22 = self.coefficients()["B22"]
        csch, coth = _csch_coth(k * self.depth)
        return (eps / k, om / k * eps, eps**2 * B22 / k, om / k * 2.0 * eps**2 * B22,
                om / k * eps, om / k * 2.0 * eps**2, 0.75 * coth * csch * csch)

    def _surface(self, theta: Array) -> tuple[Array, Array]:
        eps, k, B22 = self.epsilon, self.k, self.coefficients()["B22"]
        eta = (eps * np.cos(theta) + eps**2 * B22 * np.cos(2.0 * theta)) / k
        eta_t = self.omega / k * (eps * np.sin(theta) + 2.0 * eps**2 * B22 * np.sin(2.0 * theta))
        return eta, eta_t

    def _field(self, theta: Array, z: Array) -> Field:
        k, kh, om, eps = self.k, self.k * self.depth, self.omega, self.epsilon
        kz = k * (z + self.depth)
        # first order: A11 cosh(kζ) = cosh(kζ)/sinh(kh)
        c1, s1 = cosh_over_sinh(kz, kh), sinh_over_sinh(kz, kh)
        # second order: A22 cosh(2kζ) = [cosh(2kζ)/sinh(2kh)] · ¾ coth(kh) csch²(kh)
        csch, coth = _csch_coth(kh)
        f2 = 0.75 * coth * csch * csch
        c2, s2 = f2 * cosh_over_sinh(2.0 * kz, 2.0 * kh), f2 * sinh_over_sinh(2.0 * kz, 2.0 * kh)
        a1, a2 = om / k * eps, om / k * 2.0 * eps**2      # velocity scales of the two orders
        cs1, sn1, cs2, sn2 = np.cos(theta), np.sin(theta), np.cos(2.0 * theta), np.sin(2.0 * theta)
        u = a1 * c1 * cs1 + a2 * c2 * cs2
        w = a1 * s1 * sn1 + a2 * s2 * sn2
        u_t = om * (a1 * c1 * sn1 + 2.0 * a2 * c2 * sn2)
        w_t = -om * (a1 * s1 * cs1 + 2.0 * a2 * s2 * cs2)
        u_z = k * (a1 * s1 * cs1 + 2.0 * a2 * s2 * cs2)
        w_z = k * (a1 * c1 * sn1 + 2.0 * a2 * c2 * sn2)
        return u, w, u_t, w_t, u_z, w_z
