"""Triangle meshes of solids for the 3D interference check (OpenCascade's BRepMesh).

:func:`tessellate` meshes a solid at an ABSOLUTE chord tolerance and returns plain numpy
arrays: vertices (n, 3) float64 in mm and faces (m, 3) int64, every triangle wound
counter-clockwise seen from outside (normals out), vertices shared across the solid's
faces so that the mesh is closed (watertight) and 2-manifold; the result is checked.

How: ``BRepMesh_IncrementalMesh`` meshes every face with the edges discretised once, so
two faces meeting on an edge carry the same edge nodes; each face's triangulation is read
with its location (a placed face's nodes are moved by it) and its orientation (a reversed
face's triangles are flipped), and coincident nodes of neighbouring faces are merged
(within :data:`MERGE_TOLERANCE_MM`). The mesh's volume is then within the chord error of
the exact one (see :func:`chord_volume_bound_mm3`).

:func:`max_edge_angle_deg` gives the largest angle about the Z axis any mesh edge spans:
the figure that says whether a per-vertex mapping that varies with the polar angle (the
wave generator's deformation) is smooth enough on the mesh as it is. Lengths in mm.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
from OCP.TopExp import TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS

from hd_cad.check.mesh import (Mesh, closed_manifold_problem, max_edge_angle_deg,
                               signed_volume_mm3)
from hd_cad.cad.export import STL_ANGULAR_TOLERANCE_RAD, import_step, topods
from hd_cad.cad.kernel import CadError, kernel_errors

#: Nodes of neighbouring faces closer than this (mm) are one vertex. BRepMesh puts the same
#: edge nodes on both faces, so they coincide to rounding; distinct nodes of a mesh at
#: 0.001 mm or coarser lie far further apart.
MERGE_TOLERANCE_MM = 1.0e-6


class MeshError(CadError):
    """A solid's triangulation is missing, open or not 2-manifold (the message says which
    part and why)."""


def _face_triangles(face, n0: int) -> tuple[np.ndarray, np.ndarray]:
    loc = TopLoc_Location()
    tri = BRep_Tool.Triangulation_s(face, loc)
    if tri is None:
        raise MeshError("a face has no triangulation")
    trsf = loc.Transformation()
    identity = loc.IsIdentity()
    nodes = np.array([(tri.Node(i) if identity else tri.Node(i).Transformed(trsf)).Coord()
                      for i in range(1, tri.NbNodes() + 1)], dtype=np.float64)
    tris = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)],
                    dtype=np.int64).reshape(-1, 3) - 1
    if face.Orientation() == TopAbs_REVERSED:
        tris = tris[:, ::-1]
    return nodes.reshape(-1, 3), tris + n0


def merge_vertices(vertices: np.ndarray, faces: np.ndarray,
                   tolerance_mm: float = MERGE_TOLERANCE_MM) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices closer than ``tolerance_mm`` (clusters of such pairs become their
    first vertex), drop the triangles that collapse and the vertices no triangle uses.
    Returns (vertices (n', 3), faces (m', 3) int64)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(vertices)
    pairs = cKDTree(vertices).query_pairs(tolerance_mm, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    first = np.full(label.max() + 1, n)
    np.minimum.at(first, label, np.arange(n))
    f = first[label][faces]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])
    used, inverse = np.unique(f[keep], return_inverse=True)
    return vertices[used].copy(), inverse.reshape(-1, 3).astype(np.int64)


def tessellate(shape: Any, tolerance_mm: float,
               angular_tolerance_rad: float = STL_ANGULAR_TOLERANCE_RAD,
               what: str = "part") -> tuple[np.ndarray, np.ndarray]:
    """A closed, outward-oriented triangle mesh of a solid.

    Args:
        shape: a build123d/CadQuery shape or a ``TopoDS_Shape`` (one solid, or a compound
            of solids that do not touch).
        tolerance_mm: largest distance (mm) between the surface and its mesh (absolute).
        angular_tolerance_rad: largest angle between neighbouring mesh normals (rad); loose
            by default so the chord tolerance governs (as for the STL files).
        what: the part's name in error messages.

    Returns:
        vertices (n, 3) float64 (mm), faces (m, 3) int64 (counter-clockwise from outside).

    Raises:
        ValueError: a tolerance is not positive. MeshError: the mesh is not closed and
        2-manifold. CadError: the kernel failed.
    """
    if not tolerance_mm > 0.0 or not angular_tolerance_rad > 0.0:
        raise ValueError(f"mesh tolerances must be > 0, got {tolerance_mm!r} mm, "
                         f"{angular_tolerance_rad!r} rad")
    raw = topods(shape)
    with kernel_errors(f"meshing {what}"):
        BRepTools.Clean_s(raw)         # a mesh cached at another tolerance would be reused
        # the constructor meshes (a second Perform() would only walk the faces again)
        mesher = BRepMesh_IncrementalMesh(raw, float(tolerance_mm), False,
                                          float(angular_tolerance_rad), True)
        if not mesher.IsDone():
            raise MeshError(f"meshing {what} failed")
        verts, tris = [], []
        n0 = 0
        exp = TopExp_Explorer(raw, TopAbs_FACE)
        while exp.More():
            try:
                v, t = _face_triangles(TopoDS.Face_s(exp.Current()), n0)
            except MeshError as err:
                raise MeshError(f"{what}: {err}") from None
            verts.append(v)
            tris.append(t)
            n0 += len(v)
            exp.Next()
    if not tris:
        raise MeshError(f"{what} has no faces to mesh")
    vertices, faces = merge_vertices(np.vstack(verts), np.vstack(tris))
    problem = closed_manifold_problem(faces)
    if problem is not None:
        raise MeshError(f"the mesh of {what} at {tolerance_mm} mm is not watertight: "
                        f"{problem}")
    if signed_volume_mm3(vertices, faces) <= 0.0:
        raise MeshError(f"the mesh of {what} is inside out (non-positive volume)")
    return vertices, faces


def mesh_from_step(path: str | os.PathLike[str], tolerance_mm: float,
                   angular_tolerance_rad: float = STL_ANGULAR_TOLERANCE_RAD
                   ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`tessellate` of the shape in a STEP file (see :func:`import_step`)."""
    return tessellate(import_step(path), tolerance_mm, angular_tolerance_rad,
                      what=Path(path).name)


