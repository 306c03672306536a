"""The 3D interference check on triangle meshes (numpy, scipy, manifold3d; no CAD kernel).

The undeformed flexspline mesh (part frame: tooth 0 on +Y, axis +Z, ring from z = 0 to
z = b) is deformed vertex by vertex by :func:`hd_cad.check.deformation.deform_xyz` at each
wave-generator angle and intersected with the rigid gear's mesh (fixed, its own frame).
Both ``manifold3d.Manifold`` objects are built once; per angle only the flexspline's
vertex positions change (``Manifold.warp_batch``: 7 ms for the paper ring's 19k
triangles against 15 ms to rebuild the manifold from new vertex arrays; the
intersection with the rigid gear's 64k triangles, ~40-60 ms, dominates either way:
``benchmarks/bench_check.py``).

Per angle the overlap solid O = F(theta) ∩ R gives

* ``overlap_volume_mm3``: vol(O);
* ``section_volume_mm3``: vol(O) in the slab of each check section (the Voronoi cells of
  the section positions along z: for sections 0, b/2, b the slabs z < b/4, b/4..3b/4,
  z > 3b/4, of widths b/4, b/2, b/4 on the part), comparable with the 2D overlap area
  times the slab width (:func:`slab_widths_mm`);
* ``section_depth_rigid_mm`` / ``section_depth_mm`` / ``depth_mm``: penetration depths
  from distances, measured in each section's plane (:func:`section_depths`): O's
  outline there is made of pieces of the rigid outline inside the flexspline and pieces
  of the flexspline outline inside the rigid gear; a point of the first kind measures
  its distance to the flexspline outline (how deep the rigid surface reaches into the
  tooth: the 2D check's penetration, which is the rigid boundary's signed distance to
  the tooth), a point of the second kind its distance to the rigid outline.

  Why in the sections' planes, not from O's vertices in 3D: both parts end in the
  planes z = 0 and z = b, so every point of O near a face is within reach of the other
  part's end face and its 3D distance to the other surface falls to 0 there; and a
  prism's triangles span the whole face width, so O has hardly any vertex between the
  faces (on the paper's ring at k = 1.05 the 3D vertex distances gave 0.0097 mm on the
  rigid side and 0 on the flexspline's, against 0.0108 mm in 2D). In a section plane the
  distance is the same one-sided depth the 2D check computes, exact to the meshes'
  outlines and maximised along O's edges by bisection; it misses the exact geometry's
  depth by the meshes' chord error (at most the mesh tolerance).

Meshes: :class:`Mesh` holds plain arrays; :func:`prepare_flexspline` crops a flexspline
mesh to the rigid gear's axial slab (a cup's body never meets the rigid gear) and, for a
coning cup, cuts it at the sections' z so that each section carries its own deformation
coefficient. Lengths in mm, angles in radians unless a name says deg.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from hd_cad.check.deformation import cones, deform_xyz, section_positions_mm
from hd_cad.design import Design
from hd_cad.errors import HdCadError

#: Vertices closer than this (mm) to a splitting plane count as lying on it.
SNAP_MM = 1.0e-7
#: The flexspline mesh is cropped to z in [-CROP_MARGIN_MM, b + CROP_MARGIN_MM].
CROP_MARGIN_MM = 0.5
#: The outlines the depths are measured to are sampled (to find each point's nearest
#: segments) every this fraction of the mesh tolerance.
DEPTH_STEP_FRACTION = 0.25
#: The faces' sections are sliced this far (mm) inside the face width for the depths.
SLICE_INSET_MM = 1.0e-4
#: A coning mesh with more distinct z than this is deformed by interpolation in z.
MAX_Z_LEVELS = 16
#: Overlaps below this volume (mm^3) are treated as empty (boolean round-off).
EMPTY_VOLUME_MM3 = 1.0e-12


class MeshInputError(HdCadError):
    """A mesh given to the 3D check is malformed (the message names the argument)."""


# --------------------------------------------------------------------------- meshes

@dataclass(frozen=True)
class Mesh:
    """A closed, outward-oriented triangle mesh: ``vertices`` (n, 3) float64 in mm and
    ``faces`` (m, 3) int64 indices into them."""

    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        v = np.ascontiguousarray(self.vertices, dtype=np.float64)
        f = np.ascontiguousarray(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3:
            raise MeshInputError(f"Mesh.vertices must have shape (n, 3), got {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3:
            raise MeshInputError(f"Mesh.faces must have shape (m, 3), got {f.shape}")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise MeshInputError(f"Mesh.faces index vertices outside 0..{len(v) - 1}")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)

    @property
    def n_triangles(self) -> int:
        return len(self.faces)

    def volume_mm3(self, vertices: np.ndarray | None = None) -> float:
        """Enclosed volume (mm^3), optionally with other positions of the same vertices."""
        v = self.vertices if vertices is None else vertices
        a, b, c = (v[self.faces[:, i]] for i in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)

    def max_edge_angle_deg(self) -> float:
        """The largest angle (deg) about the Z axis that an edge spans."""
        return max_edge_angle_deg(self.vertices, self.faces)


def max_edge_angle_deg(vertices: np.ndarray, faces: np.ndarray) -> float:
    """The largest angle (deg) about the Z axis that an edge of the mesh spans (the
    shorter way round)."""
    if not len(faces):
        return 0.0
    a = np.arctan2(vertices[:, 1], vertices[:, 0])
    e = _edges(faces)
    d = np.abs(np.angle(np.exp(1j * (a[e[:, 0]] - a[e[:, 1]]))))
    return float(np.degrees(d.max()))


def _edges(faces: np.ndarray) -> np.ndarray:
    return np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])


def _checked(make: Callable[[], object], what: str):
    """The Manifold that ``make()`` returns, or MeshInputError ``"{what} (ErrorName)"`` when
    it failed. manifold3d 3.x returns a Manifold with an error status (and its queries then
    read as empty: a failed boolean would pass for no overlap); 4.x raises ManifoldError,
    whose ``code`` is that status, from constructors, warps and queries (booleans stay
    lazy: ``status()`` reads their error without raising in both)."""
    import manifold3d

    raised = getattr(manifold3d, "ManifoldError", None)      # 4.x only
    try:
        m = make()
    except Exception as exc:
        if raised is None or not isinstance(exc, raised):
            raise
        code = getattr(exc, "code", None)
        raise MeshInputError(f"{what} ({code.name if code is not None else exc})") from None
    status = m.status()
    if status != manifold3d.Error.NoError:
        raise MeshInputError(f"{what} ({status.name})")
    return m


def _manifold(mesh: Mesh, what: str):
    import manifold3d

    problem = f"{what}: not a closed oriented 2-manifold mesh"
    m = _checked(lambda: manifold3d.Manifold(manifold3d.Mesh64(
        vert_properties=np.ascontiguousarray(mesh.vertices),
        tri_verts=np.ascontiguousarray(mesh.faces.astype(np.uint64)))), problem)
    if m.is_empty():
        raise MeshInputError(f"{problem} ({manifold3d.Error.NoError.name})")
    return m


def _from_manifold(m) -> Mesh:
    out = m.to_mesh64()
    return Mesh(np.array(out.vert_properties, dtype=np.float64)[:, :3].copy(),
                np.array(out.tri_verts, dtype=np.int64))


# --------------------------------------------------------------------------- splitting

def split_by_plane(mesh: Mesh, normal: Sequence[float], offset: float,
                   snap_mm: float = SNAP_MM) -> Mesh:
    """The same surface with every triangle that crosses the plane n . x = offset (``normal``
    a unit vector) split along it; vertices within ``snap_mm`` of the plane count as on
    it. Neighbouring triangles share the new vertices, so a closed mesh stays closed and
    keeps its orientation and its volume."""
    n = np.asarray(normal, dtype=float)
    v, f = mesh.vertices, mesh.faces
    d = v @ n - offset
    s = np.where(np.abs(d) <= snap_mm, 0, np.sign(d)).astype(np.int8)
    sf = s[f]
    cross = (sf.max(axis=1) > 0) & (sf.min(axis=1) < 0)
    if not cross.any():
        return mesh
    keep = f[~cross]
    fc, sc = f[cross], sf[cross]
    # rotate each crossing triangle (cyclically: orientation kept) so that vertex 0 is
    # the special one: the vertex on the plane (case "one on"), else the lone vertex on
    # its side (case "apex")
    on = sc == 0
    one_on = on.any(axis=1)
    lone = np.where(one_on[:, None], on,
                    sc != np.where((sc.sum(axis=1) > 0)[:, None], 1, -1))
    k = np.argmax(lone, axis=1)
    idx = (k[:, None] + np.arange(3)) % 3
    tri = np.take_along_axis(fc, idx, axis=1)
    # the edges the plane crosses: (1, 2) in case "one on", (0, 1) and (0, 2) in "apex"
    e_a = np.where(one_on, tri[:, 1], tri[:, 0])
    e_b = np.where(one_on, tri[:, 2], tri[:, 1])
    e_pairs = np.concatenate([np.column_stack([e_a, e_b]),
                              tri[~one_on][:, [0, 2]]])
    lo, hi = e_pairs.min(axis=1), e_pairs.max(axis=1)
    uniq, inv = np.unique(np.column_stack([lo, hi]), axis=0, return_inverse=True)
    inv = inv.ravel()
    da, db = d[uniq[:, 0]], d[uniq[:, 1]]
    t = (da / (da - db))[:, None]
    new_v = v[uniq[:, 0]] + t * (v[uniq[:, 1]] - v[uniq[:, 0]])
    base = len(v)
    m_first = base + inv[:len(tri)]              # on edge (1,2) or (0,1)
    m_second = base + inv[len(tri):]             # on edge (0,2), apex case only
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    oo = one_on
    out = [keep,
           np.column_stack([a[oo], b[oo], m_first[oo]]),
           np.column_stack([a[oo], m_first[oo], c[oo]])]
    ap = ~one_on
    m1, m2 = m_first[ap], m_second
    out += [np.column_stack([a[ap], m1, m2]),
            np.column_stack([m1, b[ap], c[ap]]),
            np.column_stack([m1, c[ap], m2])]
    return Mesh(np.vstack([v, new_v]), np.vstack(out))


def split_by_planes(mesh: Mesh, planes: Sequence[tuple[Sequence[float], float]]) -> Mesh:
    """:func:`split_by_plane` for each (unit normal, offset) in turn."""
    for normal, offset in planes:
        mesh = split_by_plane(mesh, normal, offset)
    return mesh


def split_at_z_levels(mesh: Mesh, levels: Sequence[float], snap_mm: float = SNAP_MM) -> Mesh:
    """The same surface with every triangle cut along the planes z = ``levels``.

    All planes at once, so a triangle crossing n of them becomes about 2 n + 1 triangles
    (cutting plane after plane would double the pieces at every plane): with its corners
    sorted by z (lo, mid, hi), the triangle between two neighbouring planes is the quad
    (or, holding ``mid``, the pentagon) between its long edge lo-hi and its chain
    lo-mid-hi, fanned into triangles. The cut points are shared through their (edge,
    plane), so a closed mesh stays closed, oriented and of the same volume; corners within
    ``snap_mm`` of a plane count as on it."""
    planes = np.unique(np.asarray(levels, dtype=float))
    v, f = mesh.vertices, mesh.faces
    if not planes.size or not len(f):
        return mesh
    z = v[:, 2]
    order = np.argsort(z[f], axis=1, kind="stable")
    srt = np.take_along_axis(f, order, axis=1)
    z0, z1, z2 = z[srt[:, 0]], z[srt[:, 1]], z[srt[:, 2]]
    first = np.searchsorted(planes, z0 + snap_mm, side="right")
    n = np.maximum(np.searchsorted(planes, z2 - snap_mm, side="left") - first, 0)
    cut = n > 0
    if not cut.any():
        return mesh
    keep = f[~cut]
    # a sorted triple that is a cyclic shift of the original keeps its orientation
    even = ((order[cut, 1] - order[cut, 0]) % 3) == 1
    srt, z1, first, n = srt[cut], z1[cut], first[cut], n[cut]
    n_t = len(srt)
    # one entry per (triangle, plane crossed)
    t = np.repeat(np.arange(n_t), n)
    k = first[t] + np.arange(t.size) - np.repeat(np.cumsum(n) - n, n)
    zk = planes[k]
    i0, i1, i2 = srt[t, 0], srt[t, 1], srt[t, 2]
    below = zk < z1[t] - snap_mm
    above = zk > z1[t] + snap_mm
    # the new points: on the long edge (i0, i2) always, on the chain unless at mid
    eu = np.concatenate([i0, np.where(below, i0, i1)[below | above]])
    ev = np.concatenate([i2, np.where(below, i1, i2)[below | above]])
    ek = np.concatenate([k, k[below | above]])
    lo_e, hi_e = np.minimum(eu, ev), np.maximum(eu, ev)
    keys, inv = np.unique(np.column_stack([lo_e, hi_e, ek]), axis=0, return_inverse=True)
    inv = inv.ravel()
    pu, pv = v[keys[:, 0]], v[keys[:, 1]]
    frac = (planes[keys[:, 2]] - pu[:, 2]) / (pv[:, 2] - pu[:, 2])
    new_v = pu + frac[:, None] * (pv - pu)
    new_v[:, 2] = planes[keys[:, 2]]
    ids = len(v) + inv
    long_id = ids[:t.size]
    chain_id = i1.copy()
    chain_id[below | above] = ids[t.size:]
    # rungs per triangle: (lo, lo), one per plane crossed, (hi, hi)
    n_r = n + 2
    r_start = np.cumsum(n_r) - n_r
    rung_l = np.empty(n_r.sum(), dtype=np.int64)
    rung_s = np.empty_like(rung_l)
    rung_l[r_start], rung_s[r_start] = srt[:, 0], srt[:, 0]
    last = r_start + n_r - 1
    rung_l[last], rung_s[last] = srt[:, 2], srt[:, 2]
    inner = np.repeat(r_start + 1, n) + (np.arange(t.size) - np.repeat(np.cumsum(n) - n, n))
    rung_l[inner], rung_s[inner] = long_id, chain_id
    # pieces r = 0..n between rungs r and r + 1; mid goes into one unless on a plane
    n_p = n + 1
    pt = np.repeat(np.arange(n_t), n_p)
    pr = np.arange(pt.size) - np.repeat(np.cumsum(n_p) - n_p, n_p)
    a = r_start[pt] + pr
    la, sa, lb, sb = rung_l[a], rung_s[a], rung_l[a + 1], rung_s[a + 1]
    on_plane = np.zeros(n_t, dtype=bool)
    np.logical_or.at(on_plane, t, ~(below | above))
    mid_piece = np.clip(np.searchsorted(planes, z1, side="left") - first, 0, n)
    has_mid = (pr == mid_piece[pt]) & ~on_plane[pt]
    mid = srt[pt, 1]
    tris = [np.column_stack([la, lb, sb]),
            np.column_stack([la, sb, np.where(has_mid, mid, sa)]),
            np.column_stack([la, mid, sa])[has_mid]]
    flip = [even[pt], even[pt], even[pt][has_mid]]
    out = []
    for tri, fl in zip(tris, flip):
        tri = np.where(fl[:, None], tri[:, ::-1], tri)
        ok = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])
        out.append(tri[ok])
    return Mesh(np.vstack([v, new_v]), np.vstack([keep] + out))


def axial_planes(z1: int, refine_angle_deg: float | None) -> list[tuple[tuple, float]]:
    """Planes through the Z axis on every pitch-cell boundary of a z1-tooth flexspline
    (cell j centred at the clockwise angle 2 pi j / z1 from +Y, boundaries half a pitch
    either side), each cell further split evenly so that no wedge exceeds
    ``refine_angle_deg``. A plane through the axis cuts the ring twice, so planes cover
    half a turn; an even z1 puts both cuts on cell boundaries."""
    pitch = 360.0 / z1
    per = 1 if refine_angle_deg is None else max(1, math.ceil(pitch / refine_angle_deg - 1e-9))
    step = pitch / per
    n_half = z1 * per // 2 if z1 % 2 == 0 else z1 * per
    angles = 0.5 * pitch + step * np.arange(n_half)           # clockwise from +Y
    out = []
    for a in np.radians(angles):
        # the plane holding the direction (sin a, cos a, 0) and the axis
        out.append(((math.cos(a), -math.sin(a), 0.0), 0.0))
    return out


# --------------------------------------------------------------------------- preparation

@dataclass(frozen=True)
class PreparedFlexspline:
    """The flexspline mesh the 3D check deforms (see :func:`prepare_flexspline`).

    ``mesh``: cropped and split; ``z_levels_mm``: the z planes it was cut at;
    ``max_edge_angle_deg`` / ``source_max_edge_angle_deg``: the largest angle about the
    axis an edge spans after / before the splits; ``source_triangles``: triangles of the
    mesh given; ``cell_split`` / ``refine_angle_deg``: the options used."""

    mesh: Mesh
    z_levels_mm: np.ndarray
    max_edge_angle_deg: float
    source_max_edge_angle_deg: float
    source_triangles: int
    cell_split: bool
    refine_angle_deg: float | None

    @property
    def n_triangles(self) -> int:
        return self.mesh.n_triangles


def crop_to_slab(mesh: Mesh, z_lo: float, z_hi: float) -> Mesh:
    """The closed mesh of the solid's part with z_lo <= z <= z_hi (cut faces capped by
    manifold3d); the mesh itself when it lies within."""
    z = mesh.vertices[:, 2]
    if z.min() >= z_lo and z.max() <= z_hi:
        return mesh
    m = _manifold(mesh, "flexspline mesh")
    if z.min() < z_lo:
        m = m.trim_by_plane((0.0, 0.0, 1.0), z_lo)
    if z.max() > z_hi:
        m = m.trim_by_plane((0.0, 0.0, -1.0), -z_hi)
    m = _checked(lambda: m, f"flexspline mesh cropped to z = {z_lo}..{z_hi} mm")
    if m.is_empty():
        raise MeshInputError(f"flexspline mesh: nothing of it lies in z = {z_lo}..{z_hi} mm")
    return _from_manifold(m)


def prepare_flexspline(design: Design, mesh: Mesh, refine_angle_deg: float | None = None, *,
                       cell_split: bool = False, z_sections_mm: Sequence[float] | None = None,
                       crop_margin_mm: float = CROP_MARGIN_MM) -> PreparedFlexspline:
    """The undeformed flexspline mesh made ready for :func:`check_3d`.

    * Crop to z in [-margin, b + margin]: the rigid gear spans z = 0..b, a cup's body
      below never meets it (the cup's 22k triangles become ~21k, its hub and diaphragm
      gone).
    * z levels (a coning cup only): the deformation coefficient varies with z, so the
      mesh is cut at the sections' positions (``z_sections_mm``, default the
      ``design.check.sections`` of :func:`section_positions_mm`) strictly inside the
      part: each section then carries vertices deformed with its own coefficient. A ring
      (or ``coning = "none"``) needs none: its mapping does not depend on z.
    * ``cell_split``: also cut along the planes through the axis on the pitch-cell
      boundaries, so that every triangle lies in one cell and moves rigidly with it;
      ``refine_angle_deg``: cut every cell further so that no edge spans more than this
      angle about the axis. Both off by default: the teeth lie inside their cells
      already (the mapping carries them exactly), only the rim's and root lands'
      triangles cross cells, and on the paper's ring neither option changes the overlap
      volume measurably (to 1e-8) while 0.2 deg multiplies the triangles by 8
      (``benchmarks/bench_check.py``).

    Raises:
        MeshInputError: the mesh has nothing in the slab or is not a closed manifold.
    """
    b = design.gear.face_width_mm
    source_angle = mesh.max_edge_angle_deg()
    out = crop_to_slab(mesh, -crop_margin_mm, b + crop_margin_mm)
    levels = np.empty(0)
    if cones(design):
        zs = (section_positions_mm(design, design.check.sections) if z_sections_mm is None
              else np.asarray(z_sections_mm, dtype=float))
        zmin, zmax = out.vertices[:, 2].min(), out.vertices[:, 2].max()
        levels = np.unique(zs[(zs > zmin + SNAP_MM) & (zs < zmax - SNAP_MM)])
        out = split_at_z_levels(out, levels)
    if cell_split or refine_angle_deg is not None:
        out = split_by_planes(out, axial_planes(design.gear.z_flexspline, refine_angle_deg))
    return PreparedFlexspline(mesh=out, z_levels_mm=levels,
                              max_edge_angle_deg=out.max_edge_angle_deg(),
                              source_max_edge_angle_deg=source_angle,
                              source_triangles=mesh.n_triangles, cell_split=cell_split,
                              refine_angle_deg=refine_angle_deg)


def deform_vertices(design: Design, theta_rad: float, xyz: np.ndarray,
                    max_levels: int = MAX_Z_LEVELS) -> np.ndarray:
    """:func:`hd_cad.check.deformation.deform_xyz` of the vertices (n, 3) at ``theta_rad``.

    A coning design evaluates one wave generator per distinct z; when the vertices sit on
    more than ``max_levels`` of them (a cup split along planes through the axis), each
    vertex is instead interpolated linearly in z between the deformations at about
    ``max_levels`` levels (half the most used ones, half evenly spaced), exact on those.
    The mapping is smooth in z (the coefficient is linear in z and the pose nearly
    linear in it), so the error is second order: below 1e-5 mm on the paper cup."""
    xyz = np.asarray(xyz, dtype=float)
    if not cones(design):
        return deform_xyz(design, theta_rad, xyz)
    z = np.round(xyz[:, 2], 6)
    levels, counts = np.unique(z, return_counts=True)
    if len(levels) <= max_levels:
        return deform_xyz(design, theta_rad, xyz)
    half = max_levels // 2
    pick = levels[np.argsort(-counts, kind="stable")[:half]]
    grid = np.unique(np.concatenate([pick, np.linspace(levels[0], levels[-1], half)]))
    i = np.clip(np.searchsorted(grid, z, side="right") - 1, 0, len(grid) - 2)
    w = (z - grid[i]) / (grid[i + 1] - grid[i])
    lo, hi = xyz.copy(), xyz.copy()
    lo[:, 2], hi[:, 2] = grid[i], grid[i + 1]
    d_lo, d_hi = deform_xyz(design, theta_rad, lo), deform_xyz(design, theta_rad, hi)
    out = xyz.copy()
    out[:, :2] = (1.0 - w)[:, None] * d_lo[:, :2] + w[:, None] * d_hi[:, :2]
    return out


def deformed_mesh(design: Design, mesh: Mesh, theta_rad: float) -> Mesh:
    """The flexspline mesh deformed at ``theta_rad`` (same faces, moved vertices)."""
    return Mesh(deform_vertices(design, float(theta_rad), mesh.vertices), mesh.faces)


# --------------------------------------------------------------------------- the check

def slab_bounds_mm(z_sections_mm: Sequence[float]) -> np.ndarray:
    """Bounds (S + 1,) of the sections' slabs: -inf, the midpoints, +inf (sorted input)."""
    z = np.asarray(z_sections_mm, dtype=float)
    return np.concatenate([[-np.inf], 0.5 * (z[1:] + z[:-1]), [np.inf]])


