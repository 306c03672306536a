"""Placing the flexspline tooth in the rigid-gear frame X2O2Y2, and the meshing function.

(x2, y2) = R(psi) (x1, y1) + rho (sin beta, cos beta), with R(psi) the paper's matrix,
beta = (z2 - z1) phi / z2 + nu / r_m and psi = mu + beta (docs/model.md section 3).

The meshing function f = dx2/dphi dy2/ds - dy2/dphi dx2/ds reduces, for a unit tangent
t = (x1', y1') of the arc-length parametrised flank, to

    f(s, phi) = psi'(phi) (p . t)(s) + u(phi) t_y(s) - v(phi) t_x(s)

with (u, v) = R(psi)^T d/dphi [rho (sin beta, cos beta)]: a sum of three outer products, so
f on an (s, phi) grid is one matrix product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hd_cad.design import GearData
from hd_cad.model.wave import WaveGenerator, WaveState


@dataclass(frozen=True)
class Poses:
    """Tooth-frame placement at angles ``phi`` (rad); every field has the shape of ``phi``.

    ``beta, psi`` in rad and ``rho`` in mm with phi-derivatives ``_d``/``_dd``; ``u, v`` (mm
    per rad) the origin's velocity in tooth axes, ``u_d, v_d`` their phi-derivatives.
    """

    phi: np.ndarray
    rho: np.ndarray
    rho_d: np.ndarray
    beta: np.ndarray
    beta_d: np.ndarray
    psi: np.ndarray
    psi_d: np.ndarray
    psi_dd: np.ndarray
    u: np.ndarray
    v: np.ndarray
    u_d: np.ndarray
    v_d: np.ndarray


def poses(gear: GearData, wave: WaveGenerator, phi_rad: np.ndarray) -> Poses:
    """Poses of the tooth frame at ``phi_rad`` for this gear and wave generator."""
    w: WaveState = wave.state(phi_rad)
    ratio = (gear.z_rigid - gear.z_flexspline) / gear.z_rigid
    r_m = wave.r_m
    beta = ratio * w.phi + w.nu / r_m
    beta_d = ratio + w.nu_d / r_m
    beta_dd = w.nu_dd / r_m
    psi = w.mu + beta
    psi_d = w.mu_d + beta_d
    psi_dd = w.mu_dd + beta_dd
    sm, cm = np.sin(w.mu), np.cos(w.mu)
    rb = w.rho * beta_d
    rb_d = w.rho_d * beta_d + w.rho * beta_dd
    u = -w.rho_d * sm + rb * cm
    v = w.rho_d * cm + rb * sm
    u_d = -w.rho_dd * sm - w.rho_d * w.mu_d * cm + rb_d * cm - rb * w.mu_d * sm
    v_d = w.rho_dd * cm - w.rho_d * w.mu_d * sm + rb_d * sm + rb * w.mu_d * cm
    return Poses(phi=w.phi, rho=w.rho, rho_d=w.rho_d, beta=beta, beta_d=beta_d, psi=psi,
                 psi_d=psi_d, psi_dd=psi_dd, u=u, v=v, u_d=u_d, v_d=v_d)


def to_frame2(p: Poses, x1, y1):
    """Frame-1 points (x1, y1) placed at poses ``p`` (shapes broadcast); returns (x2, y2) mm."""
    c, s = np.cos(p.psi), np.sin(p.psi)
    x2 = c * x1 + s * y1 + p.rho * np.sin(p.beta)
    y2 = -s * x1 + c * y1 + p.rho * np.cos(p.beta)
    return x2, y2


def to_frame1(p: Poses, x2, y2):
    """Inverse of :func:`to_frame2`: frame-2 points seen from the tooth at poses ``p``."""
    c, s = np.cos(p.psi), np.sin(p.psi)
    dx = x2 - p.rho * np.sin(p.beta)
    dy = y2 - p.rho * np.cos(p.beta)
    return c * dx - s * dy, s * dx + c * dy


def pose_matrix(p: Poses) -> np.ndarray:
    """The phi-factor of f: shape (n_phi, 3), columns (psi', u, -v)."""
    return np.column_stack([np.ravel(p.psi_d), np.ravel(p.u), -np.ravel(p.v)])


def pose_matrix_d(p: Poses) -> np.ndarray:
    """The phi-derivative of :func:`pose_matrix`: columns (psi'', u', -v')."""
    return np.column_stack([np.ravel(p.psi_dd), np.ravel(p.u_d), -np.ravel(p.v_d)])


def flank_matrix(x1, y1, tx, ty) -> np.ndarray:
    """The s-factor of f: shape (3, n) with rows (p.t, t_y, t_x)."""
    return np.vstack([np.ravel(x1 * tx + y1 * ty), np.ravel(ty), np.ravel(tx)])


def meshing(p: Poses, x1, y1, tx, ty):
    """f(s, phi) elementwise (shapes broadcast); mm^2/rad."""
    return p.psi_d * (x1 * tx + y1 * ty) + p.u * ty - p.v * tx


def meshing_d_phi(p: Poses, x1, y1, tx, ty):
    """df/dphi elementwise (shapes broadcast)."""
    return p.psi_dd * (x1 * tx + y1 * ty) + p.u_d * ty - p.v_d * tx
