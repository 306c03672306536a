"""``hd-cad shop`` through main([...]): the files, read back by other readers (ezdxf, csv,
json), the exit codes and the bad input that writes nothing. A whole shop pack takes 10 to
15 s, so the tests that write one are marked slow (``.ci/run`` runs them); the bad-input
tests, which stop before any cutter is made, run by default."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from hd_cad.cli.main import main
from hd_cad.design import Design, ShopSpec
from hd_cad.io.design_file import design_to_toml, load_design

GEAR_FILES = ("recut.json", "recut.png", "inspection.csv", "drawing.svg", "drawing.pdf")


def _write(tmp_path, design, name="design.toml"):
    path = tmp_path / name
    path.write_text(design_to_toml(design))
    return path


def _csv(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


@pytest.fixture(scope="module")
def paper_shop(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("shop")
    out = tmp / "out"
    rc = main(["shop", str(_write(tmp, Design())), "--out", str(out)])
    return rc, out


@pytest.mark.slow
def test_shop_writes_every_file(paper_shop):
    rc, out = paper_shop
    assert rc == 0
    # the design named by its file name only: no folder of this machine in the files
    data = json.loads((out / "shop.json").read_text())
    assert data["design"] == "design.toml"
    for gear in ("flexspline", "rigid_gear"):
        assert str(out.parent) not in (out / gear / "drawing.svg").read_text()
    for gear, tool in (("flexspline", "hob_rack"), ("rigid_gear", "shaper_cutter")):
        for name in GEAR_FILES + (f"{tool}.dxf", f"{tool}.csv"):
            assert (out / gear / name).stat().st_size > 0, (gear, name)
    assert not (out / "dynamic_spline").exists()
    assert [g["gear"] for g in data["gears"]] == ["flexspline", "rigid_gear"]
    assert data["meets_target"] is True
    for g in data["gears"]:
        assert g["recut"]["worst_working_deviation_mm"] <= 1e-3
        assert sorted(g["files"]) == sorted(f"{g['gear']}/{n}" for n in
                                            GEAR_FILES + (f"{g['tool']['kind']}.dxf",
                                                          f"{g['tool']['kind']}.csv"))
    rigid = data["gears"][1]
    assert rigid["cutter_teeth"] == 100 and rigid["cutter_check"]["safe"] is True
    safe = [r["cutter_teeth"] for r in rigid["cutter_table"] if r["safe"]]
    assert 100 in safe and max(safe) < 202


@pytest.mark.slow
def test_pins_csv_matches_shop_json(paper_shop):
    _, out = paper_shop
    header, rows = _csv(out / "pins.csv")
    gears = {g["gear"]: g for g in json.loads((out / "shop.json").read_text())["gears"]}
    assert [r[0] for r in rows] == ["flexspline", "rigid_gear"]
    for r in rows:
        row = dict(zip(header, r))
        pins = gears[row["gear"]]["pins"]
        assert float(row["dimension_mm"]) == pytest.approx(pins["dimension_mm"], abs=1e-12)
        assert float(row["pin_diameter_mm"]) == pins["pin_diameter_mm"]
        # M from the pin centre: external over pins, internal between pins (even z)
        sign = -1.0 if row["kind"] == "between pins" else 1.0
        assert float(row["dimension_mm"]) == pytest.approx(
            2.0 * float(row["pin_centre_radius_mm"]) + sign * float(row["pin_diameter_mm"]),
            abs=1e-9)


@pytest.mark.slow
def test_cutter_dxf_reads_back_with_ezdxf(paper_shop):
    """The DXF files, read by ezdxf: millimetres, the cutter's entities, and the rack's
    profile spans one pitch pi m; the shaper cutter's outline lies between its root and
    tip circles (radii from shop.json)."""
    import ezdxf
    _, out = paper_shop
    data = {g["gear"]: g for g in json.loads((out / "shop.json").read_text())["gears"]}
    rack = ezdxf.readfile(out / "flexspline" / "hob_rack.dxf")
    assert rack.header["$INSUNITS"] == 4
    pts = []
    for e in rack.modelspace():
        if e.dxftype() == "LINE":
            pts += [(e.dxf.start.x, e.dxf.start.y), (e.dxf.end.x, e.dxf.end.y)]
        elif e.dxftype() == "SPLINE":
            pts += [(p[0], p[1]) for p in e.control_points]
    pts = np.array(pts)
    assert pts[:, 0].max() - pts[:, 0].min() == pytest.approx(math.pi * 0.5, abs=1e-9)
    tool = data["flexspline"]["tool"]
    assert pts[:, 1].max() == pytest.approx(tool["root_line_y_mm"], abs=1e-9)
    assert pts[:, 1].min() == pytest.approx(tool["tip_line_y_mm"], abs=1e-9)
    cutter = ezdxf.readfile(out / "rigid_gear" / "shaper_cutter.dxf")
    tool = data["rigid_gear"]["tool"]
    radii = []
    for e in cutter.modelspace():
        if e.dxftype() == "ARC":
            radii.append(math.hypot(e.dxf.center.x, e.dxf.center.y) + e.dxf.radius)
        elif e.dxftype() == "SPLINE":
            radii += [math.hypot(p[0], p[1]) for p in e.control_points]
    assert min(radii) >= tool["root_radius_mm"] - 1e-6
    assert max(radii) <= tool["tip_radius_mm"] + 1e-3     # control points stand off a little


@pytest.mark.slow
def test_inspection_csv_points_lie_on_the_flank_and_normals_are_unit(paper_shop):
    """Read back with csv: every point on the design flank (independent: the exact
    distance to the section's own primitives) and every normal of unit length."""
    from hd_cad.sections.biarc import distance_to
    from helpers import shop_case
    _, out = paper_shop
    for g in shop_case("paper"):
        header, rows = _csv(out / g.name / "inspection.csv")
        col = {h: i for i, h in enumerate(header)}
        xy = np.array([[float(r[col["x_mm"]]), float(r[col["y_mm"]])] for r in rows])
        n = np.array([[float(r[col["nx"]]), float(r[col["ny"]])] for r in rows])
        right = np.array([r[col["flank"]] == "right" for r in rows])
        assert right.any() and (~right).any()
        assert distance_to(xy[right], g.right_flank).max() < 1e-8
        assert distance_to(xy[~right], g.left_flank()).max() < 1e-8
        assert np.abs(np.hypot(*n.T) - 1.0).max() < 1e-9
        assert len(rows) == 2 * Design().shop.inspection_points


@pytest.mark.slow
def test_an_interfering_cutter_is_bad_input_and_nothing_is_written(tmp_path, capsys):
    d = replace(Design(), shop=ShopSpec(cutter_teeth=196))
    out = tmp_path / "out"
    assert main(["shop", str(_write(tmp_path, d)), "--out", str(out)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(err) == 1
    assert "shop.cutter_teeth = 196" in err[0] and "interferes" in err[0]
    assert "design.toml" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("name, value", [
    ("accuracy_grade", "12"), ("flexspline_pin_diameter_mm", "-1.0"),
    ("inspection_points", "1"), ("cutter_teeth", "1.5"),
])
def test_bad_shop_keys_name_the_key(tmp_path, capsys, name, value):
    lines = design_to_toml(Design()).splitlines()
    start = lines.index("[shop]")
    at = next(i for i in range(start, len(lines)) if lines[i].startswith(f"{name} = "))
    lines[at] = f"{name} = {value}"
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "o"
    assert main(["shop", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert f"shop.{name}" in err and value in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_a_pin_that_rests_on_the_tips_is_bad_input(tmp_path, capsys):
    d = replace(Design(), shop=ShopSpec(flexspline_pin_diameter_mm=2.5))
    out = tmp_path / "out"
    assert main(["shop", str(_write(tmp_path, d)), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "shop.flexspline_pin_diameter_mm = 2.5" in err
    assert not out.exists()


def test_unwritable_out_is_bad_input(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["shop", str(_write(tmp_path, Design())), "--out", str(blocker)]) == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.slow
def test_a_given_pin_and_cutter_are_used(tmp_path):
    d = replace(Design(), shop=ShopSpec(cutter_teeth=80, rigid_gear_pin_diameter_mm=0.8,
                                        inspection_points=5, accuracy_grade=5))
    out = tmp_path / "out"
    assert main(["shop", str(_write(tmp_path, d)), "--out", str(out)]) == 0
    data = json.loads((out / "shop.json").read_text())
    rigid = data["gears"][1]
    assert rigid["cutter_teeth"] == 80 and rigid["tool"]["cutter_teeth"] == 80
    assert rigid["pins"]["pin_diameter_mm"] == 0.8 and rigid["pins"]["default_pin"] is False
    assert data["accuracy_grade"] == 5
    _, rows = _csv(out / "rigid_gear" / "inspection.csv")
    assert len(rows) == 10


@pytest.mark.slow
def test_pancake_shop_covers_the_dynamic_spline(tmp_path):
    from hd_cad.io.templates import templates_dir
    src = templates_dir() / "designs" / "pancake_example.toml"
    design = load_design(src)
    out = tmp_path / "out"
    assert main(["shop", str(_write(tmp_path, design)), "--out", str(out)]) == 0
    data = json.loads((out / "shop.json").read_text())
    assert [g["gear"] for g in data["gears"]] == ["flexspline", "rigid_gear", "dynamic_spline"]
    dyn = data["gears"][2]
    assert dyn["teeth"] == 200 and dyn["internal"] is True
    assert dyn["recut"]["worst_working_deviation_mm"] <= 1e-3
    for name in GEAR_FILES + ("shaper_cutter.dxf", "shaper_cutter.csv"):
        assert (out / "dynamic_spline" / name).stat().st_size > 0


def test_a_pin_that_touches_off_the_working_flank_is_warned():
    """The circular spline takes pins up to about 2.1 mm, but above about 1.6 mm they
    touch its tip-path piece, below the working flank: hd-cad shop says so."""
    from helpers import shop_case
    from hd_cad.shop.pins import pin_dimension
    from hd_cad.shop.run import pin_warning
    rigid = shop_case("paper")[1]
    key = "shop.rigid_gear_pin_diameter_mm"
    assert pin_warning(rigid, pin_dimension(rigid), key) is None
    pins = pin_dimension(rigid, 1.8)
    assert pins.contact_radius_mm < rigid.working_radii_mm[0]
    text = pin_warning(rigid, pins, key)
    assert f"{key} = 1.8" in text and f"r = {pins.contact_radius_mm:.4f} mm" in text
