"""How the flexspline tooth moves in the rigid gear's frame 2 (pure numpy/scipy): the
meshing function f(s, phi) of a flank point with its derivatives, frame-2 points and
tangents of flank samples, paths of frame-1 points over the meshing cycle and the largest
radius such a point reaches (:class:`SweepKinematics`). The swept flank
(:mod:`hd_cad.sections.rigid_flank`) and the root circle
(:func:`hd_cad.sections.rigid_blank.root_radius_mm`) are built on it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from hd_cad.design import Design
from hd_cad.errors import DesignError
from hd_cad.model.conjugate import cut_depth
from hd_cad.model.kinematics import meshing, meshing_d_phi, poses, to_frame2
from hd_cad.model.profile import SEGMENTS, ToothGeometry, sample_segment, tooth_geometry
from hd_cad.model.wave import make_wave_generator

#: The meshing cycle's range of the wave generator angle phi (rad).
PHI_RANGE = (-math.pi / 2.0, math.pi / 2.0)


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


class SweepKinematics:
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
        grid = np.linspace(*PHI_RANGE, 8001)
        r = np.hypot(*self.corner(x1, y1, grid)[0].T)
        i = int(np.argmax(r))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        res = minimize_scalar(lambda ph: -float(np.hypot(*self.corner(x1, y1, ph)[0][0])),
                              bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12})
        return max(float(r[i]), -float(res.fun))
