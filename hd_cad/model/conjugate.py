"""Conjugate rigid-gear profile by envelope theory (docs/model.md section 4).

For each flank sample s, every root phi in [-pi/2, pi/2] of the meshing function is found by
a scan and a safeguarded Newton refinement. Roots are numbered into branches 1-6 (odd: the
smaller phi of a segment's two roots), and every conjugate point is classified as real
contact (on the boundary of the region the tooth sweeps) or inside (cut through by the tooth
at another phi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hd_cad.design import Design
from hd_cad.model.kinematics import (flank_matrix, meshing, meshing_d_phi, pose_matrix, poses,
                         to_frame1, to_frame2)
from hd_cad.model.profile import SEGMENTS, ToothGeometry, sample_segment, tooth_geometry, tooth_depth_mm
from hd_cad.model.wave import WaveGenerator, make_wave_generator

PHI_RANGE = (-math.pi / 2.0, math.pi / 2.0)


@dataclass(frozen=True)
class ConjugatePoints:
    """All conjugate points; arrays of shape (N,).

    ``branch`` 1..6 (0 for a third or later root of one s, which has no paper number),
    ``segment`` index into SEGMENTS, ``s_mm`` arc length from A, ``phi_rad`` the root,
    ``x2_mm, y2_mm`` the point in frame 2, ``real`` True for real contact,
    ``cut_depth_mm`` the deepest the tooth covers the point at any other phi,
    ``roots_per_s`` how many roots the point's flank sample has. ``flank_segment``,
    ``flank_s_mm`` and ``flank_roots`` (shape (3 n,)) give the root count of every flank
    sample, including those with no root (a part of the flank that never meshes).
    """

    branch: np.ndarray
    segment: np.ndarray
    s_mm: np.ndarray
    phi_rad: np.ndarray
    x2_mm: np.ndarray
    y2_mm: np.ndarray
    real: np.ndarray
    cut_depth_mm: np.ndarray
    roots_per_s: np.ndarray
    flank_segment: np.ndarray
    flank_s_mm: np.ndarray
    flank_roots: np.ndarray

    _PER_POINT = ("branch", "segment", "s_mm", "phi_rad", "x2_mm", "y2_mm", "real",
                  "cut_depth_mm", "roots_per_s")

    def select(self, branch: int) -> "ConjugatePoints":
        """Points of one branch, ordered by s (the flank arrays are kept whole)."""
        idx = np.flatnonzero(self.branch == branch)
        idx = idx[np.argsort(self.s_mm[idx], kind="stable")]
        return replace(self, **{f: getattr(self, f)[idx] for f in self._PER_POINT})

    def __len__(self) -> int:
        return int(self.branch.size)


def find_roots(gear, wave: WaveGenerator, x1, y1, tx, ty, n_scan: int = 1441,
               phi_range=PHI_RANGE, tol_rad: float = 1e-13, max_iter: int = 60):
    """All roots in ``phi_range`` of f(s, .) for each flank sample (arrays of shape (n,)).

    Returns ``(sample_index, phi_rad)`` arrays, one entry per root, ordered by sample then phi.
    A root is bracketed by a sign change on a uniform scan of ``n_scan`` angles, then refined
    by Newton steps on the analytic df/dphi, falling back to bisection outside the bracket.
    """
    grid = np.linspace(phi_range[0], phi_range[1], n_scan)
    pg = poses(gear, wave, grid)
    F = pose_matrix(pg) @ flank_matrix(x1, y1, tx, ty)           # (n_scan, n)
    pos = F >= 0.0
    k_phi, k_s = np.nonzero(pos[1:] != pos[:-1])
    lo, hi = grid[k_phi].copy(), grid[k_phi + 1].copy()
    f_lo = F[k_phi, k_s]
    xs, ys, txs, tys = x1[k_s], y1[k_s], tx[k_s], ty[k_s]
    phi = lo - f_lo * (hi - lo) / (F[k_phi + 1, k_s] - f_lo)      # regula falsi start
    for _ in range(max_iter):
        p = poses(gear, wave, phi)
        f = meshing(p, xs, ys, txs, tys)
        df = meshing_d_phi(p, xs, ys, txs, tys)
        same = (f >= 0.0) == (f_lo >= 0.0)
        lo = np.where(same, phi, lo)
        f_lo = np.where(same, f, f_lo)
        hi = np.where(same, hi, phi)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = phi - f / df
        bad = ~np.isfinite(newton) | (newton <= np.minimum(lo, hi)) | (newton >= np.maximum(lo, hi))
        new = np.where(bad, 0.5 * (lo + hi), newton)
        step = np.abs(new - phi)
        phi = new
        if np.all(step < tol_rad):
            break
    order = np.lexsort((phi, k_s))
    return k_s[order], phi[order]


def number_branches(sample: np.ndarray, segment_index: int, n_samples: int):
    """Branch numbers for roots ordered by (sample, phi): 2j+1 first root, 2j+2 last root.

    A sample with one root gets the odd number; third and later middle roots get 0.
    Returns ``(branch, roots_per_sample)``.
    """
    counts = np.bincount(sample, minlength=n_samples)
    if sample.size == 0:
        return np.zeros(0, dtype=int), counts[sample]
    first = np.r_[True, sample[1:] != sample[:-1]]
    last = np.r_[sample[1:] != sample[:-1], True]
    branch = np.zeros(sample.size, dtype=int)
    odd, even = 2 * segment_index + 1, 2 * segment_index + 2
    branch[first] = odd
    branch[last & ~first] = even
    return branch, counts[sample]


def cut_depth(gear, wave: WaveGenerator, g: ToothGeometry, x2, y2,
              n_phi: int = 2881) -> np.ndarray:
    """Deepest cover (mm) of frame-2 points by the tooth over the meshing cycle.

    The tooth (with its rim, one pitch wide) is placed at ``n_phi`` angles; each point is
    taken into frame 1 and its depth inside the tooth region computed. At the point's own
    root the depth is ~0, so a real point scores at most about 0. Shape of ``x2``.
    """
    grid = np.linspace(PHI_RANGE[0], PHI_RANGE[1], n_phi)
    p = poses(gear, wave, grid[:, None])
    best = np.full(np.shape(x2), -np.inf)
    chunk = max(1, 4_000_000 // max(1, n_phi))
    for start in range(0, best.size, chunk):
        sl = slice(start, start + chunk)
        X1, Y1 = to_frame1(p, x2[None, sl], y2[None, sl])
        best[sl] = tooth_depth_mm(g, X1, Y1).max(axis=0)
    return best


def solve(design: Design, samples_per_segment: int | None = None, n_scan: int = 1441,
          n_phi_classify: int = 2881) -> ConjugatePoints:
    """The accurate conjugate solution of a design: every root of every flank sample."""
    gear = design.gear
    g = tooth_geometry(gear, design.tooth)
    wave = make_wave_generator(gear, design.wave_generator)
    n = samples_per_segment or design.objective.samples_per_segment
    u = np.linspace(0.0, 1.0, n)
    parts, flank = [], []
    for j, seg in enumerate(SEGMENTS):
        f = sample_segment(g, seg, u)
        k, phi = find_roots(gear, wave, f.x, f.y, f.tx, f.ty, n_scan=n_scan)
        branch, counts = number_branches(k, j, n)
        p = poses(gear, wave, phi)
        x2, y2 = to_frame2(p, f.x[k], f.y[k])
        parts.append((branch, np.full(k.size, j), f.s[k], phi, x2, y2, counts))
        flank.append((np.full(n, j), f.s, np.bincount(k, minlength=n)))
    branch, segment, s, phi, x2, y2, counts = (np.concatenate(c) for c in zip(*parts))
    flank_segment, flank_s, flank_roots = (np.concatenate(c) for c in zip(*flank))
    depth = cut_depth(gear, wave, g, x2, y2, n_phi=n_phi_classify)
    real = depth <= design.objective.cut_tolerance_mm
    return ConjugatePoints(branch=branch, segment=segment, s_mm=s, phi_rad=phi, x2_mm=x2,
                           y2_mm=y2, real=real, cut_depth_mm=depth, roots_per_s=counts,
                           flank_segment=flank_segment, flank_s_mm=flank_s,
                           flank_roots=flank_roots)
