"""CMM flank points (hd_cad.shop.inspection) against independent checks: exact distance to
the flank, neighbours' finite differences, a dense polyline's arc length, shapely's
point-in-region and a plain rotation of tooth 0."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from helpers import shop_case
from hd_cad.errors import DesignError
from hd_cad.sections.biarc import distance_to
from hd_cad.sections.primitives import Arc, Line, Loop
from hd_cad.shop.inspection import COLUMNS, flank_points

ROOT = Path(__file__).resolve().parents[1]
GEARS = ("paper flexspline", "paper circular spline", "GA flexspline",
         "GA circular spline", "pancake dynamic spline")


@pytest.fixture(scope="module")
def gears():
    fs, rg = shop_case("paper")
    fs_ga, rg_ga = shop_case("ga")
    dyn = shop_case("pancake")[2]
    return dict(zip(GEARS, (fs, rg, fs_ga, rg_ga, dyn)))


def _rot(xy: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Points (n, 2) turned by angles a (n,) counter-clockwise, via complex numbers."""
    z = (xy[:, 0] + 1j * xy[:, 1]) * np.exp(1j * a)
    return np.column_stack([z.real, z.imag])


@pytest.mark.parametrize("label", GEARS)
@pytest.mark.parametrize("whole", [False, True])
def test_points_on_the_exact_flank_with_unit_normals(gears, label, whole):
    g = gears[label]
    t = flank_points(g, 41, whole_flank=whole)
    assert len(t) == 82
    right, left = t.flank == "right", t.flank == "left"
    assert right.sum() == left.sum() == 41
    assert distance_to(t.xy[right], g.right_flank).max() < 1e-12
    assert distance_to(t.xy[left], g.left_flank()).max() < 1e-12
    assert np.abs(np.hypot(t.nx, t.ny) - 1.0).max() < 1e-14
    assert np.allclose(t.radius_mm, np.hypot(t.x_mm, t.y_mm), rtol=0, atol=1e-13)
    assert np.all(t.tooth == 0) and np.all(t.index_angle_rad == 0.0)
    # left = right mirrored x -> -x, points and normals
    assert np.array_equal(t.x_mm[left], -t.x_mm[right])
    assert np.array_equal(t.ny[left], t.ny[right])


def _max_curvature(p) -> float:
    """Largest curvature (1/mm) of a primitive (B-splines: densely sampled derivatives)."""
    if isinstance(p, Line):
        return 0.0
    if isinstance(p, Arc):
        return 1.0 / p.radius
    c = p._curve()
    k = np.asarray(p.knots)
    t = np.linspace(k[0], k[-1], 200001)
    d1, d2 = c.derivative(1)(t), c.derivative(2)(t)
    return float((np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
                  / np.hypot(*d1.T) ** 3).max() * 1.001)


@pytest.mark.parametrize("label", GEARS)
def test_band_ends_and_even_arc_length(gears, label):
    """Working band: first and last points on the band's radii; spacing even in arc length
    against a dense polyline of the primitives' own samples; the whole flank from end to
    end."""
    g = gears[label]
    lo, hi = g.working_radii_mm
    t = flank_points(g, 31)
    r = t.radius_mm[t.flank == "right"]
    assert abs(r[0] - lo) < 1e-9 and abs(r[-1] - hi) < 1e-9
    assert np.all(np.diff(r) > 0) and t.working.all()
    # arc length along a dense polyline through the flank's own samples, interpolated at
    # the band's radii (the radius rises along the flank)
    dense = np.vstack([p.sample(200001)[:-1] for p in g.right_flank]
                      + [np.asarray(g.right_flank[-1].end)[None]])
    rd = np.hypot(*dense.T)
    assert np.all(np.diff(rd) > 0)
    cum = np.r_[0.0, np.cumsum(np.hypot(*np.diff(dense, axis=0).T))]
    s = t.s_mm[t.flank == "right"]
    assert abs(s[0] - np.interp(lo, rd, cum)) < 1e-7
    assert abs(s[-1] - np.interp(hi, rd, cum)) < 1e-7
    assert np.ptp(np.diff(s)) < 1e-12
    # the chords between neighbours on one primitive: at most the arc h, and short of it
    # by h^3 k^2 / 24 at most (k: the primitive's largest curvature)
    right = t.flank == "right"
    same = t.item[right][1:] == t.item[right][:-1]
    chord = np.hypot(*np.diff(t.xy[right], axis=0).T)[same]
    kmax = np.array([_max_curvature(p) for p in g.right_flank])[t.item[right][1:][same]]
    h = (s[-1] - s[0]) / 30
    assert np.all(chord <= h + 1e-12)
    assert np.all(chord >= h * (1 - h**2 * kmax**2 / 24) - 1e-12)
    w = flank_points(g, 31, whole_flank=True)
    wr = w.xy[w.flank == "right"]
    assert math.dist(wr[0], g.right_flank[0].start) < 1e-12
    assert math.dist(wr[-1], g.right_flank[-1].end) < 1e-12
    ws = w.s_mm[w.flank == "right"]
    assert ws[0] == 0.0 and abs(ws[-1] - cum[-1]) < 1e-7
    assert np.array_equal(w.working, (w.radius_mm >= lo) & (w.radius_mm <= hi))
    assert w.working.all() == (lo <= rd[0] and hi >= rd[-1])