def chord_volume_bound_mm3(area_mm2: float, tolerance_mm: float) -> float:
    """A bound (mm^3) on |mesh volume - exact volume|: every surface point lies within the
    chord tolerance of the mesh, so the two differ by at most the surface area times the
    tolerance."""
    return float(area_mm2) * float(tolerance_mm)


def part_meshes(design, section=None, tolerance_mm: float | None = None,
                angular_tolerance_rad: float = STL_ANGULAR_TOLERANCE_RAD):
    """The flexspline and rigid gear of ``design`` built and meshed for the 3D check:
    (flexspline :class:`~hd_cad.check.mesh.Mesh`, rigid gear ``Mesh``), at
    ``tolerance_mm`` (default ``design.check.mesh_tolerance_mm``). ``section``: a
    :class:`~hd_cad.sections.rigid.RigidSection` already computed for the design."""
    from hd_cad.cad.parts import flexspline_solid, rigid_gear_solid

    tol = design.check.mesh_tolerance_mm if tolerance_mm is None else tolerance_mm
    flex = Mesh(*tessellate(flexspline_solid(design), tol, angular_tolerance_rad,
                            what="flexspline"))
    rigid = Mesh(*tessellate(rigid_gear_solid(design, section=section), tol,
                             angular_tolerance_rad, what="rigid_gear"))
    return flex, rigid


def flexspline_mesh(design, tolerance_mm: float | None = None,
                    angular_tolerance_rad: float = STL_ANGULAR_TOLERANCE_RAD):
    """The flexspline of ``design`` built and meshed for the 3D check (a
    :class:`~hd_cad.check.mesh.Mesh`, at ``tolerance_mm``, default the check's)."""
    from hd_cad.cad.parts import flexspline_solid

    tol = design.check.mesh_tolerance_mm if tolerance_mm is None else tolerance_mm
    return Mesh(*tessellate(flexspline_solid(design), tol, angular_tolerance_rad,
                            what="flexspline"))


def internal_gear_mesh(mesh, section=None, tolerance_mm: float | None = None,
                       angular_tolerance_rad: float = STL_ANGULAR_TOLERANCE_RAD):
    """The internal gear of one :class:`hd_cad.drive.GearMesh` (the circular spline or a
    pancake drive's dynamic spline) built on its axial range and meshed for the 3D check;
    ``section``: its RigidSection if already computed."""
    from hd_cad.cad.parts import internal_gear_solid

    tol = mesh.design.check.mesh_tolerance_mm if tolerance_mm is None else tolerance_mm
    return Mesh(*tessellate(internal_gear_solid(mesh, section=section), tol,
                            angular_tolerance_rad, what=mesh.part))


__all__ = [
    "MERGE_TOLERANCE_MM",
    "Mesh",
    "MeshError",
    "chord_volume_bound_mm3",
    "closed_manifold_problem",
    "flexspline_mesh",
    "internal_gear_mesh",
    "max_edge_angle_deg",
    "merge_vertices",
    "mesh_from_step",
    "part_meshes",
    "signed_volume_mm3",
    "tessellate",
]
