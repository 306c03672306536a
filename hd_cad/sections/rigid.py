"""The rigid gear's transverse section (internal, z2 teeth) from the conjugate branches
(pure numpy/scipy, no CAD kernel).

Frame 2 (model.md section 3): origin on the gear axis, tooth space 0 centred on +Y2; the
rigid gear's material lies outside the toothed loop, its tooth spaces open towards the axis.
The right flank of space 0 (x2 > 0) is the boundary of the region the flexspline tooth
(with its rim, :func:`hd_cad.model.profile.outline`) sweeps over the meshing cycle
(model.md sections 4 and 8), between two circles about the axis:

* the **root circle**: the largest radius the tip land reaches over the cycle (at its
  corners A, A', near phi = 0) plus ``root_clearance_mm``;
* the **tip circle**: the largest radius the flexspline root land (the segment from D to the
  pitch edge at y1 = t/2; its end points D and (pi m / 2, t/2)) reaches over the cycle (near
  phi = 0, where the flexspline is pushed furthest out), plus ``tip_clearance_mm``.

Between them the boundary is a polar graph (its polar angle falls strictly as the radius
grows; checked) made of pieces of two kinds, ordered by radius:

* **conjugate** pieces: the real conjugate points (``ConjugatePoints.real``). Duplicates at
  segment joints are dropped; two real branches crossing within the solver's cut tolerance
  can put a point out of polar order by a few nanometres: such a point is dropped (a larger
  disorder is an error). Where neighbours on one flank segment are farther apart than
  1.5 x the median spacing (a fold of the meshing roots: the two roots of a segment merge and
  the contact runs fast along the rigid flank), points are inserted by pseudo-arclength
  continuation of the meshing equation in (s, phi) and kept if real.
* **tip path** pieces: the path of the flexspline tip corner A on the exit side (phi > 0),
  where its points are real (not covered by the tooth at any other phi). Below the lowest
  contact of the tip arc the tooth withdraws with its corner A leading; for some teeth the
  concave arc's contacts near the root D come back below that path, so the pieces can
  alternate (conjugate, tip path, conjugate).

Neighbouring pieces meet where the tip path crosses the conjugate curve (a corner) or, where
the contact is A itself (branch 1 or 2 at s = 0), tangentially. The highest contact (A on
the entry side, branch 1 at s = 0) is joined to the root circle by a radial **root wall**
(checked: the tip corner's path above it stays inside the wall).

The left flank is the mirror image (x2 -> -x2). Backlash: each flank (with its root wall)
is rotated about the gear axis by backlash / (2 R2), R2 = m z2 / 2, away from the space
centre line. That opens the space by exactly ``backlash_mm`` along the pitch circle
(by backlash r / R2 at radius r); the normal clearance at a flank point is
backlash r / (2 R2) times the sine of the angle between the flank and the radial
direction. A rotation maps arcs to arcs and B-splines to B-splines (control points), so it
is exact for both flank representations, and it keeps the root and tip radii.

Each piece is fitted on its own, as one clamped cubic B-spline (``flank="bspline"``) or as a
G1 chain of arcs and lines (``flank="biarc"``), within ``tolerance_mm`` of its
(backlash-rotated) points. A space is: the right flank from the tip circle up, the root
wall, the root arc, the mirrored left side reversed, then the tip arc to the next space; the
z2 spaces by rotation through 2 pi k / z2. The toothed loop runs counter-clockwise; the
section is the annulus between it and the outer circle (two arcs), less the mounting holes.

**Outer diameter, mounting holes, chamfer** (``[rigid_gear]``): ``mounting_holes`` axial
through holes (:class:`~hd_cad.sections.primitives.Circle`) of ``mounting_hole_diameter_mm``, evenly
spaced on the mounting circle (diameter ``mounting_circle_diameter_mm``; 0: midway between
the root circle and the outer circle), hole 0 on +Y2 (the centre line of tooth space 0), so
the section stays mirror-symmetric about Y2. Each hole keeps at least :data:`MIN_WALL_MM` to
the root circle, to the inner edge of the outer chamfer (outer radius minus ``chamfer_mm``:
a hole never cuts the chamfer, so its volume stays exact) and to its neighbours. Without an
``outer_diameter_mm`` the outer diameter is m (z2 + 10), or, if that cannot hold the holes,
the smallest whole number of millimetres that can (:func:`outer_radius_mm`; 112 mm for the
paper case, whose root circle is 101.9 mm across: m (z2 + 10) = 106 mm leaves a 2 mm wall
for 3.4 mm holes). The 45-degree chamfer on both outer circular edges is a solid feature
(:func:`hd_cad.cad.parts.rigid_gear_solid`); it removes :func:`chamfer_volume_mm3`, exactly
2 (c^2 / 2) 2 pi (R - c / 3) by Pappus, and must leave the wall :data:`MIN_WALL_MM` above
the root circle and less than half the face width.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, fsolve, minimize_scalar

from hd_cad.sections.biarc import end_tangent, fit_biarcs, fit_bspline, start_tangent
from hd_cad.model.conjugate import ConjugatePoints, cut_depth, solve
from hd_cad.design import FLANK_KINDS, Design, RigidGearSpec  # noqa: F401  (re-exported)
from hd_cad.errors import DesignError
from hd_cad.sections.primitives import Arc, BSpline, Circle, Line, Loop, Primitive, Section
from hd_cad.model.kinematics import meshing, meshing_d_phi, poses, to_frame2
from hd_cad.model.profile import SEGMENTS, ToothGeometry, sample_segment, tooth_geometry
from hd_cad.model.wave import make_wave_generator

CONJUGATE, TIP_PATH = "conjugate", "tip path"
_PHI = (-math.pi / 2.0, math.pi / 2.0)

#: Least wall (mm) a mounting hole keeps to the root circle, to the outer chamfer's inner
#: edge and to its neighbours, and the least wall the chamfer leaves above the root circle;
#: also the least distance from a hole to a sector cut line (:func:`sector_sections`).
MIN_WALL_MM = 0.5


@dataclass(frozen=True)
class FlankBoundary:
    """The right flank of space 0 in frame 2, before backlash (mm, rad, deg).

    ``pieces`` (arrays (n, 2)) from the tip circle up to the highest contact, each of kind
    ``kinds[i]`` (CONJUGATE or TIP_PATH), with unit ``tangents``; neighbouring pieces share
    their end points, where the tangent turns by ``junction_angles_deg`` (0: tangential).
    ``n_real`` real conjugate points taken from the solver, ``n_inserted`` added at folds,
    ``n_dropped`` dropped as out of polar order (within the cut tolerance);
    ``max_step_mm`` the largest spacing of neighbouring points; ``tip_path_cut_mm`` the
    largest cut depth of a tip-path point (<= the cut tolerance: the path is on the swept
    boundary; -inf without a tip path); ``root_wall_margin_rad`` how far (polar angle) the
    tip corner's path stays inside the root wall; ``r_tip_land_max_mm``,
    ``r_root_land_max_mm`` the largest radii the flexspline tip land and root land reach.
    """

    pieces: tuple[np.ndarray, ...] = field(repr=False, compare=False)
    tangents: tuple[np.ndarray, ...] = field(repr=False, compare=False)
    kinds: tuple[str, ...]
    junction_angles_deg: tuple[float, ...]
    n_real: int
    n_inserted: int
    n_dropped: int
    max_step_mm: float
    tip_path_cut_mm: float
    root_wall_margin_rad: float
    r_tip_land_max_mm: float
    r_root_land_max_mm: float
    tip_radius_mm: float
    root_radius_mm: float

    @property
    def points(self) -> np.ndarray:
        """All flank points from the tip circle up, each junction once, shape (N, 2)."""
        return np.vstack([p if i == 0 else p[1:] for i, p in enumerate(self.pieces)])


@dataclass(frozen=True)
class RigidSection:
    """The rigid gear's section and how well its flanks hold the points.

    ``section``: outer circle (two arcs) with the toothed loop as its first hole and the
    mounting holes (circles) after it;
    ``worst_deviation_mm``: largest distance of a flank point (real conjugate, inserted and
    tip-path points, after the backlash rotation) from the fitted flank;
    ``worst_conjugate_deviation_mm`` / ``worst_tip_path_deviation_mm``: the same per kind;
    ``flank_points``: the right flank's points after backlash, tip circle to the top
    (``conjugate_points`` the conjugate ones among them); ``right_flank``: its primitives
    (the pieces, then the root wall); ``space_items``: the primitives of space 0 with the tip
    arc after it (the loop is these rotated by 2 pi k / z2); ``items_per_space``: their
    counts by kind; ``backlash_rad``: the rotation of each flank, backlash / (2 R2).
    """

    section: Section
    spec: RigidGearSpec
    worst_deviation_mm: float
    worst_conjugate_deviation_mm: float
    worst_tip_path_deviation_mm: float
    n_flank_points: int
    flank_points: np.ndarray = field(repr=False, compare=False)
    conjugate_points: np.ndarray = field(repr=False, compare=False)
    right_flank: tuple[Primitive, ...] = field(repr=False, compare=False)
    space_items: tuple[Primitive, ...] = field(repr=False, compare=False)
    items_per_space: dict[str, int]
    tip_radius_mm: float
    root_radius_mm: float
    outer_radius_mm: float
    backlash_rad: float
    boundary: FlankBoundary
    #: the mounting holes (also ``section.holes[1:]``) and the radius of their circle
    mounting_holes: tuple[Circle, ...] = ()
    mounting_radius_mm: float = 0.0

    @property
    def toothed_loop(self) -> Loop:
        return self.section.holes[0]

    @property
    def chamfer_volume_mm3(self) -> float:
        """Volume the two outer chamfers remove from the prism (Pappus, exact)."""
        return pappus_chamfer_volume_mm3(self.spec.chamfer_mm, self.outer_radius_mm)


# --------------------------------------------------------------------------- flank geometry

def _flank_at(g: ToothGeometry, s: np.ndarray):
    """Flank position, unit tangent and curvature at arc lengths ``s`` (any segment)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    bounds = (0.0, float(g.l1), float(g.l2), float(g.l3))
    x, y, tx, ty, k = (np.empty_like(s) for _ in range(5))
    seg = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, 2)
    for j, name in enumerate(SEGMENTS):
        m = seg == j
        if m.any():
            u = (s[m] - bounds[j]) / (bounds[j + 1] - bounds[j])
            f = sample_segment(g, name, u)
            x[m], y[m], tx[m], ty[m] = f.x, f.y, f.tx, f.ty
            k[m] = f.dtheta_ds
    return x, y, tx, ty, k


