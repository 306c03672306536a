"""The interference check across every wrap-around of the model's angles (issue 9).

A tooth's phi_j = (z2 / z1) theta + 2 pi j / z1 passes the multiples of pi (the major axis's
two ends: 0, pi, 2 pi, 3 pi within a cycle) whenever theta is a multiple of the rigid pitch,
and the cycle ends at theta = pi where the next one starts (tooth j then takes the place of
tooth j + z2 / 2 at theta = 0). There the pose is symmetric (mu = 0, the tooth centred on a
rigid space: a rigid sample lies on the tooth's axis to rounding), the elliptical wave's
polar angle wraps (arctan2), and the 2D check once read 116 um instead of 32 um at one such
pose (theta = 60 deg, tooth 83 at phi = 2 pi, of a 100/102 cup at z = b). Here the per-tooth
clearance must be continuous at every wrap, for both waves, ring and cup, 200/202 and
100/102, and agree with the brute force of tests/check_brute.py at the exact poses.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from check_brute import deformed_flexspline, rigid_boundary, tooth_clearance
from hd_cad.check import engine2d as i2d
from hd_cad.io.design_file import load_default_design
from hd_cad.check.deformation import deform_xy, section_wave, tooth_phi_rad
from hd_cad.model.kinematics import poses
from hd_cad.sections.rigid import rigid_gear_section
from hd_cad.model.wave import CosineWave, EllipticalWave

#: A 1e-9 rad step of theta moves a point by < 1e-7 mm; the sampled minimum may move
#: between refinement windows by a few nm.
CONTINUITY_MM = 1e-5
#: As in test_interference2d: the brute force's chords and point samples, with margin.
BRUTE_TOL_MM = 3e-5
TINY = 1e-9
ULPS = 1


def _small(d):
    """The 100/102-tooth drive of issue 9: m 0.4, the paper's tooth lengths scaled by 0.8."""
    s = 0.8
    g = replace(d.gear, module_mm=0.4, z_flexspline=100, z_rigid=102,
                addendum_mm=s * d.gear.addendum_mm, dedendum_mm=s * d.gear.dedendum_mm,
                wall_thickness_mm=s * d.gear.wall_thickness_mm, face_width_mm=8.0)
    t = replace(d.tooth, rho_a_mm=s * d.tooth.rho_a_mm, rho_f_mm=s * d.tooth.rho_f_mm,
                h_l1_mm=s * d.tooth.h_l1_mm, h_l2_mm=s * d.tooth.h_l2_mm)
    return replace(d, gear=g, tooth=t)


_RIGID: dict = {}


def _case(size: int, wave: str, kind: str):
    """(design, rigid section, the section's wave, z) for one combination; the rigid gear
    (which does not depend on the flexspline's kind) built once per size and wave."""
    d = load_default_design()
    if size == 100:
        d = _small(d)
    d = replace(d, wave_generator=replace(d.wave_generator, type=wave),
                flexspline=replace(d.flexspline, kind=kind))
    if (size, wave) not in _RIGID:
        _RIGID[size, wave] = rigid_gear_section(d)
    z = d.gear.face_width_mm if kind == "cup" else 0.5 * d.gear.face_width_mm
    return d, _RIGID[size, wave], section_wave(d, z), z


CASES = [(size, wave, kind) for size in (200, 100) for wave in ("cosine", "elliptical")
         for kind in ("ring", "cup")]


def _ids(c):
    return "-".join(map(str, c))


def _ulps(x: float, n: int = ULPS) -> list[float]:
    """x and its n nearest floats on either side."""
    out, lo, hi = [x], x, x
    for _ in range(n):
        lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
        out += [float(lo), float(hi)]
    return out


def _clearances(d, rs, wave, thetas, teeth=None):
    """The check's own per-tooth clearances (mm), shape (len(thetas), z1) or, with
    ``teeth`` (one per angle), (len(thetas),)."""
    cell = i2d.tooth_cell(d)
    rsm = i2d.rigid_samples(rs, d.gear.z_rigid)
    if teeth is None:
        pose = i2d._pose_arrays(d, np.asarray(thetas, dtype=float), wave)
        cl, _ = i2d._clearances(cell, rsm, *pose, i2d.CAP_MM)
        return cl.reshape(len(thetas), d.gear.z_flexspline)
    phi = [tooth_phi_rad(d.gear, t)[j] for t, j in zip(thetas, teeth)]   # as the check
    cl, _ = i2d._clearances(cell, rsm, *i2d.space_poses(d.gear, wave, phi), i2d.CAP_MM)
    return cl


