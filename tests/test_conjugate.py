"""The conjugate solver at the paper's point (docs/model.md section 4), checked against
independent computations: a denser independent root scan, the finite-difference meshing
function, and a brute-force swept region (shapely union of the placed tooth outlines).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.ops import unary_union

from hd_cad.model import conjugate
from hd_cad.design import Design
from hd_cad.model.kinematics import flank_matrix, meshing, meshing_d_phi, pose_matrix, poses, to_frame2
from hd_cad.model.profile import SEGMENTS, outline, tooth_geometry
from hd_cad.model.wave import make_wave_generator

from helpers import flank_at_s, segment_bounds

DESIGN = Design()
GEAR = DESIGN.gear
G = tooth_geometry(GEAR, DESIGN.tooth)
WAVE = make_wave_generator(GEAR, DESIGN.wave_generator)
N_S = DESIGN.objective.samples_per_segment
CUT_TOL = DESIGN.objective.cut_tolerance_mm


@pytest.fixture(scope="module")
def sol():
    return conjugate.solve(DESIGN)


def _flank(sol, idx=None):
    """Flank samples (x1, y1, tx, ty) at the solution's s, recomputed per segment."""
    idx = np.arange(len(sol)) if idx is None else idx
    x = np.empty(idx.size)
    y, tx, ty = np.empty_like(x), np.empty_like(x), np.empty_like(x)
    for j, seg in enumerate(SEGMENTS):
        m = sol.segment[idx] == j
        f = flank_at_s(G, seg, sol.s_mm[idx][m])
        x[m], y[m], tx[m], ty[m] = f.x, f.y, f.tx, f.ty
    return x, y, tx, ty


# --------------------------------------------------------------------------- roots

def test_two_roots_per_profile_point(sol):
    assert len(sol) == 2 * 3 * N_S
    assert np.all(sol.roots_per_s == 2)
    for j in range(3):
        m = sol.segment == j
        s0, s1 = segment_bounds(G)[SEGMENTS[j]]
        # Every s of the segment grid appears exactly twice.
        s_grid = np.linspace(s0, s1, N_S)
        np.testing.assert_allclose(np.sort(sol.s_mm[m])[::2], s_grid, atol=1e-12, rtol=0)
        np.testing.assert_allclose(np.sort(sol.s_mm[m])[1::2], s_grid, atol=1e-12, rtol=0)
    assert np.all(np.abs(sol.phi_rad) <= math.pi / 2)


def test_every_root_satisfies_the_meshing_equation(sol):
    x, y, tx, ty = _flank(sol)
    p = poses(GEAR, WAVE, sol.phi_rad)
    f = meshing(p, x, y, tx, ty)
    df = meshing_d_phi(p, x, y, tx, ty)
    # Roots are simple (|df/dphi| bounded away from 0), so |f / f'| is the distance to the
    # root in phi. The solver refines to 1e-13 rad; 1e-11 rad leaves room for rounding of
    # f (~1e-16 * 50 mm * O(0.01) terms) and is far below the 1e-3 rad scan step.
    assert np.min(np.abs(df)) > 1e-3
    assert np.max(np.abs(f / df)) < 1e-11
    # The returned frame-2 points are the flank points placed at the root.
    x2, y2 = to_frame2(p, x, y)
    np.testing.assert_allclose(sol.x2_mm, x2, atol=1e-12, rtol=0)
    np.testing.assert_allclose(sol.y2_mm, y2, atol=1e-12, rtol=0)


def test_roots_vanish_in_the_finite_difference_meshing_function(sol):
    """Independent of the analytic f: dx2/dphi dy2/ds - dy2/dphi dx2/ds from central
    differences of to_frame2 (h = 1e-5: error ~1e-9 mm^2/rad, see test_kinematics) is
    zero at every root, while it is O(0.1-1) a few milliradians away."""
    h = 1e-5
    worst, away = 0.0, np.inf
    for j, seg in enumerate(SEGMENTS):
        m = np.flatnonzero(sol.segment == j)
        s, phi = sol.s_mm[m], sol.phi_rad[m]

        def fd_f(ph):
            p = poses(GEAR, WAVE, ph)
            fp, fm, f0 = (flank_at_s(G, seg, s + d) for d in (h, -h, 0.0))
            dxs = (to_frame2(p, fp.x, fp.y)[0] - to_frame2(p, fm.x, fm.y)[0]) / (2 * h)
            dys = (to_frame2(p, fp.x, fp.y)[1] - to_frame2(p, fm.x, fm.y)[1]) / (2 * h)
            pp, pm = poses(GEAR, WAVE, ph + h), poses(GEAR, WAVE, ph - h)
            dxp = (to_frame2(pp, f0.x, f0.y)[0] - to_frame2(pm, f0.x, f0.y)[0]) / (2 * h)
            dyp = (to_frame2(pp, f0.x, f0.y)[1] - to_frame2(pm, f0.x, f0.y)[1]) / (2 * h)
            return dxp * dys - dyp * dxs

        worst = max(worst, float(np.max(np.abs(fd_f(phi)))))
        away = min(away, float(np.min(np.abs(fd_f(phi + 0.005)) + np.abs(fd_f(phi - 0.005)))))
    assert worst < 1e-8
    assert away > 1e-5          # the root is a sign-changing zero, not a flat region


