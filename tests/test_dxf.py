"""DXF drawings of the sections: entity counts, units, layers and the exact geometry back."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

ezdxf = pytest.importorskip("ezdxf")

from scipy.interpolate import make_interp_spline

from hd_cad.io.design_file import load_default_design
from hd_cad.io.dxf import arc_angles_deg, section_to_dxf
from hd_cad.errors import OutputError
from hd_cad.sections.flexspline import bore_radius_mm, ring_section
from hd_cad.sections.primitives import Arc, BSpline, Circle, Line, Loop, Section
from hd_cad.model.profile import tooth_geometry

DESIGN = load_default_design()
RING = ring_section(DESIGN.gear, tooth_geometry(DESIGN.gear, DESIGN.tooth))


def _by_type(msp, layer=None):
    out: dict[str, list] = {}
    for e in msp:
        if layer is None or e.dxf.layer == layer:
            out.setdefault(e.dxftype(), []).append(e)
    return out


@pytest.fixture(scope="module")
def ring_dxf(tmp_path_factory):
    path = tmp_path_factory.mktemp("dxf") / "flexspline.dxf"
    counts = section_to_dxf({"flexspline": RING}, path)
    return path, counts


def test_ring_dxf_opens_clean_with_the_expected_entities(ring_dxf):
    path, counts = ring_dxf
    z1 = DESIGN.gear.z_flexspline
    # per tooth: 4 flank arcs, top land, root land = 6 arcs; 2 tangent lines; one bore
    assert counts == {"LINE": 2 * z1, "ARC": 6 * z1, "SPLINE": 0, "CIRCLE": 1}
    assert (counts["ARC"], counts["LINE"]) == (1200, 400)
    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    assert not auditor.has_errors and not auditor.has_fixes
    assert doc.header["$INSUNITS"] == 4
    found = {t: len(v) for t, v in _by_type(doc.modelspace(), "flexspline").items()}
    assert found == {"LINE": 400, "ARC": 1200, "CIRCLE": 1}
    assert "flexspline" in doc.layers
    (circle,) = _by_type(doc.modelspace())["CIRCLE"]
    assert circle.dxf.radius == pytest.approx(bore_radius_mm(DESIGN.gear), abs=1e-12)


def test_dxf_arcs_are_the_section_arcs(ring_dxf):
    """Each ARC has the primitive's end points (as a set: a clockwise arc is written from
    its end) and its mid point; each LINE its end points."""
    path, _ = ring_dxf
    msp = ezdxf.readfile(path).modelspace()
    arcs = [p for p in RING.outer.items if isinstance(p, Arc)]
    lines = [p for p in RING.outer.items if isinstance(p, Line)]
    dxf_arcs = _by_type(msp)["ARC"]
    assert sum(p.sweep < 0 for p in arcs) == 400          # the concave flank arcs
    for p, e in zip(arcs, dxf_arcs):
        s, t = np.array(e.start_point)[:2], np.array(e.end_point)[:2]
        ends = [np.array(p.start), np.array(p.end)]
        if p.sweep < 0:
            ends.reverse()
        assert np.allclose([s, t], ends, atol=1e-9)
        a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
        sweep = (a1 - a0) % (2 * math.pi)
        assert sweep == pytest.approx(abs(p.sweep), abs=1e-12)
        mid = np.array(e.dxf.center)[:2] + e.dxf.radius * np.array(
            [math.cos(a0 + sweep / 2), math.sin(a0 + sweep / 2)])
        assert np.allclose(mid, p.mid, atol=1e-9)
    for p, e in zip(lines, _by_type(msp)["LINE"]):
        assert np.allclose([tuple(e.dxf.start)[:2], tuple(e.dxf.end)[:2]], [p.start, p.end],
                           atol=1e-12)


def test_arc_angles_swap_for_a_clockwise_sweep():
    assert arc_angles_deg(Arc((0, 0), 1, 0.0, math.pi / 2)) == pytest.approx((0.0, 90.0))
    assert arc_angles_deg(Arc((0, 0), 1, 0.0, -math.pi / 2)) == pytest.approx((270.0, 0.0))
    assert arc_angles_deg(Arc((0, 0), 1, -1.0, 0.5)) == pytest.approx(
        (math.degrees(-1.0) % 360, math.degrees(-0.5) % 360))


def test_splines_layers_and_holes(tmp_path):
    t = np.linspace(0, 1, 9)
    sp = make_interp_spline(t, np.column_stack([4 * t, np.sin(3 * t)]), k=3)
    b = BSpline(tuple(map(tuple, sp.c)), tuple(map(float, sp.t)), 3)
    closing = Line(b.end, b.start)
    hole = Loop((Arc((3, 0.3), 0.1, 0.0, math.pi), Arc((3, 0.3), 0.1, math.pi, math.pi)))
    sections = {"rigid_gear": Section(Loop((b, closing)), (hole,)),
                "cam": Section(Loop((b, closing)), (Circle((1.0, 0.2), 0.05),))}
    path = tmp_path / "parts.dxf"
    counts = section_to_dxf(sections, path)
    assert counts == {"LINE": 2, "ARC": 2, "SPLINE": 2, "CIRCLE": 1}
    doc = ezdxf.readfile(path)
    assert not doc.audit().has_errors
    by_layer = {name: {k: len(v) for k, v in _by_type(doc.modelspace(), name).items()}
                for name in sections}
    assert by_layer == {"rigid_gear": {"SPLINE": 1, "LINE": 1, "ARC": 2},
                        "cam": {"SPLINE": 1, "LINE": 1, "CIRCLE": 1}}
    spline = _by_type(doc.modelspace(), "cam")["SPLINE"][0]
    assert spline.dxf.degree == 3
    assert np.allclose(np.array(spline.control_points)[:, :2], np.array(b.control))
    assert np.allclose(spline.knots, b.knots)
    u = np.linspace(0, 1, 33)
    tool = spline.construction_tool()
    got = np.array([tool.point(x) for x in u])[:, :2]
    assert np.allclose(got, sp(u), atol=1e-12)


def test_dxf_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    path = tmp_path / "old.dxf"
    path.write_text("old")

    def broken(self, filename, *args, **kwargs):
        Path(filename).write_text("partial")
        raise OSError("disk full")

    monkeypatch.setattr(ezdxf.document.Drawing, "saveas", broken)
    with pytest.raises(OutputError, match="disk full"):
        section_to_dxf({"flexspline": RING}, path)
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["old.dxf"]
    with pytest.raises(OutputError, match="does not exist"):
        section_to_dxf({"flexspline": RING}, tmp_path / "missing" / "x.dxf")
