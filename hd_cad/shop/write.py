"""The shop pack's files in a staging folder (:func:`write_shop`).

Per gear, in a folder named after the part (``flexspline/``, ``rigid_gear/``,
``dynamic_spline/``): the cutter (``hob_rack`` or ``shaper_cutter``, DXF and CSV), the
re-cut comparison (``recut.json``, ``recut.png``), the inspection points
(``inspection.csv``) and the drawing (``drawing.svg``, ``drawing.pdf``); at the top
``pins.csv`` and ``shop.json`` (everything, summarised)."""

from __future__ import annotations

from dataclasses import asdict

from hd_cad import __version__
from hd_cad.io.dxf import section_to_dxf
from hd_cad.io.staging import json_safe
from hd_cad.sections.primitives import Loop, Section
from hd_cad.shop.run import RECUT_TARGET_MM, GearPack, ShopResult

PIN_COLUMNS = ("gear", "kind", "teeth", "pin_diameter_mm", "default_pin", "dimension_mm",
               "pin_centre_radius_mm", "contact_radius_mm", "dM_ds",
               "reference_radius_mm", "tooth_thickness_mm", "space_width_mm",
               "chordal_thickness_mm", "chordal_height_mm")


def _rows(cols: dict):
    """CSV rows of equal-length columns (floats written with 12 significant digits)."""
    def fmt(v):
        return f"{v:.12g}" if isinstance(v, float) else v
    return ([fmt(v.item() if hasattr(v, "item") else v) for v in row]
            for row in zip(*cols.values()))


def _gear_summary(p: GearPack) -> dict:
    g = p.gear
    out = {"gear": g.name, "label": g.label, "internal": g.internal, "teeth": g.teeth,
           "module_mm": g.module_mm, "pitch_diameter_mm": 2.0 * g.pitch_radius_mm,
           "tip_diameter_mm": 2.0 * g.tip_radius_mm,
           "root_diameter_mm": 2.0 * g.root_radius_mm,
           "working_flank_radii_mm": list(g.working_radii_mm),
           "tool": {"kind": p.tool_name, **p.tool.to_dict()},
           "recut": {**p.recut.to_dict(), "target_mm": RECUT_TARGET_MM,
                     "meets_target": p.meets_target},
           "pins": p.pins.to_dict(),
           "files": [f"{g.name}/{n}" for n in _gear_files(p)]}
    if p.cutter_teeth is not None:
        out["cutter_teeth"] = p.cutter_teeth
        out["cutter_check"] = p.cutter_check.to_dict()
        out["cutter_table"] = [asdict(r) for r in p.cutter_table]
    return out


def _gear_files(p: GearPack) -> list[str]:
    return [f"{p.tool_name}.dxf", f"{p.tool_name}.csv", "recut.json", "recut.png",
            "inspection.csv", "drawing.svg", "drawing.pdf"]


def write_shop(stage, result: ShopResult, *, design_label: str = "") -> list[str]:
    """Write the shop pack into ``stage`` (a :class:`~hd_cad.io.staging.Staging` or a
    prefixed view of one); returns the names written, relative to it."""
    from hd_cad.shop.drawing import gear_drawing, save_drawing, tooth_data_rows
    from hd_cad.shop.plots import plot_recut

    design = result.design
    names: list[str] = []
    for p in result.gears:
        g, d = p.gear, f"{p.gear.name}/"
        section_to_dxf({p.tool_name: Section(Loop(tuple(p.tool.profile())))},
                       stage.path(d + f"{p.tool_name}.dxf"))
        cols = p.tool.arrays()
        stage.write_csv(d + f"{p.tool_name}.csv", list(cols), _rows(cols))
        stage.write_json(d + "recut.json", json_safe(
            {**p.recut.to_dict(), "target_mm": RECUT_TARGET_MM,
             "meets_target": p.meets_target,
             "points": [{"radius_mm": float(r), "deviation_mm": float(e),
                         "working": bool(w)} for r, e, w in
                        zip(p.recut.radius_mm, p.recut.deviation_mm, p.recut.working)]}))
        stage.save_figure(d + "recut.png", plot_recut(g, p.recut, RECUT_TARGET_MM))
        header, rows = p.points.table()
        stage.write_csv(d + "inspection.csv", list(header), rows)
        rows = tooth_data_rows(g, p.pins, accuracy_grade=design.shop.accuracy_grade,
                               mating_teeth=(design.gear.z_flexspline if g.internal
                                             else design.gear.z_rigid))
        fig = gear_drawing(g, rows, title={"part": g.label, "design": design_label,
                                           "software": f"hd_cad {__version__}"},
                           pins=p.pins)
        save_drawing(fig, stage.path(d + "drawing.svg"), stage.path(d + "drawing.pdf"))
        names.extend(d + n for n in _gear_files(p))
    stage.write_csv("pins.csv", list(PIN_COLUMNS),
                    ([p.gear.name, p.pins.kind, p.gear.teeth] +
                     [getattr(p.pins, c) for c in PIN_COLUMNS[3:]] for p in result.gears))
    stage.write_json("shop.json", json_safe({
        "software": f"hd_cad {__version__}", "design": design_label,
        "recut_target_mm": RECUT_TARGET_MM, "meets_target": result.meets_target,
        "accuracy_grade": design.shop.accuracy_grade,
        "gears": [_gear_summary(p) for p in result.gears]}))
    return names + ["pins.csv", "shop.json"]


def summary_line(result: ShopResult) -> str:
    """One line: per gear its tool and the worst re-cut deviation, and the pin dimension."""
    parts = []
    for p in result.gears:
        tool = (f"shaper cutter z_c = {p.cutter_teeth}" if p.cutter_teeth is not None
                else "hob rack")
        parts.append(f"{p.gear.label}: {tool}, re-cut within "
                     f"{1e3 * p.recut.worst_working_deviation_mm:.3f} um, "
                     f"M = {p.pins.dimension_mm:.4f} mm {p.pins.kind} "
                     f"(pin {p.pins.pin_diameter_mm:g} mm)")
    return "; ".join(parts)