def test_dense_independent_scan_finds_the_same_roots(sol):
    """Sign changes of f on a 20x denser phi grid (not the solver's grid), at every sample
    of each segment's s grid (including any the solver might have found no root for), give
    exactly two roots per s, bracketing the solver's two roots."""
    grid = np.linspace(-math.pi / 2, math.pi / 2, 28_801)
    pg = poses(GEAR, WAVE, grid)
    for j, seg in enumerate(SEGMENTS):
        s0, s1 = segment_bounds(G)[seg]
        s = np.linspace(s0, s1, N_S)
        f = flank_at_s(G, seg, s)
        F = pose_matrix(pg) @ flank_matrix(f.x, f.y, f.tx, f.ty)        # (n_phi, n_s)
        change = np.signbit(F[1:]) != np.signbit(F[:-1])
        assert np.all(change.sum(axis=0) == 2)
        k = np.nonzero(change.T)[1].reshape(-1, 2)                     # bracket indices
        lo, hi = grid[k], grid[k + 1]
        m = np.flatnonzero(sol.segment == j)
        m = m[np.lexsort((sol.phi_rad[m], sol.s_mm[m]))]
        np.testing.assert_allclose(sol.s_mm[m].reshape(-1, 2), np.column_stack([s, s]),
                                   atol=1e-12, rtol=0)
        phis = sol.phi_rad[m].reshape(-1, 2)
        assert np.all((lo <= phis + 1e-12) & (phis <= hi + 1e-12))


def test_branch_numbering(sol):
    for j in range(3):
        m = sol.segment == j
        assert set(np.unique(sol.branch[m])) == {2 * j + 1, 2 * j + 2}
        odd, even = sol.select(2 * j + 1), sol.select(2 * j + 2)
        assert len(odd) == len(even) == N_S
        np.testing.assert_array_equal(odd.s_mm, even.s_mm)
        # Within a segment the root with the smaller phi is the odd branch.
        assert np.all(odd.phi_rad < even.phi_rad)
    # "Conjugate profile 2" is the convex arc on the exit side (larger phi), "profile 5"
    # the concave arc near the major axis.
    assert np.all(sol.select(2).phi_rad > 0.2)
    assert np.all(np.abs(sol.select(5).phi_rad) < 0.1)


def test_number_branches_unit():
    # Sample 0: one root; sample 1: three roots; sample 2: two roots (segment CD, j = 2).
    sample = np.array([0, 1, 1, 1, 2, 2])
    branch, counts = conjugate.number_branches(sample, 2, 4)
    np.testing.assert_array_equal(branch, [5, 5, 0, 6, 5, 6])
    np.testing.assert_array_equal(counts, [1, 3, 3, 3, 2, 2])


def test_classification_fields(sol):
    assert sol.real.dtype == bool
    assert np.all(np.isfinite(sol.cut_depth_mm))
    np.testing.assert_array_equal(sol.real, sol.cut_depth_mm <= CUT_TOL)
    # At the paper's point both kinds occur.
    assert sol.real.any() and not sol.real.all()


# --------------------------------------------------------------------------- brute force

N_PHI = 4001           # 1.4x denser than the classifier's 2881 angles, and a different grid
N_OUTLINE = 400        # outline vertices per flank segment


@pytest.fixture(scope="module")
def swept():
    """Union of the tooth outline (with its rim) placed in frame 2 at N_PHI angles over
    the whole meshing cycle [-pi/2, pi/2]. The whole cycle is used rather than a window
    around the conjugate points: it contains every placement that comes near them and
    costs ~3 s, so no placement has to be argued away."""
    ol = outline(G, N_OUTLINE)
    phi = np.linspace(-math.pi / 2, math.pi / 2, N_PHI)
    p = poses(GEAR, WAVE, phi[:, None])
    x2, y2 = to_frame2(p, ol[None, :, 0], ol[None, :, 1])
    union = unary_union(shapely.polygons(np.stack([x2, y2], axis=-1)))
    pf = poses(GEAR, WAVE, phi)
    r_max = float(np.max(np.hypot(ol[:, 0], ol[:, 1])))
    # Upper bound of the speed (mm/rad) of any tooth point: origin speed + |psi'| r_max.
    v_max = float(np.max(np.hypot(pf.u, pf.v) + np.abs(pf.psi_d) * r_max))
    return union, phi[1] - phi[0], v_max


def _outline_sag_mm() -> float:
    """Largest gap between the outline's chords and the exact arcs: (L/(n-1))^2 / (8 rho)."""
    return max((float(G.l1) / (N_OUTLINE - 1))**2 / (8 * float(G.rho_a)),
               (float(G.l3 - G.l2) / (N_OUTLINE - 1))**2 / (8 * float(G.rho_f)))