class _Kin:
    """The design's kinematics and meshing function f(s, phi) with its derivatives."""

    def __init__(self, design: Design):
        self.gear = design.gear
        self.g = tooth_geometry(design.gear, design.tooth)
        self.wave = make_wave_generator(design.gear, design.wave_generator)
        self.cut_tol = design.objective.cut_tolerance_mm

    def f(self, s, phi):
        """Meshing function, f_s and f_phi."""
        x, y, tx, ty, k = _flank_at(self.g, s)
        p = poses(self.gear, self.wave, np.atleast_1d(np.asarray(phi, float)))
        f = meshing(p, x, y, tx, ty)
        f_phi = meshing_d_phi(p, x, y, tx, ty)
        # d/ds: t' = k (-t_y, t_x); f_s = psi' (1 + k p.n) + k (u t_x + v t_y), n = (-t_y, t_x)
        f_s = p.psi_d * (1.0 + k * (-x * ty + y * tx)) + k * (p.u * tx + p.v * ty)
        return f, f_s, f_phi

    def point(self, s, phi):
        """Frame-2 point of flank sample s at phi, and the unit tangent of the flank there."""
        x, y, tx, ty, _ = _flank_at(self.g, s)
        p = poses(self.gear, self.wave, np.atleast_1d(np.asarray(phi, float)))
        X, Y = to_frame2(p, x, y)
        c, sn = np.cos(p.psi), np.sin(p.psi)
        return np.column_stack([X, Y]), np.column_stack([c * tx + sn * ty, -sn * tx + c * ty])

    def corner(self, x1: float, y1: float, phi):
        """Path of the frame-1 point (x1, y1) in frame 2 and its phi-derivative."""
        phi = np.atleast_1d(np.asarray(phi, float))
        p = poses(self.gear, self.wave, phi)
        X, Y = to_frame2(p, x1, y1)
        c, sn = np.cos(p.psi), np.sin(p.psi)
        dX = p.psi_d * (-sn * x1 + c * y1) + p.rho_d * np.sin(p.beta) \
            + p.rho * p.beta_d * np.cos(p.beta)
        dY = p.psi_d * (-c * x1 - sn * y1) + p.rho_d * np.cos(p.beta) \
            - p.rho * p.beta_d * np.sin(p.beta)
        return np.column_stack([X, Y]), np.column_stack([dX, dY])

    def depth(self, pts: np.ndarray) -> np.ndarray:
        return cut_depth(self.gear, self.wave, self.g, pts[:, 0].copy(), pts[:, 1].copy())

    def phi_root(self, s: float, phi0: float) -> float:
        """The meshing root phi(s) near phi0 (Newton)."""
        phi = phi0
        for _ in range(50):
            f, _, f_phi = self.f(s, phi)
            step = float(f[0] / f_phi[0])
            phi -= step
            if abs(step) < 1e-15:
                break
        return phi

    def march_to_radius(self, s0: float, phi0: float, radius: float,
                        max_distance: float, step: float = 2e-4):
        """(s, phi) where the conjugate curve through the contact (s0, phi0), followed
        along s towards smaller radii, reaches ``radius`` (within ``max_distance`` of s)."""
        def rad(s, ph0):
            ph = self.phi_root(s, ph0)
            return float(np.hypot(*self.point(s, ph)[0][0])), ph
        l3 = float(self.g.l3)
        r_plus = rad(min(s0 + step, l3), phi0)[0]
        r_minus = rad(max(s0 - step, 0.0), phi0)[0]
        sign = 1.0 if r_plus < r_minus else -1.0
        s_prev, ph_prev = s0, phi0
        r_prev = rad(s0, phi0)[0]
        n = math.ceil(max_distance / step) + 1
        for _ in range(n):
            s_new = min(max(s_prev + sign * step, 0.0), l3)
            r_new, ph_new = rad(s_new, ph_prev)
            if r_new <= radius:
                s = brentq(lambda ss, ph=ph_prev: rad(ss, ph)[0] - radius, s_prev, s_new,
                           xtol=1e-15)
                return s, self.phi_root(s, ph_prev)
            if s_new in (0.0, l3) or r_new >= r_prev:
                break
            s_prev, ph_prev, r_prev = s_new, ph_new, r_new
        raise DesignError(f"the lowest contact (r = {rad(s0, phi0)[0]:.6f} mm) does not reach "
                         f"the tip circle r = {radius:.6f} mm and no tip path continues it: "
                         "the swept boundary between them is unknown")

    def max_radius(self, x1: float, y1: float) -> float:
        """Largest radius the frame-1 point (x1, y1) reaches over the meshing cycle."""
        grid = np.linspace(*_PHI, 8001)
        r = np.hypot(*self.corner(x1, y1, grid)[0].T)
        i = int(np.argmax(r))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        res = minimize_scalar(lambda ph: -float(np.hypot(*self.corner(x1, y1, ph)[0][0])),
                              bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12})
        return max(float(r[i]), -float(res.fun))


