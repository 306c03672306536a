"""Brute-force 2D interference figures for the tests, independent of hd_cad.check.engine2d:
the whole deformed flexspline outline (every primitive of every tooth, densely sampled,
each point mapped by hd_cad.check.deformation) against the densely sampled rigid boundary, with
shapely doing the geometry."""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from hd_cad.check.deformation import deform_xy
from hd_cad.sections.flexspline import outer_loop
from hd_cad.model.profile import tooth_geometry

PER_PRIMITIVE = 200       # flexspline points per primitive (chord error ~ 2 nm)
PER_RIGID = 600           # rigid points per primitive


def deformed_flexspline(design, wave, theta_rad: float, tooth_design=None):
    """The deformed outer outline, shape (z1, 8 * PER_PRIMITIVE, 2), counter-clockwise:
    row i is the loop's tooth i, which is the clockwise tooth j = -i mod z1."""
    src = tooth_design or design
    loop = outer_loop(design.gear, tooth_geometry(src.gear, src.tooth))
    z1 = design.gear.z_flexspline
    pts = np.stack([p.sample(PER_PRIMITIVE) for p in loop.items])      # (8 z1, n, 2)
    pts = pts.reshape(z1, 8 * PER_PRIMITIVE, 2)
    X, Y = deform_xy(design.gear, wave, theta_rad, pts[..., 0], pts[..., 1])
    return np.stack([X, Y], axis=-1)


def rigid_boundary(rs) -> np.ndarray:
    """The rigid gear's toothed loop, densely sampled, shape (N, 2)."""
    return np.vstack([p.sample(PER_RIGID) for p in rs.toothed_loop.items])


def _material(flex: np.ndarray):
    """The deformed flexspline's outer outline as a valid polygon (adjacent cells meet to
    a fraction of a micron, which can leave slivers; make_valid removes them)."""
    return shapely.make_valid(Polygon(flex.reshape(-1, 2)))


def tooth_clearance(flex: np.ndarray, rigid: np.ndarray, j: int) -> float:
    """Least distance (mm) from tooth j's own flanks and top (its 7 primitives, not the
    root lands) to the rigid boundary points near it; negative (minus the depth of the
    deepest point) where rigid points lie inside that tooth."""
    z1 = flex.shape[0]
    i = (-j) % z1
    tooth = flex[i, :7 * PER_PRIMITIVE]
    near = rigid[np.hypot(*(rigid - tooth.mean(axis=0)).T) < 1.5]
    d = shapely.distance(LineString(tooth), shapely.points(near))
    poly = Polygon(np.vstack([tooth, tooth[:1]]))
    inside = shapely.contains_xy(poly, near[:, 0], near[:, 1])
    return float(-d[inside].max()) if inside.any() else float(d.min())


def overlap_area(flex: np.ndarray, rs, rigid: np.ndarray) -> float:
    """Area (mm^2) shared by the deformed flexspline and the rigid gear's material."""
    whole = _material(flex)
    r_out = rs.outer_radius_mm
    outside = Polygon(r_out * np.column_stack([np.cos(np.linspace(0, 2 * math.pi, 720)),
                                               np.sin(np.linspace(0, 2 * math.pi, 720))]),
                      [rigid[::-1]]).buffer(0)
    return float(whole.intersection(outside).area)
