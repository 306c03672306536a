"""The flank of a rigid gear that clears several swept regions at once (pure numpy): the
outer envelope of the flank boundaries of several axial sections of a coning flexspline
(``coning_compensation = "rigid"``, :mod:`hd_cad.sections.coning`).

Each section's right flank (:class:`~hd_cad.sections.rigid_flank.FlankBoundary`, frame 2,
before backlash) is a polar graph a_i(r) (polar angle from +Y2, falling as r grows) from
its tip circle up to its highest contact, continued by its radial root wall (a_i constant
above). The tooth space that clears every section's swept region has the flank
a(r) = max_i a_i(r), from the largest tip circle to the largest root circle. Between
neighbouring sample radii of all sections every a_i is linear in r (the flank points are
joined by chords, as in the fit), so the sections' dominance changes at crossings found
exactly on those chords. The envelope keeps each dominating section's own points, piece
kinds and tangents; a crossing is a corner of the flank (a junction). Above the envelope's
last crossing with a root wall the flank is that wall. Lengths in mm, angles in rad.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hd_cad.errors import DesignError
from hd_cad.sections.rigid_flank import FlankBoundary, _monotone, _polar


def _chain(fb: FlankBoundary):
    """The flank's points, unit tangents and, per point, the piece it starts (the last
    point: the last piece), each junction once."""
    pts, tan, piece = [], [], []
    for k, (p, t) in enumerate(zip(fb.pieces, fb.tangents)):
        s = 0 if k == 0 else 1
        pts.append(p[s:])
        tan.append(t[s:])
        piece.append(np.full(len(p) - s, k))
    return np.vstack(pts), np.vstack(tan), np.concatenate(piece)


def _at(r_grid, r, values):
    """Linear interpolation of the rows ``values`` (n, d) at radii ``r_grid``."""
    return np.column_stack([np.interp(r_grid, r, values[:, j]) for j in range(values.shape[1])])


def _unit(v):
    return v / np.hypot(v[:, 0], v[:, 1])[:, None]


def envelope_boundary(boundaries: Sequence[FlankBoundary]) -> FlankBoundary:
    """The flank boundary whose swept region is the union of ``boundaries``' (see the module
    notes). Raises DesignError where the envelope leaves a root wall for a flank above it
    (a radial step inside the flank, which no rigid tooth of this form has)."""
    fbs = list(boundaries)
    if len(fbs) == 1:
        return fbs[0]
    r_tip = max(f.tip_radius_mm for f in fbs)
    r_root = max(f.root_radius_mm for f in fbs)
    chains = [_chain(f) for f in fbs]
    polar = [_polar(c[0]) for c in chains]
    r_top = np.array([p[0][-1] for p in polar])
    if r_tip >= r_top.max():
        raise DesignError(f"coning compensation (rigid): the tip circle r = {r_tip:.6f} mm "
                          "of the widest section lies above every highest contact")
    grid = np.unique(np.concatenate([p[0] for p in polar] + [[r_tip]]))
    grid = grid[(grid >= r_tip) & (grid <= r_top.max())]
    a = np.array([np.interp(grid, r, ang) for r, ang in polar])      # walls: held flat
    dom = np.argmax(a, axis=0)
    change = np.flatnonzero(dom[1:] != dom[:-1])

    # the crossings: exact on the chords between grid radii g and g + 1
    ends = [(r_tip, int(dom[0]))]
    for g in change:
        p, q = int(dom[g]), int(dom[g + 1])
        d0 = a[p, g] - a[q, g]
        d1 = a[p, g + 1] - a[q, g + 1]
        t = d0 / (d0 - d1) if d0 != d1 else 0.0
        ends.append((float(grid[g] + t * (grid[g + 1] - grid[g])), q))
    runs = [(r0, (ends[i + 1][0] if i + 1 < len(ends) else math.inf), st)
            for i, (r0, st) in enumerate(ends)]

    pieces, tangents, kinds, junctions = [], [], [], []
    finished = False
    for r0, r1, st in runs:
        pts_all, tan_all, piece_of = chains[st]
        r, ang = polar[st]
        if finished:
            if r0 < r_top[st] - 1e-12:
                raise DesignError(f"coning compensation (rigid): the envelope of the "
                                  f"sections' flanks leaves a root wall at r = {r0:.6f} mm "
                                  "for a flank above it")
            continue
        if r0 >= r[-1] - 1e-12:       # this run is the section's root wall: the flank ends
            finished = True
            continue
        top = min(r1, r[-1])
        inside = np.flatnonzero((r > r0 + 1e-12) & (r < top - 1e-12))
        ends_xy = []
        for rr in (r0, top):
            aa = float(np.interp(rr, r, ang))
            ends_xy.append((rr * math.sin(aa), rr * math.cos(aa)))
        p_run = np.vstack([ends_xy[0], pts_all[inside], ends_xy[1]])
        t_run = _unit(np.vstack([_at([r0], r, tan_all), tan_all[inside],
                                 _at([top], r, tan_all)]))
        # the section's own pieces: segment j (p_run[j] -> p_run[j + 1]) lies on the chord
        # ending at the chain point after it; a chord belongs to its later point's piece
        later = np.r_[inside, min(int(np.searchsorted(r, top - 1e-12)), len(r) - 1)]
        seg = piece_of[later]
        own = fbs[st]
        cuts = np.r_[0, np.flatnonzero(seg[1:] != seg[:-1]) + 1, len(seg)]
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            if pieces:
                junctions.append(_turn_deg(tangents[-1][-1], t_run[lo]))
            pieces.append(p_run[lo:hi + 1])
            tangents.append(t_run[lo:hi + 1])
            kinds.append(own.kinds[int(seg[lo])])
        if r1 > r[-1]:                 # the section's flank ends inside the run: its wall
            finished = True
    allp = np.vstack([p if i == 0 else p[1:] for i, p in enumerate(pieces)])
    r_all, a_all = _polar(allp)
    if np.any(np.diff(r_all) <= 0) or not _monotone(r_all, a_all, 1e-9).all():
        raise DesignError("coning compensation (rigid): the envelope of the sections' "
                          "flanks is not one polar graph")
    steps = np.hypot(*np.diff(allp, axis=0).T)
    return FlankBoundary(
        pieces=tuple(pieces), tangents=tuple(tangents), kinds=tuple(kinds),
        junction_angles_deg=tuple(junctions), n_real=sum(f.n_real for f in fbs),
        n_inserted=sum(f.n_inserted for f in fbs), n_dropped=sum(f.n_dropped for f in fbs),
        max_step_mm=float(steps.max()), tip_path_cut_mm=max(f.tip_path_cut_mm for f in fbs),
        root_wall_margin_rad=min(f.root_wall_margin_rad for f in fbs),
        r_tip_land_max_mm=max(f.r_tip_land_max_mm for f in fbs),
        r_root_land_max_mm=max(f.r_root_land_max_mm for f in fbs),
        tip_radius_mm=r_tip, root_radius_mm=r_root)


def _turn_deg(t0, t1) -> float:
    """Angle (deg) between two unit tangents."""
    return math.degrees(math.atan2(abs(t0[0] * t1[1] - t0[1] * t1[0]),
                                   t0[0] * t1[0] + t0[1] * t1[1]))


__all__ = ["envelope_boundary"]