def _polar(pts: np.ndarray):
    """Radius and polar angle measured from +Y2 towards +X2 (clockwise)."""
    return np.hypot(pts[:, 0], pts[:, 1]), np.arctan2(pts[:, 0], pts[:, 1])


def _continue_fold(kin: _Kin, a: tuple[float, float], b: tuple[float, float],
                   n: int) -> np.ndarray:
    """``n`` roots (s, phi) of f between roots a and b, by pseudo-arclength continuation in
    scaled (s, phi) coordinates (robust where s(phi) turns, at a fold)."""
    sa, pa = a
    sb, pb = b
    S = max(abs(sb - sa), 1e-9)
    P = max(abs(pb - pa), 1e-12)
    d = np.array([(sb - sa) / S, (pb - pa) / P])
    nrm = np.array([-d[1], d[0]]) / math.hypot(*d)
    out = []
    for t in np.linspace(0.0, 1.0, n + 2)[1:-1]:
        lam = 0.0
        for _ in range(40):
            s = sa + t * (sb - sa) + lam * nrm[0] * S
            ph = pa + t * (pb - pa) + lam * nrm[1] * P
            f, f_s, f_phi = kin.f(s, ph)
            df = float(f_s[0] * nrm[0] * S + f_phi[0] * nrm[1] * P)
            step = float(f[0]) / df
            lam -= step
            if abs(step) < 1e-14:
                break
        out.append((sa + t * (sb - sa) + lam * nrm[0] * S,
                    pa + t * (pb - pa) + lam * nrm[1] * P))
    return np.array(out).reshape(-1, 2)


def _monotone(r: np.ndarray, a: np.ndarray, tol_mm: float) -> np.ndarray:
    """Keep-mask for points sorted by radius so that the polar angle falls strictly; a point
    out of order by more than ``tol_mm`` (arc length) is an error."""
    keep = np.ones(r.size, dtype=bool)
    last = math.inf
    for i in range(r.size):
        if a[i] < last:
            last = a[i]
            continue
        if (a[i] - last) * r[i] > tol_mm:
            raise DesignError(
                "the rigid-gear flank is not a polar graph: ordered by radius its polar angle "
                f"rises by {(a[i] - last) * r[i]:.3g} mm of arc at r = {r[i]:.6f} mm "
                "(real branches overlap or cross)")
        keep[i] = False
    return keep


