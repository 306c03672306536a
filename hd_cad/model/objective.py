"""The population-vectorised objective (T or the deviation) of the optimisers and the metrics.

Only profiles 2 and 5 are solved: for each design of a population (rows of X, shape (P, 6),
columns in :data:`hd_cad.design.VARIABLES` order) the meshing function on the (phi, s) grid is
one batched matrix product; the last sign change of each convex-arc sample and the first of
each concave-arc sample bracket the roots, which a few Newton steps refine. The extremes of
each branch in x2 that set the common domain's edges are solved exactly
(:mod:`hd_cad.model.branch`), and the fits integrate along the branches on that domain
(:mod:`hd_cad.model.fit`). Designs that are not a tooth, or whose branches do not overlap,
get a penalty instead of an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hd_cad.design import Design
from hd_cad.model.branch import (CUSP, FOLD, FOLD_FD_STEP_RAD, PHI_END, TURN, Flank, slice_poses,
                                 branch_state, flank, fold_guess, profile_arcs, refine)
from hd_cad.model.fit import (BranchEnds, T_from_fits, domain_nodes, legendre_basis,
                              longest_run, mean_normal_distance, weighted_fits)
from hd_cad.model.kinematics import flank_matrix, pose_matrix, poses
from hd_cad.model.profile import derive, feasible_mask, violations
from hd_cad.model.wave import make_wave_generator

#: Objective value of a design with no usable T: larger than any real T (mm).
PENALTY_MM = 100.0

#: Status codes of :class:`FastEvaluation`.
OK, NOT_A_TOOTH, NO_COMMON_DOMAIN, BELOW_MIN_OVERLAP = 0, 1, 2, 3


@dataclass(frozen=True)
class FastEvaluation:
    """Per-design results of a population, each of shape (P,).

    ``objective`` is T or the deviation (mm) where ``status == OK`` and a penalty of at
    least :data:`PENALTY_MM` otherwise; ``T, T_ave`` are NaN where they do not exist;
    ``overlap_mm`` the common x2 domain [``x_lo_mm``, ``x_hi_mm``] length of profiles 2 and
    5; ``dual_gap_mm`` the longest stretch of it where the two lie within the design's gap
    tolerance and ``deviation_mm`` their mean normal distance on it (both polynomial-free,
    NaN unless asked for); ``n_fit_2, n_fit_5`` the nodes each fit used.
    """

    objective: np.ndarray
    T: np.ndarray
    T_ave: np.ndarray
    overlap_mm: np.ndarray
    dual_gap_mm: np.ndarray
    status: np.ndarray
    deviation_mm: np.ndarray
    x_lo_mm: np.ndarray
    x_hi_mm: np.ndarray
    n_fit_2: np.ndarray
    n_fit_5: np.ndarray


class FastObjective:
    """Callable objective(X) for a design's gear, wave generator and objective settings.

    Picklable, so it can be sent to worker processes. ``n_phi`` scan angles over
    [-pi/2, pi/2] and ``n_samples`` flank points per arc (default: the design's
    ``fast_samples_per_segment``); ``newton_steps`` refinements of each root (the last one
    moves the point to first order). The objective is T or the deviation
    (``design.objective.kind``).
    """

    def __init__(self, design: Design, n_phi: int = 181, n_samples: int | None = None,
                 newton_steps: int = 2, min_overlap_mm: float | None = None):
        if newton_steps < 2:
            raise ValueError(f"newton_steps must be at least 2, got {newton_steps}")
        self.gear = design.gear
        self.wave = make_wave_generator(design.gear, design.wave_generator)
        self.K_definition = design.tooth.K_definition
        self.radial_shift_mm = design.tooth.radial_shift_mm
        self.kind = design.objective.kind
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

    def __call__(self, X) -> np.ndarray:
        """Penalised objective (mm) for X of shape (P, 6) → (P,), or (6,) → float."""
        X = np.asarray(X, dtype=float)
        out = self.evaluate(np.atleast_2d(X)).objective
        return float(out[0]) if X.ndim == 1 else out

    def _scan(self, S: np.ndarray, is2: np.ndarray, block: int = 1024):
        """Bracket each column's root: profile 2 columns (``is2``) the last sign change of f
        over the scan, profile 5 columns the first. ``S`` is the (3, M) flank matrix.

        Returns the bracket index k of [grid[k], grid[k+1]], f at both ends, the other end
        root's bracket index and f at its ends (for folds), and whether the column has its
        root (profile 2 needs two roots: a single root is branch 1), all (M,). Done in
        blocks of columns, each scanned along a contiguous row, so that f stays in cache.
        """
        M = S.shape[1]
        last = self.grid.size - 2
        out = [np.empty(M, dtype=np.intp), np.empty(M), np.empty(M), np.empty(M, dtype=np.intp),
               np.empty(M), np.empty(M), np.empty(M, dtype=bool)]
        PhiT = np.ascontiguousarray(self.Phi.T)
        for a in range(0, M, block):
            b = min(M, a + block)
            F = S[:, a:b].T @ PhiT                                   # (block, n_phi)
            pos = F >= 0.0
            change = pos[:, 1:] != pos[:, :-1]
            k_first = np.argmax(change, axis=1)
            k_last = last - np.argmax(change[:, ::-1], axis=1)
            j = np.arange(b - a)
            w2 = is2[a:b]
            k = np.where(w2, k_last, k_first)
            other = np.where(w2, k_first, k_last)
            found = change[j, k_first] & (~w2 | (k_first != k_last))
            for arr, v in zip(out, (k, F[j, k], F[j, k + 1], other, F[j, other],
                                    F[j, other + 1], found)):
                arr[a:b] = v
        return tuple(out)

    def samples(self, X: np.ndarray) -> "BranchSamples":
        """Profiles 2 and 5 of a population X (P, 6), solved on the flank samples, with
        their exact extremes in x2 (see :class:`BranchSamples`)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        P, n = X.shape[0], self.n
        g = derive(self.gear, X[:, 0:1], X[:, 1:2], np.radians(X[:, 2:3]), X[:, 3:4],
                   X[:, 4:5], X[:, 5:6], self.K_definition, self.radial_shift_mm)
        tooth_ok = np.ravel(feasible_mask(g))
        arcs = profile_arcs(g)                                     # rows: P of AB, P of CD
        R = 2 * P
        sigma = arcs.L * self.u                                    # (R, n) mm
        fl = flank(arcs, sigma)
        flat = Flank(*(np.ravel(v) for v in (fl.x, fl.y, fl.tx, fl.ty, fl.tpx, fl.tpy)))
        is2 = np.repeat(np.arange(R) < P, n)
        k, f_lo, f_hi, ko, fo_lo, fo_hi, found = self._scan(
            flank_matrix(flat.x, flat.y, flat.tx, flat.ty), is2)
        found &= np.repeat(np.concatenate([tooth_ok, tooth_ok]), n)
        lo, hi = self.grid[k], self.grid[k + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            phi = np.where(found, lo - f_lo * (hi - lo) / (f_hi - f_lo), 0.0)
            other = self.grid[ko] - fo_lo * (self.grid[ko + 1] - self.grid[ko]) / (fo_hi - fo_lo)
            st = None
            for _ in range(self.newton_steps - 1):
                st = branch_state(poses(self.gear, self.wave, phi), flat)
                step = st.f / st.f_phi
                new = np.clip(phi - np.where(np.isfinite(step), step, 0.0), lo, hi)
                st = _moved(st, new - phi)
                phi = new
        valid = found.reshape(R, n)
        cand = _candidates(st, phi, other, sigma, valid, self.grid, P)
        # the last Newton step of every sample and the first step of every candidate share
        # one evaluation of the poses
        h = FOLD_FD_STEP_RAD
        cphi = cand.phi0
        pz = poses(self.gear, self.wave, np.concatenate([phi, cphi, cphi + h, cphi - h]))
        M, K = phi.size, cphi.size
        p_s = slice_poses(pz, slice(0, M))
        first = tuple(slice_poses(pz, slice(M + j * K, M + (j + 1) * K)) for j in range(3))
        with np.errstate(divide="ignore", invalid="ignore"):
            st = branch_state(p_s, flat)
            step = st.f / st.f_phi
            new = np.clip(phi - np.where(np.isfinite(step), step, 0.0), lo, hi)
            st = _moved(st, new - phi)
        ref = refine(self.gear, self.wave, arcs.take(cand.row), cand.kind, cand.sigma0,
                     cphi, cand.phi_end, first=first, tol=NEWTON_TOL, sigma_lo=cand.lo,
                     sigma_hi=cand.hi)
        return _assemble(st, new, sigma, valid, cand, ref, tooth_ok, P)

    def _fit(self, X: np.ndarray):
        """Samples, exact common domain (lo, hi, and where it exists), quadrature nodes and
        the Legendre coefficients of both fits (rows: profile 2 of each design, then 5)."""
        P = X.shape[0]
        b = self.samples(X)
        lo = np.maximum(b.x_min[:P], b.x_min[P:])
        hi = np.minimum(b.x_max[:P], b.x_max[P:])
        meet = b.tooth_ok & (hi > lo)
        lo_r, hi_r = np.concatenate([lo, lo]), np.concatenate([hi, hi])
        lo_r, hi_r = np.where(np.isfinite(lo_r), lo_r, 0.0), np.where(np.isfinite(hi_r), hi_r, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            nodes = domain_nodes(b.sigma, b.x2, b.y2, b.x2_s, b.y2_s, b.valid, lo_r, hi_r,
                                 b.phi, b.phi_s, ends=b.ends)
        coef, good = weighted_fits(*nodes, lo_r, hi_r, self.degree)
        return b, lo, hi, meet, nodes, coef, good

    def difference(self, x) -> tuple[np.ndarray, np.ndarray]:
        """F = P1 - P2 of one design (x of shape (6,)) at the n evenly spaced x_i of the
        exact common domain: ``(x_i, F_i)`` in mm, each (n_points,); T = ||F||. Raises
        ValueError where T is undefined."""
        X = np.atleast_2d(np.asarray(x, dtype=float))
        b, lo, hi, meet, _, coef, good = self._fit(X)
        if not (meet[0] and good.all()):
            raise ValueError("T is undefined for this design (no common domain)")
        basis = legendre_basis(np.linspace(-1.0, 1.0, self.n_points), self.degree)
        return np.linspace(lo[0], hi[0], self.n_points), basis @ (coef[0] - coef[1])

    def evaluate(self, X: np.ndarray, with_dual_gap: bool = False,
                 with_deviation: bool | None = None) -> FastEvaluation:
        """Everything the optimisers need about a population X of shape (P, 6).

        The deviation is computed when the objective is the deviation or when asked for.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        P = X.shape[0]
        b, lo, hi, meet, (xn, yn, wn), coef, good = self._fit(X)
        tooth_ok = b.tooth_ok
        overlap = np.where(meet, hi - lo, 0.0)
        T, T_ave = T_from_fits(coef[:P], coef[P:], self.n_points)
        ok = meet & good[:P] & good[P:]
        T = np.where(ok, T, np.nan)
        T_ave = np.where(ok, T_ave, np.nan)
        status = np.full(P, OK)
        status[~ok] = NO_COMMON_DOMAIN
        status[~tooth_ok] = NOT_A_TOOTH
        below = ok & (overlap < self.min_overlap_mm)
        status[below] = BELOW_MIN_OVERLAP
        want_dev = self.kind == "deviation" if with_deviation is None else with_deviation
        deviation = np.full(P, np.nan)
        if want_dev or self.kind == "deviation":
            for i in np.flatnonzero(ok):
                d2 = mean_normal_distance(xn[i], yn[i], wn[i], b.x2[P + i], b.y2[P + i],
                                          b.valid[P + i])
                d5 = mean_normal_distance(xn[P + i], yn[P + i], wn[P + i], b.x2[i], b.y2[i],
                                          b.valid[i])
                w2, w5 = wn[i].sum(), wn[P + i].sum()
                deviation[i] = (w2 * d2 + w5 * d5) / (w2 + w5)
        value = deviation if self.kind == "deviation" else T
        objective = np.where(status == OK, value, PENALTY_MM)
        objective = np.where(np.isfinite(objective), objective, PENALTY_MM)
        if (~tooth_ok).any():
            X_bad = X[~tooth_ok]
            g = derive(self.gear, X_bad[:, 0:1], X_bad[:, 1:2], np.radians(X_bad[:, 2:3]),
                       X_bad[:, 3:4], X_bad[:, 4:5], X_bad[:, 5:6], self.K_definition,
                       self.radial_shift_mm)
            short = sum(np.ravel(np.maximum(-np.nan_to_num(mg, nan=-1.0), 0.0))
                        for mg in violations(g).values())
            objective[~tooth_ok] = 2.0 * PENALTY_MM + short
        objective = np.where(below, PENALTY_MM + (self.min_overlap_mm - overlap), objective)
        dual = np.full(P, np.nan)
        if with_dual_gap:
            for i in np.flatnonzero(ok):
                va, vb = b.valid[i], b.valid[P + i]
                dual[i] = _dual_gap_length(b.x2[i][va], b.y2[i][va], b.x2[P + i][vb],
                                           b.y2[P + i][vb], lo[i], hi[i], self.gap_tolerance_mm)
        n_fit = (wn > 0).sum(1)
        return FastEvaluation(objective=objective, T=T, T_ave=T_ave, overlap_mm=overlap,
                              dual_gap_mm=dual, status=status, deviation_mm=deviation,
                              x_lo_mm=np.where(meet, lo, np.nan),
                              x_hi_mm=np.where(meet, hi, np.nan),
                              n_fit_2=n_fit[:P], n_fit_5=n_fit[P:])


#: A candidate's Newton step below this (mm, rad) leaves an error of its square.
NEWTON_TOL = 1e-7

#: A refined extreme can lie at most this many times the last sample step beyond the sample.
BOUND_STEPS = 8.0


@dataclass(frozen=True)
class BranchSamples:
    """Profiles 2 and 5 of a population on the flank samples: rows 0..P-1 profile 2,
    P..2P-1 profile 5; arrays (2P, n) unless stated.

    ``sigma`` arc length along the arc (mm), ``phi`` the root (rad), ``x2, y2`` the point,
    ``x2_s, y2_s`` its derivative along the branch per mm of s, ``valid`` where the branch
    has its root. ``x_min, x_max`` (2P,) the branch's extremes in x2, exact (solved
    turning points and ends where they matter, samples at the arc ends); ``ends`` the solved
    branch ends; ``phi_s`` d phi / ds at the samples. ``tooth_ok`` (P,).
    """

    sigma: np.ndarray
    phi: np.ndarray
    x2: np.ndarray
    y2: np.ndarray
    x2_s: np.ndarray
    y2_s: np.ndarray
    valid: np.ndarray
    x_min: np.ndarray
    x_max: np.ndarray
    ends: BranchEnds
    tooth_ok: np.ndarray
    phi_s: np.ndarray


@dataclass(frozen=True)
class _Candidates:
    row: np.ndarray        # (K,) branch row
    which: np.ndarray      # (K,) 0 min, 1 max, -1 an end that is no extreme
    end: np.ndarray        # (K,) -1 not an end, 0 run start, 1 run end
    kind: np.ndarray
    sigma0: np.ndarray
    phi0: np.ndarray
    phi_end: np.ndarray
    lo: np.ndarray         # (K,) where a solution may lie along the arc (mm)
    hi: np.ndarray


def _moved(st, dphi):
    """``st`` with its point moved by ``dphi`` along phi to first order (x2_s etc. kept)."""
    return replace(st, x2=st.x2 + st.x2_phi * dphi, y2=st.y2 + st.y2_phi * dphi)


def _candidates(st, phi, other, sigma, valid, grid, P) -> _Candidates:
    """The extremes in x2 of each branch that must be solved, with starting guesses.

    ``st`` holds the (approximate) branch state of the samples, flat (R n,). An extreme at
    an arc end is a sample, exact already; one between valid samples is a turning point
    (TURN), one at the end of a run of valid samples a fold (FOLD) or, next to the ends of
    the scan range, the phi limit (PHI_END). Only extremes that can set the common domain's
    edges are solved: one far below (above) the other branch's minimum (maximum) cannot.
    """
    R, n = valid.shape
    x = st.x2.reshape(R, n)
    xs = st.x2_s.reshape(R, n)
    ph = phi.reshape(R, n)
    phs = st.phi_s.reshape(R, n)
    oth = other.reshape(R, n)
    rows = np.arange(R)
    has = valid.any(1)
    out = {k: [] for k in ("row", "which", "end", "kind", "sigma0", "phi0", "phi_end", "lo",
                           "hi")}
    ext = {}
    for which, arg, big in ((0, np.argmin, np.inf), (1, np.argmax, -np.inf)):
        i = arg(np.where(valid, x, big), axis=1)
        xi = x[rows, i]
        left = (i > 0) & valid[rows, np.maximum(i - 1, 0)]
        right = (i < n - 1) & valid[rows, np.minimum(i + 1, n - 1)]
        step = np.maximum(np.where(left, np.abs(x[rows, np.maximum(i - 1, 0)] - xi), 0.0),
                          np.where(right, np.abs(x[rows, np.minimum(i + 1, n - 1)] - xi), 0.0))
        # a sample at an arc end is the extreme unless the branch heads further that way
        xs_i = xs[rows, i] * (1.0 if which == 0 else -1.0)
        exact = ((i == 0) & (xs_i >= 0)) | ((i == n - 1) & (xs_i <= 0))
        bound = np.where(exact, 0.0, BOUND_STEPS * step)
        ext[which] = (i, xi, left, right, exact, bound)
    def add(**kw):
        for key, v in kw.items():
            out[key].append(v)

    def end_guess(r, k, nb):
        """Start of the search for the branch end next to sample k (nb: the sample further
        in): the phi limit when the root is next to it, else a fold."""
        if grid[-1] - abs(ph[r, k]) < 2.0 * (grid[1] - grid[0]):
            pe = math.copysign(grid[-1], ph[r, k])
            ok = np.isfinite(phs[r, k]) and phs[r, k] != 0
            return (sigma[r, k] + (pe - ph[r, k]) / phs[r, k] if ok else sigma[r, k]), pe, \
                PHI_END, pe
        s0, p0 = fold_guess(sigma[r, k], ph[r, k], oth[r, k], sigma[r, nb], ph[r, nb])
        return s0, p0, FOLD, 0.0

    ends_done = set()
    for which in (0, 1):
        i, xi, left, right, exact, bound = ext[which]
        oi = np.concatenate([np.arange(P, 2 * P), np.arange(P)])       # the other profile
        sign = 1.0 if which == 0 else -1.0
        # min: irrelevant if far below the other's lowest possible minimum (max: mirrored)
        irrelevant = sign * (xi - xi[oi]) < -bound[oi]
        need = has & valid[rows, i] & ~exact & ~irrelevant & np.isfinite(xi)
        for r in np.flatnonzero(need):
            k = int(i[r])
            at_arc_end = k == 0 or k == n - 1
            if (left[r] and right[r]) or at_arc_end:                  # turning point
                a = k - 1 if sign * xs[r, k] > 0 else k                 # the interval [a, a+1]
                a = min(max(a, 0), n - 2)
                s0, p0 = _turn_guess(sigma[r], x[r], xs[r], ph[r], phs[r], a)
                # The branch turns back in x2 where it is vertical (TURN) or at a cusp, where
                # the point stands still and the branch reverses (CUSP): both are solved,
                # and a solution counts only inside the two sample steps around it.
                for kind in (TURN, CUSP):
                    add(row=r, which=which, end=-1, kind=kind, sigma0=s0, phi0=p0,
                        phi_end=0.0, lo=sigma[r, max(a - 1, 0)], hi=sigma[r, min(a + 2, n - 1)])
            elif left[r] or right[r]:
                end = 1 if left[r] else 0                               # run end / run start
                nb = k - 1 if left[r] else k + 1
                s0, p0, kind, pe = end_guess(r, k, nb)
                add(row=r, which=which, end=end, kind=kind, sigma0=s0, phi0=p0, phi_end=pe,
                    lo=-np.inf, hi=np.inf)
                ends_done.add((r, end))
                # the branch may still turn back between the end and the next sample
                a = min(k, nb)
                s0, p0 = _turn_guess(sigma[r], x[r], xs[r], ph[r], phs[r], a)
                hh = abs(sigma[r, nb] - sigma[r, k])
                for kind in (TURN, CUSP):
                    add(row=r, which=which, end=-1, kind=kind, sigma0=s0, phi0=p0,
                        phi_end=0.0, lo=min(sigma[r, k], sigma[r, nb]) - 2 * hh,
                        hi=max(sigma[r, k], sigma[r, nb]) + 2 * hh)
    # Branch ends inside the arc that lie in (or near) the common domain close the
    # quadrature there, even where they are no extreme.
    if valid[:, 0].all() and valid[:, -1].all():            # every run spans its arc
        return _Candidates(**_arrays(out))
    lo_a = np.maximum(ext[0][1][:P], ext[0][1][P:])
    hi_a = np.minimum(ext[1][1][:P], ext[1][1][P:])
    lo_a, hi_a = np.concatenate([lo_a, lo_a]), np.concatenate([hi_a, hi_a])
    first = np.argmax(valid, axis=1)
    last = n - 1 - np.argmax(valid[:, ::-1], axis=1)
    for end, k_all, step_dir in ((0, first, 1), (1, last, -1)):
        inner = np.clip(k_all + step_dir, 0, n - 1)
        cand = has & (k_all != (0 if end == 0 else n - 1)) & valid[rows, inner]
        for r in np.flatnonzero(cand):
            if (r, end) in ends_done:
                continue
            k, nb = int(k_all[r]), int(inner[r])
            margin = BOUND_STEPS * abs(x[r, k] - x[r, nb])
            if not (lo_a[r] - margin <= x[r, k] <= hi_a[r] + margin):
                continue
            s0, p0, kind, pe = end_guess(r, k, nb)
            add(row=r, which=-1, end=end, kind=kind, sigma0=s0, phi0=p0, phi_end=pe,
                lo=-np.inf, hi=np.inf)
    return _Candidates(**_arrays(out))


def _arrays(out: dict) -> dict:
    """The candidates' lists as arrays (integer codes, float values)."""
    return {k: np.asarray(v, dtype=int if k in ("row", "which", "end", "kind") else float)
            for k, v in out.items()}


def _turn_guess(sig, x, xs, ph, phs, a):
    """Turning point of x(s) on [sig[a], sig[a+1]] from the cubic Hermite of x and phi."""
    hh = sig[a + 1] - sig[a]
    t = float(np.clip(xs[a] / (xs[a] - xs[a + 1]), 0.0, 1.0)) if xs[a] != xs[a + 1] else 0.5
    for _ in range(3):                       # Newton on the cubic's derivative
        t2 = t * t
        d1 = ((6 * t2 - 6 * t) * x[a] + (3 * t2 - 4 * t + 1) * hh * xs[a]
              + (-6 * t2 + 6 * t) * x[a + 1] + (3 * t2 - 2 * t) * hh * xs[a + 1])
        d2 = ((12 * t - 6) * x[a] + (6 * t - 4) * hh * xs[a] + (-12 * t + 6) * x[a + 1]
              + (6 * t - 2) * hh * xs[a + 1])
        if d2 == 0 or not np.isfinite(d1 / d2):
            break
        t = float(np.clip(t - d1 / d2, 0.0, 1.0))
    t2, t3 = t * t, t * t * t
    p0 = ((2 * t3 - 3 * t2 + 1) * ph[a] + (t3 - 2 * t2 + t) * hh * phs[a]
          + (-2 * t3 + 3 * t2) * ph[a + 1] + (t3 - t2) * hh * phs[a + 1])
    if not np.isfinite(p0):
        p0 = ph[a] + t * (ph[a + 1] - ph[a])
    return sig[a] + t * hh, p0


def _assemble(st, phi, sigma, valid, cand: _Candidates, ref, tooth_ok, P) -> BranchSamples:
    R, n = valid.shape
    x = np.where(valid, st.x2.reshape(R, n), np.nan)
    x_min = np.where(valid.any(1), np.nanmin(np.where(valid, x, np.inf), axis=1), np.nan)
    x_max = np.where(valid.any(1), np.nanmax(np.where(valid, x, -np.inf), axis=1), np.nan)
    e = {k: np.zeros((R, 2)) for k in ("sigma", "phi", "x", "y", "x_phi", "y_phi")}
    e_use, e_fold = np.zeros((R, 2), dtype=bool), np.zeros((R, 2), dtype=bool)
    for j in range(cand.row.size):
        if not ref.ok[j]:
            continue
        r, v = cand.row[j], ref.x2[j]
        if cand.which[j] == 0 or cand.end[j] >= 0:      # an end bounds the branch too
            x_min[r] = min(x_min[r], v)
        if cand.which[j] == 1 or cand.end[j] >= 0:
            x_max[r] = max(x_max[r], v)
        if cand.end[j] >= 0:
            c = cand.end[j]
            for key, val in (("sigma", ref.sigma[j]), ("phi", ref.phi[j]), ("x", v),
                             ("y", ref.y2[j]), ("x_phi", ref.x2_phi[j]),
                             ("y_phi", ref.y2_phi[j])):
                e[key][r, c] = val
            e_use[r, c], e_fold[r, c] = True, cand.kind[j] == FOLD
    return BranchSamples(sigma=sigma, phi=phi.reshape(R, n), x2=st.x2.reshape(R, n),
                         y2=st.y2.reshape(R, n), x2_s=st.x2_s.reshape(R, n),
                         y2_s=st.y2_s.reshape(R, n), valid=valid, x_min=x_min, x_max=x_max,
                         ends=BranchEnds(**e, fold=e_fold, use=e_use), tooth_ok=tooth_ok,
                         phi_s=st.phi_s.reshape(R, n))


def _dual_gap_length(xa, ya, xb, yb, lo, hi, tol, n_dense: int = 400) -> float:
    """Length along x (mm) of the longest run where two branches are within ``tol``."""
    oa, ob = np.argsort(xa), np.argsort(xb)
    xd = np.linspace(lo, hi, n_dense)
    close = np.abs(np.interp(xd, xa[oa], ya[oa]) - np.interp(xd, xb[ob], yb[ob])) <= tol
    a, b = longest_run(close)
    return float(xd[b - 1] - xd[a]) if b > a else 0.0
