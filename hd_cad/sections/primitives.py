"""Exact planar curves for the transverse sections of the parts (pure numpy, no CAD kernel).

A section is built from three kinds of primitive: :class:`Line`, :class:`Arc` and
:class:`BSpline` (a clamped, non-rational B-spline: the rigid-gear flanks). A :class:`Loop`
is a closed chain of primitives, each ending where the next begins; a :class:`Section` is an
outer loop with holes. The CAD layer turns these into kernel edges one to one, and the
numbers here (areas, sampled points, entity counts) are what the tests check the kernel's
solids and the exported files against. Lengths in mm, angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline as _ScipyBSpline

Point = tuple[float, float]


@dataclass(frozen=True)
class Line:
    """Segment from ``start`` to ``end``."""

    start: Point
    end: Point

    def sample(self, n: int) -> np.ndarray:
        """``n`` points from start to end, shape (n, 2)."""
        t = np.linspace(0.0, 1.0, n)[:, None]
        return (1 - t) * np.asarray(self.start) + t * np.asarray(self.end)

    def green_x_dy(self) -> float:
        """The contribution of this curve to the area integral 1/2 ∮ (x dy - y dx)."""
        (x0, y0), (x1, y1) = self.start, self.end
        return 0.5 * (x0 * y1 - x1 * y0)

    def transformed(self, angle_rad: float) -> "Line":
        return Line(_rot(self.start, angle_rad), _rot(self.end, angle_rad))

    def reversed(self) -> "Line":
        """The same segment traversed backwards."""
        return Line(self.end, self.start)


@dataclass(frozen=True)
class Arc:
    """Circular arc: centre, radius, start angle ``theta0`` and signed ``sweep`` (CCW > 0)."""

    center: Point
    radius: float
    theta0: float
    sweep: float

    def at(self, theta: float) -> Point:
        cx, cy = self.center
        return (cx + self.radius * math.cos(theta), cy + self.radius * math.sin(theta))

    @property
    def start(self) -> Point:
        return self.at(self.theta0)

    @property
    def end(self) -> Point:
        return self.at(self.theta0 + self.sweep)

    @property
    def mid(self) -> Point:
        return self.at(self.theta0 + 0.5 * self.sweep)

    def sample(self, n: int) -> np.ndarray:
        th = self.theta0 + self.sweep * np.linspace(0.0, 1.0, n)
        cx, cy = self.center
        return np.column_stack([cx + self.radius * np.cos(th), cy + self.radius * np.sin(th)])

    def green_x_dy(self) -> float:
        cx, cy = self.center
        r, a, b = self.radius, self.theta0, self.theta0 + self.sweep
        # 1/2 ∫ (x y' - y x') dθ with x = cx + r cos θ, y = cy + r sin θ
        return 0.5 * (r * r * (b - a) + cx * r * (math.sin(b) - math.sin(a))
                      - cy * r * (math.cos(b) - math.cos(a)))

    def transformed(self, angle_rad: float) -> "Arc":
        return Arc(_rot(self.center, angle_rad), self.radius, self.theta0 + angle_rad,
                   self.sweep)

    def reversed(self) -> "Arc":
        """The same arc traversed backwards."""
        return Arc(self.center, self.radius, self.theta0 + self.sweep, -self.sweep)


@dataclass(frozen=True)
class BSpline:
    """Clamped non-rational B-spline: ``control`` (n, 2) poles, full ``knots`` vector
    (n + degree + 1 values, first and last repeated degree + 1 times), ``degree``."""

    control: tuple[Point, ...]
    knots: tuple[float, ...]
    degree: int

    def _curve(self) -> _ScipyBSpline:
        return _ScipyBSpline(np.asarray(self.knots), np.asarray(self.control), self.degree)

    @property
    def start(self) -> Point:
        return tuple(map(float, self.control[0]))

    @property
    def end(self) -> Point:
        return tuple(map(float, self.control[-1]))

    def sample(self, n: int) -> np.ndarray:
        k = np.asarray(self.knots)
        return self._curve()(np.linspace(k[0], k[-1], n))

    def green_x_dy(self) -> float:
        """Exact for the polynomial pieces: Gauss-Legendre with ``degree`` + 1 nodes per span."""
        c = self._curve()
        d = c.derivative()
        k = np.unique(np.asarray(self.knots))
        u, w = np.polynomial.legendre.leggauss(self.degree + 1)
        a, b = k[:-1, None], k[1:, None]
        t = (0.5 * (b - a) * u + 0.5 * (a + b)).ravel()
        wt = (0.5 * (b - a) * w).ravel()
        p, q = c(t), d(t)
        return float(0.5 * np.sum(wt * (p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0])))

    def transformed(self, angle_rad: float) -> "BSpline":
        return BSpline(tuple(_rot(p, angle_rad) for p in self.control), self.knots,
                       self.degree)

    def reversed(self) -> "BSpline":
        """The same curve traversed backwards (poles reversed, knots mirrored)."""
        k = np.asarray(self.knots)
        return BSpline(tuple(reversed(self.control)),
                       tuple(map(float, (k[0] + k[-1] - k)[::-1])), self.degree)


Primitive = Line | Arc | BSpline


def _rot(p: Point, angle_rad: float) -> Point:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return (c * p[0] - s * p[1], s * p[0] + c * p[1])


@dataclass(frozen=True)
class Loop:
    """A closed chain of primitives (counter-clockwise for an outer boundary)."""

    items: tuple[Primitive, ...]

    def signed_area(self) -> float:
        """Area enclosed (mm^2), positive when counter-clockwise; exact for every primitive."""
        return float(sum(p.green_x_dy() for p in self.items))

    def max_gap(self) -> float:
        """Largest distance between one primitive's end and the next one's start (mm)."""
        gaps = [math.dist(a.end, b.start) for a, b in
                zip(self.items, self.items[1:] + self.items[:1])]
        return max(gaps)

    def sample(self, n_per_item: int = 16) -> np.ndarray:
        """Points along the loop, shape (N, 2), each primitive's end point dropped."""
        return np.vstack([p.sample(n_per_item)[:-1] for p in self.items])

    def counts(self) -> dict[str, int]:
        """How many primitives of each kind: {'Line': .., 'Arc': .., 'BSpline': ..}."""
        out = {"Line": 0, "Arc": 0, "BSpline": 0}
        for p in self.items:
            out[type(p).__name__] += 1
        return out

    def reversed(self) -> "Loop":
        """The same loop traversed the other way round."""
        return Loop(tuple(p.reversed() for p in reversed(self.items)))

    def rotated(self, angle_rad: float) -> "Loop":
        return Loop(tuple(p.transformed(angle_rad) for p in self.items))


@dataclass(frozen=True)
class Circle:
    """A full circle (a bore or a bolt hole), centred at ``center``."""

    center: Point
    radius: float

    def signed_area(self) -> float:
        return math.pi * self.radius**2


@dataclass(frozen=True)
class Section:
    """A planar region: the ``outer`` loop minus the ``holes`` (loops or circles)."""

    outer: Loop
    holes: tuple[Loop | Circle, ...] = ()

    def area(self) -> float:
        """Exact area (mm^2) of the region."""
        return abs(self.outer.signed_area()) - sum(abs(h.signed_area()) for h in self.holes)