def _real_contacts(kin: _Kin, sol: ConjugatePoints):
    """Real conjugate points sorted by radius (duplicates and out-of-order points dropped,
    folds filled): dict of arrays pts, s, phi, seg, r, a and the counts."""
    g = kin.g
    real = np.flatnonzero(sol.real)
    if real.size < 4:
        raise DesignError(f"the conjugate solution has {real.size} real contact points: "
                         "too few for a rigid-gear flank")
    c = {"pts": np.column_stack([sol.x2_mm[real], sol.y2_mm[real]]), "s": sol.s_mm[real],
         "phi": sol.phi_rad[real], "seg": sol.segment[real]}
    if np.any(c["pts"][:, 0] <= 0.0):
        raise DesignError("a real conjugate point of the right flank lies left of the space "
                         "centre line (x2 <= 0)")

    def order(c, mask=None):
        if mask is not None:
            c = {k: v[mask] for k, v in c.items()}
        r, a = _polar(c["pts"])
        o = np.argsort(r, kind="stable")
        c = {k: v[o] for k, v in c.items()}
        c["r"], c["a"] = r[o], a[o]
        return c

    c = order(c)
    c = order(c, np.r_[True, np.hypot(*np.diff(c["pts"], axis=0).T) > 1e-9])
    n_real = len(c["r"])
    steps = np.hypot(*np.diff(c["pts"], axis=0).T)
    med = float(np.median(steps))
    add_s, add_phi = [], []
    for i in np.flatnonzero(steps > 1.5 * med):
        if c["seg"][i] != c["seg"][i + 1]:
            continue
        k = math.ceil(steps[i] / med) - 1
        sp = _continue_fold(kin, (c["s"][i], c["phi"][i]), (c["s"][i + 1], c["phi"][i + 1]), k)
        add_s.append(sp[:, 0])
        add_phi.append(sp[:, 1])
    n_ins = 0
    if add_s:
        ns, nphi = np.concatenate(add_s), np.concatenate(add_phi)
        npts, _ = kin.point(ns, nphi)
        ok = kin.depth(npts) <= kin.cut_tol
        n_ins = int(ok.sum())
        c = {"pts": np.vstack([c["pts"], npts[ok]]), "s": np.r_[c["s"], ns[ok]],
             "phi": np.r_[c["phi"], nphi[ok]],
             "seg": np.r_[c["seg"], np.searchsorted((g.l1, g.l2), ns[ok], side="right")]}
        c = order(c)
    keep = _monotone(c["r"], c["a"], 10.0 * kin.cut_tol)
    n_drop = int((~keep).sum())
    c = order({k: c[k] for k in ("pts", "s", "phi", "seg")}, keep)
    c["tan"] = _oriented(kin.point(c["s"], c["phi"])[1], c["pts"])
    return c, n_real, n_ins, n_drop, med


