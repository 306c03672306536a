"""The interference check's verdict: one case per wave-generator angle and axial section,
from the 2D and (where sampled) the 3D engine; ``check.json``'s data and JUnit XML (no file
I/O: :mod:`hd_cad.check.write` writes them).

A case fails when its 2D penetration exceeds ``check.penetration_threshold_mm``, when its
3D overlap volume (the section's slab) exceeds ``check.overlap_volume_threshold_mm3``, or
when the engines disagree: the 2D geometry penetrates by more than the mesh tolerance and
the 3D meshes find no overlap in that slab.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree as ET

import numpy as np

from hd_cad.design import CheckSettings
from hd_cad.check.engine2d import Check2D

if TYPE_CHECKING:                                  # pragma: no cover - typing only
    from hd_cad.check.engine3d import Check3D
    from hd_cad.check.run import CheckMeshes


@dataclass(frozen=True)
class Case:
    """One wave-generator angle and axial section. Lengths in mm, areas mm^2, volumes mm^3;
    the 3D fields are None where the 3D engine did not sample the angle."""

    angle_deg: float
    z_mm: float
    k: float
    penetration_mm: float
    min_clearance_mm: float
    teeth_in_contact: int
    worst_tooth: int
    overlap_area_mm2: float                      # NaN where not computed
    overlap_volume_mm3: float | None = None      # the section's slab
    depth_3d_mm: float | None = None             # rigid surface into the flexspline, here
    failures: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return f"angle {self.angle_deg:8.3f} deg, z {self.z_mm:7.3f} mm"


@dataclass(frozen=True)
class WorstPose:
    """The case with the least clearance (the deepest 2D penetration when the parts
    collide): its wave-generator angle, section, flexspline tooth and figures; the 3D
    overlap volume of the whole pose (all sections) where the 3D engine ran there."""

    angle_deg: float
    z_mm: float
    tooth: int
    min_clearance_mm: float
    penetration_mm: float
    overlap_volume_mm3: float | None
    case: Case = field(repr=False)


@dataclass(frozen=True)
class CheckReport:
    """The check's result (:func:`hd_cad.check.run.check`): all cases, the verdict, the
    settings, where the parts came from, timings, mesh figures and the meshes.

    ``cases``: one per angle and section; ``failed`` / ``passed``: the verdict; ``worst``:
    the least-clearance pose; ``parts_source``: check.json's ``parts``;
    ``parts_provenance``: the ``--parts`` folder's :meth:`PartsCheck.to_dict
    <hd_cad.io.provenance.PartsCheck.to_dict>` (None without one); ``seconds_2d`` /
    ``seconds_3d``: wall time of the engines (3D with meshing; None without 3D angles);
    ``mesh_info``: tolerance, triangles, per-angle time; ``check_2d`` / ``check_3d``: the
    engines' arrays; ``rigid_section``: the design's rigid section the 2D engine used;
    ``meshes``: the parts' meshes as ``trimesh.Trimesh`` and the poses' (None without 3D
    angles): see :class:`hd_cad.check.run.CheckMeshes` and :meth:`worst_pose_meshes`."""

    settings: CheckSettings
    cases: tuple[Case, ...] = field(repr=False)
    parts_source: str
    n_teeth: int
    seconds_2d: float
    seconds_3d: float | None
    mesh_info: dict[str, Any] = field(default_factory=dict)
    parts_provenance: dict[str, Any] | None = field(default=None, repr=False)
    check_2d: Check2D | None = field(default=None, repr=False, compare=False)
    check_3d: "Check3D | None" = field(default=None, repr=False, compare=False)
    rigid_section: Any = field(default=None, repr=False, compare=False)
    meshes: "CheckMeshes | None" = field(default=None, repr=False, compare=False)

    @property
    def failed(self) -> tuple[Case, ...]:
        return tuple(c for c in self.cases if c.failures)

    @property
    def passed(self) -> bool:
        return not self.failed

    @property
    def worst(self) -> WorstPose:
        """The least-clearance case (what the summary line and check_worst_pose.png show)."""
        c = min(self.cases, key=lambda c: c.min_clearance_mm)
        return WorstPose(angle_deg=c.angle_deg, z_mm=c.z_mm, tooth=c.worst_tooth,
                         min_clearance_mm=c.min_clearance_mm, penetration_mm=c.penetration_mm,
                         overlap_volume_mm3=self.overlap_volume_at(c.angle_deg), case=c)

    def overlap_volume_at(self, angle_deg: float) -> float | None:
        """The 3D overlap volume (mm^3, all sections) at one of the 3D angles, else None."""
        vols = [c.overlap_volume_mm3 for c in self.cases
                if c.angle_deg == angle_deg and c.overlap_volume_mm3 is not None]
        return float(sum(vols)) if vols else None

    @property
    def mesh_pose_deg(self) -> float:
        """The pose the report's meshes show (:meth:`worst_pose_meshes`, ``--save-overlaps``):
        the 3D angle with the largest overlap volume when the 3D engine found one, else the
        least-clearance pose :attr:`worst`."""
        with3d = [c for c in self.cases if c.overlap_volume_mm3 is not None]
        if with3d:
            angles = sorted({c.angle_deg for c in with3d})
            vols = [self.overlap_volume_at(a) for a in angles]
            i = int(np.argmax(vols))
            if vols[i] > 0.0:
                return angles[i]
        return self.worst.angle_deg

    def worst_pose_meshes(self):
        """The meshes at :attr:`mesh_pose_deg` (a :class:`hd_cad.check.run.PoseMeshes`:
        ``deformed_flexspline``, ``rigid_gear``, ``overlap`` as ``trimesh.Trimesh``; the
        overlap empty when there is none), or None when the check ran no 3D angles. Costs
        one warp and one boolean the first time."""
        return None if self.meshes is None else self.meshes.at(self.mesh_pose_deg)

    def worst_summary(self) -> dict[str, Any]:
        """check.json's ``worst``: the deepest 2D penetration (else the least clearance),
        the largest 3D volume, and the fewest and most teeth in contact."""
        cs = self.cases
        by_clear = min(cs, key=lambda c: c.min_clearance_mm)
        out = {"least_clearance": _case_dict(by_clear),
               "teeth_in_contact_min": min(c.teeth_in_contact for c in cs),
               "teeth_in_contact_max": max(c.teeth_in_contact for c in cs)}
        with3d = [c for c in cs if c.overlap_volume_mm3 is not None]
        if with3d:
            out["largest_overlap_volume"] = _case_dict(max(with3d,
                                                           key=lambda c: c.overlap_volume_mm3))
        return out

    def to_dict(self) -> dict[str, Any]:
        s = self.settings
        return {
            "passed": self.passed,
            "n_cases": len(self.cases),
            "n_failed": len(self.failed),
            "parts": self.parts_source,
            "n_teeth": self.n_teeth,
            "settings": {k: getattr(s, k) for k in s.__dataclass_fields__},
            "seconds_2d": self.seconds_2d,
            "seconds_3d": self.seconds_3d,
            "mesh": self.mesh_info,
            "worst": self.worst_summary(),
            "cases": [_case_dict(c) for c in self.cases],
            **({} if self.parts_provenance is None
               else {"parts_provenance": self.parts_provenance}),
        }

    def junit_xml(self, suite: str = "hd-cad check") -> str:
        """JUnit XML: one test case per angle and section; failures carry the numbers."""
        root = ET.Element("testsuites")
        ts = ET.SubElement(root, "testsuite", name=suite, tests=str(len(self.cases)),
                           failures=str(len(self.failed)), errors="0",
                           time=f"{self.seconds_2d + (self.seconds_3d or 0.0):.3f}")
        props = ET.SubElement(ts, "properties")
        for k, v in self.to_dict()["settings"].items():
            ET.SubElement(props, "property", name=k, value=str(v))
        ET.SubElement(props, "property", name="parts", value=self.parts_source)
        for c in self.cases:
            tc = ET.SubElement(ts, "testcase", classname="hd_cad.check", name=c.name)
            if c.failures:
                f = ET.SubElement(tc, "failure", message="; ".join(c.failures),
                                  type="interference")
                f.text = _numbers(c)
            else:
                ET.SubElement(tc, "system-out").text = _numbers(c)
        ET.indent(root)
        return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def _numbers(c: Case) -> str:
    parts = [f"penetration {c.penetration_mm:.6g} mm", f"min clearance "
             f"{c.min_clearance_mm:.6g} mm (tooth {c.worst_tooth})",
             f"teeth in contact {c.teeth_in_contact}", f"k {c.k:.6g}"]
    if math.isfinite(c.overlap_area_mm2):
        parts.append(f"2D overlap area {c.overlap_area_mm2:.6g} mm^2")
    if c.overlap_volume_mm3 is not None:
        parts.append(f"3D overlap volume {c.overlap_volume_mm3:.6g} mm^3")
    if c.depth_3d_mm is not None:
        parts.append(f"3D depth {c.depth_3d_mm:.6g} mm")
    return "; ".join(parts)


def _case_dict(c: Case) -> dict[str, Any]:
    d = {k: getattr(c, k) for k in c.__dataclass_fields__}
    d["failures"] = list(c.failures)
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in d.items()}


def build_report(settings: CheckSettings, d2: Check2D, d3=None, *, parts_source: str,
                 seconds_2d: float, seconds_3d: float | None = None,
                 mesh_info: dict[str, Any] | None = None) -> CheckReport:
    """Combine the engines' results into cases and verdicts. ``d3``: a
    :class:`hd_cad.check.engine3d.Check3D` on a subset of ``d2``'s angles, or None."""
    pen = d2.penetration_mm
    clear = d2.min_clearance_mm
    contact = d2.teeth_in_contact
    worst_tooth = np.argmin(d2.clearance_mm, axis=2)
    row3 = {}
    if d3 is not None:
        for i, th in enumerate(np.asarray(d3.theta_deg)):
            a = int(np.argmin(np.abs(d2.theta_deg - th)))
            if abs(d2.theta_deg[a] - th) > 1e-9:
                raise ValueError(f"3D angle {th} deg is not one of the 2D angles")
            row3[a] = i
    cases = []
    for a, th in enumerate(d2.theta_deg):
        for si, z in enumerate(d2.z_mm):
            vol = depth = None
            fails = []
            if pen[a, si] > settings.penetration_threshold_mm:
                fails.append(f"2D penetration {pen[a, si]:.6g} mm > "
                             f"{settings.penetration_threshold_mm} mm")
            if a in row3:
                i = row3[a]
                vol = float(d3.section_volume_mm3[i, si])
                depth = float(d3.section_depth_rigid_mm[i, si])
                if vol > settings.overlap_volume_threshold_mm3:
                    fails.append(f"3D overlap volume {vol:.6g} mm^3 > "
                                 f"{settings.overlap_volume_threshold_mm3} mm^3")
                if pen[a, si] > settings.mesh_tolerance_mm and vol <= 0.0:
                    fails.append(f"2D and 3D disagree: 2D penetration {pen[a, si]:.6g} mm "
                                 f"above the mesh tolerance, no 3D overlap")
            cases.append(Case(angle_deg=float(th), z_mm=float(z), k=float(d2.k_section[si]),
                              penetration_mm=float(pen[a, si]),
                              min_clearance_mm=float(clear[a, si]),
                              teeth_in_contact=int(contact[a, si]),
                              worst_tooth=int(worst_tooth[a, si]),
                              overlap_area_mm2=float(d2.overlap_area_mm2[a, si]),
                              overlap_volume_mm3=vol, depth_3d_mm=depth,
                              failures=tuple(fails)))
    return CheckReport(settings=settings, cases=tuple(cases), parts_source=parts_source,
                       n_teeth=int(d2.clearance_mm.shape[2]), seconds_2d=seconds_2d,
                       seconds_3d=seconds_3d, mesh_info=mesh_info or {})


def angles_3d_index(n_angles: int, n_3d: int) -> np.ndarray:
    """Indices of ``n_3d`` of ``n_angles`` evenly spaced angles (0 first)."""
    if n_3d <= 0:
        return np.zeros(0, dtype=int)
    return np.unique((np.arange(n_3d) * n_angles) // n_3d)