def slab_widths_mm(design: Design, z_sections_mm: Sequence[float]) -> np.ndarray:
    """Width (S,) of each section's slab within the face width 0..b."""
    bnd = np.clip(slab_bounds_mm(z_sections_mm), 0.0, design.gear.face_width_mm)
    return np.diff(bnd)


@dataclass(frozen=True)
class Check3D:
    """3D results: per angle (A,) and per angle and section (A, S).

    ``overlap_volume_mm3``: volume the deformed flexspline shares with the rigid gear;
    ``section_volume_mm3``: that volume in each section's slab (:func:`slab_bounds_mm`);
    ``section_depth_rigid_mm``: how deep the rigid outline reaches into the flexspline in
    the plane of each section (the 2D check's penetration, measured on the meshes);
    ``section_depth_mm``: the larger of that and the flexspline outline's depth into the
    rigid gear; ``depth_mm``: the largest section depth per angle (0 without overlap;
    see :func:`section_depths`); ``overlap_triangles``: triangles of the overlap solid.
    """

    theta_deg: np.ndarray
    z_mm: np.ndarray
    overlap_volume_mm3: np.ndarray
    section_volume_mm3: np.ndarray
    section_depth_mm: np.ndarray
    section_depth_rigid_mm: np.ndarray
    overlap_triangles: np.ndarray
    flex_triangles: int
    rigid_triangles: int
    max_edge_angle_deg: float
    seconds_per_angle: float
    setup_seconds: float

    @property
    def depth_mm(self) -> np.ndarray:
        """(A,) the deepest penetration over the sections (mm)."""
        return self.section_depth_mm.max(axis=1)

    @property
    def worst_index(self) -> int:
        """Index of the angle with the largest overlap volume."""
        return int(np.argmax(self.overlap_volume_mm3)) if self.overlap_volume_mm3.size else 0