def _oriented(tan: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Tangents pointed along the order of ``pts``."""
    ref = np.gradient(pts, axis=0) if len(pts) > 1 else tan
    return tan * np.where(np.sum(tan * ref, axis=1) < 0, -1.0, 1.0)[:, None]


def _runs(kind: np.ndarray) -> list[list[int]]:
    """[kind, start, stop) runs of equal values."""
    edges = np.flatnonzero(np.diff(kind)) + 1
    starts = np.r_[0, edges]
    stops = np.r_[edges, kind.size]
    return [[int(kind[a]), int(a), int(b)] for a, b in zip(starts, stops)]


def _junction(kin: _Kin, s_c: float, phi_c: float, phi_guess: float):
    """Where the tip corner's path meets the conjugate curve through contact (s_c, phi_c).

    Returns (point (2,), conjugate tangent (2,), phi on the path, turn angle in degrees)."""
    g = kin.g
    xA, yA = float(g.x_A), float(g.y_tip)
    if abs(s_c) < 1e-12:
        # the contact is A itself: the path passes through it along the flank tangent
        p, t = kin.point(s_c, phi_c)
        return p[0], t[0], float(phi_c), 0.0

    def eqs(v):
        ph = kin.phi_root(v[0], phi_c)
        return kin.point(v[0], ph)[0][0] - kin.corner(xA, yA, v[1])[0][0]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ss, pa = fsolve(eqs, [s_c, phi_guess], xtol=1e-13)
    res = float(np.hypot(*eqs((ss, pa))))
    if res > 1e-9:
        raise DesignError("the flexspline tip corner's path does not meet the conjugate flank "
                         f"near contact s = {s_c:.6f} mm, phi = {phi_c:.6f} rad "
                         f"(residual {res:.3g} mm)")
    ph = kin.phi_root(ss, phi_c)
    p, t = kin.point(ss, ph)
    dq = kin.corner(xA, yA, pa)[1][0]
    cosk = abs(float(dq @ t[0])) / float(np.linalg.norm(dq))
    return p[0], t[0], float(pa), math.degrees(math.acos(min(1.0, cosk)))


def _tip_path_points(kin: _Kin, phi_lo: float, phi_hi: float, spacing: float):
    """The tip corner's path between two angles, ordered by increasing radius (the corner
    withdraws as phi grows): points, unit tangents, phi."""
    g = kin.g
    xA, yA = float(g.x_A), float(g.y_tip)
    fine = np.linspace(phi_lo, phi_hi, 2001)
    length = float(np.sum(np.hypot(*np.diff(kin.corner(xA, yA, fine)[0], axis=0).T)))
    n = max(8, math.ceil(length / spacing) + 1)
    ph = np.linspace(phi_hi, phi_lo, n)
    pts, d = kin.corner(xA, yA, ph)
    return pts, -d / np.hypot(*d.T)[:, None], ph


def flank_boundary(design: Design, spec: RigidGearSpec | None = None,
                   points: ConjugatePoints | None = None) -> FlankBoundary:
    """The right flank of tooth space 0 in frame 2 before backlash (see the module notes).
    ``points``: a precomputed :func:`hd_cad.model.conjugate.solve` of the same design."""
    spec = spec or design.rigid_gear
    kin = _Kin(design)
    g = kin.g
    xA, yA = float(g.x_A), float(g.y_tip)
    sol = points if points is not None else solve(design)
    c, n_real, n_ins, n_drop, spacing = _real_contacts(kin, sol)

    r_tip_land = kin.max_radius(xA, yA)
    r_root_land = max(kin.max_radius(float(g.x_D), float(g.y_root)),
                      kin.max_radius(float(g.half_pitch), float(g.y_root)))
    r_root = r_tip_land + spec.root_clearance_mm
    r_tip = r_root_land + spec.tip_clearance_mm
    r_top = float(c["r"][-1])
    if r_tip >= r_top:
        raise DesignError(f"tip circle radius {r_tip:.6f} mm (flexspline root land "
                         f"{r_root_land:.6f} mm + tip clearance) is not below the highest "
                         f"contact r = {r_top:.6f} mm: no flank is left")
    # the root wall: the tip corner's path above the highest contact stays inside it
    grid = np.linspace(*_PHI, 20001)
    A_all, _ = kin.corner(xA, yA, grid)
    rA, aA = _polar(A_all)
    above = rA >= r_top
    margin = float(c["a"][-1] - aA[above].max()) if above.any() else math.inf
    if margin < -1e-9:
        raise DesignError(f"the flexspline tip corner passes {-margin:.3g} rad beyond the "
                         "radial root wall above the highest contact point")

    # real points of the tip corner's path on the exit side, between the circles
    grid = np.linspace(0.0, _PHI[1], 1201)
    A, _ = kin.corner(xA, yA, grid)
    rA, aA = _polar(A)
    cand = np.flatnonzero((A[:, 0] > 0.0) & (rA >= r_tip) & (rA < r_top - 1e-9))
    t_idx = cand[kin.depth(A[cand]) <= kin.cut_tol] if cand.size else cand

    # contacts above the tip circle, merged with the tip path by radius, split into runs
    ci = np.flatnonzero(c["r"] >= r_tip)
    kind = np.r_[np.zeros(ci.size, int), np.ones(t_idx.size, int)]
    ref = np.r_[ci, t_idx]
    rr = np.r_[c["r"][ci], rA[t_idx]]
    o = np.argsort(rr, kind="stable")
    kind, ref, rr = kind[o], ref[o], rr[o]
    runs = _runs(kind)
    # short interior runs are the two curves touching within the cut tolerance: drop them
    while True:
        short = [k for k in range(1, len(runs) - 1)
                 if runs[k][2] - runs[k][1] < 3
                 or rr[runs[k][2] - 1] - rr[runs[k][1]] < 5.0 * spacing]
        if not short:
            break
        k = short[0]
        runs[k - 1][2] = runs[k + 1][2]
        del runs[k:k + 2]
    if runs[-1][0] != 0:
        raise DesignError("the highest part of the rigid-gear flank is not a contact")

    # the junctions between runs, from the bottom up: (point, tangent, phi on the path, angle)
    junctions = []
    for lo, hi in zip(runs[:-1], runs[1:]):
        if lo[0] == 1:                        # tip path below, contacts above
            near = ref[hi[1]:min(hi[1] + 4, hi[2])]
            phi_guess = grid[ref[lo[2] - 1]]
        else:                                 # contacts below, tip path above
            near = ref[max(lo[2] - 4, lo[1]):lo[2]][::-1]
            phi_guess = grid[ref[hi[1]]]
        # the run's end contact; a contact of A itself near it is where the path leaves the
        # flank tangentially
        r_b = float(c["r"][near[0]])
        at_a = np.flatnonzero((np.abs(c["s"]) < 1e-12)
                              & (np.abs(c["r"] - r_b) < 5.0 * spacing))
        j = int(at_a[0]) if at_a.size else int(near[0])
        junctions.append(_junction(kin, float(c["s"][j]), float(c["phi"][j]), phi_guess))

    pieces, tangents, kinds, cuts = [], [], [], []
    for k, (kd, a, _) in enumerate(runs):
        below = junctions[k - 1] if k > 0 else None
        above_j = junctions[k] if k < len(junctions) else None
        if kd == 1:
            phi_hi = below[2] if below is not None else None
            if phi_hi is None:                # the bottom piece: down to the tip circle
                h = lambda ph: float(np.hypot(*kin.corner(xA, yA, ph)[0][0])) - r_tip
                i0 = ref[a]
                after = np.flatnonzero((grid > grid[i0]) & (np.hypot(*A.T) < r_tip))
                if after.size == 0:
                    raise DesignError("the flexspline tip corner never withdraws below the "
                                     "tip circle")
                phi_hi = brentq(h, grid[after[0] - 1], grid[after[0]], xtol=1e-15)
            phi_lo = above_j[2]
            pts, tan, _ = _tip_path_points(kin, phi_lo, phi_hi, spacing)
            if below is not None:
                pts[0] = below[0]
            pts[-1] = above_j[0]
            cuts.append(float(kin.depth(pts[1:-1]).max()) if len(pts) > 2 else -math.inf)
        else:
            r_lo = np.hypot(*below[0]) if below is not None else r_tip
            r_hi = np.hypot(*above_j[0]) if above_j is not None else math.inf
            sel = np.flatnonzero((c["r"] > r_lo + 1e-9) & (c["r"] < r_hi - 1e-9))
            if sel.size == 0:
                raise DesignError(f"no contact between r = {r_lo:.6f} and {r_hi:.6f} mm")
            pts, tan = c["pts"][sel], c["tan"][sel]
            if below is not None:
                p0, t0 = below[0][None], below[1][None]
            else:                             # the bottom piece: trim at the tip circle
                j = sel[0]
                # the contacts must go on below the tip circle (else the boundary between
                # the lowest one and the circle is unknown)
                if j == 0 or math.dist(c["pts"][j - 1], c["pts"][j]) > 2.0 * spacing:
                    raise DesignError(
                        f"the lowest contact (r = {c['r'][j]:.6f} mm) does not reach the tip "
                        f"circle r = {r_tip:.6f} mm and no tip path continues it: the swept "
                        "boundary between them is unknown")
                sj, pj = kin.march_to_radius(float(c["s"][j]), float(c["phi"][j]), r_tip,
                                             max_distance=0.05)
                p0, t0 = kin.point(sj, pj)
            pts, tan = np.vstack([p0, pts]), np.vstack([t0, tan])
            if above_j is not None:
                pts = np.vstack([pts, above_j[0][None]])
                tan = np.vstack([tan, above_j[1][None]])
            tan = _oriented(tan, pts)
        pieces.append(pts)
        tangents.append(tan)
        kinds.append(TIP_PATH if kd == 1 else CONJUGATE)
    tip_cut = max(cuts) if cuts else -math.inf
    if tip_cut > 10.0 * kin.cut_tol:
        raise DesignError(f"the flexspline tip corner's path is covered by the tooth by "
                         f"{tip_cut:.3g} mm: it is not the boundary of the swept region")
    allp = np.vstack([p if i == 0 else p[1:] for i, p in enumerate(pieces)])
    r_all, a_all = _polar(allp)
    if np.any(np.diff(r_all) <= 0) or not _monotone(r_all, a_all, 10.0 * kin.cut_tol).all():
        raise DesignError("the rigid-gear flank pieces do not join into one polar graph")
    steps = np.hypot(*np.diff(allp, axis=0).T)
    return FlankBoundary(
        pieces=tuple(pieces), tangents=tuple(tangents), kinds=tuple(kinds),
        junction_angles_deg=tuple(j[3] for j in junctions), n_real=n_real,
        n_inserted=n_ins, n_dropped=n_drop, max_step_mm=float(steps.max()),
        tip_path_cut_mm=tip_cut, root_wall_margin_rad=margin,
        r_tip_land_max_mm=r_tip_land, r_root_land_max_mm=r_root_land,
        tip_radius_mm=r_tip, root_radius_mm=r_root)


# --------------------------------------------------------------------------- the section

def _mirror(p: Primitive) -> Primitive:
    """Mirror x -> -x and reverse the direction of travel."""
    if isinstance(p, Line):
        return Line((-p.end[0], p.end[1]), (-p.start[0], p.start[1]))
    if isinstance(p, Arc):
        end = p.theta0 + p.sweep
        return Arc((-p.center[0], p.center[1]), p.radius, math.pi - end, p.sweep)
    k = np.asarray(p.knots)
    ctrl = [(-x, y) for x, y in reversed(p.control)]
    return BSpline(tuple(ctrl), tuple(map(float, (k[0] + k[-1] - k)[::-1])), p.degree)


def _rotate_pts(pts: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return pts @ np.array([[c, s], [-s, c]])


def _fit(pts, tan, spec: RigidGearSpec):
    """One flank piece: primitives and the worst deviation of its points."""
    if spec.flank == "bspline":
        f = fit_bspline(pts, spec.tolerance_mm, tangents=tan)
        return (f.spline,), f.worst_deviation_mm
    f = fit_biarcs(pts, tan, spec.tolerance_mm)
    return f.items, f.worst_deviation_mm


def pappus_chamfer_volume_mm3(chamfer_mm: float, outer_radius_mm: float) -> float:
    """Volume removed by 45-degree chamfers of leg ``chamfer_mm`` on both circular edges of
    a cylinder of radius ``outer_radius_mm``: each is a right triangle of area c^2 / 2
    whose centroid runs round the circle of radius R - c / 3 (Pappus), so
    2 (c^2 / 2) 2 pi (R - c / 3)."""
    c = float(chamfer_mm)
    return 2.0 * math.pi * c * c * (float(outer_radius_mm) - c / 3.0)


def _min_outer_radius(spec: RigidGearSpec, gear, r_root: float) -> float:
    """The outer radius a design without ``outer_diameter_mm`` gets: m (z2 + 10) / 2, or
    the smallest whole-millimetre diameter that holds the mounting holes with their walls
    and the chamfer."""
    r0 = gear.module_mm * (gear.z_rigid + 10) / 2.0
    if spec.mounting_holes == 0:
        return r0
    d, w, c = spec.mounting_hole_diameter_mm, MIN_WALL_MM, spec.chamfer_mm
    if spec.mounting_circle_diameter_mm > 0.0:
        need = spec.mounting_circle_diameter_mm / 2.0 + d / 2.0 + w + c
    else:   # midway: (R - r_root) / 2 >= d / 2 + w + c
        need = r_root + d + 2.0 * w + 2.0 * c
    return max(r0, math.ceil(2.0 * need - 1e-9) / 2.0)


def root_radius_mm(design: Design, spec: RigidGearSpec | None = None) -> float:
    """The rigid root circle's radius (the largest radius of the flexspline tip land over
    the meshing cycle plus ``root_clearance_mm``), without solving the conjugate."""
    spec = spec or design.rigid_gear
    kin = _Kin(design)
    return kin.max_radius(float(kin.g.x_A), float(kin.g.y_tip)) + spec.root_clearance_mm


def outer_radius_mm(design: Design, spec: RigidGearSpec | None = None,
                    root_radius: float | None = None) -> float:
    """The rigid gear's outer radius: ``outer_diameter_mm / 2``, or without it m (z2 + 10)
    / 2 enlarged to the smallest whole-millimetre diameter that holds the mounting holes
    (see the module notes). ``root_radius``: the root circle's, if known."""
    spec = spec or design.rigid_gear
    if spec.outer_diameter_mm is not None:
        return spec.outer_diameter_mm / 2.0
    if spec.mounting_holes == 0:
        return _min_outer_radius(spec, design.gear, 0.0)
    r_root = root_radius if root_radius is not None else root_radius_mm(design, spec)
    return _min_outer_radius(spec, design.gear, r_root)


