"""The fast, population-vectorised objective T used by the optimisers.

Only profiles 2 and 5 are solved: for each design of a population (rows of X, shape (P, 6),
columns in :data:`hd_cad.design.VARIABLES` order) the meshing function on the (phi, s) grid is
one batched matrix product; the last sign change of each convex-arc sample and the first of
each concave-arc sample bracket the roots, which a few Newton steps refine. Designs that are
not a tooth, or whose branches do not overlap, get a penalty instead of an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre

from .design import Design
from .kinematics import flank_matrix, meshing, meshing_d_phi, pose_matrix, poses, to_frame2
from .profile import derive, feasible_mask, sample_segment, violations
from .wave import make_wave_generator

#: Objective value of a design with no usable T: larger than any real T (mm).
PENALTY_MM = 100.0

#: Status codes of :class:`FastEvaluation`.
OK, NOT_A_TOOTH, NO_COMMON_DOMAIN, BELOW_MIN_OVERLAP = 0, 1, 2, 3


@dataclass(frozen=True)
class FastEvaluation:
    """Per-design results of a population, each of shape (P,).

    ``objective`` is T (mm) where ``status == OK`` and a penalty above :data:`PENALTY_MM`
    otherwise; ``T, T_ave`` are NaN where they do not exist; ``overlap_mm`` the common x2
    domain length of profiles 2 and 5; ``dual_gap_mm`` the longest stretch of it where the
    two lie within the design's gap tolerance (polynomial-free; only when asked for).
    """

    objective: np.ndarray
    T: np.ndarray
    T_ave: np.ndarray
    overlap_mm: np.ndarray
    dual_gap_mm: np.ndarray
    status: np.ndarray


class FastObjective:
    """Callable T(X) for a design's gear, wave generator and objective settings.

    Picklable, so it can be sent to worker processes. ``n_phi`` scan angles over
    [-pi/2, pi/2] and ``n_samples`` flank points per arc (default: the design's
    ``fast_samples_per_segment``); ``newton_steps`` refinements of each root.
    """

    def __init__(self, design: Design, n_phi: int = 181, n_samples: int | None = None,
                 newton_steps: int = 2, min_overlap_mm: float | None = None):
        self.gear = design.gear
        self.wave = make_wave_generator(design.gear, design.wave_generator)
        self.K_definition = design.tooth.K_definition
        self.degree = design.objective.degree
        self.n_points = design.objective.n_points
        self.gap_tolerance_mm = design.objective.gap_tolerance_mm
        self.min_overlap_mm = (design.optimizer.min_overlap_mm if min_overlap_mm is None
                               else min_overlap_mm)
        self.n = n_samples or design.objective.fast_samples_per_segment
        self.u = np.linspace(0.0, 1.0, self.n)
        self.newton_steps = newton_steps
        self.grid = np.linspace(-math.pi / 2.0, math.pi / 2.0, n_phi)
        self.Phi = pose_matrix(poses(self.gear, self.wave, self.grid))          # (n_phi, 3)
        t_eval = np.linspace(-1.0, 1.0, self.n_points)
        self.V_eval = legendre.legvander(t_eval, self.degree)                    # (n_points, d+1)

    def __call__(self, X) -> np.ndarray:
        """Penalised T (mm) for X of shape (P, 6) → (P,), or (6,) → float."""
        X = np.asarray(X, dtype=float)
        out = self.evaluate(np.atleast_2d(X)).objective
        return float(out[0]) if X.ndim == 1 else out

    def branches(self, X: np.ndarray):
        """Profiles 2 and 5 of a population: ``x2, y2, valid`` each (P, 2n), AB then CD;
        with the population's geometry and its (P,) not-a-tooth mask."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        g = derive(self.gear, X[:, 0:1], X[:, 1:2], np.radians(X[:, 2:3]), X[:, 3:4],
                   X[:, 4:5], X[:, 5:6], self.K_definition)
        ab = sample_segment(g, "AB", self.u)
        cd = sample_segment(g, "CD", self.u)
        x1, y1 = np.hstack([ab.x, cd.x]), np.hstack([ab.y, cd.y])
        tx, ty = np.hstack([ab.tx, cd.tx]), np.hstack([ab.ty, cd.ty])
        P, m = x1.shape
        F = self.Phi @ flank_matrix(x1, y1, tx, ty)                              # (n_phi, P*2n)
        pos = F >= 0.0
        change = pos[1:] != pos[:-1]
        found = change.any(axis=0)
        first = np.argmax(change, axis=0)
        last = change.shape[0] - 1 - np.argmax(change[::-1], axis=0)
        is_ab = np.tile(np.arange(m) < self.n, P)
        k = np.where(is_ab, last, first)
        cols = np.arange(k.size)
        lo, hi = self.grid[k].reshape(P, m), self.grid[k + 1].reshape(P, m)
        f_lo, f_hi = F[k, cols].reshape(P, m), F[k + 1, cols].reshape(P, m)
        found = found.reshape(P, m)
        with np.errstate(divide="ignore", invalid="ignore"):
            phi = np.where(found, lo - f_lo * (hi - lo) / (f_hi - f_lo), 0.0)
            # The points are placed with the poses of the last Newton iterate: the final step
            # is below 1e-9 rad there, which moves a point by under 1e-9 mm.
            for _ in range(self.newton_steps):
                p = poses(self.gear, self.wave, phi)
                step = meshing(p, x1, y1, tx, ty) / meshing_d_phi(p, x1, y1, tx, ty)
                phi = np.clip(phi - np.where(np.isfinite(step), step, 0.0), lo, hi)
        x2, y2 = to_frame2(p, x1, y1)
        tooth_ok = np.ravel(feasible_mask(g))
        valid = found & tooth_ok[:, None]
        return x2, y2, valid, g, tooth_ok

    def evaluate(self, X: np.ndarray, with_dual_gap: bool = False) -> FastEvaluation:
        """Everything the optimisers need about a population X of shape (P, 6)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        P, n, d = X.shape[0], self.n, self.degree
        x2, y2, valid, g, tooth_ok = self.branches(X)
        xa, ya, va = x2[:, :n], y2[:, :n], valid[:, :n]
        xb, yb, vb = x2[:, n:], y2[:, n:], valid[:, n:]
        with np.errstate(invalid="ignore"):
            lo = np.maximum(np.where(va, xa, np.inf).min(1), np.where(vb, xb, np.inf).min(1))
            hi = np.minimum(np.where(va, xa, -np.inf).max(1), np.where(vb, xb, -np.inf).max(1))
        meet = hi > lo
        overlap = np.where(meet, hi - lo, 0.0)
        span = np.where(meet, hi - lo, 1.0)
        mid = np.where(meet, 0.5 * (np.where(meet, hi, 0.0) + np.where(meet, lo, 0.0)), 0.0)
        count = valid.sum(1)
        y_ref = np.where(valid, y2, 0.0).sum(1) / np.maximum(count, 1)       # offset for the fits

        def fit(x, y, v):
            t = (x - mid[:, None]) * (2.0 / span[:, None])
            w = (v & (t >= -1.0 - 1e-12) & (t <= 1.0 + 1e-12)).astype(float)
            V = legendre.legvander(np.where(w > 0, t, 0.0), d)                 # (P, n, d+1)
            A = np.einsum("pni,pnj->pij", V * w[..., None], V)
            b = np.einsum("pni,pn->pi", V * w[..., None], np.where(w > 0, y - y_ref[:, None], 0.0))
            count = w.sum(1)
            good = count >= d + 1
            A[~good] = np.eye(d + 1)
            b[~good] = 0.0
            return np.linalg.solve(A, b[..., None])[..., 0], good

        c1, good1 = fit(xa, ya, va)
        c2, good2 = fit(xb, yb, vb)
        Fi = (c1 - c2) @ self.V_eval.T                                            # (P, n_points)
        ok = tooth_ok & meet & good1 & good2
        T = np.where(ok, np.linalg.norm(Fi, axis=1), np.nan)
        T_ave = np.where(ok, np.abs(Fi).mean(1), np.nan)
        status = np.full(P, OK)
        status[~ok] = NO_COMMON_DOMAIN
        status[~tooth_ok] = NOT_A_TOOTH
        below = ok & (overlap < self.min_overlap_mm)
        status[below] = BELOW_MIN_OVERLAP
        objective = np.where(status == OK, T, PENALTY_MM)
        if (~tooth_ok).any():
            margins = violations(g)
            short = sum(np.ravel(np.maximum(-np.nan_to_num(m, nan=-1.0), 0.0)) for m in margins.values())
            objective = np.where(status == NOT_A_TOOTH, 2.0 * PENALTY_MM + short, objective)
        objective = np.where(below, PENALTY_MM + (self.min_overlap_mm - overlap), objective)
        dual = np.full(P, np.nan)
        if with_dual_gap:
            for i in np.flatnonzero(ok):
                dual[i] = _dual_gap_length(xa[i][va[i]], ya[i][va[i]], xb[i][vb[i]],
                                           yb[i][vb[i]], lo[i], hi[i], self.gap_tolerance_mm)
        return FastEvaluation(objective=objective, T=T, T_ave=T_ave, overlap_mm=overlap,
                              dual_gap_mm=dual, status=status)


def _dual_gap_length(xa, ya, xb, yb, lo, hi, tol, n_dense: int = 400) -> float:
    """Length along x (mm) of the longest run where two branches are within ``tol``."""
    oa, ob = np.argsort(xa), np.argsort(xb)
    xd = np.linspace(lo, hi, n_dense)
    close = np.abs(np.interp(xd, xa[oa], ya[oa]) - np.interp(xd, xb[ob], yb[ob])) <= tol
    if not close.any():
        return 0.0
    edges = np.diff(np.r_[0, close.astype(int), 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    j = np.argmax(stops - starts)
    return float(xd[stops[j] - 1] - xd[starts[j]])