@pytest.mark.parametrize("label", GEARS)
def test_normals_perpendicular_to_neighbours(gears, label):
    """The normal at each point against the chord of its two neighbours (a central finite
    difference along the flank), away from the joints between primitives: within 1e-6 rad
    with neighbours 2 h ~ 0.1 um apart, and the error falls as h^2 (10 times more points,
    the same points in between)."""
    g = gears[label]

    def worst(n):
        t = flank_points(g, n, whole_flank=True)
        out = []
        for side in ("right", "left"):
            m = t.flank == side
            xy, nrm, item = t.xy[m], t.normals[m], t.item[m]
            chord = xy[2:] - xy[:-2]
            chord /= np.hypot(*chord.T)[:, None]
            cos = np.abs(np.sum(chord * nrm[1:-1], axis=1))
            same = item[2:] == item[:-2]
            out.append(cos[same].max())
        return max(out)

    coarse, fine = worst(2001), worst(20001)
    assert fine < 1e-6, (label, fine)
    assert fine < coarse / 50 or fine < 1e-9, (label, coarse, fine)


def _material(g) -> shapely.Geometry:
    """The gear's material near tooth (space) 0 as a shapely polygon of densely sampled
    section primitives."""
    if g.internal:
        loop = next(h for h in g.section.holes if isinstance(h, Loop))
    else:
        loop = g.section.outer
    pts = []
    for p in loop.items:
        c = p.sample(5)
        if np.abs(np.arctan2(c[:, 1], c[:, 0]) - math.pi / 2).min() < 3 * g.pitch_rad:
            pts.append(p.sample(4001)[:-1])
        else:
            pts.append(c[:-1])
    region = Polygon(np.vstack(pts))         # flexspline: the toothed disc; internal: air
    if g.internal:                           # material: an annulus outside the toothed hole
        outer = shapely.Point(0, 0).buffer(g.root_radius_mm + 5.0, quad_segs=2048)
        return shapely.difference(outer, region)
    return region


@pytest.mark.parametrize("label", GEARS)
def test_normals_point_into_the_space(gears, label):
    g = gears[label]
    t = flank_points(g, 41, whole_flank=True)
    mat = _material(g)
    eps = 1e-3
    # skip the two ends (corners: the tip corner, the root corner / root wall ends)
    keep = np.ones(len(t), bool)
    for side in ("right", "left"):
        idx = np.flatnonzero(t.flank == side)
        keep[idx[[0, -1]]] = False
    out = t.xy[keep] + eps * t.normals[keep]
    inn = t.xy[keep] - eps * t.normals[keep]
    assert not np.any(shapely.contains_xy(mat, out[:, 0], out[:, 1]))
    assert np.all(shapely.contains_xy(mat, inn[:, 0], inn[:, 1]))


@pytest.mark.parametrize("label", ["paper flexspline", "paper circular spline",
                                   "pancake dynamic spline"])
def test_every_tooth_is_tooth_zero_turned(gears, label):
    g = gears[label]
    one = flank_points(g, 7)
    every = flank_points(g, 7, every_tooth=True)
    assert len(every) == g.teeth * len(one)
    assert set(every.tooth) == set(range(g.teeth))
    for k in (0, 1, g.teeth // 3, g.teeth - 1):
        m = every.tooth == k
        a = 2.0 * math.pi * k / g.teeth
        assert np.allclose(every.index_angle_rad[m], a, rtol=0, atol=1e-15)
        assert np.allclose(every.index_angle_deg[m], 360.0 * k / g.teeth, rtol=0,
                           atol=1e-12)
        ang = np.full(m.sum(), a)
        assert np.abs(every.xy[m] - _rot(one.xy, ang)).max() < 1e-12
        assert np.abs(every.normals[m] - _rot(one.normals, ang)).max() < 1e-15
        assert np.array_equal(every.flank[m], one.flank)
        # and they lie on the flank turned by that angle
        r = m & (every.flank == "right")
        turned = tuple(p.transformed(a) for p in g.right_flank)
        assert distance_to(every.xy[r], turned).max() < 1e-11


def test_rows_for_a_csv_writer(gears):
    g = gears["paper circular spline"]
    t = flank_points(g, 5)
    rows = t.rows()
    assert t.columns() == COLUMNS and len(rows) == len(t)
    assert all(len(r) == len(COLUMNS) for r in rows)
    assert {"x_mm", "y_mm", "nx", "ny", "radius_mm", "index_angle_deg"} <= set(COLUMNS)
    first = dict(zip(COLUMNS, rows[0]))
    assert type(first["tooth"]) is int and type(first["x_mm"]) is float
    assert first["flank"] == "right" and type(first["working"]) is bool
    assert first["x_mm"] == t.x_mm[0] and first["kind"] in g.flank_kinds
    import csv
    import io
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(t.columns())
    w.writerows(rows)
    back = list(csv.reader(io.StringIO(buf.getvalue())))
    assert t.table() == (COLUMNS, rows)
    assert back[0] == list(COLUMNS) and float(back[1][4]) == t.x_mm[0]


def test_bad_point_count(gears):
    g = gears["paper flexspline"]
    for bad in (1, 0, -3):
        with pytest.raises(DesignError, match=rf"^shop\.inspection_points = {bad}:"):
            flank_points(g, bad)
    with pytest.raises(DesignError, match=r"^my\.key = 1:"):
        flank_points(g, 1, key="my.key")
