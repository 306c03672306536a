"""Wave generators behind one interface (docs/model.md section 3).

A wave generator maps the undeformed angular position ``phi`` (rad, from the major axis) of
a point of the neutral line to its polar radius ``rho`` (mm), tangential displacement ``nu``
(mm, along increasing phi) and the rotation ``mu`` (rad) of the tooth axis away from the
radial direction, with their first and second phi-derivatives. All keep the neutral line
inextensible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc

from hd_cad.design import WAVE_TYPES, GearData, WaveGeneratorSpec
from hd_cad.errors import DesignFileError


@dataclass(frozen=True)
class WaveState:
    """Deformation at angles ``phi``; every field has the shape of ``phi``.

    ``*_d`` and ``*_dd`` are first and second derivatives with respect to phi (per rad).
    """

    phi: np.ndarray
    rho: np.ndarray
    rho_d: np.ndarray
    rho_dd: np.ndarray
    nu: np.ndarray
    nu_d: np.ndarray
    nu_dd: np.ndarray
    mu: np.ndarray
    mu_d: np.ndarray
    mu_dd: np.ndarray


class WaveGenerator(Protocol):
    """What the kinematics needs from a wave generator."""

    r_m: float   # undeformed neutral-line radius, mm
    w0: float    # radial deflection on the major axis, mm

    def state(self, phi_rad: np.ndarray) -> WaveState:
        """Deformation at ``phi_rad`` (any shape)."""
        ...


@dataclass(frozen=True)
class CosineWave:
    """The paper's cam: w = w0 cos 2phi, nu = -(w0/2) sin 2phi, mu = -atan(rho'/rho)."""

    r_m: float
    w0: float

    def state(self, phi_rad: np.ndarray) -> WaveState:
        phi = np.asarray(phi_rad, dtype=float)
        w0 = self.w0
        c2, s2 = np.cos(2.0 * phi), np.sin(2.0 * phi)
        rho = self.r_m + w0 * c2
        r1 = -2.0 * w0 * s2
        r2 = -4.0 * w0 * c2
        r3 = 8.0 * w0 * s2
        q = r1 / rho
        q1 = (r2 * rho - r1 * r1) / rho**2
        q2 = (r3 * rho - r1 * r2) / rho**2 - 2.0 * q1 * q
        one_q2 = 1.0 + q * q
        return WaveState(
            phi=phi, rho=rho, rho_d=r1, rho_dd=r2,
            nu=-0.5 * w0 * s2, nu_d=-w0 * c2, nu_dd=2.0 * w0 * s2,
            mu=-np.arctan(q), mu_d=-q1 / one_q2, mu_dd=-q2 / one_q2 + 2.0 * q * q1**2 / one_q2**2,
        )


@dataclass(frozen=True)
class EllipticalWave:
    """Neutral line on an ellipse: semi-major a = r_m + w0, semi-minor b from inextensibility.

    The point at undeformed angle phi sits at arc length r_m phi from the major vertex; ``mu``
    is the angle between the ellipse's true outward normal and the radius to the point.
    """

    r_m: float
    w0: float

    @property
    def a(self) -> float:
        return self.r_m + self.w0

    @property
    def b(self) -> float:
        return _semi_minor(self.r_m, self.w0)

    def perimeter_mm(self) -> float:
        a, b = self.a, self.b
        return 4.0 * a * float(ellipe(1.0 - (b / a) ** 2))

    def eccentric_anomaly(self, phi_rad: np.ndarray) -> np.ndarray:
        """Parameter t of (a cos t, b sin t) whose arc length from the vertex is r_m phi."""
        a, b = self.a, self.b
        e2 = 1.0 - (b / a) ** 2
        target = self.r_m * np.asarray(phi_rad, dtype=float)
        full = float(ellipe(e2))
        t = np.asarray(phi_rad, dtype=float).copy()
        for _ in range(30):
            arc = a * (full - ellipeinc(math.pi / 2.0 - t, e2))
            speed = np.sqrt(a * a * np.sin(t) ** 2 + b * b * np.cos(t) ** 2)
            step = (arc - target) / speed
            t = t - step
            if np.all(np.abs(step) < 1e-15):
                break
        return t

    def state(self, phi_rad: np.ndarray) -> WaveState:
        phi = np.asarray(phi_rad, dtype=float)
        a, b, r_m = self.a, self.b, self.r_m
        t = self.eccentric_anomaly(phi)
        st, ct = np.sin(t), np.cos(t)
        speed = np.sqrt(a * a * st * st + b * b * ct * ct)          # dsigma/dt
        speed_t = (a * a - b * b) * st * ct / speed                   # d2sigma/dt2
        kappa = a * b / speed**3
        kappa_s = -3.0 * a * b * speed_t / speed**4 / speed           # dkappa/dsigma
        px, py = a * ct, b * st
        tx, ty = -a * st / speed, b * ct / speed                      # unit tangent
        nx, ny = ty, -tx                                              # outward normal
        p1x, p1y = r_m * tx, r_m * ty                                 # dP/dphi
        p2x, p2y = -r_m**2 * kappa * nx, -r_m**2 * kappa * ny         # d2P/dphi2
        rho = np.hypot(px, py)
        rho_d = (px * p1x + py * p1y) / rho
        rho_dd = (p1x**2 + p1y**2 + px * p2x + py * p2y) / rho - rho_d**2 / rho
        theta = np.arctan2(py, px)
        theta_d = (px * p1y - py * p1x) / rho**2
        theta_dd = (px * p2y - py * p2x) / rho**2 - 2.0 * theta_d * rho_d / rho
        normal_angle = np.arctan2(ny, nx)
        mu = np.angle(np.exp(1j * (normal_angle - theta)))
        # arctan2 wraps theta into (-pi, pi]; the polar angle runs on with phi, a little
        # ahead of or behind it (|nu| <= w0): theta - phi less its nearest multiple of
        # 2 pi (none for |phi| < pi), so nu does not jump by 2 pi r_m at phi = pi, 3 pi
        lag = theta - phi
        lag = lag - 2.0 * math.pi * np.rint(lag / (2.0 * math.pi))
        return WaveState(
            phi=phi, rho=rho, rho_d=rho_d, rho_dd=rho_dd,
            nu=r_m * lag, nu_d=r_m * (theta_d - 1.0), nu_dd=r_m * theta_dd,
            mu=mu, mu_d=r_m * kappa - theta_d, mu_dd=r_m**2 * kappa_s - theta_dd,
        )


def _semi_minor(r_m: float, w0: float) -> float:
    """Semi-minor axis b of the ellipse with semi-major r_m + w0 and perimeter 2 pi r_m."""
    a = r_m + w0
    if w0 == 0.0:
        return a

    def excess(b: float) -> float:
        return 4.0 * a * float(ellipe(1.0 - (b / a) ** 2)) - 2.0 * math.pi * r_m

    return brentq(excess, r_m - 2.0 * w0, a, xtol=1e-14, rtol=1e-15)


def make_wave_generator(gear: GearData, spec: WaveGeneratorSpec) -> WaveGenerator:
    """The wave generator a design asks for; w0 = k m."""
    w0 = spec.deformation_coefficient * gear.module_mm
    if spec.type == "cosine":
        return CosineWave(r_m=gear.neutral_radius_mm, w0=w0)
    if spec.type == "elliptical":
        return EllipticalWave(r_m=gear.neutral_radius_mm, w0=w0)
    raise DesignFileError(f"wave_generator.type must be one of {WAVE_TYPES}, got {spec.type!r}")
