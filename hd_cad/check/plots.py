"""Figures of the interference check: penetration, clearance and contact against the
wave-generator angle, and the worst pose as a picture of the meshing zone.

Pure functions returning :class:`matplotlib.figure.Figure` (object API; the CLI saves them).
Penetration and clearance in microns, angles in degrees, lengths in mm.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from hd_cad.report.plots import _new_figure

if TYPE_CHECKING:                                  # pragma: no cover - typing only
    from matplotlib.figure import Figure

    from hd_cad.design import CheckSettings, Design
    from hd_cad.check.engine2d import Check2D, ToothCell
    from hd_cad.sections.rigid import RigidSection


def plot_check_angles(d2: "Check2D", settings: "CheckSettings", d3=None, *,
                      meshes=None) -> "Figure":
    """Penetration, least clearance and teeth in contact per section against the angle
    (the 3D engine's overlap volume below, where it ran).

    ``meshes``: for a drive with several meshes (a pancake drive), [(mesh name, Check2D,
    Check3D or None), ...] drawn together, each line named by its mesh (``d2``/``d3`` are
    then not drawn again)."""
    from matplotlib.ticker import MaxNLocator

    held = list(meshes) if meshes else [(None, d2, d3)]
    with3d = any(m[2] is not None for m in held)
    rows = 4 if with3d else 3
    fig = _new_figure(8.0, 2.2 * rows)
    axes = fig.subplots(rows, 1, sharex=True)
    for name, d2, _ in held:
        th = d2.theta_deg
        lead = f"{name}, " if name else ""
        for si, z in enumerate(d2.z_mm):
            label = f"{lead}z = {z:.2f} mm (k = {d2.k_section[si]:.4f})"
            axes[0].plot(th, 1e3 * d2.penetration_mm[:, si], lw=1.0, label=label)
            axes[1].plot(th, 1e3 * d2.min_clearance_mm[:, si], lw=1.0, label=label)
            axes[2].step(th, d2.teeth_in_contact[:, si], where="mid", lw=1.0, label=label)
    axes[0].axhline(1e3 * settings.penetration_threshold_mm, color="k", ls="--", lw=0.8,
                    label="threshold")
    axes[0].set_ylabel("2D penetration (µm)")
    axes[1].axhline(0.0, color="k", lw=0.6)
    axes[1].set_ylabel("least clearance (µm)")
    axes[2].set_ylabel(f"teeth within\n{1e3 * settings.contact_tolerance_mm:g} µm")
    axes[2].yaxis.set_major_locator(MaxNLocator(integer=True))     # whole teeth
    if with3d:
        for name, d2, d3 in held:
            if d3 is None:
                continue
            lead = f"{name}, " if name else ""
            t3 = np.asarray(d3.theta_deg)
            for si, z in enumerate(d2.z_mm):
                axes[3].plot(t3, d3.section_volume_mm3[:, si], "o-", ms=3, lw=0.8,
                             label=f"{lead}z = {z:.2f} mm slab")
            axes[3].plot(t3, d3.overlap_volume_mm3, ".-", lw=0.8,
                         label=f"{lead}whole part" if name else "whole part",
                         **({} if name else {"color": "k"}))
        axes[3].axhline(settings.overlap_volume_threshold_mm3, color="k", ls="--", lw=0.8,
                        label="threshold")
        axes[3].set_ylabel("3D overlap (mm³)")
    for ax in axes:
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=7, loc="upper right")
    if with3d:
        axes[3].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("wave-generator angle (deg)")
    names = [name for name, *_ in held if name]
    axes[0].set_title("Interference check: every tooth at each wave-generator angle"
                      + (f"\n({' and '.join(names)})" if names else ""))
    return fig


def _placed(gear, wave, polys, cell, theta_rad: float, tooth: int, neighbours: int):
    """The outlines (frame 2) of the teeth tooth - n .. tooth + n at their poses and of the
    rigid spaces nearest to them: (teeth [(j, X, Y)], rigid [(material polygon X, Y,
    toothed boundary X, Y)])."""
    from hd_cad.check.deformation import from_space_frame, space_offset, tooth_phi_rad
    from hd_cad.model.kinematics import poses, to_frame2

    phi = tooth_phi_rad(gear, theta_rad)
    teeth, spaces = [], set()
    for k in range(-neighbours, neighbours + 1):
        j = (tooth + k) % gear.z_flexspline
        p = poses(gear, wave, np.array([phi[j]]))
        q = polys.cell
        x2, y2 = to_frame2(p, q[:, 0], q[:, 1] - cell.r_m)
        teeth.append((j, *from_space_frame(gear, x2, y2, j)))
        m = j + int(space_offset(gear, p.beta[0]))          # the space the tooth is in
        spaces.update((m - 1, m, m + 1))
    r, b = polys.rigid, polys.rigid_boundary
    return teeth, [(*from_space_frame(gear, r[:, 0], r[:, 1], m),
                    *from_space_frame(gear, b[:, 0], b[:, 1], m)) for m in sorted(spaces)]


def _closest_rigid_point(design, rs, cell, wave, theta_rad: float, tooth: int):
    """Frame-2 point of the rigid boundary nearest to (deepest in) ``tooth``."""
    from hd_cad.check.deformation import from_space_frame, space_offset, tooth_phi_rad
    from hd_cad.check.engine2d import _to_cell, cell_signed_distance, rigid_samples
    from hd_cad.model.kinematics import poses

    gear = design.gear
    pts = rigid_samples(rs, gear.z_rigid).points
    p = poses(gear, wave, tooth_phi_rad(gear, theta_rad)[tooth:tooth + 1])
    m = int(space_offset(gear, p.beta[0]))                # the space it sits in: tooth + m
    a = m * 2.0 * math.pi / gear.z_rigid                  # its pose in that space's frame
    beta, psi = float(p.beta[0]) - a, float(p.psi[0]) - a
    rho = float(p.rho[0])
    X, Y = _to_cell(math.cos(psi), math.sin(psi), rho * math.sin(beta), rho * math.cos(beta),
                    pts[:, 0], pts[:, 1], cell.r_m)
    k = int(np.argmin(cell_signed_distance(cell, X, Y)))
    x, y = from_space_frame(gear, pts[k, 0], pts[k, 1], tooth + m)
    return float(x), float(y)


def plot_worst_pose(design: "Design", rs: "RigidSection", cell: "ToothCell",
                    theta_rad: float, z_mm: float, tooth: int, clearance_mm: float,
                    tol_mm: float = 0.002, neighbours: int = 2,
                    mesh: str | None = None) -> "Figure":
    """The meshing zone around ``tooth`` at ``theta_rad`` and section ``z_mm``: the rigid
    gear's material (grey) and the deformed flexspline teeth (blue; the worst in red),
    with an inset magnifying the closest (or deepest) point of the rigid boundary, and a
    legend naming each colour. ``mesh``: the internal gear's mesh, named in the title
    (a pancake drive's "circular_spline" or "dynamic_spline"; ``design`` and ``rs`` are
    then that mesh's)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from hd_cad.check.deformation import section_wave
    from hd_cad.check.engine2d import OverlapPolygons

    gear = design.gear
    wave = section_wave(design, z_mm)
    fig = _new_figure(7.0, 6.0)
    ax = fig.subplots()
    teeth, rigid = _placed(gear, wave, OverlapPolygons(cell, rs, design, tol_mm), cell,
                           theta_rad, tooth, neighbours)
    for X, Y, bx, by in rigid:
        ax.fill(X, Y, color="0.75", lw=0, zorder=1)
        ax.plot(bx, by, color="0.3", lw=0.6, zorder=1)
    for j, X, Y in teeth:
        worst = j == tooth % gear.z_flexspline
        ax.fill(X, Y, color="tab:red" if worst else "tab:blue", alpha=0.45, lw=0.8,
                ec="darkred" if worst else "navy", zorder=2)
    px, py = _closest_rigid_point(design, rs, cell, wave, theta_rad, tooth)
    ax.plot([px], [py], "k+", ms=12, mew=1.5, zorder=4)
    span = 1.2 * gear.module_mm * math.pi
    ax.set_xlim(px - span, px + span)
    ax.set_ylim(py - 1.4 * span, py + 0.8 * span)
    ax.set_aspect("equal")
    ax.set_xlabel("x2 (mm)")
    ax.set_ylabel("y2 (mm)")
    verdict = (f"penetration {-1e3 * clearance_mm:.3f} µm" if clearance_mm < 0
               else f"least clearance {1e3 * clearance_mm:.3f} µm")
    ax.set_title(("" if mesh is None else f"{mesh}: ")
                 + f"Worst pose: tooth {tooth} at {math.degrees(theta_rad):.2f} deg, "
                 f"z = {z_mm:.2f} mm: {verdict} (+)", fontsize=9)
    ax.grid(True, lw=0.3)
    # the inset: outlines at 0.01 µm chords, a window a few clearances wide
    half = max(4.0 * abs(clearance_mm), 0.005)
    ins = ax.inset_axes([0.62, 0.04, 0.36, 0.36])
    fine_teeth, fine_rigid = _placed(gear, wave, OverlapPolygons(cell, rs, design, 1e-5),
                                     cell, theta_rad, tooth, 1)
    for _, _, bx, by in fine_rigid:
        ins.plot(bx, by, color="0.3", lw=0.8)
    for j, X, Y in fine_teeth:
        ins.plot(np.r_[X, X[:1]], np.r_[Y, Y[:1]], lw=0.8,
                 color="darkred" if j == tooth % gear.z_flexspline else "navy")
    ins.plot([px], [py], "k+", ms=8)
    ins.set_xlim(px - half, px + half)
    ins.set_ylim(py - half, py + half)
    ins.set_aspect("equal")
    ins.set_title(f"+: {2e3 * half:.0f} µm wide", fontsize=7)
    ins.tick_params(labelsize=5)
    # What each colour is (the inset draws the same outlines in the same colours).
    worst_what = "deepest penetration" if clearance_mm < 0 else "least clearance"
    handles = [
        Patch(facecolor="0.75", edgecolor="0.3", lw=0.6,
              label="rigid gear: material, toothed boundary"),
        Patch(facecolor="tab:blue", alpha=0.45, edgecolor="navy", lw=0.8,
              label="flexspline teeth (deformed)"),
        Patch(facecolor="tab:red", alpha=0.45, edgecolor="darkred", lw=0.8,
              label=f"flexspline tooth {tooth}: the worst ({worst_what})"),
        Line2D([], [], color="k", marker="+", ms=10, mew=1.5, ls="none",
               label=("deepest" if clearance_mm < 0 else "closest")
               + " point of the rigid boundary (+)"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=8)
    return fig