def _wrap_poses(d):
    """(theta, tooth, k) where the tooth's phi is k pi / 2: theta = 2 pi m / z2,
    m = 0 .. z2 / 2 (the cycle's first to the next cycle's first), tooth j = k z1 / 4 - m.
    Even k: the major axis's ends (phi = 0, pi, 2 pi, 3 pi); odd k: the minor axis, where
    z2 - z1 = 2 puts the tooth on a rigid tooth's centre line, beta / pitch a half-integer
    (the rigid space the pose is expressed in, round(beta / pitch), flips there)."""
    z1, z2 = d.gear.z_flexspline, d.gear.z_rigid
    assert z1 % 4 == 0
    out = []
    for m in range(z2 // 2 + 1):
        for k in range(7):
            j = k * z1 // 4 - m
            if 0 <= j < z1:
                out.append((2.0 * math.pi * m / z2, j, k))
    return out


def _check_grid_thetas(d):
    """The angles `hd-cad check` evaluates at 360 and 720 angles that are multiples of the
    rigid pitch (theta = 60 deg of the 100/102 drive: the issue's pose), by their index."""
    z2 = d.gear.z_rigid
    out = []
    for n in (360, 720):
        grid = i2d.wave_angles_rad(n)
        m = grid * z2 / (2.0 * math.pi)
        out += [float(t) for t in grid[np.abs(m - np.rint(m)) < 1e-9]]
    return out


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_clearance_is_continuous_where_phi_wraps(case):
    """At every theta that puts a tooth at phi = k pi / 2 (exactly, to the nearest floats,
    and as the check's own 360/720 grid computes it) the tooth's clearance equals the one
    1e-9 rad either side."""
    d, rs, wave, _ = _case(*case)
    thetas, teeth = [], []
    grid = _check_grid_thetas(d)
    for theta, j, _k in _wrap_poses(d):
        near = _ulps(theta) + [t for t in grid if abs(t - theta) < 1e-12]
        for t in near + [theta - TINY, theta + TINY]:
            thetas.append(t)
            teeth.append(j)
    cl = _clearances(d, rs, wave, thetas, teeth)
    th, tj = np.array(thetas), np.array(teeth)
    # each pose against the mean of the two 1e-9 rad neighbours of its wrap
    worst = 0.0
    for theta, j, k in _wrap_poses(d):
        own = (np.abs(th - theta) < 2e-9) & (tj == j)
        sides = own & (np.abs(np.abs(th - theta) - TINY) < 1e-12)
        assert sides.sum() == 2
        smooth = cl[sides].mean()
        err = np.abs(cl[own] - smooth)
        i = int(np.argmax(err))
        if err[i] > worst:
            worst = float(err[i])
            where = (math.degrees(th[own][i]), j, k, cl[own][i], smooth)
    assert worst < CONTINUITY_MM, \
        f"theta {where[0]:.12f} deg tooth {where[1]} phi = {where[2]} pi / 2: clearance " \
        f"{where[3] * 1e3:.4f} um, {where[4] * 1e3:.4f} um 1e-9 rad either side"


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_cycle_ends_meet(case):
    """theta = pi is the next cycle's theta = 0: tooth j there is tooth j + z2 / 2 at 0,
    and the last instants of the cycle run continuously into it."""
    d, rs, wave, _ = _case(*case)
    z1, z2 = d.gear.z_flexspline, d.gear.z_rigid
    ends = [0.0, TINY, math.pi - TINY] + _ulps(math.pi)
    cl = _clearances(d, rs, wave, ends)
    j = np.arange(z1)
    relabel = cl[0][(j + z2 // 2) % z1]
    for row in cl[3:]:
        assert np.max(np.abs(row - relabel)) < CONTINUITY_MM
    assert np.max(np.abs(cl[2] - relabel)) < CONTINUITY_MM
    assert np.max(np.abs(cl[1] - cl[0])) < CONTINUITY_MM


@pytest.mark.parametrize("case", [(200, "elliptical", "ring"), (100, "cosine", "cup"),
                                  (100, "elliptical", "cup")], ids=_ids)
def test_wrap_poses_match_brute_force(case):
    """At exact wrap poses (theta = 0, the issue's 60 deg, pi) the teeth at phi = k pi have
    the clearance the brute force finds (shapely on the densely sampled deformed
    flexspline against the densely sampled rigid boundary)."""
    d, rs, wave, _ = _case(*case)
    z2 = d.gear.z_rigid
    rigid = rigid_boundary(rs)
    picks = [0.0, math.pi] + [t for t in _check_grid_thetas(d) if 0.0 < t < 3.0][:1]
    for theta in picks:
        phi = tooth_phi_rad(d.gear, theta)
        teeth = np.flatnonzero(np.abs(phi / math.pi - np.rint(phi / math.pi)) < 1e-9)
        assert teeth.size >= 2
        cl = _clearances(d, rs, wave, [theta])[0]
        flex = deformed_flexspline(d, wave, theta)
        for j in teeth:
            want = tooth_clearance(flex, rigid, int(j))
            # the check's cell also holds the root lands, so it can only be closer
            assert cl[j] - want < BRUTE_TOL_MM, (theta, j, cl[j], want)
            assert abs(cl[j] - want) < BRUTE_TOL_MM, (theta, j, cl[j], want)
    assert z2 % 2 == 0


def test_issue_reproduction_has_no_spike():
    """The issue's run (`hd-cad check --angles 720 --sections 2` of the 100/102 cup): the
    section z = b reads the same at theta = 60 deg (tooth 83 at phi = 2 pi) as elsewhere."""
    d, rs, wave, _ = _case(100, "cosine", "cup")
    grid = i2d.wave_angles_rad(720)
    a = 240
    assert tooth_phi_rad(d.gear, grid[a])[83] == pytest.approx(2.0 * math.pi, abs=1e-12)
    cl = _clearances(d, rs, wave, grid[[a - 1, a, a + 1]])
    pen = np.maximum(0.0, -cl.min(axis=1))
    assert abs(pen[1] - 0.5 * (pen[0] + pen[2])) < 1e-3, pen * 1e3


def test_signed_distance_on_the_tooth_axis_and_the_sector_edge():
    """Points within rounding of the tooth's axis see the top land, and points on the
    sector's edge the root land: the half-lands' ends there are no ends of the boundary
    (the top land's end ray, from cos(pi / 2) = 6e-17, passes ~1e-15 mm off the axis)."""
    d = load_default_design()
    cell = i2d.tooth_cell(d)
    for y_gap in (-0.03, -0.007, 0.004, 0.05):                 # in and above the top land
        y = np.full(7, cell.r_top + y_gap)
        x = np.array([-1e-14, -2e-15, -1e-16, 0.0, 1e-16, 1.2e-15, 1e-14])
        sd = i2d.cell_signed_distance(cell, x, y)
        assert np.allclose(sd, y_gap, atol=1e-12), (y_gap, sd)
    hp = cell.half_pitch_rad
    for gap in (-0.02, 0.01):                                  # at the root land
        r = cell.r_root + gap
        a = np.pi / 2.0 - hp + np.array([0.0, 1e-15, 1e-12, 1e-9])
        x, y = r * np.cos(a), r * np.sin(a)
        ok = i2d.in_sector(cell, x, y)
        sd = i2d.cell_signed_distance(cell, x[ok], y[ok])
        assert ok[1:].all() and np.allclose(sd, gap, atol=1e-12), (gap, sd)


# --------------------------------------------------------------------------- the mappings

@pytest.mark.parametrize("wave_cls", [CosineWave, EllipticalWave])
def test_wave_state_is_continuous_and_periodic_across_wraps(wave_cls):
    """rho, nu, mu and their derivatives are continuous at phi = k pi / 2 and repeat every
    pi (the two-lobed wave): nu stays a small tangential displacement (|nu| <= w0), not
    the polar angle's jump by 2 pi r_m."""
    w = wave_cls(r_m=49.075, w0=0.5)
    for k in range(7):
        phi = k * math.pi / 2.0
        a = w.state(np.array([phi - TINY, phi, phi + TINY]))
        b = w.state(np.array([phi - TINY, phi, phi + TINY]) - (k // 2) * math.pi)
        for name in ("rho", "rho_d", "nu", "nu_d", "mu", "mu_d"):
            v = getattr(a, name)
            assert np.ptp(v) < 1e-6, (k, name, v)
            assert np.allclose(v, getattr(b, name), atol=1e-9), (k, name)
        assert np.all(np.abs(a.nu) <= w.w0)


@pytest.mark.parametrize("case", [(200, "cosine", "ring"), (100, "elliptical", "cup")],
                         ids=_ids)
def test_3d_mapping_is_continuous_where_phi_wraps(case):
    """deform_xy (the 3D engine's vertex mapping) moves the teeth at phi = k pi by no more
    than the 1e-9 rad step does, and the poses' polar angle beta is continuous."""
    d, _, wave, _ = _case(*case)
    g = d.gear
    r = g.neutral_radius_mm
    for theta, j, _k in _wrap_poses(d):
        a = 2.0 * math.pi * j / g.z_flexspline
        x1 = np.array([-0.3, 0.0, 0.3])
        y1 = np.array([0.5, 1.0, 0.8])                 # points of tooth j, frame 1
        px = (r + y1) * math.sin(a) + x1 * math.cos(a)
        py = (r + y1) * math.cos(a) - x1 * math.sin(a)
        xy = [np.array(deform_xy(g, wave, t, px, py)) for t in _ulps(theta, 1)
              + [theta - TINY, theta + TINY]]
        moved = max(float(np.max(np.abs(p - xy[0]))) for p in xy)
        assert moved < 1e-6, (theta, j, moved)
        phi = tooth_phi_rad(g, theta)[j]
        beta = poses(g, wave, np.array([phi - TINY, phi, phi + TINY])).beta
        assert np.ptp(beta) < 1e-8, (theta, j, beta)