def chamfer_volume_mm3(design: Design, spec: RigidGearSpec | None = None) -> float:
    """Volume the outer chamfers remove from the rigid gear's prism (exact, no kernel and
    no conjugate solve): :func:`pappus_chamfer_volume_mm3` at :func:`outer_radius_mm`."""
    spec = spec or design.rigid_gear
    if spec.chamfer_mm == 0.0:
        return 0.0
    return pappus_chamfer_volume_mm3(spec.chamfer_mm, outer_radius_mm(design, spec))


def _check_chamfer(spec: RigidGearSpec, r_root: float, r_out: float, width: float) -> None:
    c = spec.chamfer_mm
    if c == 0.0:
        return
    if r_out - c - r_root < MIN_WALL_MM:
        raise DesignError(
            f"rigid_gear.chamfer_mm = {c}: larger than the ring: it must leave at least "
            f"{MIN_WALL_MM} mm of the {r_out - r_root:.4f} mm wall between the root circle "
            f"(diameter {2 * r_root:.4f} mm) and the outside (diameter {2 * r_out:.4f} mm), "
            f"so at most {max(r_out - r_root - MIN_WALL_MM, 0.0):.4f} mm")
    if not 2.0 * c < width:
        raise DesignError(f"rigid_gear.chamfer_mm = {c}: the chamfers of both outer edges "
                         f"must together be narrower than the face width {width} mm")


