"""Closed triangle meshes for the interference check: the :class:`Mesh` type and the helpers
on it (numpy and manifold3d only; no CAD kernel, no design).

:class:`Mesh` holds plain arrays (vertices (n, 3) float64 in mm, faces (m, 3) int64, wound
counter-clockwise from outside). :func:`to_manifold` / :func:`from_manifold` convert to and
from ``manifold3d.Manifold`` (the boolean engine), refusing a mesh that is not a closed
oriented 2-manifold with :class:`MeshInputError`; :func:`split_by_plane`,
:func:`split_at_z_levels` and :func:`crop_to_slab` cut a closed mesh and keep it closed;
:func:`closed_manifold_problem`, :func:`signed_volume_mm3` and :func:`max_edge_angle_deg`
measure one. Lengths in mm, angles in degrees where a name says deg.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from hd_cad.errors import HdCadError

#: Vertices closer than this (mm) to a splitting plane count as lying on it.
SNAP_MM = 1.0e-7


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


def to_manifold(mesh: Mesh, what: str = "mesh"):
    """The ``manifold3d.Manifold`` of a closed oriented mesh; MeshInputError naming
    ``what`` and the fault when it is not one."""
    return _manifold(mesh, what)


def from_manifold(m) -> Mesh:
    """The :class:`Mesh` of a ``manifold3d.Manifold`` (empty arrays for an empty one)."""
    return _from_manifold(m)


def empty_mesh() -> Mesh:
    """A mesh with no vertices and no faces."""
    return Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))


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



def closed_manifold_problem(faces: np.ndarray) -> str | None:
    """Why a triangle mesh is not closed, oriented and 2-manifold, or None if it is: every
    directed edge must occur once and its reverse once."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    n = int(faces.max()) + 1 if faces.size else 1
    key = e[:, 0] * n + e[:, 1]
    uniq, counts = np.unique(key, return_counts=True)
    if np.any(counts > 1):
        return f"{int(np.sum(counts > 1))} directed edges are used twice (inconsistent " \
               "orientation or a non-manifold edge)"
    rev = e[:, 1] * n + e[:, 0]
    missing = ~np.isin(rev, uniq)
    if np.any(missing):
        return f"{int(np.sum(missing))} edges have no neighbour (the mesh is open)"
    return None


def signed_volume_mm3(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Volume enclosed by a closed triangle mesh (positive when normals point out)."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
