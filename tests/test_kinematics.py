"""Placing the tooth in the rigid-gear frame and the meshing function (docs/model.md sections 3-4),
checked against the paper's matrix written out here and against finite differences of
`to_frame2` in s (flank sampled with sample_segment at s +- h) and in phi.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hd_cad.design import GearData, WaveGeneratorSpec
from hd_cad.model.kinematics import (flank_matrix, meshing, meshing_d_phi, pose_matrix, pose_matrix_d,
                               poses, to_frame1, to_frame2)
from hd_cad.model.profile import SEGMENTS, sample_segment, tooth_geometry
from hd_cad.model.wave import make_wave_generator

from helpers import PAPER_TOOTH, flank_at_s, segment_bounds

GEAR = GearData()
G = tooth_geometry(GEAR, PAPER_TOOTH)
Y_PITCH = GEAR.wall_thickness_mm / 2 + GEAR.dedendum_mm
WAVE_TYPES = ["cosine", "elliptical"]


def wave_of(kind: str, k: float = 1.0, gear: GearData = GEAR):
    return make_wave_generator(gear, WaveGeneratorSpec(type=kind, deformation_coefficient=k))


PHI_GRID = np.linspace(-1.5, 1.5, 25)


# --------------------------------------------------------------------------- phi = 0, k = 1

@pytest.mark.parametrize("kind", WAVE_TYPES)
@pytest.mark.parametrize("gear", [GEAR, GearData(module_mm=0.3, z_flexspline=160,
                                                 z_rigid=162, addendum_mm=0.25,
                                                 dedendum_mm=0.33, wall_thickness_mm=0.6)],
                         ids=["paper", "m0.3-z160"])
def test_pitch_line_touches_rigid_pitch_circle_at_major_axis(kind, gear):
    wave = wave_of(kind, 1.0, gear)
    y_p = gear.wall_thickness_mm / 2 + gear.dedendum_mm
    r2 = gear.module_mm * gear.z_rigid / 2
    p0 = poses(gear, wave, np.array(0.0))
    x2, y2 = to_frame2(p0, 0.0, y_p)
    # Lands on the circle (the exact sum r_m + w0 + t/2 + h_f = m (z1 + 2) / 2).
    assert float(x2) == pytest.approx(0.0, abs=1e-12)
    assert float(y2) == pytest.approx(r2, abs=1e-12)
    # Tangent: the pitch line direction in frame 2 is perpendicular to the radius there.
    xa, ya = to_frame2(p0, -0.1, y_p)
    xb, yb = to_frame2(p0, 0.1, y_p)
    direction = np.array([float(xb - xa), float(yb - ya)])
    radius = np.array([float(x2), float(y2)])
    assert abs(direction @ radius) / (np.linalg.norm(direction) * r2) < 1e-12
    # The deformed pitch line (the pitch point over phi) stays inside the rigid pitch circle
    # and touches it only at phi = 0, with zero radial velocity there (second-order contact).
    phi = np.linspace(-0.5, 0.5, 201)
    xs, ys = to_frame2(poses(gear, wave, phi), 0.0, y_p)
    r = np.hypot(xs, ys)
    assert np.all(r <= r2 + 1e-12)
    assert np.argmax(r) == 100
    h = 1e-5
    (xp, yp), (xm, ym) = (to_frame2(poses(gear, wave, np.array(v)), 0.0, y_p) for v in (h, -h))
    dr = (math.hypot(xp, yp) - math.hypot(xm, ym)) / (2 * h)
    assert abs(dr) < 1e-9        # rounding 50 mm * eps / h ~ 1e-9 mm/rad


@pytest.mark.parametrize("kind", WAVE_TYPES)
def test_tooth_axis_is_the_rigid_space_centre_line_at_phi_0(kind):
    p0 = poses(GEAR, wave_of(kind), np.array(0.0))
    for y1 in (-0.4, 0.0, 1.0, 1.4):
        x2, _ = to_frame2(p0, 0.0, y1)
        assert float(x2) == pytest.approx(0.0, abs=1e-13)


# --------------------------------------------------------------------------- the transform

@pytest.mark.parametrize("kind", WAVE_TYPES)
def test_pose_angles_and_papers_matrix(kind):
    wave = wave_of(kind)
    p = poses(GEAR, wave, PHI_GRID)
    st = wave.state(PHI_GRID)
    z1, z2 = GEAR.z_flexspline, GEAR.z_rigid
    beta = (z2 - z1) * PHI_GRID / z2 + st.nu / wave.r_m
    np.testing.assert_allclose(p.beta, beta, atol=1e-15, rtol=0)
    np.testing.assert_allclose(p.psi, st.mu + beta, atol=1e-15, rtol=0)
    np.testing.assert_allclose(p.rho, st.rho, atol=0, rtol=0)
    rng = np.random.default_rng(3)
    x1, y1 = rng.uniform(-1, 1, PHI_GRID.size), rng.uniform(-0.5, 1.5, PHI_GRID.size)
    for i in range(PHI_GRID.size):
        c, s = math.cos(beta[i] + st.mu[i]), math.sin(beta[i] + st.mu[i])
        mat = np.array([[c, s, st.rho[i] * math.sin(beta[i])],
                        [-s, c, st.rho[i] * math.cos(beta[i])],
                        [0.0, 0.0, 1.0]])
        want = mat @ np.array([x1[i], y1[i], 1.0])
        got = to_frame2(poses(GEAR, wave, PHI_GRID[i]), x1[i], y1[i])
        # |x2| ~ 50 mm: rounding ~1e-14 mm.
        assert float(got[0]) == pytest.approx(want[0], abs=1e-11)
        assert float(got[1]) == pytest.approx(want[1], abs=1e-11)


@pytest.mark.parametrize("kind", WAVE_TYPES)
def test_to_frame1_inverts_to_frame2(kind):
    wave = wave_of(kind)
    rng = np.random.default_rng(1)
    phi = rng.uniform(-math.pi / 2, math.pi / 2, (50, 1))
    p = poses(GEAR, wave, phi)
    x1, y1 = rng.uniform(-1, 1, (1, 30)), rng.uniform(-0.5, 1.5, (1, 30))
    x2, y2 = to_frame2(p, x1, y1)
    bx, by = to_frame1(p, x2, y2)
    # Round trip through coordinates of ~50 mm: rounding ~1e-14 mm.
    np.testing.assert_allclose(bx, np.broadcast_to(x1, bx.shape), atol=1e-11, rtol=0)
    np.testing.assert_allclose(by, np.broadcast_to(y1, by.shape), atol=1e-11, rtol=0)
    # ...and the other way round, for frame-2 points near the rigid-gear teeth.
    X2, Y2 = rng.uniform(-2, 2, (1, 30)), rng.uniform(48, 52, (1, 30))
    cx, cy = to_frame2(p, *to_frame1(p, X2, Y2))
    np.testing.assert_allclose(cx, np.broadcast_to(X2, cx.shape), atol=1e-11, rtol=0)
    np.testing.assert_allclose(cy, np.broadcast_to(Y2, cy.shape), atol=1e-11, rtol=0)
    # A rigid motion: distances are preserved.
    d1 = np.hypot(x1[0, 1:] - x1[0, :-1], y1[0, 1:] - y1[0, :-1])
    d2 = np.hypot(x2[:, 1:] - x2[:, :-1], y2[:, 1:] - y2[:, :-1])
    np.testing.assert_allclose(d2, np.broadcast_to(d1, d2.shape), atol=1e-11, rtol=0)


@pytest.mark.parametrize("kind", WAVE_TYPES)
def test_pose_derivatives_match_finite_differences(kind):
    """beta', psi', psi'' and the origin velocity (u, v) in tooth axes, and u', v'.

    h = 1e-5 rad. Angles: third derivatives O(w0 / r_m) -> truncation < 1e-12, rounding
    eps / h ~ 2e-11: tolerance 1e-9. Origin position ~50 mm: rounding 50 eps / h ~ 1e-9,
    truncation h^2 * 8 w0 / 6 ~ 1e-10: tolerance 1e-8 mm/rad; u, v ~ 0.5 mm/rad and their
    third derivatives ~8 w0: tolerance 1e-8 mm/rad^2 for u', v'.
    """
    wave = wave_of(kind)
    h = 1e-5
    p, pp, pm = (poses(GEAR, wave, PHI_GRID + d) for d in (0.0, h, -h))
    fd = lambda a, b: (a - b) / (2 * h)  # noqa: E731
    np.testing.assert_allclose(p.beta_d, fd(pp.beta, pm.beta), atol=1e-9, rtol=0)
    np.testing.assert_allclose(p.psi_d, fd(pp.psi, pm.psi), atol=1e-9, rtol=0)
    np.testing.assert_allclose(p.psi_dd, fd(pp.psi_d, pm.psi_d), atol=1e-9, rtol=0)
    np.testing.assert_allclose(p.rho_d, fd(pp.rho, pm.rho), atol=1e-8, rtol=0)
    # Origin of frame 1 in frame 2 is rho (sin beta, cos beta); its velocity, rotated into
    # the tooth axes (R(psi)^T), is (u, v).
    ox_p, oy_p = to_frame2(pp, 0.0, 0.0)
    ox_m, oy_m = to_frame2(pm, 0.0, 0.0)
    vx, vy = fd(ox_p, ox_m), fd(oy_p, oy_m)
    c, s = np.cos(p.psi), np.sin(p.psi)
    np.testing.assert_allclose(p.u, c * vx - s * vy, atol=1e-8, rtol=0)
    np.testing.assert_allclose(p.v, s * vx + c * vy, atol=1e-8, rtol=0)
    np.testing.assert_allclose(p.u_d, fd(pp.u, pm.u), atol=1e-8, rtol=0)
    np.testing.assert_allclose(p.v_d, fd(pp.v, pm.v), atol=1e-8, rtol=0)


# --------------------------------------------------------------------------- meshing

def _grid_samples():
    """(segment, s) pairs inside each segment, away from the junctions."""
    out = []
    for seg, (s0, s1) in segment_bounds(G).items():
        for u in (0.1, 0.35, 0.6, 0.9):
            out.append((seg, s0 + u * (s1 - s0)))
    return out


@pytest.mark.parametrize("kind", WAVE_TYPES)
@pytest.mark.parametrize("k", [1.0, 1.6])
def test_meshing_equals_finite_difference_cross_product(kind, k):
    """f = dx2/dphi dy2/ds - dy2/dphi dx2/ds with both partials from central differences
    of to_frame2: s-derivative with the flank resampled at s +- h via sample_segment.

    h = 1e-5 (mm and rad). s: truncation h^2 / (6 rho^2) ~ 3e-11, rounding 50 mm eps / h
    ~ 1e-9. phi: third derivatives of x2 are O(w0) -> truncation ~1e-10, same rounding.
    |f| is up to ~1 mm^2/rad and each partial enters multiplied by an O(1) factor:
    tolerance 1e-8 mm^2/rad.
    """
    wave = wave_of(kind, k)
    h = 1e-5
    p0, pp, pm = (poses(GEAR, wave, PHI_GRID + d) for d in (0.0, h, -h))
    worst = 0.0
    for seg, s in _grid_samples():
        f0, fp, fm = (flank_at_s(G, seg, np.array(s + d)) for d in (0.0, h, -h))
        x2p, y2p = to_frame2(p0, fp.x, fp.y)
        x2m, y2m = to_frame2(p0, fm.x, fm.y)
        dx_ds, dy_ds = (x2p - x2m) / (2 * h), (y2p - y2m) / (2 * h)
        X2p, Y2p = to_frame2(pp, f0.x, f0.y)
        X2m, Y2m = to_frame2(pm, f0.x, f0.y)
        dx_dphi, dy_dphi = (X2p - X2m) / (2 * h), (Y2p - Y2m) / (2 * h)
        f_fd = dx_dphi * dy_ds - dy_dphi * dx_ds
        f = meshing(p0, f0.x, f0.y, f0.tx, f0.ty)
        np.testing.assert_allclose(f, f_fd, atol=1e-8, rtol=0, err_msg=f"{seg} s={s}")
        worst = max(worst, float(np.max(np.abs(f))))
    assert worst > 0.01         # f is not trivially small on this grid


@pytest.mark.parametrize("kind", WAVE_TYPES)
def test_meshing_d_phi_matches_finite_differences(kind):
    """h = 1e-5 rad; f's third phi-derivative is O(8 w0) ~ 4 mm^2: truncation ~7e-11,
    rounding |f| eps / h ~ 1e-11: tolerance 1e-8 mm^2/rad^2."""
    wave = wave_of(kind)
    h = 1e-5
    u = np.linspace(0.0, 1.0, 9)
    p0, pp, pm = (poses(GEAR, wave, PHI_GRID[:, None] + d) for d in (0.0, h, -h))
    for seg in SEGMENTS:
        f = sample_segment(G, seg, u)
        args = (f.x[None], f.y[None], f.tx[None], f.ty[None])
        fd = (meshing(pp, *args) - meshing(pm, *args)) / (2 * h)
        np.testing.assert_allclose(meshing_d_phi(p0, *args), fd, atol=1e-8, rtol=0)


@pytest.mark.parametrize("kind", WAVE_TYPES)
def test_matrix_form_equals_elementwise_meshing(kind):
    wave = wave_of(kind)
    phi = np.linspace(-math.pi / 2, math.pi / 2, 61)
    p_col = poses(GEAR, wave, phi[:, None])
    p_flat = poses(GEAR, wave, phi)
    u = np.linspace(0.0, 1.0, 23)
    for seg in SEGMENTS:
        f = sample_segment(G, seg, u)
        F = pose_matrix(p_flat) @ flank_matrix(f.x, f.y, f.tx, f.ty)
        Fd = pose_matrix_d(p_flat) @ flank_matrix(f.x, f.y, f.tx, f.ty)
        assert F.shape == (phi.size, u.size)
        # Same arithmetic in a different order: rounding ~1e-16 * |terms| ~ 1e-15.
        np.testing.assert_allclose(F, meshing(p_col, f.x, f.y, f.tx, f.ty), atol=1e-13, rtol=0)
        np.testing.assert_allclose(Fd, meshing_d_phi(p_col, f.x, f.y, f.tx, f.ty), atol=1e-13,
                                   rtol=0)


def test_meshing_vanishes_where_relative_velocity_is_tangent():
    """Independent meaning of f = 0: at a root the velocity of the material point
    (d/dphi of to_frame2) is parallel to the placed flank tangent. Find one root by
    bisection on f and check the angle between the two vectors by finite differences."""
    wave = wave_of("cosine")
    seg, s = "CD", float(G.l2 + 0.3 * (G.l3 - G.l2))
    fl = flank_at_s(G, seg, np.array(s))

    def f(phi):
        return float(meshing(poses(GEAR, wave, np.array(phi)), fl.x, fl.y, fl.tx, fl.ty))

    grid = np.linspace(-math.pi / 2, math.pi / 2, 2001)
    vals = np.array([f(v) for v in grid])
    k = np.flatnonzero(np.sign(vals[1:]) != np.sign(vals[:-1]))
    assert k.size >= 1
    lo, hi = grid[k[0]], grid[k[0] + 1]
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if np.sign(f(mid)) == np.sign(f(lo)):
            lo = mid
        else:
            hi = mid
    phi = 0.5 * (lo + hi)
    h = 1e-6
    xp, yp = to_frame2(poses(GEAR, wave, np.array(phi + h)), fl.x, fl.y)
    xm, ym = to_frame2(poses(GEAR, wave, np.array(phi - h)), fl.x, fl.y)
    vel = np.array([float(xp - xm), float(yp - ym)]) / (2 * h)
    p = poses(GEAR, wave, np.array(phi))
    c, sn = math.cos(float(p.psi)), math.sin(float(p.psi))
    tan2 = np.array([c * float(fl.tx) + sn * float(fl.ty), -sn * float(fl.tx) + c * float(fl.ty)])
    sine = (vel[0] * tan2[1] - vel[1] * tan2[0]) / np.linalg.norm(vel)
    # FD rounding 50 eps / h ~ 1e-8 mm/rad against |vel| ~ 0.1-0.5 mm/rad.
    assert abs(sine) < 1e-6