def _contact_path_acceleration(sol) -> np.ndarray:
    """A = |d^2/d delta^2 X(s - lambda delta, phi + delta)| at each root, lambda = X_phi . t.

    At a root X_phi is parallel to the flank tangent X_s (that is f = 0), so following the
    flank by s - lambda delta while phi moves by delta keeps the placed flank within
    A delta^2 / 2 of the conjugate point. Second differences with h = 1e-4 (rounding
    50 mm eps / h^2 ~ 1e-6 mm/rad^2 against A ~ 1-3)."""
    h = 1e-4
    A = np.empty(len(sol))
    for j, seg in enumerate(SEGMENTS):
        m = sol.segment == j
        s, phi = sol.s_mm[m], sol.phi_rad[m]

        def X(ss, ph):
            f = flank_at_s(G, seg, ss)
            return np.array(to_frame2(poses(GEAR, WAVE, ph), f.x, f.y))

        x_phi = (X(s, phi + h) - X(s, phi - h)) / (2 * h)
        x_s = (X(s + h, phi) - X(s - h, phi)) / (2 * h)
        lam = np.sum(x_phi * x_s, axis=0) / np.sum(x_s * x_s, axis=0)
        acc = X(s - lam * h, phi + h) - 2 * X(s, phi) + X(s + lam * h, phi - h)
        A[m] = np.hypot(*acc) / h**2
    return A


def test_real_points_lie_on_the_swept_boundary(sol, swept):
    """Chord-error bound. The union U of sampled placements lies inside the true swept
    region S up to the outline's chord sag on the concave arc. A real point P = X(s0, phi0)
    lies on the boundary of S. The nearest sampled angle is phi0 + delta, |delta| <= dphi/2
    (|delta| <= dphi at the segment ends A, D, where only one side of the contact path stays
    on the flank). At that angle the flank point X(s0 - lambda delta, phi0 + delta) is
    within A delta^2 / 2 of P (see _contact_path_acceleration): so P is outside U by at most
    A dphi^2 / 8 (A dphi^2 / 2 at A, D) plus the sag. A real point may also be covered by up
    to cut_tolerance (that is the solver's definition of 'real'), plus the sag."""
    union, dphi, _ = swept
    real = np.flatnonzero(sol.real)
    pts = shapely.points(sol.x2_mm[real], sol.y2_mm[real])
    dist = shapely.distance(union.boundary, pts)
    inside = shapely.contains(union, pts)
    A = _contact_path_acceleration(sol)[real]
    u = np.isclose(sol.s_mm[real], 0.0) | np.isclose(sol.s_mm[real], float(G.l3))
    delta = np.where(u, dphi, dphi / 2)
    sag = _outline_sag_mm()
    # 1e-9 mm: O(delta^3) remainder (~(4e-4)^3 * 10) and shapely rounding at 50 mm.
    chord = A * delta**2 / 2 + sag + 1e-9
    out = ~inside
    assert np.all(dist[out] <= chord[out]), float(np.max(dist[out] / chord[out]))
    assert np.all(dist[inside] <= CUT_TOL + sag)
    # The bound is tight enough to mean something: well below the cut tolerance.
    assert np.max(chord) < 0.1 * CUT_TOL


def test_inside_points_are_strictly_inside_the_swept_region(sol, swept):
    """Points the solver marks as cut, with a cut depth well above the tolerance (10x),
    are strictly inside U. Quantitatively: the solver's depth d was found at one of its own
    angles; our nearest angle is at most dphi/2 away, and no tooth point moves faster than
    v_max, so U covers the point by at least d - v_max dphi / 2; tooth_depth_mm itself is the
    distance to first order, off by <= c d^2 with c = max tan^2(alpha) / (2 rho) <= 1 / mm
    near the flanks (test_profile), applied for d < 0.01 mm only; the sag covers the
    polygon."""
    union, dphi, v_max = swept
    deep = (~sol.real) & (sol.cut_depth_mm > 10 * CUT_TOL)
    # At the paper's point every cut point is cut well above the tolerance: the test
    # covers all 1200 points between this test and the previous one.
    assert np.count_nonzero(~sol.real & ~deep) == 0
    idx = np.flatnonzero(deep)
    pts = shapely.points(sol.x2_mm[idx], sol.y2_mm[idx])
    assert np.all(shapely.contains(union, pts))
    dist = shapely.distance(union.boundary, pts)
    A = _contact_path_acceleration(sol)[idx]
    chord = A * (dphi / 2)**2 / 2 + _outline_sag_mm()
    assert np.all(dist > chord)
    d = sol.cut_depth_mm[idx]
    c = max(math.tan(float(G.alpha_a))**2 / (2 * float(G.rho_a)),
            math.tan(float(G.alpha_f))**2 / (2 * float(G.rho_f)))
    shallow = d < 0.01
    lower = d - c * d**2 - v_max * dphi / 2 - _outline_sag_mm()
    assert np.all(dist[shallow] >= lower[shallow]), float(np.min(dist[shallow] - lower[shallow]))