def _mounting_holes(spec: RigidGearSpec, r_root: float,
                    r_out: float) -> tuple[tuple[Circle, ...], float]:
    """The mounting holes (hole 0 on +Y2) and their circle's radius, checked to fit."""
    n = spec.mounting_holes
    if n == 0:
        return (), 0.0
    d, w, c = spec.mounting_hole_diameter_mm, MIN_WALL_MM, spec.chamfer_mm
    rh = d / 2.0
    r_in = r_out - c                      # where the chamfer begins on the end faces
    explicit = spec.mounting_circle_diameter_mm > 0.0
    r_m = spec.mounting_circle_diameter_mm / 2.0 if explicit else 0.5 * (r_root + r_out)
    where = (f"the root circle (diameter {2 * r_root:.4f} mm) and the outside (diameter "
             f"{2 * r_out:.4f} mm" + (f", {c} mm chamfer)" if c else ")"))
    if explicit and not r_root < r_m < r_in:
        raise DesignError(f"rigid_gear.mounting_circle_diameter_mm = "
                         f"{spec.mounting_circle_diameter_mm}: must lie between {where}")
    inner, outer = r_m - rh - r_root, r_in - (r_m + rh)
    if min(inner, outer) < w:
        if inner >= w and r_out - (r_m + rh) >= w:     # they would fit but for the chamfer
            raise DesignError(
                f"rigid_gear.chamfer_mm = {c}: the chamfer reaches within {outer:.4f} mm of "
                f"the mounting holes (diameter {d} mm on the {2 * r_m:.4f} mm circle); at "
                f"least {w} mm is needed, so a chamfer of at most "
                f"{r_out - r_m - rh - w:.4f} mm")
        d_max = 2.0 * (min(r_m - r_root, r_in - r_m) - w)
        raise DesignError(
            f"rigid_gear.mounting_hole_diameter_mm = {d}: the holes do not fit on the "
            f"mounting circle (diameter {2 * r_m:.4f} mm) between {where}: they leave "
            f"{min(inner, outer):.4f} mm of wall where at least {w} mm is needed; holes of at "
            f"most {max(d_max, 0.0):.4f} mm fit there (or enlarge "
            "rigid_gear.outer_diameter_mm)")
    if n >= 2:
        gap = 2.0 * r_m * math.sin(math.pi / n) - d
        if gap < w:
            q = (d + w) / (2.0 * r_m)
            n_max = math.floor(math.pi / math.asin(q) + 1e-9) if q < 1.0 else 1
            raise DesignError(
                f"rigid_gear.mounting_holes = {n}: {n} holes of diameter {d} mm on the "
                f"{2 * r_m:.4f} mm circle overlap or leave {gap:.4f} mm between neighbours "
                f"where at least {w} mm is needed; at most {n_max} fit")
    holes = []
    for j in range(n):
        a = math.pi / 2.0 + 2.0 * math.pi * j / n
        holes.append(Circle((r_m * math.cos(a), r_m * math.sin(a)), rh))
    return tuple(holes), r_m


def rigid_gear_section(design: Design, spec: RigidGearSpec | None = None,
                       points: ConjugatePoints | None = None) -> RigidSection:
    """The rigid gear's transverse section for ``design`` (``points``: a precomputed
    :func:`hd_cad.model.conjugate.solve` of the same design)."""
    spec = spec or design.rigid_gear
    spec.check()
    gear = design.gear
    # the outside, the chamfer and the holes first (cheap: the root circle needs no solve)
    r_root = root_radius_mm(design, spec)
    r_out = outer_radius_mm(design, spec, r_root)
    if not r_out > r_root:
        raise DesignError(f"rigid_gear.outer_diameter_mm = {2 * r_out}: must exceed the root "
                         f"diameter {2 * r_root:.6f} mm")
    _check_chamfer(spec, r_root, r_out, gear.face_width_mm)
    holes, r_mount = _mounting_holes(spec, r_root, r_out)
    fb = flank_boundary(design, spec, points)
    z2 = gear.z_rigid
    delta = spec.backlash_mm / (2.0 * gear.rigid_pitch_radius_mm)
    # rotate the right flank by -delta (clockwise, towards +x2: away from the centre line)
    right: list[Primitive] = []
    worst = {CONJUGATE: 0.0, TIP_PATH: 0.0}
    conj = []
    for pts, tan, kind in zip(fb.pieces, fb.tangents, fb.kinds):
        p, t = _rotate_pts(pts, -delta), _rotate_pts(tan, -delta)
        items, dev = _fit(p, t, spec)
        right.extend(items)
        worst[kind] = max(worst[kind], dev)
        if kind == CONJUGATE:
            conj.append(p)
    top = np.asarray(right[-1].end)
    wall_end = top * (fb.root_radius_mm / math.hypot(*top))
    right.append(Line(tuple(map(float, top)), tuple(map(float, wall_end))))
    # polar angles (counter-clockwise from +x) of the root wall and of the lowest point
    th_root = math.atan2(wall_end[1], wall_end[0])
    bottom = right[0].start
    th_tip = math.atan2(bottom[1], bottom[0])
    pitch = 2.0 * math.pi / z2
    tip_sweep = 2.0 * th_tip + pitch - math.pi
    if not tip_sweep > 0.0:
        raise DesignError(f"the rigid tooth has no tip land: the spaces overlap on the tip "
                         f"circle r = {fb.tip_radius_mm:.6f} mm by "
                         f"{-tip_sweep * fb.tip_radius_mm:.4g} mm")
    root_arc = Arc((0.0, 0.0), fb.root_radius_mm, th_root, math.pi - 2.0 * th_root)
    left = [_mirror(p) for p in reversed(right)]
    tip_arc = Arc((0.0, 0.0), fb.tip_radius_mm, math.pi - th_tip, tip_sweep)
    one = right + [root_arc] + left + [tip_arc]
    loop_items: list[Primitive] = []
    for k in range(z2):
        loop_items.extend(p.transformed(k * pitch) for p in one)
    outer = Loop((Arc((0.0, 0.0), r_out, 0.0, math.pi),
                  Arc((0.0, 0.0), r_out, math.pi, math.pi)))
    flank_pts = _rotate_pts(fb.points, -delta)
    return RigidSection(
        section=Section(outer, (Loop(tuple(loop_items)),) + holes), spec=spec,
        worst_deviation_mm=max(worst.values()), worst_conjugate_deviation_mm=worst[CONJUGATE],
        worst_tip_path_deviation_mm=worst[TIP_PATH], n_flank_points=len(flank_pts),
        flank_points=flank_pts, conjugate_points=np.vstack(conj), right_flank=tuple(right),
        space_items=tuple(one), items_per_space=Loop(tuple(one)).counts(),
        tip_radius_mm=fb.tip_radius_mm, root_radius_mm=fb.root_radius_mm,
        outer_radius_mm=r_out,
        backlash_rad=delta, boundary=fb, mounting_holes=holes, mounting_radius_mm=r_mount)