def _segments(cs) -> np.ndarray:
    """The boundary edges (n, 2, 2) of a manifold3d CrossSection (mm)."""
    polys = [np.asarray(p, dtype=float) for p in cs.to_polygons()]
    if not polys:
        return np.zeros((0, 2, 2))
    return np.concatenate([np.stack([p, np.roll(p, -1, axis=0)], axis=1) for p in polys])


def _sample(seg: np.ndarray, step_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) along the segments, at most ``step_mm`` apart, both ends included,
    and the segment index (N,) of each."""
    length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    n = np.maximum(1, np.ceil(length / step_mm).astype(np.int64))
    sid = np.repeat(np.arange(len(seg)), n + 1)
    start = np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)
    t = (np.arange(sid.size) - start) / n[sid]
    a, b = seg[sid, 0], seg[sid, 1]
    return a + t[:, None] * (b - a), sid


def _point_segment_distance(p: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Distance (mm) of points (n, 2) to segments (n, 2, 2), pairwise."""
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    ll = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(ll > 0.0, ll, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


class _Outline:
    """Boundary segments of a section near a region, for exact distance queries."""

    def __init__(self, seg: np.ndarray, step_mm: float):
        from scipy.spatial import cKDTree

        self.seg = seg
        pts, self.sid = _sample(seg, step_mm) if len(seg) else (np.zeros((0, 2)), None)
        self.tree = cKDTree(pts) if len(pts) else None

    def distance(self, p: np.ndarray, k: int = 8) -> np.ndarray:
        """Distance (mm) of points (n, 2) to the outline: exact to the segments of the
        ``k`` nearest sample points (the nearest segment is among them unless the
        outline folds back within a sample step)."""
        if self.tree is None or not len(p):
            return np.full(len(p), np.inf)
        k = min(k, self.tree.n)
        _, nn = self.tree.query(p, k=k)
        nn = nn.reshape(len(p), k)
        segs = self.sid[nn]                                           # (n, k)
        d = _point_segment_distance(np.repeat(p, k, axis=0), self.seg[segs.ravel()])
        return d.reshape(len(p), k).min(axis=1)


def _near_segments(seg: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """The segments whose bounding box meets one of the boxes (m, 2, 2: lo, hi)."""
    if not len(seg) or not len(boxes):
        return seg[:0]
    lo, hi = seg.min(axis=1), seg.max(axis=1)
    some = np.flatnonzero(np.all(hi >= boxes[:, 0].min(axis=0), axis=1)
                          & np.all(lo <= boxes[:, 1].max(axis=0), axis=1))
    lo, hi = lo[some], hi[some]
    hit = np.zeros(len(some), dtype=bool)
    for blo, bhi in boxes:      # one per connected piece of the overlap
        hit |= np.all(hi >= blo, axis=1) & np.all(lo <= bhi, axis=1)
    return seg[some[hit]]


def _max_distance(edges: np.ndarray, outline: _Outline, tol_mm: float) -> float:
    """The largest distance (mm, within ``tol_mm``) from a point on the edges (n, 2, 2) to
    the outline, by bisection: the distance is 1-Lipschitz, so on an edge of length L
    with end distances d_a, d_b it is at most (d_a + d_b + L) / 2; edges whose bound
    exceeds the best distance found by more than ``tol_mm`` are halved."""
    if not len(edges):
        return 0.0
    a, b = edges[:, 0], edges[:, 1]
    da, db = outline.distance(a), outline.distance(b)
    best = float(max(da.max(), db.max()))
    for _ in range(60):
        bound = 0.5 * (da + db + np.linalg.norm(b - a, axis=1))
        live = bound > best + tol_mm
        if not live.any():
            break
        a, b, da, db = a[live], b[live], da[live], db[live]
        m = 0.5 * (a + b)
        dm = outline.distance(m)
        best = max(best, float(dm.max()))
        a, b = np.concatenate([a, m]), np.concatenate([m, b])
        da, db = np.concatenate([da, dm]), np.concatenate([dm, db])
    return best


def section_depths(overlap_cs, flex_cs, rigid_seg: np.ndarray, step_mm: float,
                   tol_mm: float | None = None) -> tuple[float, float]:
    """Penetration depths (mm) in one section from the slices of the overlap O, of the
    deformed flexspline and (as segments) of the rigid gear.

    O's outline is made of pieces of the rigid outline inside the flexspline and pieces
    of the flexspline outline inside the rigid gear (an edge of O belongs to the outline
    its midpoint is nearer). The largest distance from a rigid piece to the flexspline
    outline is the rigid surface's depth into the flexspline (what the 2D check calls
    penetration: the rigid boundary's distance into the tooth), the largest from a
    flexspline piece to the rigid outline the flexspline's depth into the rigid gear.
    Distances are exact to the outlines' segments and maximised along O's edges by
    bisection to ``tol_mm`` (default ``step_mm / 100``). Returns (rigid depth,
    flexspline depth)."""
    o_seg = _segments(overlap_cs)
    if not len(o_seg):
        return 0.0, 0.0
    boxes = []
    for piece in overlap_cs.decompose():
        (x0, y0, x1, y1) = piece.bounds()
        grow = math.hypot(x1 - x0, y1 - y0)    # O's outline bounds the distances
        boxes.append(((x0 - grow, y0 - grow), (x1 + grow, y1 + grow)))
    boxes = np.asarray(boxes, dtype=float)
    f_out = _Outline(_near_segments(_segments(flex_cs), boxes), step_mm)
    r_out = _Outline(_near_segments(rigid_seg, boxes), step_mm)
    mid = o_seg.mean(axis=1)
    on_rigid = r_out.distance(mid) <= f_out.distance(mid)
    tol = 0.01 * step_mm if tol_mm is None else tol_mm
    return (_max_distance(o_seg[on_rigid], f_out, tol),
            _max_distance(o_seg[~on_rigid], r_out, tol))


def check_3d(design: Design, flex_mesh: Mesh | PreparedFlexspline, rigid_mesh: Mesh,
             thetas_rad: Sequence[float], z_sections_mm: Sequence[float] | None = None,
             progress: Callable[[int, int], None] | None = None,
             depths: bool = True) -> Check3D:
    """Intersect the deformed flexspline with the rigid gear at each angle.

    Args:
        design: gives the kinematics (gear, wave generator, coning settings).
        flex_mesh: the UNDEFORMED flexspline mesh in its part frame, best from
            :func:`prepare_flexspline` (a plain :class:`Mesh` is used as it is).
        rigid_mesh: the rigid gear's mesh in its own frame (tooth space 0 on +Y).
        thetas_rad: wave-generator angles (A,), e.g.
            :func:`hd_cad.check.engine2d.wave_angles_rad`.
        z_sections_mm: section positions (S,), sorted (default: ``design.check.sections``
            of :func:`hd_cad.check.deformation.section_positions_mm`).
        progress: called with (angles done, angles) after each angle.
        depths: compute the section depths (else NaN where O is not empty); their
            search samples the outlines every ``DEPTH_STEP_FRACTION`` x
            ``design.check.mesh_tolerance_mm``.

    Raises:
        MeshInputError: a mesh is not a closed oriented manifold, or the sections are not
            increasing. HdCadError: a ``[check]`` setting is out of range.
    """
    design.check.check(design.gear)
    t0 = time.perf_counter()
    prepared = flex_mesh if isinstance(flex_mesh, PreparedFlexspline) else None
    fmesh = prepared.mesh if prepared is not None else flex_mesh
    zs = (section_positions_mm(design, design.check.sections) if z_sections_mm is None
          else np.asarray(z_sections_mm, dtype=float))
    if zs.ndim != 1 or not zs.size or np.any(np.diff(zs) <= 0.0):
        raise MeshInputError(f"z_sections_mm must be increasing positions, got {zs!r}")
    thetas = np.asarray(thetas_rad, dtype=float).ravel()
    base = _manifold(fmesh, "flexspline mesh")
    rigid = _manifold(rigid_mesh, "rigid gear mesh")
    bounds = slab_bounds_mm(zs)
    b = design.gear.face_width_mm
    # depths are measured in the sections' planes, the faces' just inside the part
    z_cut = np.clip(zs, SLICE_INSET_MM, b - SLICE_INSET_MM)
    step = DEPTH_STEP_FRACTION * design.check.mesh_tolerance_mm
    rigid_seg = [_segments(rigid.slice(float(z))) for z in z_cut] if depths else []
    n_a, n_s = len(thetas), len(zs)
    vol = np.zeros(n_a)
    sec = np.zeros((n_a, n_s))
    dep = np.zeros((n_a, n_s))
    dep_r = np.zeros((n_a, n_s))
    n_tri = np.zeros(n_a, dtype=np.int64)
    setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    for i, theta in enumerate(thetas):
        th = float(theta)
        at = f"flexspline mesh deformed at {math.degrees(th):.6g} deg"
        warped = _checked(lambda th=th: base.warp_batch(
            lambda x: deform_vertices(design, th, x)), at)
        o = _checked(lambda: warped ^ rigid, f"{at}: intersection with the rigid gear mesh")
        v = o.volume() if not o.is_empty() else 0.0
        if v > EMPTY_VOLUME_MM3:
            vol[i] = v
            cuts = [_checked(lambda c=c: o.trim_by_plane((0.0, 0.0, -1.0), -float(c)),
                             f"{at}: overlap below z = {c:.6g} mm") for c in bounds[1:-1]]
            below = [0.0] + [cut.volume() for cut in cuts] + [v]
            sec[i] = np.diff(below)
            n_tri[i] = o.num_tri()
            for j, z in enumerate(z_cut):
                if not depths:
                    dep[i, j] = dep_r[i, j] = np.nan
                    continue
                o_cs = o.slice(float(z))
                if o_cs.is_empty():
                    continue
                d_r, d_f = section_depths(o_cs, warped.slice(float(z)), rigid_seg[j], step)
                dep_r[i, j], dep[i, j] = d_r, max(d_r, d_f)
        if progress is not None:
            progress(i + 1, n_a)
    per = (time.perf_counter() - t1) / max(n_a, 1)
    return Check3D(theta_deg=np.degrees(thetas), z_mm=zs, overlap_volume_mm3=vol,
                   section_volume_mm3=sec, section_depth_mm=dep, section_depth_rigid_mm=dep_r,
                   overlap_triangles=n_tri, flex_triangles=fmesh.n_triangles,
                   rigid_triangles=rigid_mesh.n_triangles,
                   max_edge_angle_deg=(prepared.max_edge_angle_deg if prepared is not None
                                       else fmesh.max_edge_angle_deg()),
                   seconds_per_angle=per, setup_seconds=setup)
