"""Points of the exact flanks for a CMM: evenly spaced in arc length, with unit normals
out of the material into the space (pure numpy/scipy).

One tooth (the flexspline's tooth 0, an internal gear's tooth space 0, centred on +Y) is
given with its index angle so a measuring program can turn it to any tooth; or every tooth,
each the first turned by its index angle k 2 pi / z (counter-clockwise). Arc lengths of
B-spline pieces are Gauss-Legendre integrals over each knot span (the integrand is smooth
there), inverted by Newton's method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from hd_cad.errors import DesignError
from hd_cad.sections.primitives import Arc, BSpline, Line, Primitive
from hd_cad.shop.gears import ShopGear, space_normals

#: Gauss-Legendre nodes per knot span (B-spline arc length).
GAUSS_NODES = 24

#: The columns of :meth:`FlankTable.rows`, with units.
COLUMNS: tuple[str, ...] = ("tooth", "flank", "index_angle_rad", "index_angle_deg",
                            "x_mm", "y_mm", "nx", "ny", "radius_mm", "s_mm", "working",
                            "item", "kind")


@dataclass(frozen=True)
class FlankTable:
    """Flank points of one gear (gear frame, mm and rad); every array has shape (n,).

    ``tooth``: the tooth index k (flexspline) or tooth-space index (internal gear);
    ``flank``: "right" (x > 0 for k = 0) or "left"; ``index_angle_rad`` / ``_deg``: k 2 pi / z,
    the turn from tooth (space) 0; ``x_mm``, ``y_mm`` the point; ``nx``, ``ny`` the unit
    normal out of the material into the space; ``radius_mm`` its radius; ``s_mm`` the arc
    length along the flank from the start of the stored flank (the flexspline's root end D,
    an internal gear's tip-circle end), the same on both flanks; ``working`` True inside the working band ``working_radii_mm``;
    ``item`` the index of the flank primitive (in :attr:`ShopGear.right_flank`) and ``kind``
    its label."""

    gear: str
    internal: bool
    tooth: np.ndarray = field(repr=False)
    flank: np.ndarray = field(repr=False)
    index_angle_rad: np.ndarray = field(repr=False)
    index_angle_deg: np.ndarray = field(repr=False)
    x_mm: np.ndarray = field(repr=False)
    y_mm: np.ndarray = field(repr=False)
    nx: np.ndarray = field(repr=False)
    ny: np.ndarray = field(repr=False)
    radius_mm: np.ndarray = field(repr=False)
    s_mm: np.ndarray = field(repr=False)
    working: np.ndarray = field(repr=False)
    item: np.ndarray = field(repr=False)
    kind: np.ndarray = field(repr=False)

    def __len__(self) -> int:
        return int(self.x_mm.size)

    @property
    def xy(self) -> np.ndarray:
        """Points, shape (n, 2) mm."""
        return np.column_stack([self.x_mm, self.y_mm])

    @property
    def normals(self) -> np.ndarray:
        """Unit normals, shape (n, 2)."""
        return np.column_stack([self.nx, self.ny])

    def columns(self) -> tuple[str, ...]:
        """Column names (with units) of :meth:`rows`."""
        return COLUMNS

    def table(self) -> tuple[tuple[str, ...], list[tuple]]:
        """(:data:`COLUMNS`, :meth:`rows`), for a CSV writer."""
        return COLUMNS, self.rows()

    def rows(self) -> list[tuple]:
        """One tuple of plain Python values per point, in :data:`COLUMNS` order."""
        cols = [getattr(self, c) for c in COLUMNS]
        return [tuple(v.item() if hasattr(v, "item") else v for v in r) for r in zip(*cols)]


# --------------------------------------------------------------------------- arc length

def _gauss(nodes: int = GAUSS_NODES) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1]."""
    return np.polynomial.legendre.leggauss(nodes)


def _bspline_length(p: BSpline, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """Arc length of ``p`` from parameter ``t0`` to ``t1`` (arrays, within one knot span)."""
    d = p._curve().derivative()
    x, w = _gauss()
    t0, t1 = np.atleast_1d(t0).astype(float), np.atleast_1d(t1).astype(float)
    t = 0.5 * (t1 - t0)[:, None] * x[None] + 0.5 * (t1 + t0)[:, None]
    speed = np.hypot(*np.moveaxis(d(t.ravel()).reshape(t.shape + (2,)), -1, 0))
    return 0.5 * (t1 - t0) * (speed @ w)


class _Param:
    """Arc length along one primitive: ``length``, ``at(s)`` -> (xy (n, 2), unit tangent
    (n, 2)) for arc lengths ``s`` in [0, length] from its start."""

    def __init__(self, p: Primitive):
        self.p = p
        if isinstance(p, Line):
            self.length = math.dist(p.start, p.end)
        elif isinstance(p, Arc):
            self.length = abs(p.radius * p.sweep)
        else:
            k = np.unique(np.asarray(p.knots))
            self.spans = k
            self.cum = np.r_[0.0, np.cumsum(_bspline_length(p, k[:-1], k[1:]))]
            self.length = float(self.cum[-1])

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        p = self.p
        if isinstance(p, Line):
            a, b = np.asarray(p.start), np.asarray(p.end)
            t = (b - a) / self.length
            return a + s[:, None] * t, np.tile(t, (s.size, 1))
        if isinstance(p, Arc):
            sg = math.copysign(1.0, p.sweep)
            th = p.theta0 + sg * s / p.radius
            cx, cy = p.center
            xy = np.column_stack([cx + p.radius * np.cos(th), cy + p.radius * np.sin(th)])
            return xy, sg * np.column_stack([-np.sin(th), np.cos(th)])
        c = p._curve()
        d = c.derivative()
        k = self.spans
        j = np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(k) - 2)
        a, b = k[j], k[j + 1]
        # start: linear in each span
        t = a + (b - a) * (s - self.cum[j]) / (self.cum[j + 1] - self.cum[j])
        for _ in range(30):
            f = self.cum[j] + _bspline_length(p, a, t) - s
            sp = np.hypot(*d(t).T)
            step = f / sp
            t = np.clip(t - step, a, b)
            if np.all(np.abs(step) < 1e-15 * (1.0 + np.abs(t))):
                break
        dv = d(t)
        return c(t), dv / np.hypot(*dv.T)[:, None]


def _band_s(params: list[_Param], radius_mm: float, r_lo: float, r_hi: float) -> float:
    """Arc length along the chain (from its start) where its radius is ``radius_mm``,
    clamped to the chain's ends."""
    if radius_mm <= r_lo:
        return 0.0
    if radius_mm >= r_hi:
        return float(sum(q.length for q in params))
    s0 = 0.0
    for q in params:
        xy, _ = q.at(np.array([0.0, q.length]))
        ra, rb = np.hypot(*xy.T)
        if ra <= radius_mm <= rb:
            def f(s):
                return float(np.hypot(*q.at(np.array([s]))[0][0])) - radius_mm
            return s0 + brentq(f, 0.0, q.length, xtol=1e-15, rtol=8.9e-16, maxiter=200)
        s0 += q.length
    raise ValueError(f"radius {radius_mm} mm not on the flank")


def flank_points(gear: ShopGear, n_per_flank: int = 41, every_tooth: bool = False,
                 whole_flank: bool = False, *,
                 key: str = "shop.inspection_points") -> FlankTable:
    """``n_per_flank`` points per flank, evenly spaced in arc length over the working band
    (``gear.working_radii_mm``) or, with ``whole_flank``, over the whole stored flank (root
    wall of an internal gear included); both flanks of tooth (space) 0, or of every tooth
    with ``every_tooth``. The flank's radius must rise along it (it does for every
    :class:`ShopGear`). A count below 2 raises DesignError naming ``key``."""
    if isinstance(n_per_flank, bool) or not isinstance(n_per_flank, (int, np.integer)) \
            or n_per_flank < 2:
        raise DesignError(f"{key} = {n_per_flank}: must be a whole number >= 2 (points "
                          "per flank)")
    n = int(n_per_flank)
    items = gear.right_flank
    params = [_Param(p) for p in items]
    ends = np.r_[0.0, np.cumsum([q.length for q in params])]
    total = float(ends[-1])
    r_lo = math.hypot(*items[0].start)
    r_hi = math.hypot(*items[-1].end)
    if whole_flank:
        s_a, s_b = 0.0, total
    else:
        lo, hi = gear.working_radii_mm
        s_a, s_b = (_band_s(params, r, r_lo, r_hi) for r in (lo, hi))
    s = np.linspace(s_a, s_b, n)
    k = np.clip(np.searchsorted(ends, s, side="right") - 1, 0, len(items) - 1)
    xy = np.empty((n, 2))
    tan = np.empty((n, 2))
    for i, q in enumerate(params):
        m = k == i
        if m.any():
            xy[m], tan[m] = q.at(s[m] - ends[i])
    nrm = space_normals(gear, tan)
    lo, hi = gear.working_radii_mm
    # left flank: mirror x -> -x (points and normals)
    mir = np.array([-1.0, 1.0])
    one_xy = np.vstack([xy, xy * mir])
    one_n = np.vstack([nrm, nrm * mir])
    one_s = np.r_[s, s]
    one_k = np.r_[k, k]
    one_f = np.array(["right"] * n + ["left"] * n)
    teeth = range(gear.teeth) if every_tooth else range(1)
    out = {c: [] for c in ("tooth", "flank", "ang", "xy", "n", "s", "k")}
    for j in teeth:
        a = j * gear.pitch_rad
        c, sn = math.cos(a), math.sin(a)
        rot = np.array([[c, -sn], [sn, c]])
        out["tooth"].append(np.full(2 * n, j))
        out["flank"].append(one_f)
        out["ang"].append(np.full(2 * n, a))
        out["xy"].append(one_xy @ rot.T)
        out["n"].append(one_n @ rot.T)
        out["s"].append(one_s)
        out["k"].append(one_k)
    P = np.vstack(out["xy"])
    N = np.vstack(out["n"])
    ang = np.concatenate(out["ang"])
    r = np.hypot(*P.T)
    kk = np.concatenate(out["k"])
    return FlankTable(
        gear=gear.name, internal=gear.internal, tooth=np.concatenate(out["tooth"]),
        flank=np.concatenate(out["flank"]), index_angle_rad=ang,
        index_angle_deg=np.degrees(ang), x_mm=P[:, 0], y_mm=P[:, 1], nx=N[:, 0],
        ny=N[:, 1], radius_mm=r, s_mm=np.concatenate(out["s"]),
        working=(r >= lo) & (r <= hi), item=kk,
        kind=np.asarray(gear.flank_kinds, dtype=object)[kk].astype(str))