def _cut_clears_holes(angle: float, holes: tuple[Circle, ...]) -> bool:
    """True if the radial cut at polar ``angle`` passes every hole by MIN_WALL_MM."""
    for h in holes:
        r = math.hypot(*h.center)
        da = math.remainder(math.atan2(h.center[1], h.center[0]) - angle, 2.0 * math.pi)
        if abs(da) < math.pi / 2.0 and r * abs(math.sin(da)) < h.radius + MIN_WALL_MM:
            return False
    return True


def _sector_bounds(rs: RigidSection, n_sectors: int, z2: int, cut_angle) -> list[int]:
    """The tooth indices k of the cuts (through the tip middle before space k): spread as
    evenly as possible, each moved to the nearest k whose cut clears the mounting holes."""
    ideal = [int(k) for k in np.round(np.linspace(0, z2, n_sectors + 1)).astype(int)]
    holes = rs.mounting_holes
    if not holes:
        return ideal

    def nearest(target: int, lo: int, hi: int) -> int | None:
        """The k in (lo, hi) nearest ``target`` whose cut clears the holes."""
        for step in range(z2):
            for k in ((target,) if step == 0 else (target - step, target + step)):
                if lo < k < hi and _cut_clears_holes(cut_angle(k), holes):
                    return k
        return None

    first = nearest(0, -z2 // 2 - 1, z2 // 2 + 1)
    bounds = [first] if first is not None else []
    for target in ideal[1:-1]:
        if not bounds:
            break
        k = nearest(first + target, bounds[-1], first + z2)
        if k is None:
            bounds = []
            break
        bounds.append(k)
    if not bounds:
        raise DesignError(
            f"n_sectors = {n_sectors}: the sector cuts cannot all pass the "
            f"{len(holes)} mounting holes by {MIN_WALL_MM} mm (each sector must hold its "
            "holes whole); use fewer sectors")
    return bounds + [first + z2]


def sector_sections(rs: RigidSection, n_sectors: int) -> list[Section]:
    """The ring cut into ``n_sectors`` sectors along radial lines through the middles of
    rigid tooth tips; the spaces are shared out as evenly as possible (z2 = 202 has no
    divisor near 20, so sizes may differ by one), except that a cut which would pass
    within :data:`MIN_WALL_MM` of a mounting hole moves to the nearest tooth tip clear of
    the holes: the first cut to the nearest clear tip, the others keeping their spacing from
    it where they can (for the default 12 holes and 20 sectors every cut turns back by one
    tooth, one of them by two, and the sizes stay 10 and 11). Each sector is one
    counter-clockwise loop: outer arc, radial cut in, the toothed boundary backwards,
    radial cut out, with the mounting holes it holds whole as its holes. The sectors'
    areas add up to the ring's; a solid glued from sectors imports far faster from STEP
    than one bounded by a single huge wire."""
    items = rs.space_items
    z2 = len(rs.toothed_loop.items) // len(items)
    if not 1 <= n_sectors <= z2:
        raise DesignError(f"n_sectors must be between 1 and {z2}, got {n_sectors}")
    pitch = 2.0 * math.pi / z2
    tip = items[-1]                                   # the tip arc after space 0
    half = 0.5 * tip.sweep
    first_half = Arc(tip.center, tip.radius, tip.theta0, half)
    second_half = Arc(tip.center, tip.radius, tip.theta0 + half, half)
    body = items[:-1]
    r_out = rs.outer_radius_mm

    def cut_angle(k: int) -> float:                   # polar angle of the cut before space k
        return second_half.theta0 + (k - 1) * pitch

    bounds = _sector_bounds(rs, n_sectors, z2, cut_angle)
    hole_angles = [math.atan2(h.center[1], h.center[0]) for h in rs.mounting_holes]
    placed = [0] * len(hole_angles)
    out = []
    for k0, k1 in zip(bounds[:-1], bounds[1:]):
        curve: list[Primitive] = [second_half.transformed((k0 - 1) * pitch)]
        for k in range(k0, k1):
            curve.extend(p.transformed(k * pitch) for p in body)
            curve.append((tip if k < k1 - 1 else first_half).transformed(k * pitch))
        a0 = cut_angle(k0)                            # polar angles of the cuts
        a1 = first_half.theta0 + half + (k1 - 1) * pitch
        o0 = (r_out * math.cos(a0), r_out * math.sin(a0))
        o1 = (r_out * math.cos(a1), r_out * math.sin(a1))
        loop = [Arc((0.0, 0.0), r_out, a0, a1 - a0), Line(o1, curve[-1].end)]
        loop.extend(p.reversed() for p in reversed(curve))
        loop.append(Line(curve[0].start, o0))
        mine = []
        for j, a in enumerate(hole_angles):
            if (a - a0) % (2.0 * math.pi) < a1 - a0:
                mine.append(rs.mounting_holes[j])
                placed[j] += 1
        out.append(Section(Loop(tuple(loop)), tuple(mine)))
    if any(n != 1 for n in placed):       # cannot happen: the cuts clear every hole
        raise DesignError(f"mounting holes shared out to the sectors {placed} times")
    return out


def flank_tangent_defects(rs: RigidSection) -> list[float]:
    """Sine of the tangent turn at each joint of the right flank (0 where G1)."""
    out = []
    for a, b in zip(rs.right_flank, rs.right_flank[1:]):
        ta, tb = end_tangent(a), start_tangent(b)
        out.append(float(abs(ta[0] * tb[1] - ta[1] * tb[0])))
    return out
