"""Wave generators (docs/model.md section 3) against independent numerical computations:
central finite differences of every returned quantity, a quadrature of the ellipse's
perimeter, chord sums along the deformed neutral line, and the normal of the numerically
differentiated curve.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from hd_cad.design import GearData, WaveGeneratorSpec
from hd_cad.errors import DesignFileError
from hd_cad.model.wave import CosineWave, EllipticalWave, make_wave_generator

from helpers import wrap_angle

GEAR = GearData()
R_M = GEAR.neutral_radius_mm          # 49.025 mm
M = GEAR.module_mm

# k = 1 is the default; k = 2 and a small k exercise a larger / smaller deformation.
WAVES = [
    CosineWave(r_m=R_M, w0=1.0 * M),
    CosineWave(r_m=R_M, w0=2.0 * M),
    EllipticalWave(r_m=R_M, w0=1.0 * M),
    EllipticalWave(r_m=R_M, w0=2.0 * M),
    EllipticalWave(r_m=R_M, w0=0.1 * M),
]
WAVE_IDS = [f"{type(w).__name__}-w0={w.w0}" for w in WAVES]
waves = pytest.mark.parametrize("wave", WAVES, ids=WAVE_IDS)

# Avoid phi = 0 and +-pi/2 exactly only to sample generic points; the grid includes
# points close to both axes.
PHI = np.linspace(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, 37)


def test_r_m_is_mid_wall_under_the_root():
    assert R_M == pytest.approx(0.5 * 200 / 2 - 0.55 - 0.85 / 2, abs=1e-12)


def _fd(wave, field, h):
    return (getattr(wave.state(PHI + h), field) - getattr(wave.state(PHI - h), field)) / (2 * h)


# (quantity, its derivative field, step h, absolute tolerance).
# Central differences err by h^2 |f'| / 6 + eps |f| / h. With h = 2e-5 rad:
#  * rho (~50 mm), nu: the third derivatives of rho, rho_d, nu, nu_d are at most 16 w0 =
#    16 mm (w0 = 1 mm): truncation 4e-10 * 16 / 6 ~ 1.1e-9, rounding 50 * 2.2e-16 / 2e-5
#    ~ 5.5e-10 (plus ~5e-11 from the ellipse's Newton-solved anomaly): tolerance 1e-8 mm/rad.
#  * mu ~ 2 w0 sin(2 phi) / r_m: third derivatives of mu, mu_d at most 32 w0 / r_m ~ 0.65:
#    truncation 4e-10 * 0.65 / 6 ~ 4.4e-11, rounding negligible: tolerance 2e-10 rad/rad.
FD_CASES = [
    ("rho", "rho_d", 2e-5, 1e-8),
    ("rho_d", "rho_dd", 2e-5, 1e-8),
    ("nu", "nu_d", 2e-5, 1e-8),
    ("nu_d", "nu_dd", 2e-5, 1e-8),
    ("mu", "mu_d", 2e-5, 2e-10),
    ("mu_d", "mu_dd", 2e-5, 2e-10),
]


@waves
@pytest.mark.parametrize("value,deriv,h,tol", FD_CASES, ids=[c[1] for c in FD_CASES])
def test_derivatives_match_central_differences(wave, value, deriv, h, tol):
    st = wave.state(PHI)
    np.testing.assert_allclose(getattr(st, deriv), _fd(wave, value, h), atol=tol, rtol=0)
    # The derivative is not trivially zero (so the check has teeth).
    assert np.max(np.abs(getattr(st, deriv))) > 100 * tol


@waves
def test_second_derivatives_from_values_alone(wave):
    """rho_dd, nu_dd, mu_dd against the second difference of the values (no use of *_d).
    h = 1e-3: rounding 4 eps |f| / h^2 ~ 4e-8 for rho ~ 50 mm, truncation h^2 |f''''| / 12
    ~ 1e-6 * 32 w0 / 12 ~ 3e-6 (w0 = 1): tolerance 1e-5 mm/rad^2 (rho_dd ~ 4 w0 = 2-4)."""
    h = 1e-3
    s0, sp, sm = wave.state(PHI), wave.state(PHI + h), wave.state(PHI - h)
    for field, tol in (("rho", 1e-5), ("nu", 1e-5), ("mu", 1e-7)):
        dd = (getattr(sp, field) - 2 * getattr(s0, field) + getattr(sm, field)) / h**2
        np.testing.assert_allclose(getattr(s0, field + "_dd"), dd, atol=tol, rtol=0,
                                   err_msg=field)


@waves
def test_symmetry_and_major_axis(wave):
    st0 = wave.state(np.array([0.0, math.pi / 2]))
    # On the major axis the radius is r_m + w0, nothing is displaced or rotated.
    assert st0.rho[0] == pytest.approx(R_M + wave.w0, abs=1e-12)
    assert st0.nu[0] == pytest.approx(0.0, abs=1e-12)
    assert st0.mu[0] == pytest.approx(0.0, abs=1e-14)
    # rho even, nu and mu odd in phi.
    a, b = wave.state(PHI), wave.state(-PHI)
    np.testing.assert_allclose(a.rho, b.rho, atol=1e-10, rtol=0)
    np.testing.assert_allclose(a.nu, -b.nu, atol=1e-10, rtol=0)
    np.testing.assert_allclose(a.mu, -b.mu, atol=1e-12, rtol=0)


# --------------------------------------------------------------------------- cosine cam

@pytest.mark.parametrize("k", [1.0, 2.0])
def test_cosine_is_the_papers_cam_and_small_deformation_inextensible(k):
    wave = CosineWave(r_m=R_M, w0=k * M)
    st = wave.state(PHI)
    w = st.rho - R_M
    np.testing.assert_allclose(w, k * M * np.cos(2 * PHI), atol=1e-12, rtol=0)
    np.testing.assert_allclose(st.nu, -(k * M / 2) * np.sin(2 * PHI), atol=1e-12, rtol=0)
    # mu from the model's definition -atan(rho' / rho), rho' by finite differences.
    rho_fd = _fd(wave, "rho", 1e-5)
    np.testing.assert_allclose(st.mu, -np.arctan(rho_fd / st.rho), atol=1e-10, rtol=0)
    # Small-deformation inextensibility w + d nu / d phi = 0, with nu differentiated
    # numerically (h = 1e-5: error ~ 1e-10 * 4 w0 / 6 + 1e-16 / 1e-5; tolerance 1e-9 mm).
    dnu = _fd(wave, "nu", 1e-5)
    np.testing.assert_allclose(w + dnu, 0.0, atol=1e-9, rtol=0)


# --------------------------------------------------------------------------- elliptical cam

def _polar_points(wave, phi):
    """Deformed neutral line as the polar curve (rho, theta = phi + nu / r_m)."""
    st = wave.state(phi)
    theta = phi + st.nu / wave.r_m
    return st.rho * np.cos(theta), st.rho * np.sin(theta)


@pytest.mark.parametrize("k", [0.1, 1.0, 2.0])
def test_ellipse_perimeter_by_quadrature(k):
    wave = EllipticalWave(r_m=R_M, w0=k * M)
    a, b = wave.a, wave.b
    assert a == pytest.approx(R_M + k * M, abs=1e-12)
    assert b < R_M < a
    # Quadrature of |d/dt (a cos t, b sin t)| over one revolution (no elliptic integrals).
    per = 4.0 * quad(lambda t: math.hypot(a * math.sin(t), b * math.cos(t)), 0.0,
                     math.pi / 2, epsabs=0.0, epsrel=1e-13, limit=200)[0]
    # brentq solves b to 1e-14 mm; the quadrature (smooth integrand, one quarter by
    # symmetry) is good to 1e-13 relative: tolerance 1e-12 relative.
    assert per == pytest.approx(2 * math.pi * R_M, rel=1e-12)
    assert wave.perimeter_mm() == pytest.approx(2 * math.pi * R_M, rel=1e-12)


@pytest.mark.parametrize("k", [0.1, 1.0, 2.0])
def test_ellipse_points_lie_on_the_ellipse(k):
    wave = EllipticalWave(r_m=R_M, w0=k * M)
    x, y = _polar_points(wave, PHI)
    # Implicit equation; relative rounding of rho (~1e-16) gives ~1e-15.
    np.testing.assert_allclose((x / wave.a)**2 + (y / wave.b)**2, 1.0, atol=1e-12, rtol=0)


@pytest.mark.parametrize("k", [0.1, 1.0, 2.0])
def test_ellipse_arc_length_from_vertex_is_r_m_phi(k):
    wave = EllipticalWave(r_m=R_M, w0=k * M)
    # Dense polar curve from the vertex (phi = 0) to each target phi; chord sums
    # integrate |dP/dphi|. Chords undershoot by sum ds^3 kappa^2 / 24 = L ds^2 kappa^2 / 24;
    # with ds = r_m dphi = 49 * 1e-4 mm, kappa <= a / b^2 ~ 0.021 /mm, L <= 77 mm:
    # < 7e-8 mm. Tolerance 2e-7 mm.
    n = 15001
    for phi_end in (0.3, 0.8, math.pi / 2, -0.6):
        phi = np.linspace(0.0, phi_end, n)
        x, y = _polar_points(wave, phi)
        arc = np.sum(np.hypot(np.diff(x), np.diff(y)))
        assert arc == pytest.approx(R_M * abs(phi_end), abs=2e-7)
    # Speed |dP/dphi| from central differences of the curve equals r_m everywhere
    # (h = 1e-5: truncation h^2 r_m kappa^2 / 6 ~ 4e-16, rounding 50 eps / h ~ 1e-9).
    h = 1e-5
    xp, yp = _polar_points(wave, PHI + h)
    xm, ym = _polar_points(wave, PHI - h)
    speed = np.hypot(xp - xm, yp - ym) / (2 * h)
    np.testing.assert_allclose(speed, R_M, atol=1e-8, rtol=0)


@pytest.mark.parametrize("k", [0.1, 1.0, 2.0])
def test_ellipse_mu_is_angle_between_numerical_normal_and_radius(k):
    wave = EllipticalWave(r_m=R_M, w0=k * M)
    h = 1e-5
    xp, yp = _polar_points(wave, PHI + h)
    xm, ym = _polar_points(wave, PHI - h)
    x0, y0 = _polar_points(wave, PHI)
    tx, ty = xp - xm, yp - ym                 # tangent (counter-clockwise curve)
    nx, ny = ty, -tx                          # outward normal
    # Signed angle from the radius vector to the normal.
    angle = np.arctan2(x0 * ny - y0 * nx, x0 * nx + y0 * ny)
    # FD tangent: relative error ~ h^2 kappa^2 / 6 + 50 eps / (h r_m) ~ 1e-11 rad.
    mu = wave.state(PHI).mu
    np.testing.assert_allclose(wrap_angle(mu - angle), 0.0, atol=1e-9, rtol=0)
    assert np.max(np.abs(mu)) > 1e-3 * k       # the rotation is not trivially zero


def test_elliptical_and_cosine_agree_to_first_order_in_w0():
    """Both are inextensible with the same major-axis deflection, so they agree to first
    order in w0: the difference of rho and nu must scale like w0^2 (ratio 100 for a 10x
    w0; 5 % allows the O(w0^3) terms, w0 / r_m ~ 1 %)."""
    def diff(w0):
        e = EllipticalWave(r_m=R_M, w0=w0).state(PHI)
        c = CosineWave(r_m=R_M, w0=w0).state(PHI)
        return np.max(np.abs(e.rho - c.rho)), np.max(np.abs(e.nu - c.nu))

    small, large = diff(0.05), diff(0.5)
    for d_small, d_large in zip(small, large):
        assert d_large / d_small == pytest.approx(100.0, rel=0.05)
        assert d_large < 0.5**2 / R_M          # and the w0^2 coefficient is O(1)


def test_make_wave_generator():
    cos = make_wave_generator(GEAR, WaveGeneratorSpec())
    assert isinstance(cos, CosineWave) and cos.w0 == pytest.approx(M) and cos.r_m == R_M
    ell = make_wave_generator(GEAR, WaveGeneratorSpec(type="elliptical",
                                                      deformation_coefficient=1.3))
    assert isinstance(ell, EllipticalWave) and ell.w0 == pytest.approx(1.3 * M)
    with pytest.raises(DesignFileError):
        make_wave_generator(GEAR, WaveGeneratorSpec(type="rollers"))
