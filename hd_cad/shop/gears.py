"""The gears the shop makes, as exact flanks in each gear's own frame (pure numpy/scipy).

A :class:`ShopGear` is one gear of the drive, seen as the shop sees it: the undeformed
flexspline (external, z1 teeth) or an internal gear (the circular spline, z2 teeth, and for
a pancake drive the dynamic spline, z1 teeth). Its ``right_flank`` is a chain of exact
primitives (:mod:`hd_cad.sections.primitives`) in the gear frame, from the tip circle side
towards the root:

* flexspline: the right flank of tooth 0 (centred on +Y), concave arc D-C, tangent line C-B,
  convex arc B-A (root to tip, radius rising);
* internal gear: the right flank of tooth space 0 (centred on +Y) after backlash, from the
  tip circle up to the root circle (the fitted pieces, then the radial root wall; radius
  rising).

The left flank of the same tooth (or space) is its mirror image x -> -x. The *working flank*
is the radius band ``working_radii_mm`` where the gears touch in mesh: the real conjugate
contact on the flexspline tooth, and the real conjugate pieces on the internal gear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hd_cad.design import Design
from hd_cad.sections.primitives import Arc, BSpline, Line, Primitive, Section

FLEXSPLINE, RIGID_GEAR, DYNAMIC_SPLINE = "flexspline", "rigid_gear", "dynamic_spline"
#: The names people use for each gear (drawings, reports).
LABELS = {FLEXSPLINE: "flexspline", RIGID_GEAR: "circular spline",
          DYNAMIC_SPLINE: "dynamic spline"}


@dataclass(frozen=True)
class ShopGear:
    """One gear as the shop makes it (mm, rad; gear frame, origin on the axis).

    ``internal``: teeth point towards the axis (rigid and dynamic spline);
    ``tip_radius_mm``/``root_radius_mm``: the tip and root circles (for an internal gear the
    tip circle is the smaller; for the flexspline the radii of its corners A and D); ``right_flank``: see the module notes; ``flank_kinds``: per
    primitive a label ("concave arc", "tangent line", "convex arc"; "conjugate",
    "tip path", "root wall"); ``working_radii_mm``: (low, high) radii of the working flank;
    ``key_points``: named points of tooth (or space) 0 for drawings, each (x, y) mm;
    ``section``: the part's transverse section; ``values``: the design values the tooth-data
    table states (name -> number or text)."""

    name: str
    internal: bool
    teeth: int
    module_mm: float
    pitch_radius_mm: float
    tip_radius_mm: float
    root_radius_mm: float
    right_flank: tuple[Primitive, ...] = field(repr=False)
    flank_kinds: tuple[str, ...]
    working_radii_mm: tuple[float, float]
    key_points: dict[str, tuple[float, float]] = field(repr=False)
    section: Section = field(repr=False, compare=False)
    values: dict[str, object] = field(repr=False, compare=False, default_factory=dict)

    @property
    def label(self) -> str:
        return LABELS[self.name]

    @property
    def pitch_rad(self) -> float:
        """Angular pitch 2 pi / z."""
        return 2.0 * math.pi / self.teeth

    @property
    def space_axis_rad(self) -> float:
        """Polar angle (from +X, counter-clockwise) of the centre line of the space that
        the right flank bounds: pi/2 - pi/z for the flexspline (between tooth 0 and tooth
        -1), pi/2 for an internal gear (space 0)."""
        return math.pi / 2.0 - (math.pi / self.teeth if not self.internal else 0.0)

    def left_flank(self) -> tuple[Primitive, ...]:
        """The left flank of tooth (or space) 0: the right flank mirrored x -> -x, in the
        same order (tip side first ... as the right)."""
        return tuple(mirror(p) for p in self.right_flank)

    def space_flanks(self) -> tuple[tuple[Primitive, ...], tuple[Primitive, ...]]:
        """The two flanks bounding the space on :attr:`space_axis_rad`: the right flank
        and its mirror image about that centre line."""
        if self.internal:
            return self.right_flank, self.left_flank()
        # tooth -1's left flank: tooth 0's left flank turned clockwise by one pitch
        return self.right_flank, tuple(p.transformed(-self.pitch_rad)
                                       for p in self.left_flank())


def mirror(p: Primitive) -> Primitive:
    """``p`` mirrored x -> -x, keeping its direction of travel's order (start maps to
    start)."""
    if isinstance(p, Line):
        return Line((-p.start[0], p.start[1]), (-p.end[0], p.end[1]))
    if isinstance(p, Arc):
        return Arc((-p.center[0], p.center[1]), p.radius, math.pi - p.theta0, -p.sweep)
    return BSpline(tuple((-x, y) for x, y in p.control), p.knots, p.degree)


@dataclass(frozen=True)
class FlankPoints:
    """Points along a chain of primitives: arrays of shape (n, 2) ``xy`` (mm) and unit
    ``tangent`` (direction of travel); ``item`` (n,) the primitive's index and ``u`` (n,)
    its parameter in [0, 1]."""

    xy: np.ndarray
    tangent: np.ndarray
    item: np.ndarray
    u: np.ndarray

    def normal(self, sign: float = 1.0) -> np.ndarray:
        """Unit normals, the tangent turned by +90 degrees (sign 1) or -90 (sign -1)."""
        t = self.tangent
        return sign * np.column_stack([-t[:, 1], t[:, 0]])


def rotate(v: np.ndarray, angle_rad) -> np.ndarray:
    """Vectors ``v`` (..., 2) turned counter-clockwise by ``angle_rad`` (broadcast)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    x, y = v[..., 0], v[..., 1]
    out = np.empty(np.broadcast_shapes(x.shape, np.shape(c)) + (2,))
    out[..., 0] = c * x - s * y
    out[..., 1] = s * x + c * y
    return out


