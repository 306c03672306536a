"""The swept flank: the right flank of the rigid gear's tooth space 0, before backlash
(pure numpy/scipy, no CAD kernel).

Frame 2 (docs/model.md section 3): origin on the gear axis, tooth space 0 centred on +Y2; the
rigid gear's material lies outside the toothed loop, its tooth spaces open towards the axis.
The right flank of space 0 (x2 > 0) is the boundary of the region the flexspline tooth
(with its rim, :func:`hd_cad.model.profile.outline`) sweeps over the meshing cycle
(docs/model.md sections 4 and 8), between two circles about the axis:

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

The fitted primitives, the backlash and the left flank: :mod:`hd_cad.sections.rigid_outline`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, fsolve

from hd_cad.design import Design, RigidGearSpec
from hd_cad.errors import DesignError
from hd_cad.model.conjugate import ConjugatePoints, solve
from hd_cad.sections.rigid_sweep import PHI_RANGE, SweepKinematics

CONJUGATE, TIP_PATH = "conjugate", "tip path"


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


def _polar(pts: np.ndarray):
    """Radius and polar angle measured from +Y2 towards +X2 (clockwise)."""
    return np.hypot(pts[:, 0], pts[:, 1]), np.arctan2(pts[:, 0], pts[:, 1])


def _continue_fold(kin: SweepKinematics, a: tuple[float, float], b: tuple[float, float],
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


def _real_contacts(kin: SweepKinematics, sol: ConjugatePoints):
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


def _junction(kin: SweepKinematics, s_c: float, phi_c: float, phi_guess: float):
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


def _tip_path_points(kin: SweepKinematics, phi_lo: float, phi_hi: float, spacing: float):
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
    kin = SweepKinematics(design)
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
    grid = np.linspace(*PHI_RANGE, 20001)
    A_all, _ = kin.corner(xA, yA, grid)
    rA, aA = _polar(A_all)
    above = rA >= r_top
    margin = float(c["a"][-1] - aA[above].max()) if above.any() else math.inf
    if margin < -1e-9:
        raise DesignError(f"the flexspline tip corner passes {-margin:.3g} rad beyond the "
                         "radial root wall above the highest contact point")

    # real points of the tip corner's path on the exit side, between the circles
    grid = np.linspace(0.0, PHI_RANGE[1], 1201)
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