def point_tangent(p: Primitive, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 2) and unit tangents (n, 2) of one primitive at parameters ``u`` in [0, 1]
    (arc length for lines and arcs, the knot range for B-splines)."""
    u = np.asarray(u, dtype=float)
    if isinstance(p, Line):
        a, b = np.asarray(p.start), np.asarray(p.end)
        d = b - a
        return a + u[:, None] * d, np.tile(d / np.linalg.norm(d), (u.size, 1))
    if isinstance(p, Arc):
        th = p.theta0 + p.sweep * u
        cx, cy = p.center
        xy = np.column_stack([cx + p.radius * np.cos(th), cy + p.radius * np.sin(th)])
        sg = math.copysign(1.0, p.sweep)
        return xy, sg * np.column_stack([-np.sin(th), np.cos(th)])
    c = p._curve()
    k0, k1 = p.knots[0], p.knots[-1]
    t = k0 + (k1 - k0) * u
    d = c.derivative()(t)
    return c(t), d / np.linalg.norm(d, axis=1, keepdims=True)


def sample_chain(items: tuple[Primitive, ...], n_per_item: int) -> FlankPoints:
    """``n_per_item`` points per primitive (both ends included, so joints appear twice)."""
    u = np.linspace(0.0, 1.0, n_per_item)
    xs, ts, ks, us = [], [], [], []
    for k, p in enumerate(items):
        xy, t = point_tangent(p, u)
        xs.append(xy)
        ts.append(t)
        ks.append(np.full(u.size, k))
        us.append(u)
    return FlankPoints(np.vstack(xs), np.vstack(ts), np.concatenate(ks), np.concatenate(us))


def space_normals(gear: ShopGear, tangent: np.ndarray) -> np.ndarray:
    """Unit normals (..., 2) out of the material into the space, from the right flank's
    unit travel tangents (..., 2)."""
    # flexspline: travelling root -> tip with the tooth on the left, the space on the right;
    # internal gear: travelling tip -> root with the space (towards the axis side) on the left
    t = np.asarray(tangent, float)
    sign = 1.0 if gear.internal else -1.0
    return sign * np.stack([-t[..., 1], t[..., 0]], axis=-1)


def outward_normals(gear: ShopGear, fp: FlankPoints) -> np.ndarray:
    """Unit normals of right-flank points pointing out of the material into the space."""
    return space_normals(gear, fp.tangent)


def flexspline_gear(design: Design, points=None) -> ShopGear:
    """The undeformed flexspline's toothed ring (the reference section of a coning one).

    ``points``: the conjugate points of each mesh (:func:`hd_cad.model.conjugate.solve` of
    each :attr:`hd_cad.drive.GearMesh.design`; one :class:`ConjugatePoints` or a sequence),
    solved here if None. The working flank spans the real contact of every mesh."""
    from hd_cad.drive import drive_meshes
    from hd_cad.errors import DesignError
    from hd_cad.model.conjugate import solve
    from hd_cad.model.profile import tooth_geometry
    from hd_cad.sections.flexspline import ring_section, tooth_primitives

    gear = design.gear
    g = tooth_geometry(gear, design.tooth)
    r_m = gear.neutral_radius_mm
    right = tuple(tooth_primitives(g, r_m)[:3])            # D -> C, C -> B, B -> A
    if points is None:
        points = [solve(m.design) for m in drive_meshes(design)]
    elif not isinstance(points, (list, tuple)):
        points = [points]
    s_real = np.concatenate([np.asarray(p.s_mm)[np.asarray(p.real, bool)] for p in points])
    if not s_real.size:
        raise DesignError("tooth: the flank has no real contact with the rigid gear; there "
                          "is no working flank to make or inspect")
    s_lo, s_hi = float(s_real.min()), float(s_real.max())
    radii = [_flank_radius(g, r_m, s) for s in (s_lo, s_hi)]

    def at(x1, y1):
        return (float(x1), float(r_m + y1))
    ca, cf = at(g.x_Oa, g.y_Oa), at(g.x_Of, g.y_Of)
    B = right[2].start
    C = right[1].start
    keys = {"A": right[2].end, "B": tuple(B), "C": tuple(C), "D": right[0].start,
            "O_a": ca, "O_f": cf}
    t = design.tooth
    values = {"rho_a_mm": t.rho_a_mm, "rho_f_mm": t.rho_f_mm, "gamma_deg": t.gamma_deg,
              "h_l1_mm": t.h_l1_mm, "h_l2_mm": t.h_l2_mm, "K": t.K,
              "K_definition": t.K_definition}
    return ShopGear(
        name=FLEXSPLINE, internal=False, teeth=gear.z_flexspline, module_mm=gear.module_mm,
        pitch_radius_mm=gear.pitch_radius_mm, tip_radius_mm=math.hypot(*keys["A"]),
        root_radius_mm=math.hypot(*keys["D"]), right_flank=right,
        flank_kinds=("concave arc", "tangent line", "convex arc"),
        working_radii_mm=(min(radii), max(radii)), key_points=keys,
        section=ring_section(gear, g), values=values)


def _flank_radius(g, r_m: float, s_mm: float) -> float:
    """Radius in the gear frame of the right-flank point at arc length ``s_mm`` from A."""
    from hd_cad.model.profile import sample_segment
    for seg, lo, hi in (("AB", 0.0, g.l1), ("BC", g.l1, g.l2), ("CD", g.l2, g.l3)):
        if s_mm <= float(hi) + 1e-12:
            u = (s_mm - float(lo)) / max(float(hi) - float(lo), 1e-300)
            f = sample_segment(g, seg, np.array([min(max(u, 0.0), 1.0)]))
            return float(math.hypot(float(f.x[0]), r_m + float(f.y[0])))
    f = sample_segment(g, "CD", np.array([1.0]))
    return float(math.hypot(float(f.x[0]), r_m + float(f.y[0])))


def internal_gear(design: Design, part: str = RIGID_GEAR, points=None) -> ShopGear:
    """The internal gear ``part`` ("rigid_gear" or "dynamic_spline") of the drive."""
    from hd_cad.drive import drive_mesh
    from hd_cad.sections.drive import gear_section
    from hd_cad.sections.rigid_flank import CONJUGATE

    mesh = drive_mesh(design, part)
    rs = gear_section(mesh, points)
    gear = mesh.design.gear
    flank_kinds = tuple(rs.boundary.kinds) + ("root wall",)
    if len(flank_kinds) != len(rs.right_flank):      # biarc flanks: several items a piece
        flank_kinds = tuple(CONJUGATE if i < len(rs.right_flank) - 1 else "root wall"
                            for i in range(len(rs.right_flank)))
    r = np.hypot(*rs.conjugate_points.T)
    keys = {f"J{i}": tuple(map(float, p.start)) for i, p in enumerate(rs.right_flank)}
    keys[f"J{len(rs.right_flank)}"] = tuple(map(float, rs.right_flank[-1].end))
    spec = mesh.spec
    values = {"backlash_mm": spec.backlash_mm, "flank": spec.flank,
              "tolerance_mm": spec.tolerance_mm}
    return ShopGear(
        name=part, internal=True, teeth=gear.z_rigid, module_mm=gear.module_mm,
        pitch_radius_mm=gear.module_mm * gear.z_rigid / 2.0,
        tip_radius_mm=rs.tip_radius_mm, root_radius_mm=rs.root_radius_mm,
        right_flank=tuple(rs.right_flank), flank_kinds=flank_kinds,
        working_radii_mm=(float(r.min()), float(r.max())), key_points=keys,
        section=rs.section, values=values)


def shop_gears(design: Design, points=None) -> tuple[ShopGear, ...]:
    """Every gear of the drive the shop makes: the flexspline, the circular spline and, for
    a pancake drive, the dynamic spline (``points``: the design's conjugate points, which
    are the circular spline mesh's; the others are solved here)."""
    from hd_cad.drive import drive_meshes
    from hd_cad.model.conjugate import solve
    meshes = drive_meshes(design)
    solved = [points if (m.part == RIGID_GEAR and points is not None) else solve(m.design)
              for m in meshes]
    out = [flexspline_gear(design, solved)]
    for mesh, pts in zip(meshes, solved):
        out.append(internal_gear(design, mesh.part, pts))
    return tuple(out)
